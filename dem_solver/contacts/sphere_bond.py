"""Parallel bonds between spheres (Potyondy & Cundall 2004), a step at a time.

A bond is a disc of radius R between two spheres' centres (area A = pi R^2, second moment I = pi R^4 / 4, polar
J = 2 I). It carries, incrementally in the contact frame of the normal n (from i to j), a normal force F_n
(positive: compression), a shear force F_s, a twisting moment M_t about n and a bending moment M_b:
    dF_n = k_n A du_n,  dF_s = -k_s A du_s,  dM_t = -k_s J dtheta_t,  dM_b = -k_n I dtheta_b,
du and dtheta this step's relative displacement of the bond's centre and relative rotation (i's against j's,
from the half-step velocities, so the sums are exactly the motion since the bond was made). Before each step's
increment the stored shear force and bending moment are turned with the bond: by the rotation that takes the
last normal to the new one, then about the new normal by the pair's mean spin. The bond breaks where its
largest tensile stress -F_n/A + |M_b| R/I reaches the tensile strength or its largest shear stress |F_s|/A +
|M_t| R/J the shear strength; a broken bond carries nothing from then on (the pair's ordinary contact, which
acts beside the bond all along, is what is left).

Each bond's force on sphere i and torques on both are written to its own row; the spheres gather their rows in
a fixed order (`gather`), so the sums do not depend on a thread count.
"""
import math

from numba import njit

from .. import bonds as layout


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _carry(state, b, col, nx, ny, nz, ox, oy, oz, spin):
    """The vector state[b, col:col+3], perpendicular to the old normal o, turned onto the plane of the new
    normal n by the rotation that takes o to n (v + k x v + k x (k x v) / (1 + o.n), k = o x n: exact, no
    trigonometry) and about n by the angle `spin` (to second order: a step turns a bond by omega dt), then what
    round-off left along n taken off."""
    vx, vy, vz = state[b, col], state[b, col + 1], state[b, col + 2]
    if vx == 0.0 and vy == 0.0 and vz == 0.0:
        return
    kx, ky, kz = oy * nz - oz * ny, oz * nx - ox * nz, ox * ny - oy * nx
    if kx != 0.0 or ky != 0.0 or kz != 0.0:
        ax, ay, az = ky * vz - kz * vy, kz * vx - kx * vz, kx * vy - ky * vx
        bx, by, bz = ky * az - kz * ay, kz * ax - kx * az, kx * ay - ky * ax
        c = 1.0 / (1.0 + ox * nx + oy * ny + oz * nz)
        vx, vy, vz = vx + ax + bx * c, vy + ay + by * c, vz + az + bz * c
    if spin != 0.0:
        ax, ay, az = ny * vz - nz * vy, nz * vx - nx * vz, nx * vy - ny * vx
        bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
        h = 0.5 * spin * spin
        vx, vy, vz = vx + spin * ax + h * bx, vy + spin * ay + h * by, vz + spin * az + h * bz
    along = vx * nx + vy * ny + vz * nz
    state[b, col], state[b, col + 1], state[b, col + 2] = vx - along * nx, vy - along * ny, vz - along * nz


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _anchor(values, tri, f, weight, b):
    """A value at a facet bond's anchor: the barycentric mean of its facet's vertex values."""
    a, c, d = tri[f, 0], tri[f, 1], tri[f, 2]
    wa, wc, wd = weight[b, 0], weight[b, 1], weight[b, 2]
    return (wa * values[a, 0] + wc * values[c, 0] + wd * values[d, 0],
            wa * values[a, 1] + wc * values[c, 1] + wd * values[d, 1],
            wa * values[a, 2] + wc * values[c, 2] + wd * values[d, 2])


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def count(bonds):
    """How many bonds `bonds` (records.Bonds) holds; None (the scene has none): 0."""
    if bonds is None:
        return 0
    return bonds.bond_pair.shape[0]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def bond_forces(spheres, run, planes, surface, bonds, step, out):
    """Each intact bond's state advanced by this step's motion (`step`: the run's) and its force on i and torques on
    i and j in its row of out (records.BondForces; zero for a broken bond); a bond that breaks is counted in
    bonds.bond_log (broken count, the step of the first break). A bond to wall w (bond_pair[b, 1] = -1 - w) has
    the wall, which neither turns nor spins, as its j: its normal is the wall's, reversed, and its centre half the
    glue's thickness in front of the sphere; a bond to facet f (-1 - n_walls - f) the same with the facet's plane
    at its anchor (bonds.bond_weight on the facet as records.Surface has it now), moving with the facet's
    vertices (a facet's spin taken as none). `bonds` None (the scene has none): nothing of this is compiled."""
    if bonds is None:
        return
    pos, vel, omega, radius = spheres.pos, spheres.vel, spheres.omega, spheres.radius
    wall_point, wall_normal, wall_vel = planes.wall_point, planes.wall_normal, planes.wall_vel
    pair, param, state, intact = bonds.bond_pair, bonds.bond_param, bonds.bond_state, bonds.bond_intact
    log, dt = bonds.bond_log, run.dt
    force, torque_i, torque_j = out.force, out.torque_i, out.torque_j
    for b in range(pair.shape[0]):
        for k in range(3):
            force[b, k] = 0.0
            torque_i[b, k] = 0.0
            torque_j[b, k] = 0.0
        if not intact[b]:
            continue
        i, j = pair[b, 0], pair[b, 1]
        if j >= 0:
            d0, d1, d2 = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2]
            dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            nx, ny, nz = d0 / dist, d1 / dist, d2 / dist
            gap = dist - radius[i] - radius[j]
            ai, aj = radius[i] + 0.5 * gap, radius[j] + 0.5 * gap
            vjx, vjy, vjz = vel[j, 0], vel[j, 1], vel[j, 2]
            ojx, ojy, ojz = omega[j, 0], omega[j, 1], omega[j, 2]
        elif -1 - j < wall_point.shape[0]:
            w = -1 - j
            nx, ny, nz = -wall_normal[w, 0], -wall_normal[w, 1], -wall_normal[w, 2]
            height = -((pos[i, 0] - wall_point[w, 0]) * nx + (pos[i, 1] - wall_point[w, 1]) * ny
                       + (pos[i, 2] - wall_point[w, 2]) * nz)
            ai, aj = 0.5 * (radius[i] + height), 0.0
            vjx, vjy, vjz = wall_vel[w, 0], wall_vel[w, 1], wall_vel[w, 2]
            ojx, ojy, ojz = 0.0, 0.0, 0.0
        else:
            f = -1 - wall_point.shape[0] - j
            nx, ny, nz = -surface.facet_normal[f, 0], -surface.facet_normal[f, 1], -surface.facet_normal[f, 2]
            ax, ay, az = _anchor(surface.verts, surface.tri, f, bonds.bond_weight, b)
            height = -((pos[i, 0] - ax) * nx + (pos[i, 1] - ay) * ny + (pos[i, 2] - az) * nz)
            ai, aj = 0.5 * (radius[i] + height), 0.0
            vjx, vjy, vjz = _anchor(surface.vert_vel, surface.tri, f, bonds.bond_weight, b)
            ojx, ojy, ojz = 0.0, 0.0, 0.0
        # the bond's centre on i against j's, and i's spin against j's
        wx = ai * omega[i, 0] + aj * ojx
        wy = ai * omega[i, 1] + aj * ojy
        wz = ai * omega[i, 2] + aj * ojz
        vx = (vel[i, 0] - vjx) + (wy * nz - wz * ny)
        vy = (vel[i, 1] - vjy) + (wz * nx - wx * nz)
        vz = (vel[i, 2] - vjz) + (wx * ny - wy * nx)
        closing = vx * nx + vy * ny + vz * nz
        rx, ry, rz = omega[i, 0] - ojx, omega[i, 1] - ojy, omega[i, 2] - ojz
        twist = rx * nx + ry * ny + rz * nz
        spin = 0.5 * ((omega[i, 0] + ojx) * nx + (omega[i, 1] + ojy) * ny + (omega[i, 2] + ojz) * nz) * dt
        ox, oy, oz = state[b, layout.NORMAL], state[b, layout.NORMAL + 1], state[b, layout.NORMAL + 2]
        _carry(state, b, layout.SHEAR_FORCE, nx, ny, nz, ox, oy, oz, spin)
        _carry(state, b, layout.BENDING, nx, ny, nz, ox, oy, oz, spin)
        state[b, layout.NORMAL], state[b, layout.NORMAL + 1], state[b, layout.NORMAL + 2] = nx, ny, nz
        area, inertia, polar = param[b, layout.AREA], param[b, layout.INERTIA], param[b, layout.POLAR]
        kn, ks = param[b, layout.KN], param[b, layout.KS]
        state[b, layout.NORMAL_FORCE] += kn * area * closing * dt
        state[b, layout.TWIST] -= ks * polar * twist * dt
        state[b, layout.SHEAR_FORCE] -= ks * area * (vx - closing * nx) * dt
        state[b, layout.SHEAR_FORCE + 1] -= ks * area * (vy - closing * ny) * dt
        state[b, layout.SHEAR_FORCE + 2] -= ks * area * (vz - closing * nz) * dt
        state[b, layout.BENDING] -= kn * inertia * (rx - twist * nx) * dt
        state[b, layout.BENDING + 1] -= kn * inertia * (ry - twist * ny) * dt
        state[b, layout.BENDING + 2] -= kn * inertia * (rz - twist * nz) * dt
        fn = state[b, layout.NORMAL_FORCE]
        sx, sy, sz = state[b, layout.SHEAR_FORCE], state[b, layout.SHEAR_FORCE + 1], state[b, layout.SHEAR_FORCE + 2]
        mt = state[b, layout.TWIST]
        mx, my, mz = state[b, layout.BENDING], state[b, layout.BENDING + 1], state[b, layout.BENDING + 2]
        r_bond = param[b, layout.RADIUS]
        tension = -fn / area + math.sqrt(mx * mx + my * my + mz * mz) * r_bond / inertia
        shear = math.sqrt(sx * sx + sy * sy + sz * sz) / area + abs(mt) * r_bond / polar
        if tension >= param[b, layout.TENSILE] or shear >= param[b, layout.SHEAR]:
            intact[b] = 0
            for c in range(layout.STATE_COLUMNS):
                state[b, c] = 0.0
            log[layout.BROKEN] += 1
            if log[layout.FIRST_BREAK] < 0:
                log[layout.FIRST_BREAK] = step
            continue
        force[b, 0], force[b, 1], force[b, 2] = -fn * nx + sx, -fn * ny + sy, -fn * nz + sz
        # the shear force on i acts at +ai n, on j (-F_s) at -aj n
        cx, cy, cz = ny * sz - nz * sy, nz * sx - nx * sz, nx * sy - ny * sx
        torque_i[b, 0] = ai * cx + mt * nx + mx
        torque_i[b, 1] = ai * cy + mt * ny + my
        torque_i[b, 2] = ai * cz + mt * nz + mz
        torque_j[b, 0] = aj * cx - mt * nx - mx
        torque_j[b, 1] = aj * cy - mt * ny - my
        torque_j[b, 2] = aj * cz - mt * nz - mz


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def gather(bonds, rows, sphere_force, sphere_torque):
    """The bonds' rows (records.BondForces) added onto their spheres, in bond order."""
    if bonds is None:
        return
    pair, force, torque_i, torque_j = bonds.bond_pair, rows.force, rows.torque_i, rows.torque_j
    for b in range(pair.shape[0]):
        i, j = pair[b, 0], pair[b, 1]
        for k in range(3):
            sphere_force[i, k] += force[b, k]
            sphere_torque[i, k] += torque_i[b, k]
        if j >= 0:
            for k in range(3):
                sphere_force[j, k] -= force[b, k]
                sphere_torque[j, k] += torque_j[b, k]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def gather_walls(bonds, rows, wall_force):
    """The wall bonds' reactions added onto their walls, in bond order."""
    if bonds is None:
        return
    pair = bonds.bond_pair
    for b in range(pair.shape[0]):
        if pair[b, 1] < 0 and -1 - pair[b, 1] < wall_force.shape[0]:
            for k in range(3):
                wall_force[-1 - pair[b, 1], k] -= rows.force[b, k]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def gather_facets(bonds, rows, tri, n_walls, vertex_force):
    """The facet bonds' reactions added onto their facets' vertices by their anchors' weights, in bond order
    (as a contact's force goes to them)."""
    if bonds is None:
        return
    pair, weight = bonds.bond_pair, bonds.bond_weight
    for b in range(pair.shape[0]):
        f = -1 - n_walls - pair[b, 1]
        if pair[b, 1] < 0 and f >= 0:
            for c in range(3):
                for k in range(3):
                    vertex_force[tri[f, c], k] -= weight[b, c] * rows.force[b, k]
