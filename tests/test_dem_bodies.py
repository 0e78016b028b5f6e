"""Moving walls with a force stop, surface meshes from files (STL), particle generation and inflow."""
import meshio
import numpy as np
import pytest

from dem_helpers import solver, sphere


def box_stl(path, lo, hi):
    """A closed box surface as STL, triangles counter-clockwise seen from outside."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    pts = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                    [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    tri = [[a, b, c] for a, b, c, d in quads] + [[a, c, d] for a, b, c, d in quads]
    meshio.write(path, meshio.Mesh(pts, [("triangle", np.array(tri))]), binary=True)
    return path


def test_press_wall_stops_at_its_force_limit():
    R, limit = 0.005, 5.0
    dem = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3,
           "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5},
           "spheres": [sphere(R, (0.0, 0.0, R))],
           "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]},
                     {"point": [0, 0, 2 * R + 0.001], "normal": [0, 0, -1], "velocity": [0, 0, -0.05],
                      "group": "press"}],
           "stop": {"force_group": "press", "force_limit": limit}}
    s = solver(dem, 1e-3)
    for _ in range(200):
        s.advance(None)
        if s.stop_reason:
            break
    assert s.stop_reason == "force_limit"
    press = np.linalg.norm(s.state["wall_force_last"][1])
    assert limit <= press < limit * 1.01
    # the press moved at its speed until it stopped
    assert s.state["wall_point"][1, 2] == pytest.approx(2 * R + 0.001 - 0.05 * s.time, abs=1e-12)
    steps = s.steps
    s.advance(None)
    assert s.steps == steps, "a stopped DEM does not step on"


def test_stl_container_holds_the_particles_it_was_filled_with(tmp_path):
    stl = str(box_stl(tmp_path / "box.stl", (0, 0, 0), (0.05, 0.05, 0.05)))
    dem = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3,
           "materials": [{"name": "grain", "density": 2600.0}],
           "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5, "friction": 0.3},
           "meshes": [{"file": stl, "flip_normals": True, "group": "box"}],
           "generate": [{"region": "mesh", "file": stl, "count": 60, "radius_min": 0.003, "radius_max": 0.004,
                         "material": "grain", "seed": 1}]}
    s = solver(dem, 0.01)
    assert len(s.facets.triangles) == 12 and len(s.facets.vertices) == 8
    pos, r = s.state["pos"], s.state["radius"]
    assert len(r) == 60
    assert np.all(pos - r[:, None] >= 0) and np.all(pos + r[:, None] <= 0.05)
    for _ in range(60):
        s.advance(None)
    pos = s.state["pos"]
    assert np.all(pos > 0) and np.all(pos < 0.05)
    assert s.kinetic_energy() < 1e-6


def test_generation_is_reproducible_and_inflow_inserts_at_its_rate():
    base = {"gravity": [0.0, 0.0, -9.81], "materials": [{"name": "grain", "density": 2600.0}],
            "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5},
            "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]}
    fill = {"lo": [0, 0, 0], "hi": [0.05, 0.05, 0.05], "count": 50, "radius_min": 0.002, "radius_max": 0.003,
            "material": "grain", "seed": 5}
    a = solver({**base, "generate": [fill]}, 1e-3)
    b = solver({**base, "generate": [fill]}, 1e-3)
    c = solver({**base, "generate": [{**fill, "seed": 6}]}, 1e-3)
    assert np.array_equal(a.state["pos"], b.state["pos"]) and not np.array_equal(a.state["pos"], c.state["pos"])
    radii = a.state["radius"]
    assert radii.min() >= 0.002 and radii.max() <= 0.003
    inflow = {**fill, "lo": [0, 0, 0.1], "hi": [0.05, 0.05, 0.12], "rate": 1000.0, "count": 40,
              "velocity": [0, 0, -1.0]}
    s = solver({**base, "spheres": [sphere(0.003, (0.02, 0.02, 0.003), material="grain")],
                "generate": [inflow]}, 5e-3)
    counts = []
    for _ in range(10):
        s.advance(None)
        counts.append(len(s.state["radius"]))
    assert counts[0] == 1 + 5 and counts[5] == 1 + 30 and counts[-1] == 1 + 40
    s.checkpoint()
    s.advance(None)
    moved = s.state["pos"].copy()
    s.restore()
    s.advance(None)
    assert np.array_equal(moved, s.state["pos"])
