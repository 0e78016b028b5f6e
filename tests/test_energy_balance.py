"""The volumetric law's energy and the balance a scene of polyhedra reports (dem_solver/energy.py): against a plane
U = k_n V d is the law's potential; an undamped frictionless body bouncing keeps its energy; a dashpot takes what
the restitution says."""
import itertools
import math

import numpy as np
import pytest

from dem_helpers import plate, solver
from dem_solver.contacts import poly_wall
from dem_solver.polyhedra.clip import make_workspace
from dem_solver.polyhedra.voronoi import voronoi_polyhedron
from poly_helpers import box, placed, rotation

KN, RHO = 5e10, 2700.0
HALF = 0.05
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]
MASS = RHO * (2 * HALF) ** 3
WS = make_workspace()


@pytest.mark.parametrize("shape", ["cube on a corner", "cube on an edge", "voronoi grain"])
def test_k_n_volume_times_centroid_depth_is_the_work_of_pressing_into_a_plane(shape):
    body = box([-HALF] * 3, [HALF] * 3)
    rot = {"cube on a corner": rotation([1.0, -1.0, 0.0], math.acos(1 / math.sqrt(3))),
           "cube on an edge": rotation([1.0, 0.0, 0.0], math.pi / 4)}.get(shape)
    if rot is None:
        body, rot = voronoi_polyhedron(np.random.default_rng(3)), rotation([1.0, 2.0, 0.5], 0.7)
    verts, _, _ = placed(body, rot, [0.0, 0.0, 0.0])
    lowest = verts[:, 2].min()
    depths = np.linspace(0.0, 0.01, 2001)
    volume, energy = np.zeros_like(depths), np.zeros_like(depths)
    for i, h in enumerate(depths):
        point = np.array([0.0, 0.0, lowest + h])
        v, _, _, cz, _ = poly_wall.overlap(WS, verts, body.face_start, body.face_index, point,
                                           np.array([0.0, 0.0, 1.0]), 1e-15)
        volume[i], energy[i] = v, KN * v * (point[2] - cz)
    work = KN * np.concatenate([[0.0], np.cumsum(0.5 * (volume[1:] + volume[:-1]) * np.diff(depths))])
    np.testing.assert_allclose(energy[200::200], work[200::200], rtol=1e-4)   # the trapezoid rule's error: 3e-5


def bouncer(support: str, restitution=None, tilted=True, window=2e-4, height=0.02, speed=0.0):
    """The 0.1 m cube dropped from `height` onto a wall or a plate of 200 facets, turned so that it lands on an
    edge and tumbles (or flat), no friction; with a `speed` it is thrown down at it, without gravity."""
    contact = {"law": "volumetric", "volumetric_stiffness": KN}
    if restitution is not None:
        contact["restitution"] = restitution
    verts = np.array(CUBE) @ (rotation([1.0, 0.4, 0.0], 0.5) if tilted else np.eye(3)).T
    dem = {"gravity": [0.0, 0.0, 0.0 if speed else -9.81], "dt_safety": 0.5, "contact": contact,
           "materials": [{"name": "default", "density": RHO}],
           "polyhedra": [{"vertices": verts.tolist(), "lowest_z": height, "velocity": [0.0, 0.0, -speed]}]}
    facets = None
    if support == "wall":
        dem["walls"] = [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]
    else:
        facets = plate(10, 10, (-0.3, -0.3), (0.3, 0.3))
    return solver(dem, window, facets)


def bounce_five_times(support):
    """The tumbling cube's five bounces: the worst balance error and contacts' dissipation over its windows, of
    its largest kinetic energy."""
    s = bouncer(support)
    bounces, falling, worst, worst_dissipated, touched = 0, True, 0.0, 0.0, False
    while bounces < 5:
        s.advance(None)
        balance = s.energy_balance()
        worst = max(worst, abs(balance["relative_error"]))
        worst_dissipated = max(worst_dissipated, abs(balance["dissipated_in_contacts"]) / balance["largest_kinetic"])
        touched = touched or balance["elastic"] > 0.0
        vz = s.state["p_vel"][0, 2]
        if falling and vz > 0.0:
            bounces += 1
        falling = vz < 0.0
        assert s.time < 2.0, "fewer than five bounces in 2 s"
    assert touched                          # some windows ended inside a contact
    assert balance["kinetic"] > 0.2 * balance["largest_kinetic"]   # the energy is still there, not lost
    return worst, worst_dissipated


def test_an_undamped_frictionless_polyhedron_bouncing_five_times_keeps_its_energy():
    """The integrator's own error (measured 1.43e-4 of the largest kinetic energy, the dissipation 1.87e-4), the
    same on a wall and on 200 facets (measured to 3e-10 of each): the patch contact is the wall contact."""
    wall, facets = bounce_five_times("wall"), bounce_five_times("200 facets")
    assert wall[0] < 3e-4 and wall[1] < 4e-4
    assert facets == pytest.approx(wall, rel=1e-8)


@pytest.mark.parametrize("restitution", [0.1, 0.5, 0.95])
def test_a_volumetric_dashpot_rebounds_a_flat_face_at_the_restitution_and_counts_what_it_took(restitution):
    impact = 0.6
    for phase in np.arange(8) / 8:                  # where in a step the face arrives
        dt = bouncer("wall", restitution=restitution, tilted=False, speed=impact).dt
        s = bouncer("wall", restitution=restitution, tilted=False, window=1e-4, height=1e-3 + phase * impact * dt,
                    speed=impact)
        touched = False
        while not touched or s.energy_balance()["elastic"] > 0.0:
            s.advance(None)
            touched = touched or s.energy_balance()["elastic"] > 0.0
        balance = s.energy_balance()
        rebound = s.state["p_vel"][0, 2]
        # measured over 8 phases: within 0.37 % (e = 0.95; BENCHMARKS.md); the dissipation to rounding
        assert rebound / impact == pytest.approx(restitution, rel=0.005)
        lost = 0.5 * MASS * (impact ** 2 - rebound ** 2)
        assert balance["dissipated_in_contacts"] == pytest.approx(lost, rel=1e-12)
        assert abs(balance["relative_error"]) < 1e-12
