"""Tools in prescribed rigid motion (`fem.motion.velocity`), non-matching facet meshes (`dem.facet_mesh`), and
smoke runs of the scenes that use them (configs/tine_in_soil.toml, configs/chute.toml) at reduced size.

A moving tool is solved in its own frame: its facets are the rigid motion plus the elastic displacement, and the
FE load is the DEM force in that frame, so a scene and the same scene seen from the tool (the tool at rest, every
other velocity less the tool's) give the same FE answer.
"""
import csv
import math

import meshio
import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import CONFIGS, read_summary, run_cli
from dem_helpers import plate, solver, sphere

TOOL_V = np.array([0.3, -0.1, 0.0])


def test_moving_facets_are_the_rigid_motion_plus_the_elastic_displacement():
    verts, tri = plate(4, 4, (0.0, 0.0), (0.1, 0.1))
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": 1e-4,
           "contact": {"law": "linear", "stiffness": 1e3, "restitution": 0.5},
           "spheres": [sphere(0.005, (0.5, 0.5, 0.5), kinematic=True)]}
    s = solver(dem, 1e-3, (verts, tri), fe_motion={"velocity": TOOL_V.tolist()})
    rng = np.random.default_rng(0)
    for _ in range(3):
        u = 1e-4 * rng.standard_normal(verts.shape)
        s.advance(u)
        assert np.allclose(s.facet_positions(), verts + TOOL_V * s.time + u, rtol=0, atol=1e-15)


def test_contact_points_in_the_tool_frame():
    """A sphere carried along with the moving plate while pressing on it touches the same point of the plate."""
    verts, tri = plate(4, 4, (0.0, 0.0), (0.1, 0.1))
    start = np.array([0.037, 0.061, 0.005 - 1e-5])
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": 1e-4,
           "contact": {"law": "linear", "stiffness": 1e3, "restitution": 0.5},
           "spheres": [sphere(0.005, start, velocity=TOOL_V + [0.0, 0.0, -0.01], kinematic=True)]}
    s = solver(dem, 1e-3, (verts, tri), contacts_output=True, fe_motion={"velocity": TOOL_V.tolist()})
    for _ in range(4):
        s.advance(None)
    contacts = s.facet_contacts()
    assert len(contacts["contact_point"]) == 1
    last_step = s.time - s.dt
    assert np.allclose(contacts["contact_point"][0], [*(start[:2] + TOOL_V[:2] * last_step), 0.0], atol=1e-12)
    assert np.allclose(contacts["contact_point_body"][0], [*start[:2], 0.0], atol=1e-12)


def test_the_tool_torque_is_the_moment_of_its_facet_forces_about_its_moving_centre():
    """The sphere pressing on the moving plate at (0.037, 0.061): the plate's torque about the point its frame's
    origin has moved to is that point's lever times the contact force."""
    verts, tri = plate(4, 4, (0.0, 0.0), (0.1, 0.1))
    start = np.array([0.037, 0.061, 0.005 - 1e-5])
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": 1e-4,
           "contact": {"law": "linear", "stiffness": 1e3, "restitution": 0.5},
           "spheres": [sphere(0.005, start, velocity=TOOL_V + [0.0, 0.0, -0.01], kinematic=True)]}
    s = solver(dem, 1e-3, (verts, tri), contacts_output=True, fe_motion={"velocity": TOOL_V.tolist()})
    for _ in range(4):
        s.advance(None)
    force = s.vertex_force_last.sum(axis=0)
    assert force[2] < 0.0                                   # the sphere pushes the plate down
    lever = np.array([*start[:2], 0.0])                     # in the plate's frame, where its origin is
    np.testing.assert_allclose(s.tool_torque(), np.cross(lever, force), rtol=1e-9, atol=1e-15)


def test_only_contacts_on_the_fe_body_go_to_the_footprint_mapping(tmp_path):
    """A chute (a mesh file) and the FE body's facets both touched: the coupling gets the FE body's contact."""
    verts, tri = plate(2, 2, (0.0, 0.0), (0.1, 0.1))
    meshio.write(tmp_path / "chute.stl", meshio.Mesh(verts + [0.5, 0.0, 0.0], [("triangle", tri)]), binary=True)
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": 1e-4, "meshes": [{"file": str(tmp_path / "chute.stl")}],
           "contact": {"law": "linear", "stiffness": 1e3, "restitution": 0.5},
           "spheres": [sphere(0.005, (0.03, 0.04, 0.0049), kinematic=True),
                       sphere(0.005, (0.53, 0.04, 0.0049), kinematic=True)]}
    s = solver(dem, 1e-3, (verts, tri), contacts_output=True)
    s.advance(None)
    assert len(s.facet_contacts()["contact_facet"]) == 2
    fe = s.facet_contacts(fe_only=True)
    assert len(fe["contact_facet"]) == 1 and fe["contact_facet"][0] < len(tri)
    assert np.allclose(fe["contact_point"][0], [0.03, 0.04, 0.0])


def test_an_inflow_box_without_room_inserts_the_rest_later():
    """The chute's inflow: spheres due while the box is still full come in later windows, none is lost."""
    dem = {"gravity": [0.0, 0.0, -9.81], "materials": [{"name": "grain", "density": 2600.0}],
           "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5},
           "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]}],
           "generate": [{"lo": [0, 0, 0.1], "hi": [0.012, 0.012, 0.112], "count": 12, "rate": 1e5,
                         "radius_min": 0.0025, "radius_max": 0.003, "material": "grain",
                         "velocity": [0, 0, -1.0]}]}
    s = solver(dem, 5e-3)
    counts = []
    for _ in range(20):
        s.advance(None)
        counts.append(len(s.state["radius"]))
    assert counts[0] < 12 and counts[-1] == 12


FRAME_SCENE = """
[run]
end_time = 0.05

[dem]
dt = 1.0e-4
gravity = [0.0, 0.0, 0.0]

[dem.contact]
law = "linear"
stiffness = 1000.0
restitution = 0.5
friction = 0.3

[[dem.spheres]]
radius = 0.01
density = 1000.0
position = [{x}, 0.05, 0.0199]
velocity = [{vx}, {vy}, -0.01]
kinematic = true

[fem]
order = 2
fixed = ["bottom"]

[fem.mesh]
type = "block"
size = [0.1, 0.1, 0.01]
divisions = [4, 4, 1]

[fem.material]
E = 2.0e8
nu = 0.3

[fem.motion]
velocity = [{tx}, {ty}, 0.0]

[[fem.probes]]
name = "under"
point = [0.05, 0.05, 0.005]

[coupling]
mode = "{mode}"
window = 5.0e-3
mapping = "{mapping}"
"""


@pytest.mark.parametrize("mode, mapping", [("one-way", "footprint"), ("two-way-explicit", "vertex")])
def test_a_moving_tool_gives_the_answer_of_the_tool_at_rest(tmp_path, mode, mapping):
    """The plate dragged along under a pressing sphere against the plate at rest with the sphere sliding the
    other way: the same contact, the same FE load (in the tool frame), the same stress."""
    summaries = {}
    for frame, tool, ball in (("tool", TOOL_V, np.zeros(3)), ("world", np.zeros(3), -TOOL_V)):
        path = tmp_path / f"{frame}.toml"
        path.write_text(FRAME_SCENE.format(x=0.06, vx=ball[0], vy=ball[1], tx=tool[0], ty=tool[1], mode=mode,
                                           mapping=mapping))
        proc = run_cli("cosim", "run", str(path), "--out", str(tmp_path / frame), "--quiet")
        assert proc.returncode == 0, proc.stderr
        summaries[frame] = read_summary(tmp_path / frame)
    moving, resting = summaries["world"], summaries["tool"]
    fem_m, fem_r = moving["fem"], resting["fem"]
    force = np.array(fem_r["reaction_total"])
    assert abs(force[2]) > 0.1 and abs(force[0]) > 0.02        # pressed and dragged: friction acts
    assert np.allclose(fem_m["reaction_total"], force, rtol=1e-6, atol=1e-9 * np.abs(force).max())
    assert math.isclose(fem_m["probes"]["under"]["von_mises"], fem_r["probes"]["under"]["von_mises"],
                        rel_tol=1e-6)
    assert math.isclose(fem_m["max_displacement"], fem_r["max_displacement"], rel_tol=1e-6)
    assert resting["events"]["tool_displacement"] == pytest.approx(list(TOOL_V * 0.05))
    assert "tool_displacement" not in moving["events"]
    # the FE body is written where the tool is, lined up with the DEM facets
    fe = meshio.read(next((tmp_path / "tool").glob("fe_body_*.vtu")))
    facets = meshio.read(next((tmp_path / "tool").glob("dem_*_facets.vtu")))
    assert np.allclose(fe.points.min(axis=0), TOOL_V * 0.05, atol=1e-12)
    assert np.allclose(facets.points[:, :2].min(axis=0), (TOOL_V * 0.05)[:2], atol=1e-6)


def _history(out):
    with open(out / "history.csv") as f:
        return list(csv.DictReader(f))


def test_tine_in_soil_smoke(tmp_path):
    """configs/tine_in_soil.toml as it is but with a smaller, nearer bed and half the time."""
    out = tmp_path / "tine"
    proc = run_cli("cosim", "run", str(CONFIGS / "tine_in_soil.toml"), "--out", str(out), "--quiet",
                   "--set", "dem.generate.0.count=700", "--set", "dem.generate.0.lo=[0.02, 0.0, 0.0]",
                   "--set", "dem.generate.0.hi=[0.16, 0.12, 0.12]", "--set", "run.end_time=0.3")
    assert proc.returncode == 0, proc.stderr
    s = read_summary(out)
    assert s["mode"] == "two-way-explicit" and s["dem"]["particles"] == 700
    assert s["events"]["tool_displacement"] == pytest.approx([0.15, 0.0, 0.0])
    rows = _history(out)
    draft = [-float(r["facet_force_x"]) for r in rows]
    assert max(draft) > 0.1                                   # the soil resists the tine's motion
    # the draft acts below the frame's origin (z = 0 at the floor, the tine reaches down to 14 mm): about y
    torque = [float(r["tool_torque_y"]) for r in rows]
    assert all(math.isfinite(t) for t in torque) and max(abs(t) for t in torque) > 0.0
    assert s["fem"]["probes"]["shank"]["von_mises"] > 0 and s["coupling"]["force_conservation_error"] < 1e-9
    # static: the mount carries what the soil puts on the tine
    assert np.allclose(np.array(s["fem"]["reaction_total"]), -np.array(s["coupling"]["force_total"]),
                       atol=1e-6 * np.abs(s["coupling"]["force_total"]).max())
    # the facets at the end are the tine's surface moved rigidly, plus (a window behind) its elastic deflection
    facets = meshio.read(sorted(out.glob("dem_*_facets.vtu"))[-1])
    fe = meshio.read(sorted(out.glob("fe_body_*.vtu"))[-1])
    reference = meshio.read(CONFIGS / "meshes" / "tine.msh").points
    assert np.allclose(fe.points[:len(reference)], reference + [0.15, 0.0, 0.0], atol=1e-12)
    gap, _ = cKDTree(fe.points).query(facets.points)
    # apart by at most the deflection the DEM ran with in the last window plus the one the FE answered with
    assert gap.max() <= float(rows[-1]["facet_displacement_max"]) + s["fem"]["max_displacement"] + 1e-12
    # the soil sliding over the tine wears it: on the skin only, where the VTUs and the summary say
    assert s["wear"]["volume"] > 0.0 and (out / "wear.png").is_file()
    # the facets' depths, averaged at the skin's nodes: somewhere worn, nowhere deeper than the deepest facet
    assert 0.0 < fe.point_data["wear_depth"].max() <= s["wear"]["max_depth"]
    assert facets.cell_data["wear_depth"][0].max() == pytest.approx(s["wear"]["max_depth"], rel=1e-9)


@pytest.mark.parametrize("mapping", ["vertex", "footprint"])
def test_chute_smoke(tmp_path, mapping):
    """configs/chute.toml as it is but with fewer particles and a shorter run: the grains reach the plate through
    its own (non-matching) facet mesh, the load reaches the FE plate with force and moment conserved."""
    out = tmp_path / "chute"
    proc = run_cli("cosim", "run", str(CONFIGS / "chute.toml"), "--out", str(out), "--quiet",
                   "--set", "dem.generate.0.count=250", "--set", "run.end_time=0.35",
                   "--set", f"coupling.mapping={mapping}")
    assert proc.returncode == 0, proc.stderr
    s = read_summary(out)
    assert s["dem"]["facets"] == 70 and s["dem"]["particles"] == 250
    rows = _history(out)
    assert min(float(r["facet_force_z"]) for r in rows) < -0.05    # grains pressing on the plate
    c = s["coupling"]
    assert c["exchanges"] == 7 and c["force_conservation_error"] < 1e-9 and c["moment_conservation_error"] < 1e-9
    assert np.linalg.norm(c["force_total"]) > 0
    assert s["fem"]["probes"]["mid_span_bottom"]["von_mises"] > 0


def test_a_facet_mesh_off_the_fe_surface_is_a_one_line_error(tmp_path):
    verts, tri = plate(3, 3, (0.0, 0.0), (0.1, 0.1), z=0.012)
    meshio.write(tmp_path / "facets.stl", meshio.Mesh(verts, [("triangle", tri)]), binary=True)
    scene = FRAME_SCENE.format(x=0.06, vx=0.0, vy=0.0, tx=0.0, ty=0.0, mode="one-way", mapping="vertex")
    scene = scene.replace("[dem.contact]", '[dem.facet_mesh]\nfile = "facets.stl"\n\n[dem.contact]')
    path = tmp_path / "scene.toml"
    path.write_text(scene)
    proc = run_cli("cosim", "run", str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert proc.returncode == 2
    message = proc.stderr.strip()
    assert "\n" not in message and "DEM facet vertex" in message and "0.002 m from the FE surface" in message
