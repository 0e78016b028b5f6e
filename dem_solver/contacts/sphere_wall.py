"""Sphere against infinite rigid planes (outward normal towards the particles)."""
from numba import njit

from ..laws.linear import normal_force


@njit(cache=True, nogil=True)
def add_forces(pos, vel, radius, mass, wall_point, wall_normal, stiffness, damping_ratio, force, wall_force):
    for w in range(wall_point.shape[0]):
        n0, n1, n2 = wall_normal[w, 0], wall_normal[w, 1], wall_normal[w, 2]
        for i in range(pos.shape[0]):
            gap = ((pos[i, 0] - wall_point[w, 0]) * n0 + (pos[i, 1] - wall_point[w, 1]) * n1
                   + (pos[i, 2] - wall_point[w, 2]) * n2)
            overlap = radius[i] - gap
            if overlap <= 0.0:
                continue
            rate = -(vel[i, 0] * n0 + vel[i, 1] * n1 + vel[i, 2] * n2)
            f = normal_force(overlap, rate, stiffness, damping_ratio, mass[i])
            force[i, 0] += f * n0
            force[i, 1] += f * n1
            force[i, 2] += f * n2
            wall_force[w, 0] -= f * n0
            wall_force[w, 1] -= f * n1
            wall_force[w, 2] -= f * n2
