"""Polyhedra and spheres in one scene: the polyhedron-sphere rows (volumetric law) against hand values and
the conservation laws, the cross-pair list against brute force, a pile of spheres on a rock on a facet plate
that comes to rest carrying its whole weight, momentum in a collision, and checkpoint/restore."""
import itertools
import math

import numpy as np
import pytest

from dem_solver.preflight import Preflight
from cosim_common.scene import DemSpec, SceneError, build
from dem_helpers import plate
from poly_helpers import shapes_record
from dem_solver import collider, records
from dem_solver.contacts import poly_sphere
from dem_solver.laws import table, volumetric
from dem_solver.polyhedra.shape import Polyhedron, PolyhedronSet
from dem_solver.shapes import FacetMesh
from dem_solver.solver import STATE, DemSolver

HALF = 0.025
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]
PLATE = plate(4, 4, (-0.1, -0.1), (0.1, 0.1))
ROCK = {"law": "volumetric", "volumetric_stiffness": 5e10, "tangential_stiffness": 1e10, "friction_angle": 0.5}
SAND = {"law": "linear", "stiffness": 2e5, "restitution": 0.5, "friction": 0.5}
# softer than rock on rock, as a sand grain's springs are (and so that the grains' step stays near the rock's)
ROCK_SAND = {"law": "volumetric", "volumetric_stiffness": 1e9, "tangential_stiffness": 1e5, "friction_angle": 0.5}


def scene(spheres, **extra):
    base = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3, "dt_safety": 0.4, "contact": dict(ROCK),
            "contact_pairs": [{"materials": ["sand", "sand"], **SAND}, {"materials": ["sand", "steel"], **SAND},
                              {"materials": ["rock", "sand"], **ROCK_SAND}],
            "materials": [{"name": "rock", "density": 2700.0}, {"name": "sand", "density": 2600.0},
                          {"name": "steel"}],
            "facet_material": "steel",
            "polyhedra": [{"vertices": CUBE, "position": [0.0, 0.0, HALF + 1e-4], "material": "rock"}],
            "spheres": [{"radius": r, "position": list(p), "material": "sand"} for r, p in spheres]}
    base.update(extra)
    return base


def solver(dem: dict, window: float, facets=PLATE) -> DemSolver:
    spec = build(DemSpec, dem, "dem")
    spec.check("dem")                   # as the scene's build does for its [dem]
    Preflight(spec).check()             # and the master's pre-flight
    return DemSolver(spec, FacetMesh.build(*facets) if facets is not None else FacetMesh.empty(), window)


def cube_set(position):
    shape = Polyhedron.from_vertices(CUBE)
    bodies = PolyhedronSet.build([shape])
    pos = np.array([position], float)
    # the orientation that puts the body-frame cube back on the axes it was given in
    bodies.update(pos, shape.orientation[None, :].copy())
    return bodies, pos


def law_params(kn=5e10, ks=1e10, tan_phi=math.tan(0.5)):
    p = np.zeros((1, 1, table.N_COLUMNS))
    p[0, 0, table.LAW] = volumetric.ID
    p[0, 0, table.KN], p[0, 0, table.KS], p[0, 0, table.MU] = kn, ks, tan_phi
    return p


def rows(bodies, pos, s_pos, s_vel, s_radius, hist, dt=1e-6):
    """One evaluation of the row (cube 0, sphere 0) with both at rest but the sphere's velocity s_vel."""
    out = [np.zeros((1, 3)) for _ in range(3)]
    z3 = np.zeros((1, 3))
    one = np.zeros(1, np.int64)
    quat = np.zeros((1, 4))  # placed already: the kernels read the world vertices and planes
    shapes = shapes_record(bodies, pos, quat, z3, z3, np.ones(1))
    spheres = records.Spheres(pos=s_pos, vel=s_vel, omega=z3, radius=np.array([s_radius]), mass=np.ones(1),
                              material=one, kinematic=np.zeros(1, np.bool_), inv_mass=np.ones(1),
                              inv_inertia=np.ones(1))
    cross = records.CrossRows(body=one, sphere=one, hist=hist, force=out[0], torque_body=out[1],
                              torque_sphere=out[2])
    poly_sphere.rows(shapes, spheres, cross, law_params(), dt)
    return out


def test_a_sphere_on_a_face_gets_k_n_times_its_cap_along_the_face_normal():
    bodies, pos = cube_set([0.0, 0.0, 0.0])
    r, h = 0.005, 1e-4
    s_pos = np.array([[0.004, -0.003, HALF + r - h]])
    force, t_body, t_sphere = rows(bodies, pos, s_pos, np.zeros((1, 3)), r, np.zeros((0, 6)))
    cap = math.pi * h * h * (3 * r - h) / 3
    np.testing.assert_allclose(force[0], [0.0, 0.0, -5e10 * cap], rtol=1e-12, atol=1e-12 * 5e10 * cap)
    # angular momentum about the origin: r_b x F + tau_b + r_s x (-F) + tau_s = 0
    total = np.cross(pos[0], force[0]) + t_body[0] + np.cross(s_pos[0], -force[0]) + t_sphere[0]
    assert np.abs(total).max() < 1e-12 * np.abs(force).max()


def test_sliding_sphere_builds_shear_up_to_coulomb_and_a_sphere_apart_forgets_it():
    bodies, pos = cube_set([0.0, 0.0, 0.0])
    r, h = 0.005, 1e-4
    s_pos = np.array([[0.0, 0.0, HALF + r - h]])
    slide = np.array([[1.0, 0.0, 0.0]])
    hist = np.zeros((1, 6))
    for _ in range(20):
        m_force = rows(bodies, pos, s_pos, slide, r, hist, dt=1e-5)
    fn = -m_force[0][0, 2]
    # the sphere moves +x over the cube: the force on the cube drags it along +x, at the Coulomb limit
    assert m_force[0][0, 0] == pytest.approx(fn * math.tan(0.5), rel=1e-9)
    far = np.array([[0.0, 0.0, HALF + 2 * r]])
    m_force = rows(bodies, pos, far, slide, r, hist, dt=1e-5)
    assert not hist.any() and not m_force[0].any()


def test_cross_pairs_equal_brute_force_and_come_sorted():
    rng = np.random.default_rng(4)
    pos_a = rng.uniform(-0.2, 0.2, (7, 3))
    rad_a = rng.uniform(0.02, 0.06, 7)
    pos_b = rng.uniform(-0.2, 0.2, (3000, 3))
    rad_b = rng.uniform(0.002, 0.004, 3000)
    skin = 0.001
    got_a, got_b = collider.build_cross_pairs(pos_a, rad_a, pos_b, rad_b, skin)
    d = np.linalg.norm(pos_a[:, None] - pos_b[None], axis=2)
    want_a, want_b = np.nonzero(d < rad_a[:, None] + rad_b[None] + skin)
    assert len(want_a) > 50
    np.testing.assert_array_equal(got_a, want_a)
    np.testing.assert_array_equal(got_b, want_b)
    empty_a, empty_b = collider.build_cross_pairs(pos_a, rad_a, np.zeros((0, 3)), np.zeros(0), skin)
    assert len(empty_a) == len(empty_b) == 0


def heap():
    """Nine sand grains over the cube's top face, a second layer of four above them."""
    r = 0.006
    low = [(r, (x, y, 2 * HALF + r + 2e-4)) for x in (-0.013, 0.0, 0.013) for y in (-0.013, 0.0, 0.013)]
    high = [(r, (x, y, 2 * HALF + 3 * r + 1e-3)) for x in (-0.0065, 0.0065) for y in (-0.0065, 0.0065)]
    return low + high


def test_spheres_on_a_rock_on_a_plate_come_to_rest_and_the_plate_carries_both():
    # Without rotation: a grain touching the rock alone can spin about the face normal for ever (neither law
    # resists a twist), and a spinning grain is never at rest.
    s = solver(scene(heap(), rotation=False, stop={"at_rest": True, "min_time": 0.01}), 5e-3)
    for _ in range(200):
        s.advance(None)
        if s.stop_reason:
            break
    assert s.stop_reason == "at_rest"
    st = s.state
    # spheres stay on the rock (none fell through it or off the heap's footprint)
    assert np.all(st["pos"][:, 2] > 2 * HALF)
    assert np.all(np.isfinite(st["pos"])) and np.all(np.isfinite(st["p_pos"]))
    carried = -s.vertex_force_last.sum(axis=0)
    assert carried[2] == pytest.approx(s.total_mass * 9.81, rel=1e-3)
    # the rock carries the sand; at the rest speed (1e-4 m/s) a sand spring may still swing by k v / omega,
    # ~1% of a grain's weight, so this sum is looser than the plate's
    sand = st["mass"].sum() * 9.81
    assert len(st["ps_body"]) > 0
    assert st["sphere_force_last"][:, 2].sum() == pytest.approx(sand, rel=1e-2)


def test_a_sphere_knocks_a_free_rock_and_momentum_is_kept():
    r = 0.01
    dem = scene([(r, (-HALF - r - 1e-3, 0.003, 0.002))], gravity=[0.0, 0.0, 0.0], cundall_damping=0.0,
                polyhedra=[{"vertices": CUBE, "position": [0.0, 0.0, 0.0], "material": "rock"}])
    dem["spheres"][0]["velocity"] = [2.0, 0.0, 0.0]
    s = solver(dem, 2e-3, facets=None)
    st = s.state
    before = st["mass"] @ st["vel"] + s.p_mass @ st["p_vel"]
    for _ in range(10):
        s.advance(None)
    after = st["mass"] @ st["vel"] + s.p_mass @ st["p_vel"]
    assert st["p_vel"][0, 0] > 0.1 and st["vel"][0, 0] < 2.0       # they met
    np.testing.assert_allclose(after, before, atol=1e-12 * abs(before[0]))


def test_restore_repeats_a_mixed_run_bit_for_bit():
    s = solver(scene(heap()), 2e-3)
    for _ in range(3):
        s.advance(None)
    s.checkpoint()
    for _ in range(3):
        s.advance(None)
    first = {key: s.state[key].copy() for key in STATE}
    s.restore()
    for _ in range(3):
        s.advance(None)
    for key in STATE:
        np.testing.assert_array_equal(s.state[key], first[key], err_msg=key)


@pytest.mark.parametrize("change, message", [
    ({"contact_pairs": [{"materials": ["rock", "sand"], **ROCK_SAND}]},
     "law = 'volumetric' applies to spheres of 'sand' against 'sand'"),
    ({"contact_pairs": [{"materials": ["sand", "sand"], **SAND}, {"materials": ["sand", "steel"], **SAND},
                        {"materials": ["rock", "sand"], **SAND}]},
     "law = 'linear' applies to polyhedra of 'rock' against 'sand'"),
])
def test_mixed_scene_errors_name_the_key(change, message):
    with pytest.raises(SceneError) as err:
        solver(scene(heap(), **change), 1e-3)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_small_sphere_against_a_rock_lowers_the_automatic_step():
    # rock on sand as stiff as rock on rock (the default [dem.contact]): a 1 mm grain's step is the scene's
    stiff = [{"materials": ["sand", "sand"], **SAND}, {"materials": ["sand", "steel"], **SAND}]
    alone = solver(scene([], contact_pairs=stiff), 1e-3)
    small = solver(scene([(0.001, (0.0, 0.0, 0.2))], contact_pairs=stiff), 1e-3)
    m = 4.0 / 3.0 * math.pi * 0.001 ** 3 * 2600.0
    # the cap's cross-section pi r^2 through the centre; three shear springs at the surface (3.5 k_s / m each)
    omega2 = (5e10 * math.pi * 0.001 ** 2 + 3 * 3.5 * 1e10) / m
    expected = 2.0 / math.sqrt(omega2)
    assert small.critical_dt == pytest.approx(expected, rel=1e-12) and small.critical_dt < alone.critical_dt


def test_a_grain_under_the_plate_is_not_pushed_through_it_by_the_rocks_facet_depth():
    """The facets' depth behind them is each kind's own: a rock's (twice its radius) would reach a grain 3 cm
    under the plate and shoot it up through it."""
    dem = scene([(0.006, (0.0, 0.0, -0.03))], gravity=[0.0, 0.0, 0.0],
                polyhedra=[{"vertices": CUBE, "position": [0.3, 0.3, 0.3], "material": "rock"}])
    s = solver(dem, 1e-3)
    s.advance(None)
    assert np.abs(s.state["vel"]).max() == 0.0
    np.testing.assert_array_equal(s.state["pos"][0], [0.0, 0.0, -0.03])


def test_a_scene_step_above_the_limit_is_refused_by_a_solver_started_without_the_check():
    limit = solver(scene([]), 1e-3).critical_dt
    dt = 1.5 * limit
    with pytest.raises(ValueError, match=r"^dem.dt = .* is above the critical time step .*allow_unstable_dt"):
        solver(scene([], dt=dt), 1e-3)
    # shortened to a whole number of steps per window
    assert solver(scene([], dt=dt, allow_unstable_dt=True), 1e-3).dt == pytest.approx(1e-3 / math.ceil(1e-3 / dt))

