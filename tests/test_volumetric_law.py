"""Volumetric law: normal force from the common volume, shear history per contact."""
import math

import numpy as np
import pytest

from dem_solver.laws.volumetric import HISTORY_COLUMNS, contact_force, critical_time_step, normal_force, reset_history

KN, KS, TAN_PHI, DT = 5e10, 1e10, math.tan(0.5), 1e-6


def history(rows):
    """History rows and views of their shear force and previous-normal columns."""
    hist = np.zeros((rows, HISTORY_COLUMNS))
    return hist, hist[:, 0:3], hist[:, 3:6]


def test_normal_force_is_kn_times_volume():
    assert normal_force(2e-9, KN) == pytest.approx(100.0)
    assert normal_force(0.0, KN) == 0.0
    hist, _, _ = history(1)
    f = contact_force(2e-9, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, KN, KS, TAN_PHI, 0.0, 1.0, DT, hist, 0)
    np.testing.assert_allclose(f, [0, 0, 100.0])
    f = contact_force(2e-9, 0.0, 0.0, 0.0, 1.0, 5.0, 0.0, 0.0, 0.0, KN, KS, TAN_PHI, 0.0, 1.0, DT, np.zeros((0, 6)), 0)
    np.testing.assert_allclose(f, [0, 0, 100.0])          # no history rows: no friction


def test_shear_history_is_per_contact_and_capped_by_coulomb():
    hist, shear, prev = history(2)
    volume = 1e-8                                          # F_n = 500 N, Coulomb limit 273 N
    for _ in range(10):                                    # contact 0 slides along +x at 1 mm/s
        contact_force(volume, 0.0, 0, 0, 1.0, 1e-3, 0, 0, 0.0, KN, KS, TAN_PHI, 0.0, 1.0, DT, hist, 0)
    np.testing.assert_allclose(shear[0], [-KS * 1e-3 * DT * 10, 0, 0], rtol=1e-12)
    f1 = contact_force(volume, 0.0, 0, 0, 1.0, 0, 0, 0, 0.0, KN, KS, TAN_PHI, 0.0, 1.0, DT, hist, 1)
    np.testing.assert_allclose(f1, [0, 0, 500.0])          # a new contact starts with no shear
    for _ in range(100):                                   # slides fast: the cap holds
        contact_force(volume, 0.0, 0, 0, 1.0, 1.0, 0, 0, 0.0, KN, KS, TAN_PHI, 0.0, 1.0, DT, hist, 0)
    assert np.linalg.norm(shear[0]) == pytest.approx(500.0 * TAN_PHI, rel=1e-12)
    reset_history(hist, 0)
    assert not shear[0].any() and not prev[0].any()         # an opened contact forgets


def test_shear_turns_with_the_contact_frame():
    hist, shear, prev = history(1)
    shear[0] = [10.0, 0, 0]
    prev[0] = [0, 0, 1.0]
    angle = 0.1                                            # the normal tips towards +x about y
    n = np.array([math.sin(angle), 0, math.cos(angle)])
    contact_force(1e-6, 0.0, *n, 0, 0, 0, 0.0, KN, KS, TAN_PHI, 0.0, 1.0, DT, hist, 0)
    np.testing.assert_allclose(shear[0], [10 * math.cos(angle), 0, -10 * math.sin(angle)], atol=1e-12)
    # A twist about the normal turns it in the tangent plane.
    contact_force(1e-6, 0.0, *n, 0, 0, 0, (math.pi / 2) / DT, KN, KS, TAN_PHI, 0.0, 1.0, DT, hist, 0)
    np.testing.assert_allclose(shear[0], [0, 10.0, 0], atol=1e-9)


def test_critical_time_step_uses_the_softer_of_translation_and_rocking():
    assert critical_time_step(1.0, 1.0, 0.5, 4.0, 1.0) == pytest.approx(1.0)          # translation governs
    assert critical_time_step(1.0, 0.01, 0.5, 4.0, 1.0) == pytest.approx(2 * math.sqrt(0.04 / 4))
    # shear springs move the body sideways and rock it about its centroid at half the radius
    assert critical_time_step(1.0, 0.01, 0.5, 0.0, 1.0, 4.0) == pytest.approx(2 / math.sqrt(4 * (1 + 0.0625 / 0.01)))


def test_the_step_of_polyhedra_counts_the_shear_springs_of_three_contacts():
    """A polyhedron resting on a wall, a body or the facets of a tool makes one contact with each (one shear
    spring), however finely the tool is cut; three hold it in place."""
    from cosim_common.scene import DemSpec, build
    from dem_solver.polyhedra.bodies import shapes_of
    from dem_solver.laws import table
    from dem_solver.timestep import critical_dt
    dem = build(DemSpec, {"contact": {"law": "volumetric", "volumetric_stiffness": 5e10,
                                      "tangential_stiffness": 1e10, "friction_angle": 0.5},
                          "materials": [{"name": "default", "density": 2700.0}],
                          "polyhedra": [{"voronoi": {"size": [0.1, 0.1, 0.1], "seed": 1}}]}, "dem")
    shape = shapes_of(dem)[0][0]
    mass, inertia, r = 2700.0 * shape.volume, 2700.0 * float(np.diag(shape.inertia).min()), shape.radius
    expected = critical_time_step(mass, inertia, r, 5e10, np.pi * r * r, 3 * 1e10)
    assert critical_dt(dem, table.build(dem)) == pytest.approx(expected, rel=1e-12)


def test_tangent_stiffness_kn_area_sets_the_stability_limit():
    """A cube resting flat on a wall oscillates on the linear spring k_n a^2: stable just below
    2 sqrt(m / (k_n a^2)), unstable just above it (leapfrog's limit)."""
    from dem_solver.poly_drop import Drop
    from poly_helpers import box

    def amplitude_after(dt_factor):
        cube = box([-0.05, -0.05, -0.05], [0.05, 0.05, 0.05])
        drop = Drop(cube, walls=[((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))], damping=0.0, friction_angle=0.0, ks=0.0)
        limit = critical_time_step(drop.mass, 1e9, 1.0, drop.kn, 0.01)   # translation only: flat face
        drop.dt = dt_factor * limit
        rest = drop.mass * 9.81 / (drop.kn * 0.01)
        # A small push (0.1 x the resting depth): near the limit leapfrog's discrete orbit stretches the
        # amplitude by 1/sqrt(1 - (w dt / 2)^2), about 3x at 0.95, and the cube must stay in contact.
        drop.pos[0] = [0.0, 0.0, 0.05 - 1.1 * rest]
        heights = []
        for _ in range(200):
            drop.run(5)
            heights.append(drop.pos[0, 2])
        return np.ptp(heights[-50:]) / rest

    assert amplitude_after(0.95) < 1.0          # bounded: peak to peak about 0.6 x resting depth
    assert amplitude_after(1.05) > 10.0         # grows until it jumps off the wall
