"""Sphere-sphere contacts over the Verlet pair list.

Each pair's force and torques are written to its own row (no two threads write the same memory); the
particles then gather their rows in a fixed order, so the sums are bit-identical for any thread count.
"""
import math

from numba import njit, prange

from .. import worksharing
from ..laws import coulomb
from ..laws.pair import contact_force
from ..laws.table import MU_ROLL

# Pairs are called a chunk at a time: a call per pair passing 15 arrays costs more than the pair (sphere_phases.py).
# The threads take chunks as they come (worksharing.py); at most MAX_CHUNKS of them, so that taking one (an
# atomic add) stays a small part of the pass.
CHUNK = 256
MAX_CHUNKS = 128


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _pair_forces(first, stop, spheres, run, lists, rows):
    """Force on the first sphere of each pair first..stop-1, and the torques on both (the records: records.py)."""
    pos, vel, omega, radius, mass, mat = spheres.pos, spheres.vel, spheres.omega, spheres.radius, spheres.mass, \
        spheres.material
    params, dt, rolling = run.params, run.dt, run.rolling
    pair_i, pair_j, hist = lists.pair_i, lists.pair_j, lists.hist_ss
    pair_force, torque_i, torque_j = rows.pair_force, rows.torque_i, rows.torque_j
    for p in range(first, stop):
        i, j = pair_i[p], pair_j[p]
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        dist2 = d0 * d0 + d1 * d1 + d2 * d2
        reach = radius[i] + radius[j]
        if dist2 >= reach * reach or dist2 == 0.0:
            for k in range(3):
                pair_force[p, k] = 0.0
                torque_i[p, k] = 0.0
                torque_j[p, k] = 0.0
            if hist.shape[0]:
                hist[p, 0] = 0.0
                hist[p, 1] = 0.0
                hist[p, 2] = 0.0
            continue
        dist = math.sqrt(dist2)
        nx, ny, nz = d0 / dist, d1 / dist, d2 / dist
        overlap = reach - dist
        ai = radius[i] - 0.5 * overlap
        aj = radius[j] - 0.5 * overlap
        # velocity of i's contact point relative to j's: centres plus w x (arm along +-n)
        wx = ai * omega[i, 0] + aj * omega[j, 0]
        wy = ai * omega[i, 1] + aj * omega[j, 1]
        wz = ai * omega[i, 2] + aj * omega[j, 2]
        vx = (vel[i, 0] - vel[j, 0]) + (wy * nz - wz * ny)
        vy = (vel[i, 1] - vel[j, 1]) + (wz * nx - wx * nz)
        vz = (vel[i, 2] - vel[j, 2]) + (wx * ny - wy * nx)
        rate = vx * nx + vy * ny + vz * nz
        m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
        r_eff = radius[i] * radius[j] / reach
        pp = params[mat[i], mat[j]]
        fn, ftx, fty, ftz = contact_force(pp, overlap, rate, nx, ny, nz, vx - rate * nx, vy - rate * ny,
                                          vz - rate * nz, hist, p, m_eff, r_eff, dt)
        fx, fy, fz = -fn * nx + ftx, -fn * ny + fty, -fn * nz + ftz
        pair_force[p, 0], pair_force[p, 1], pair_force[p, 2] = fx, fy, fz
        # torque = arm x F with arm +ai n on i and -aj n on j (the force on j is -F)
        cx, cy, cz = ny * ftz - nz * fty, nz * ftx - nx * ftz, nx * fty - ny * ftx
        tix, tiy, tiz = ai * cx, ai * cy, ai * cz
        tjx, tjy, tjz = aj * cx, aj * cy, aj * cz
        if rolling:
            rx, ry, rz = coulomb.rolling_torque(omega[i, 0] - omega[j, 0], omega[i, 1] - omega[j, 1],
                                                omega[i, 2] - omega[j, 2], pp[MU_ROLL], r_eff, fn)
            tix, tiy, tiz = tix + rx, tiy + ry, tiz + rz
            tjx, tjy, tjz = tjx - rx, tjy - ry, tjz - rz
        torque_i[p, 0], torque_i[p, 1], torque_i[p, 2] = tix, tiy, tiz
        torque_j[p, 0], torque_j[p, 1], torque_j[p, 2] = tjx, tjy, tjz


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
def _pair_forces_parallel(spheres, run, lists, rows):
    n = lists.pair_i.shape[0]
    chunk = max(CHUNK, n // MAX_CHUNKS + 1)
    chunks = (n + chunk - 1) // chunk
    taken = worksharing.counter()
    for _ in prange(worksharing.LANES):
        c = worksharing.next_block(taken)
        while c < chunks:
            _pair_forces(c * chunk, min(n, (c + 1) * chunk), spheres, run, lists, rows)
            c = worksharing.next_block(taken)


@njit(cache=True, nogil=True)
def pair_forces(parallel, spheres, run, lists, rows):
    """Every pair's row; `parallel` None compiles the serial loop only."""
    if parallel is None:
        _pair_forces(0, lists.pair_i.shape[0], spheres, run, lists, rows)
    else:
        _pair_forces_parallel(spheres, run, lists, rows)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def gather(i, start, entries, pair_force, torque_i, torque_j, force, torque):
    """Sets sphere i's force and torque to the sum of its pairs' (in pair order)."""
    fx = fy = fz = tx = ty = tz = 0.0
    for slot in range(start[i], start[i + 1]):
        e = entries[slot]
        p = e >> 1
        if e & 1:
            fx -= pair_force[p, 0]
            fy -= pair_force[p, 1]
            fz -= pair_force[p, 2]
            tx += torque_j[p, 0]
            ty += torque_j[p, 1]
            tz += torque_j[p, 2]
        else:
            fx += pair_force[p, 0]
            fy += pair_force[p, 1]
            fz += pair_force[p, 2]
            tx += torque_i[p, 0]
            ty += torque_i[p, 1]
            tz += torque_i[p, 2]
    force[i, 0], force[i, 1], force[i, 2] = fx, fy, fz
    torque[i, 0], torque[i, 1], torque[i, 2] = tx, ty, tz
