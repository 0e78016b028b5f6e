"""A polyhedron on an inclined plane (gravity tilted instead of the wall): sticks below its friction angle,
slides above it with the Coulomb acceleration g (sin(theta) - cos(theta) tan(phi))."""
import math

import numpy as np
import pytest

from dem_solver.poly_drop import Drop
from poly_helpers import box

PHI = 0.5


def rest_on_incline(theta, damping=0.0):
    cube = box([-0.05, -0.05, -0.05], [0.05, 0.05, 0.05])
    g = 9.81 * np.array([math.sin(theta), 0.0, -math.cos(theta)])
    drop = Drop(cube, walls=[((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))], damping=damping, friction_angle=PHI,
                gravity=g)
    sink = drop.mass * 9.81 * math.cos(theta) / (drop.kn * 0.01)       # equilibrium depth of the bottom face
    drop.pos[0] = [0.0, 0.0, 0.05 - sink]
    return drop


def test_below_the_friction_angle_it_sticks():
    # Cundall damping as in the seed: the law has no damping of its own, and undamped, the rocking mode that
    # the sudden shear load excites lets the block creep down by ratcheting (about 2e-5 m in 0.05 s, released
    # gravity energy feeding the rocking; the total energy still decreases).
    drop = rest_on_incline(PHI - 0.1, damping=0.3)
    steps = int(0.05 / drop.dt)
    drop.run(steps)
    assert abs(drop.pos[0, 0]) < 1e-6
    assert abs(drop.vel[0, 0]) < 1e-3


def test_above_the_friction_angle_it_slides_with_the_coulomb_acceleration():
    theta = PHI + 0.1
    drop = rest_on_incline(theta)
    t = 0.05
    drop.run(int(t / drop.dt))
    accel = 9.81 * (math.sin(theta) - math.cos(theta) * math.tan(PHI))
    assert drop.pos[0, 0] == pytest.approx(0.5 * accel * t * t, rel=0.03)
    assert drop.vel[0, 0] == pytest.approx(accel * t, rel=0.03)
