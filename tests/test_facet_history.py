"""A sticking contact's shear spring goes on across the edges and vertices of a tool cut into facets
(sphere_facet._hand_over; poly_facet's one history a patch).

A sphere on a flat tool that oscillates in its plane, d(t) = A sin(w t), with acceleration A w^2 = mu g / 6, rolls
without slipping: its centre follows kappa d(t), kappa = 1 / (1 + m l^2 / I) (2/7 for l = R; l = R - delta the
contact's lever), so on the tool it swings by (1 - kappa) A about where it started and is back there after each
whole cycle. Started on that solution (velocity kappa A w, the spin that leaves its contact point at rest on the
tool; the drive's acceleration zero at t = 0, so its tangential spring is not set ringing), it must stay on it
wherever it sits, inside a facet or beside an edge or vertex it rolls across: a contact that passes to the next
facet with a fresh spring slips back by the stretch it lost (2e-8 m a cycle here) and the sphere drifts.
"""
import itertools
import math

import numpy as np
import pytest

from dem_helpers import plate, solver, sphere

R, RHO, K, MU, G, FREQUENCY = 0.02, 2700.0, 1e6, 0.5, 9.81, 5.0
DIRECTION = np.array([1.0, 0.6, 0.0]) / math.hypot(1.0, 0.6)     # across the plates' x, y and diagonal edges
STEPS_PER_CYCLE, WINDOWS_PER_CYCLE, CYCLES = 2000, 20, 2
AMPLITUDE = MU * G / 6 / (2 * math.pi * FREQUENCY) ** 2              # 8.3e-4 m: it swings 5.9e-4 m on the tool


def rocking_sphere(cells: int, where):
    """The sphere at `where` (x, y) on a 0.2 m plate of 2 cells^2 facets (1: two facets, their diagonal edge
    through the centre; 10: 200 facets, edges every 0.02 m)."""
    mass = RHO * 4 / 3 * math.pi * R ** 3
    delta = mass * G / K
    lever = R - delta
    kappa = 1 / (1 + mass * lever ** 2 / (0.4 * mass * R ** 2))
    w = 2 * math.pi * FREQUENCY
    tool_velocity = w * AMPLITUDE * DIRECTION
    velocity = kappa * tool_velocity
    # the contact point's velocity v - lever (omega_y, -omega_x, 0) is the tool's
    slip = velocity - tool_velocity
    spin = [-slip[1] / lever, slip[0] / lever, 0.0]
    dem = {"gravity": [0.0, 0.0, -G], "contact": {"law": "linear", "stiffness": K, "friction": MU},
           "materials": [{"name": "grain", "density": RHO}, {"name": "steel", "hardness": 2e9}],
           "facet_material": "steel", "wear": {"coefficient": 1e-4}, "cundall_damping": 0.0,
           "dt": 1 / FREQUENCY / STEPS_PER_CYCLE,
           "spheres": [sphere(R, [where[0], where[1], R - delta], RHO, tuple(velocity), material="grain",
                              angular_velocity=spin)]}
    motion = {"oscillation": {"amplitude": (AMPLITUDE * DIRECTION).tolist(), "frequency": FREQUENCY}}
    return solver(dem, 1 / FREQUENCY / WINDOWS_PER_CYCLE, plate(cells, cells, (-0.1, -0.1), (0.1, 0.1)),
                  fe_motion=motion)


@pytest.mark.parametrize("cells, where", [
    (1, (0.03, -0.03)),          # inside a facet
    (1, (1e-4, 0.0)),            # beside the diagonal edge, 7e-5 m off it
    (10, (0.013, 0.005)),        # inside a facet
    (10, (2.5e-4, 0.01)),        # beside the edge x = 0
    (10, (2.5e-4, 1.5e-4)),      # beside the vertex (0, 0), six facets round it
], ids=["2 facets, inside", "2 facets, edge", "200 facets, inside", "200 facets, edge", "200 facets, vertex"])
def test_a_sphere_rolling_on_an_oscillating_tool_stays_stuck_wherever_it_sits(cells, where):
    s = rocking_sphere(cells, where)
    start = s.state["pos"][0].copy()
    rows_touched = set()
    for _ in range(CYCLES):
        for _ in range(WINDOWS_PER_CYCLE):
            s.advance(None)
            rows_touched |= set(np.nonzero(np.any(s.state["hist_sf"] != 0.0, axis=1))[0].tolist())
        # after a whole cycle the tool is back where it started, and so is the sphere
        np.testing.assert_allclose(s.state["pos"][0], start, rtol=0, atol=1e-9)
    worn = s.wear_summary()
    assert worn["normal_force_times_slip"] == 0.0 and worn["volume"] == 0.0
    if where[0] < 1e-3:
        # it did roll across: its contact was on more than one facet
        assert len(rows_touched) > 1


HALF, KN, KS, PHI = 0.05, 5e10, 1e8, 0.5
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]


@pytest.mark.parametrize("cells", [1, 10], ids=["2 facets", "200 facets"])
def test_a_cube_on_an_oscillating_tool_moves_with_it(cells):
    """A polyhedron's contact is one patch over the facets it touches, with one history (poly_facet): a 0.1 m
    cube on the same tool (friction angle 0.5, the drive's acceleration a sixth of g tan 0.5), its footprint's
    sides on facet edges (200 facets) or across the diagonal (2), moves with the tool and is back where it
    started after whole cycles, without slip."""
    mass = RHO * (2 * HALF) ** 3
    sink = mass * G / (KN * (2 * HALF) ** 2)
    w = 2 * math.pi * FREQUENCY
    amplitude = math.tan(PHI) * G / 6 / w ** 2
    dem = {"gravity": [0.0, 0.0, -G], "cundall_damping": 0.0, "dt_safety": 0.4,
           "contact": {"law": "volumetric", "volumetric_stiffness": KN, "tangential_stiffness": KS,
                       "friction_angle": PHI},
           "materials": [{"name": "grain", "density": RHO}, {"name": "steel", "hardness": 2e9}],
           "facet_material": "steel", "wear": {"coefficient": 1e-4},
           "polyhedra": [{"vertices": CUBE, "material": "grain", "position": [0.01, 0.01, HALF - sink],
                          "velocity": (w * amplitude * DIRECTION).tolist()}]}
    motion = {"oscillation": {"amplitude": (amplitude * DIRECTION).tolist(), "frequency": FREQUENCY}}
    s = solver(dem, 1 / FREQUENCY / WINDOWS_PER_CYCLE, plate(cells, cells, (-0.1, -0.1), (0.1, 0.1)),
               fe_motion=motion)
    start = s.state["p_pos"][0].copy()
    for _ in range(WINDOWS_PER_CYCLE):
        s.advance(None)
    np.testing.assert_allclose(s.state["p_pos"][0], start, rtol=0, atol=1e-9)
    worn = s.wear_summary()
    assert worn["normal_force_times_slip"] == 0.0 and worn["volume"] == 0.0
