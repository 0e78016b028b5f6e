"""Sphere against infinite rigid planes (outward normal towards the particles), possibly moving."""
from numba import njit

from ..laws import coulomb
from ..laws.pair import contact_force
from ..laws.table import MU_ROLL


# inlined into the sphere loop (sphere_phases.sphere_steps): a call passing its records is too wide to make per sphere
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def sphere_contacts(i, spheres, run, planes, lists, rows, totals):
    """Adds sphere i's wall contacts (over its candidate walls, lists.wcand_*) to its force and torque (totals);
    rows.wall_force[c] gets the force on the wall of candidate c (the records: records.py)."""
    pos, vel, omega, radius, mass, mat = spheres.pos, spheres.vel, spheres.omega, spheres.radius, spheres.mass, \
        spheres.material
    params, dt, rolling = run.params, run.dt, run.rolling
    wall_point, wall_normal, wall_vel, wall_mat = planes.wall_point, planes.wall_normal, planes.wall_vel, \
        planes.wall_mat
    cand_start, cand_wall, hist = lists.wcand_start, lists.wcand_wall, lists.hist_sw
    force, torque, wall_force = totals.force, totals.torque, rows.wall_force
    for row in range(cand_start[i], cand_start[i + 1]):
        w = cand_wall[row]
        nx, ny, nz = wall_normal[w, 0], wall_normal[w, 1], wall_normal[w, 2]
        gap = ((pos[i, 0] - wall_point[w, 0]) * nx + (pos[i, 1] - wall_point[w, 1]) * ny
               + (pos[i, 2] - wall_point[w, 2]) * nz)
        overlap = radius[i] - gap
        if overlap <= 0.0:
            wall_force[row, 0] = 0.0
            wall_force[row, 1] = 0.0
            wall_force[row, 2] = 0.0
            if hist.shape[0]:
                hist[row, 0] = 0.0
                hist[row, 1] = 0.0
                hist[row, 2] = 0.0
            continue
        arm = radius[i] - overlap
        # contact point velocity of the sphere (arm along -n) relative to the wall
        vx = vel[i, 0] - wall_vel[w, 0] - arm * (omega[i, 1] * nz - omega[i, 2] * ny)
        vy = vel[i, 1] - wall_vel[w, 1] - arm * (omega[i, 2] * nx - omega[i, 0] * nz)
        vz = vel[i, 2] - wall_vel[w, 2] - arm * (omega[i, 0] * ny - omega[i, 1] * nx)
        rate = -(vx * nx + vy * ny + vz * nz)
        pp = params[mat[i], wall_mat[w]]
        fn, ftx, fty, ftz = contact_force(pp, overlap, rate, nx, ny, nz, vx + rate * nx, vy + rate * ny,
                                          vz + rate * nz, hist, row, mass[i], radius[i], dt)
        fx, fy, fz = fn * nx + ftx, fn * ny + fty, fn * nz + ftz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        torque[i, 0] -= arm * (ny * ftz - nz * fty)
        torque[i, 1] -= arm * (nz * ftx - nx * ftz)
        torque[i, 2] -= arm * (nx * fty - ny * ftx)
        if rolling:
            rx, ry, rz = coulomb.rolling_torque(omega[i, 0], omega[i, 1], omega[i, 2], pp[MU_ROLL], radius[i], fn)
            torque[i, 0] += rx
            torque[i, 1] += ry
            torque[i, 2] += rz
        wall_force[row, 0] = -fx
        wall_force[row, 1] = -fy
        wall_force[row, 2] = -fz
