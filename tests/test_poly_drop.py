"""A polyhedron on the seed's facet plate and on a wall, with the standalone driver."""
import numpy as np
import pytest

from dem_solver.poly_drop import Drop, square_plate
from dem_solver.polyhedra.voronoi import voronoi_polyhedron


def test_rock_dropped_on_the_facet_plate_comes_to_rest_carried_by_its_weight():
    rock = voronoi_polyhedron(np.random.default_rng(1))
    drop = Drop(rock, plate=square_plate(), damping=0.3)
    drop.pos[0, 2] += 0.001 - drop.lowest_point()
    steps = drop.settle(speed=1e-4, max_steps=1_500_000)
    drop.run(5000)
    assert np.linalg.norm(drop.vel[0]) < 1e-4, steps
    assert np.linalg.norm(drop.omega()) * rock.radius < 1e-4
    weight = drop.mass * 9.81
    assert drop.contact_forces[:, 2].sum() == pytest.approx(weight, rel=1e-3)
    assert np.count_nonzero(drop.contact_forces[:, 2]) >= 3
    assert np.all(np.isfinite(drop.contact_forces))
    assert abs(drop.lowest_point()) < 2e-3           # resting in the plate's surface, not sunk through it


def test_undamped_frictionless_bouncing_keeps_its_energy():
    rock = voronoi_polyhedron(np.random.default_rng(4))
    drop = Drop(rock, walls=[((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))], damping=0.0, friction_angle=0.0, ks=0.0)
    drop.pos[0, 2] += 0.02 - drop.lowest_point()
    e0 = drop.energy()
    bounces, in_contact, energies = 0, False, []
    for _ in range(200_000):
        touching = drop.run(100) > 0
        if in_contact and not touching:
            bounces += 1
            energies.append(drop.energy())
        in_contact = touching
        if bounces == 5:
            break
    assert bounces == 5
    assert np.max(np.abs(np.array(energies) / e0 - 1)) < 1e-3      # issue target 1%; measured 2.4e-5
    assert np.linalg.norm(drop.omega()) > 0.1          # corner impacts spun it: the rotation's energy counts
