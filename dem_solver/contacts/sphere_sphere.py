"""Sphere-sphere contacts from the collider's cell lists."""
import math

from numba import njit

from ..laws.linear import normal_force


@njit(cache=True, nogil=True)
def add_forces(pos, vel, radius, mass, cell_start, cell_particles, particle_cell, dims,
               stiffness, damping_ratio, force):
    """Adds every sphere-sphere contact force to `force`; pairs are visited in a fixed order."""
    n = pos.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    for i in range(n):
        ci = particle_cell[i]
        cx = ci % nx
        cy = (ci // nx) % ny
        cz = ci // (nx * ny)
        for dz in range(-1, 2):
            z = cz + dz
            if z < 0 or z >= nz:
                continue
            for dy in range(-1, 2):
                y = cy + dy
                if y < 0 or y >= ny:
                    continue
                for dx in range(-1, 2):
                    x = cx + dx
                    if x < 0 or x >= nx:
                        continue
                    cell = x + nx * (y + ny * z)
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_particles[slot]
                        if j <= i:
                            continue
                        _pair(i, j, pos, vel, radius, mass, stiffness, damping_ratio, force)


@njit(cache=True, nogil=True)
def _pair(i, j, pos, vel, radius, mass, stiffness, damping_ratio, force):
    d0 = pos[j, 0] - pos[i, 0]
    d1 = pos[j, 1] - pos[i, 1]
    d2 = pos[j, 2] - pos[i, 2]
    dist2 = d0 * d0 + d1 * d1 + d2 * d2
    reach = radius[i] + radius[j]
    if dist2 >= reach * reach or dist2 == 0.0:
        return
    dist = math.sqrt(dist2)
    n0, n1, n2 = d0 / dist, d1 / dist, d2 / dist
    overlap = reach - dist
    rate = ((vel[i, 0] - vel[j, 0]) * n0 + (vel[i, 1] - vel[j, 1]) * n1 + (vel[i, 2] - vel[j, 2]) * n2)
    m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
    f = normal_force(overlap, rate, stiffness, damping_ratio, m_eff)
    force[i, 0] -= f * n0
    force[i, 1] -= f * n1
    force[i, 2] -= f * n2
    force[j, 0] += f * n0
    force[j, 1] += f * n1
    force[j, 2] += f * n2
