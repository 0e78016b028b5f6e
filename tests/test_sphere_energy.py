"""The energy balance of scenes of spheres and of spheres with polyhedra (dem_solver/sphere_energy.py, engine.py):
the laws' stored energy is the work of their springs; an undamped frictionless bounce keeps its energy; a damped,
rubbing, spinning heap with a pushing wall and a grip closes its balance with the contacts and the damping
taking energy out, never putting it in; a bonded pair swinging stores and gives back; a rock with grains and a
load closes it too. The balance's error is the integrator's (the kinetic theorem of the leapfrog over the run,
O(dt^2)); the dissipation of an undamped contact the leapfrog's O(dt)."""

import numpy as np
import pytest

from dem_helpers import plate, solver, sphere
from dem_solver.laws import hertz_mindlin, linear
from dem_solver.laws.columns import E_STAR, KN, KS, N_COLUMNS

PLATE = plate(2, 2, (-0.05, -0.05), (0.05, 0.05))


def _work(force, depths):
    """The work of pressing a spring from 0 to each depth (trapezoids)."""
    values = np.array([force(d) for d in depths])
    return np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(depths))])


@pytest.mark.parametrize("law", ["linear", "hertz_mindlin"])
def test_a_law_s_stored_energy_is_the_work_of_its_spring(law):
    p = np.zeros(N_COLUMNS)
    p[KN], p[KS], p[E_STAR] = 1e5, 3e4, 2e8
    r_eff, m_eff = 0.004, 1e-3
    module = linear if law == "linear" else hertz_mindlin
    depths = np.linspace(0.0, 1e-4, 4001)
    # the undamped law's force (zero rate: no dashpot; no force at no overlap)
    work = _work(lambda d: module.force_and_tangent_stiffness(p, d, 0.0, r_eff, m_eff, 1e-6)[0] if d > 0.0 else 0.0,
                 depths)
    stored = np.array([module.elastic_energy(p, d, r_eff)[0] for d in depths])
    np.testing.assert_allclose(stored[400::400], work[400::400], rtol=1e-5)
    # and the tangential stiffness the energy counts with is the force law's own
    assert module.elastic_energy(p, 5e-5, r_eff)[1] == module.force_and_tangent_stiffness(p, 5e-5, 0.0, r_eff,
                                                                                          m_eff, 1e-6)[1]


def balance_after(dem, windows, window=2e-2, facets=PLATE):
    s = solver(dem, window, facets=facets)
    for _ in range(windows):
        s.advance(None)
    return s, s.energy_balance()


def test_an_undamped_frictionless_sphere_bouncing_keeps_its_energy():
    s, e = balance_after({"contact": {"law": "linear", "stiffness": 1e4, "restitution": 1.0},
                          "spheres": [sphere(0.005, (0.0, 0.0, 0.01))]}, 10)
    assert s.steps > 1000 and e["largest_kinetic"] > 0.0
    assert abs(e["relative_error"]) < 1e-6
    # what the leapfrog's spring loses or gains, O(dt), over a few bounces
    assert abs(e["dissipated_in_contacts"]) < 5e-3 * e["at_start"]
    assert e["kinetic"] + e["gravitational"] + e["elastic"] == pytest.approx(e["at_start"], rel=5e-3)


HEAP = [sphere(0.005, (0.0, 0.0, 0.01), velocity=(0.3, 0.0, 0.0), angular_velocity=[0.0, 20.0, 0.0]),
        sphere(0.005, (0.004, 0.0, 0.025)), sphere(0.004, (0.02, 0.01, 0.008)),
        sphere(0.004, (-0.02, 0.0, 0.006), kinematic=True, velocity=(0.05, 0.0, 0.0))]


@pytest.mark.parametrize("law", [{"law": "linear", "stiffness": 1e4, "restitution": 0.3},
                                 {"law": "hertz_mindlin", "restitution": 0.5}])
def test_a_damped_rubbing_heap_with_a_pushing_wall_and_a_grip_closes_its_balance(law):
    s, e = balance_after({"contact": {**law, "friction": 0.5, "rolling_friction": 0.02}, "cundall_damping": 0.2,
                          "materials": [{"name": "default", "density": 2600.0, "young": 1e7, "poisson": 0.3}],
                          "walls": [{"point": [0.045, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0],
                                     "velocity": [-0.05, 0.0, 0.0]}],
                          "spheres": HEAP}, 10)
    assert abs(e["relative_error"]) < 1e-3
    assert e["work_of_walls_and_facets"] != 0.0
    assert e["dissipated_in_contacts"] > 0.0 and e["dissipated_by_local_damping"] > 0.0


def test_a_bonded_pair_swinging_stores_and_gives_back():
    bond = {"materials": ["default", "default"], "gap": 1e-5, "normal_stiffness": 1e10, "shear_stiffness": 5e9,
            "tensile_strength": 1e12, "shear_strength": 1e12}
    s, e = balance_after({"gravity": [0.0, 0.0, 0.0], "bonds": [bond],
                          "contact": {"law": "linear", "stiffness": 1e4, "restitution": 1.0},
                          "spheres": [sphere(0.003, (0.0, 0.0, 0.02), velocity=(0.0, 0.01, 0.02)),
                                      sphere(0.003, (0.006005, 0.0, 0.02), angular_velocity=[0.0, 0.0, 3.0])]},
                         5, window=2e-3, facets=None)
    assert s.bond_summary()["intact"] == 1 and e["elastic"] > 0.0
    # the integrator's error, O((omega dt)^2) of the bond's stiff swing
    assert abs(e["relative_error"]) < 1e-3
    # no dashpot, no friction: the bond gives back what it took, to the leapfrog's error
    assert abs(e["dissipated_in_contacts"]) < 1e-3 * e["at_start"]


def test_a_rock_with_bonded_grains_and_a_load_closes_its_balance():
    from test_every_shape import mixed, solver as mixed_solver
    s = mixed_solver(mixed((0.0, 0.0, -0.05), gravity=[0.0, 0.0, -9.81], cundall_damping=0.5), 5e-3)
    for _ in range(4):
        s.advance(None)
    e = s.energy_balance()
    assert e["work_of_walls_and_facets"] > 0.0   # the load pushed them down
    assert abs(e["relative_error"]) < 1e-3
    assert e["dissipated_in_contacts"] > 0.0


def test_spheres_poured_in_bring_their_energy_with_them():
    s, e = balance_after({"contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.3, "friction": 0.3},
                          "materials": [{"name": "default", "density": 2600.0}],
                          "generate": [{"lo": [-0.03, -0.03, 0.02], "hi": [0.03, 0.03, 0.04], "count": 20,
                                        "radius_min": 0.003, "radius_max": 0.004, "rate": 400.0, "seed": 3,
                                        "velocity": [0.0, 0.0, -0.5]}]}, 10)
    assert len(s.state["radius"]) == 20
    assert abs(e["relative_error"]) < 1e-3 and e["dissipated_in_contacts"] > 0.0
