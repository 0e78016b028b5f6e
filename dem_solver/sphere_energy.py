"""The spheres' share of the energy balance (energy.py): what their contacts and bonds hold at a step.

The sphere pass (sphere_phases.py) sums each step, per block of spheres, the kinetic energy at the time-centred
velocities, the gravitational energy, and the powers of the contact forces, of the Cundall damping and of the
kinematic spheres' drives; what the springs hold is taken here, at the first step the balance samples and at a
window's last, from the state after the step: the positions one step back (x - dt v, as the integrator moved
them), the contacts' springs as the step left them. The dissipation of the contacts (dashpots, friction, a
bond's energy when it breaks) is what the balance leaves over, as for polyhedra.
"""
import numpy as np
from numba import njit

from . import bonds as layout
from .laws.pair import stored_energy

BLOCK_COLUMNS = 5
# per block of the sphere pass: the powers of the contacts, of the damping and of the drives, the kinetic and
# the gravitational energy
CONTACT_POWER, DAMPING_POWER, DRIVEN_POWER, KINETIC, GRAVITY = range(BLOCK_COLUMNS)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _back(spheres, dt, i, k):
    return spheres.pos[i, k] - dt * spheres.vel[i, k]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def elastic(spheres, run, lists, contacts, walls, surface, moved_at):
    """U of the spheres' pair, wall and facet contacts at the step before the state's (the walls have moved
    since by their step `moved_at` of the window, none for -1)."""
    radius, mat, params, dt = spheres.radius, spheres.material, run.params, run.dt
    total = 0.0
    pair_i, pair_j = lists.pair_i, lists.pair_j
    for p in range(pair_i.shape[0]):
        i, j = pair_i[p], pair_j[p]
        d0 = _back(spheres, dt, j, 0) - _back(spheres, dt, i, 0)
        d1 = _back(spheres, dt, j, 1) - _back(spheres, dt, i, 1)
        d2 = _back(spheres, dt, j, 2) - _back(spheres, dt, i, 2)
        reach = radius[i] + radius[j]
        overlap = reach - (d0 * d0 + d1 * d1 + d2 * d2) ** 0.5
        if overlap > 0.0:
            total += stored_energy(params[mat[i], mat[j]], overlap, radius[i] * radius[j] / reach, lists.hist_ss, p)
    wall_point, wall_normal, wall_mat = walls.wall_point, walls.wall_normal, walls.wall_mat
    for i in range(radius.shape[0]):
        for row in range(lists.wcand_start[i], lists.wcand_start[i + 1]):
            w = lists.wcand_wall[row]
            gap = 0.0
            for k in range(3):
                back = walls.wall_active[w] * walls.wall_step[moved_at, w, k] if moved_at >= 0 else 0.0
                gap += (_back(spheres, dt, i, k) - wall_point[w, k] + back) * wall_normal[w, k]
            overlap = radius[i] - gap
            if overlap > 0.0:
                total += stored_energy(params[mat[i], wall_mat[w]], overlap, radius[i], lists.hist_sw, row)
        for c in range(lists.cand_start[i], lists.cand_start[i + 1]):
            if contacts.c_overlap[c] > 0.0:
                total += stored_energy(params[mat[i], surface.facet_mat[lists.cand_facet[c]]], contacts.c_overlap[c],
                                       radius[i], lists.hist_sf, c)
    return total


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def step_sums(totals):
    """The step's sums over the blocks of the sphere pass: kinetic and gravitational energy, the powers of the
    contacts, of the damping and of the drives (in block order: the same bits serial or parallel)."""
    sums = np.zeros(BLOCK_COLUMNS)
    for b in range(totals.block_energy.shape[0]):
        for k in range(BLOCK_COLUMNS):
            sums[k] += totals.block_energy[b, k]
    return sums[KINETIC], sums[GRAVITY], sums[CONTACT_POWER], sums[DAMPING_POWER], sums[DRIVEN_POWER]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def bond_energy(bonds):
    """U of the intact bonds: F_n^2 / (2 k_n A) + |F_s|^2 / (2 k_s A) + M_t^2 / (2 k_s J) + |M_b|^2 / (2 k_n I)
    (None: the scene has none)."""
    if bonds is None:
        return 0.0
    state, param = bonds.bond_state, bonds.bond_param
    total = 0.0
    for b in range(state.shape[0]):
        if not bonds.bond_intact[b]:
            continue
        kn, ks = param[b, layout.KN], param[b, layout.KS]
        area, inertia, polar = param[b, layout.AREA], param[b, layout.INERTIA], param[b, layout.POLAR]
        shear = _sum_sq(state, b, layout.SHEAR_FORCE)
        bending = _sum_sq(state, b, layout.BENDING)
        total += (0.5 * state[b, layout.NORMAL_FORCE] ** 2 / (kn * area) + 0.5 * shear / (ks * area)
                  + 0.5 * state[b, layout.TWIST] ** 2 / (ks * polar) + 0.5 * bending / (kn * inertia))
    return total


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _sum_sq(state, b, col):
    return state[b, col] ** 2 + state[b, col + 1] ** 2 + state[b, col + 2] ** 2
