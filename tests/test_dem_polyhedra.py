"""Polyhedra in the DEM solver: scene validation, rest on a facet plate, the press wall and its force stop,
the penetration-peak stop, polyhedron pairs, vertex force reduction and bit-identical checkpoint/restore."""
import itertools

import numpy as np
import pytest

from dem_solver.preflight import Preflight
from cosim_common.scene import DemSpec, SceneError, build
from dem_helpers import plate
from dem_solver.shapes import FacetMesh
from dem_solver.solver import STATE, DemSolver

LAW = {"law": "volumetric", "volumetric_stiffness": 5e10, "tangential_stiffness": 1e10, "friction_angle": 0.5}
HALF = 0.025
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]
PLATE = plate(4, 4, (-0.1, -0.1), (0.1, 0.1))


def scene(**extra):
    base = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3, "dt_safety": 0.4, "contact": dict(LAW),
            "materials": [{"name": "default", "density": 2700.0}],
            "polyhedra": [{"vertices": CUBE, "position": [0.01, -0.02, HALF + 1e-4]}]}
    base.update(extra)
    return base


def solver(dem: dict, window: float, facets=None) -> DemSolver:
    spec = build(DemSpec, dem, "dem")
    spec.check("dem")                   # as the scene's build does for its [dem]
    Preflight(spec).check()             # and the master's pre-flight
    return DemSolver(spec, FacetMesh.build(*facets) if facets is not None else FacetMesh.empty(), window)


def run(s, windows):
    for _ in range(windows):
        s.advance(None)
        if s.stop_reason:
            break


def weight(s):
    return s.total_mass * 9.81


@pytest.mark.parametrize("change, message", [
    ({"contact": {"law": "linear", "stiffness": 1e5}}, "dem.contact.law = 'linear' applies to polyhedra"),
    ({"contact": {"law": "volumetric"}}, "missing key 'dem.contact.volumetric_stiffness'"),
    ({"contact": {"law": "volumetric", "volumetric_stiffness": 5e10, "friction_angle": 0.5}},
     "dem.contact.tangential_stiffness is needed"),
    ({"polyhedra": [{"vertices": CUBE, "voronoi": {"size": [0.1, 0.1, 0.1]}}]},
     "dem.polyhedra[0] needs exactly one of voronoi or vertices"),
    ({"polyhedra": [{"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]}]},
     "dem.polyhedra[0].vertices do not span a solid"),
    ({"polyhedra": [{"voronoi": {"size": [0.1, 0.1]}}]}, "dem.polyhedra[0].voronoi.size must have 3 entries"),
    ({"spheres": [{"radius": 0.01, "density": 1000.0, "position": [0, 0, 1]}]},
     "dem.spheres[0].material = 'default' is the material of polyhedra too"),
])
def test_scene_errors_name_the_key(change, message):
    with pytest.raises(SceneError) as err:
        solver(scene(**change), 1e-3, facets=PLATE)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_cube_comes_to_rest_and_its_facet_forces_carry_its_weight():
    s = solver(scene(stop={"at_rest": True, "min_time": 0.005}), 2e-3, facets=PLATE)
    run(s, 200)
    assert s.stop_reason == "at_rest"
    f = s.vertex_force_last
    np.testing.assert_allclose(f.sum(axis=0), [0.0, 0.0, -weight(s)], rtol=1e-3, atol=1e-3 * weight(s))
    # The reactions act below the cube's centroid: their moment about it vanishes (to the rest tolerance).
    moment = np.cross(s.facet_positions() - s.state["p_pos"][0], f).sum(axis=0)
    assert np.all(np.abs(moment[:2]) < 1e-3 * weight(s) * HALF)
    assert s.max_penetration > 0.0
    # the same contacts, per contact: force on the facets, points on the plate, footprints of the cube's face
    contacts = s.facet_contacts()
    np.testing.assert_allclose(contacts["contact_force"].sum(axis=0), f.sum(axis=0), rtol=1e-12)
    assert np.allclose(contacts["contact_point"][:, 2], 0.0, atol=1e-12)
    area = np.pi * (contacts["contact_radius"] ** 2).sum()
    assert area == pytest.approx((2 * HALF) ** 2, rel=1e-9)
    polygons, forces = s.footprints()               # the footprints tile the cube's bottom face
    shoelace = [0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]) for p in polygons]
    assert sum(shoelace) == pytest.approx((2 * HALF) ** 2, rel=1e-9)
    np.testing.assert_allclose(forces.sum(axis=0), f.sum(axis=0), rtol=1e-12)
    # the footprint mapping gets the same polygons with each contact (the facets here do not move)
    start, corners = contacts["contact_polygon_start"], contacts["contact_polygon_body"]
    assert len(start) == len(contacts["contact_force"]) + 1 and np.all(np.diff(start) >= 3)
    mapped = [corners[a:b] for a, b in zip(start[:-1], start[1:])]
    assert sum(len(p) for p in mapped) == sum(len(p) for p in polygons)
    np.testing.assert_allclose(np.concatenate(mapped), np.concatenate(polygons), atol=1e-15)


def test_press_wall_starts_at_rest_just_above_and_stops_at_its_force():
    limit = 2000.0
    s = solver(scene(walls=[{"point": [0.0, 0.0, 1.0], "normal": [0.0, 0.0, -1.0], "velocity": [0.0, 0.0, -0.005],
                             "group": "press", "start": "at_rest", "start_gap": 2e-4}],
                     stop={"force_group": "press", "force_limit": limit, "rest_speed": 1e-3, "min_time": 0.005}),
               2e-3, facets=PLATE)
    run(s, 400)
    st = s.state
    assert s.stop_reason == "force_limit"
    assert st["wall_active"][0] == 1.0
    # it started 0.2 mm above the cube (not at z = 1) and pressed it a few tens of micrometres into the plate
    assert 2 * HALF - 1e-4 < st["wall_point"][0, 2] < 2 * HALF
    wall = st["wall_force_last"].sum(axis=0)
    assert limit <= wall[2] < 1.05 * limit                                 # the cube pushes it up
    # quasi-static: the plate carries the press and the weight
    assert -s.vertex_force_last.sum(axis=0)[2] == pytest.approx(wall[2] + weight(s), rel=0.02)


def test_penetration_peak_stop_reports_the_deepest_step():
    s = solver(scene(cundall_damping=0.0, polyhedra=[{"vertices": CUBE, "position": [0.0, 0.0, 0.03],
                                                      "velocity": [0.0, 0.0, -2.0]}],
                     stop={"penetration_peak": True}), 1e-4, facets=PLATE)
    run(s, 200)
    assert s.stop_reason == "penetration_peak"
    st = s.state
    peak = st["pen"][0]
    assert peak > 0 and st["pen"][1] < 0.5 * peak
    assert not np.array_equal(s.vertex_force_last, st["vertex_force_last"])   # the peak copy, not the last
    # at the deepest step the cube is (nearly) stopped: its force is the largest, k_n V with V = A d
    fz = -s.vertex_force_last.sum(axis=0)[2]
    assert fz == pytest.approx(5e10 * (2 * HALF) ** 2 * peak, rel=0.02)
    assert s.facet_contacts()["contact_force"].sum(axis=0) == pytest.approx(s.vertex_force_last.sum(axis=0))
    assert s.footprints()[1].sum(axis=0) == pytest.approx(s.vertex_force_last.sum(axis=0))


def test_two_cubes_collide_conserving_momentum_and_energy():
    s = solver(scene(gravity=[0.0, 0.0, 0.0], cundall_damping=0.0, dt_safety=0.2,
                     contact={"law": "volumetric", "volumetric_stiffness": 5e10},
                     polyhedra=[{"vertices": CUBE, "position": [-0.03, 0.0, 0.0], "velocity": [1.0, 0.0, 0.0]},
                                {"vertices": CUBE, "position": [0.03, 0.002, 0.0], "velocity": [-1.0, 0.0, 0.0]}]),
               1e-3)
    e0 = s.kinetic_energy()
    run(s, 30)
    vel = s.state["p_vel"]
    assert vel[0, 0] < -0.9 and vel[1, 0] > 0.9                 # they bounced back
    np.testing.assert_allclose(vel.sum(axis=0), 0.0, atol=1e-9)
    # elastic, no damping: the explicit step's error only (it shrinks with dt: 0.2 % at 0.2 x the estimate)
    assert s.kinetic_energy() == pytest.approx(e0, rel=3e-3)
    assert abs(s.state["p_omega"][0, 2]) > 1.0                 # the off-centre contact set them spinning


def state_of(s):
    return {k: np.array(s.state[k], copy=True) for k in STATE}


def test_checkpoint_restore_is_bit_identical(tmp_path):
    # two rocks thrown at each other, a third at a wall, all landing on the plate
    start = [([-0.03, 0.0], [0.5, 0.0]), ([0.03, 0.0], [-0.5, 0.0]), ([0.0, 0.05], [0.0, 0.5])]
    rocks = [{"voronoi": {"size": [0.04, 0.04, 0.04], "seed": k}, "position": [x, y, 0.0], "lowest_z": 5e-4,
              "velocity": [vx, vy, 0.0], "angular_velocity": [0.0, 3.0, 1.0]}
             for k, ((x, y), (vx, vy)) in enumerate(start)]
    walls = [{"point": [0.0, 0.08, 0.0], "normal": [0.0, -1.0, 0.0]}]
    make = lambda: solver(scene(polyhedra=rocks, walls=walls), 2e-3, facets=PLATE)
    s = make()
    used = set()
    for _ in range(20):
        s.advance(None)
        used |= {key for key in ("hist_pf", "hist_pp", "hist_pw") if np.any(s.state[key] != 0)}
    assert used == {"hist_pf", "hist_pp", "hist_pw"}, "every shear history is exercised"
    s.checkpoint(str(tmp_path / "dem.npz"))
    run(s, 10)
    first = state_of(s)
    fresh = make()
    fresh.restore(str(tmp_path / "dem.npz"))
    run(fresh, 10)
    for key in STATE:
        assert np.array_equal(first[key], fresh.state[key]), key
