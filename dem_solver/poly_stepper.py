"""One coupling window of DEM steps for polyhedra (volumetric law), entirely in compiled code.

A step: world vertices and planes of every body; rebuild the neighbour lists (bounding spheres, as for spheres)
if a centroid or a facet moved more than skin/2 since the last build; polyhedron-polyhedron pairs, polyhedron-
facet rows, whose overlaps on facets joined by an edge make one contact each (poly_facet.patch_forces), and
polyhedron-wall rows, each contact with its own shear history; gather per body in row order,
Cundall damping, integrate (translation: symplectic Euler; rotation: the full inertia tensor, rotation.py).
Spheres in the same scene step alongside: their own kernels (stepper.py) for sphere pairs, walls and facets,
and polyhedron-sphere rows (volumetric law) whose reactions the sphere pass adds before it integrates.
Facet reactions go to the facet vertices by the barycentric weights of each contact point. Every sum is
taken in a fixed order, so a run continued from a checkpoint repeats the original bit for bit.
"""
import numpy as np
from numba import njit, prange

from . import collider, energy, integrator, records, rows, stepper, wear, worksharing
from .contacts import poly_facet, poly_poly, poly_sphere, poly_wall, sphere_facet, sphere_sphere
from .laws import table
from .laws.volumetric import contact_force, reset_history
from .polyhedra.rotation import step_rotation, world_omega
from .polyhedra import clip
from .polyhedra.shape import update_bodies, update_world

NO_STOP, STOP_FORCE, STOP_REST, STOP_PEAK = 0, 1, 4, 5
# pen[]: deepest penetration so far, this step's, the step it happened at; steps every body has been at rest
PEN_MAX, PEN_NOW, PEN_STEP, REST_STEPS = 0, 1, 2, 3
TOL_REL = 1e-12
# From this many polyhedra on, the parallel kernels share a step's polyhedron rows among the threads; below,
# a region's start and join cost more than it saves (BENCHMARKS.md, "Threads (issue 19)").
PARALLEL_FROM_BODIES = 64


@njit(cache=True, nogil=True)
def _at_rest(vel, omega, radius, rest_speed):
    for b in range(vel.shape[0]):
        v = np.sqrt(vel[b, 0] ** 2 + vel[b, 1] ** 2 + vel[b, 2] ** 2)
        w = np.sqrt(omega[b, 0] ** 2 + omega[b, 1] ** 2 + omega[b, 2] ** 2) * radius[b]
        if v >= rest_speed or w >= rest_speed:
            return False
    return True


@njit(cache=True, nogil=True)
def _apart(world_verts, v0, v1, normals, offsets, tol):
    """True if every vertex is outside one of a facet region's planes (no overlap, without clipping)."""
    for p in range(normals.shape[0]):
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        outside = True
        for i in range(v0, v1):
            if nx * world_verts[i, 0] + ny * world_verts[i, 1] + nz * world_verts[i, 2] - offsets[p] < tol:
                outside = False
                break
        if outside:
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _group_sum(in_group, force):
    """Sum of the rows of `force` whose own index is in the group (walls, bodies, spheres)."""
    x, y, z = 0.0, 0.0, 0.0
    for r in range(force.shape[0]):
        if in_group[r]:
            x += force[r, 0]
            y += force[r, 1]
            z += force[r, 2]
    return x, y, z


@njit(cache=True, nogil=True, inline="always")
def _group_rows_sum(facet, in_group, force):
    """Sum of the contact rows whose facet is in the group."""
    x, y, z = 0.0, 0.0, 0.0
    for r in range(force.shape[0]):
        if in_group[facet[r]]:
            x += force[r, 0]
            y += force[r, 1]
            z += force[r, 2]
    return x, y, z


@njit(cache=True, nogil=True)
def _wall_rows(first, stop, shapes, planes, wall_rows, run, ws):
    """Rows b * nw + w of bodies b = first..stop-1 against each wall w (planes.wall_vel: the walls' velocity, zero
    for one that waits); wall_rows.elastic[row] its elastic energy (energy.plane_contact)."""
    world_verts, face_start, face_index = shapes.world_vertices, shapes.face_start, shapes.face_index
    vbeg, fbeg, ibeg = shapes.vbeg, shapes.fbeg, shapes.ibeg
    pos, vel, omega, radius, mass, mat = shapes.pos, shapes.vel, shapes.omega, shapes.radius, shapes.mass, \
        shapes.material
    params, dt = run.params, run.dt
    wall_point, wall_normal, wall_vel, wall_mat = planes.wall_point, planes.wall_normal, planes.wall_vel, \
        planes.wall_mat
    hist_pw, w_force, w_torque, w_elastic = wall_rows.hist, wall_rows.force, wall_rows.torque, wall_rows.elastic
    nw = wall_point.shape[0]
    for b in range(first, stop):
        for w in range(nw):
            row = b * nw + w
            for k in range(3):
                w_force[row, k] = 0.0
                w_torque[row, k] = 0.0
            w_elastic[row] = 0.0
            nx, ny, nz = wall_normal[w, 0], wall_normal[w, 1], wall_normal[w, 2]
            gap = ((pos[b, 0] - wall_point[w, 0]) * nx + (pos[b, 1] - wall_point[w, 1]) * ny
                   + (pos[b, 2] - wall_point[w, 2]) * nz)
            volume = 0.0
            if gap < radius[b]:
                volume, cx, cy, cz, area = poly_wall.overlap(ws, world_verts[vbeg[b]:vbeg[b + 1]],
                                                          face_start[fbeg[b] + b:fbeg[b + 1] + b + 1],
                                                          face_index[ibeg[b]:ibeg[b + 1]], wall_point[w],
                                                          wall_normal[w], TOL_REL * radius[b])
            if volume <= 0.0:
                reset_history(hist_pw, row)
                continue
            p = params[mat[b], wall_mat[w]]
            rx, ry, rz = cx - pos[b, 0], cy - pos[b, 1], cz - pos[b, 2]
            vx = vel[b, 0] + omega[b, 1] * rz - omega[b, 2] * ry - wall_vel[w, 0]
            vy = vel[b, 1] + omega[b, 2] * rx - omega[b, 0] * rz - wall_vel[w, 1]
            vz = vel[b, 2] + omega[b, 0] * ry - omega[b, 1] * rx - wall_vel[w, 2]
            twist = 0.5 * (omega[b, 0] * nx + omega[b, 1] * ny + omega[b, 2] * nz)
            fx, fy, fz = contact_force(volume, area, nx, ny, nz, vx, vy, vz, twist, p[table.KN], p[table.KS],
                                       p[table.MU], p[table.DAMP], mass[b], dt, hist_pw, row)
            depth = ((wall_point[w, 0] - cx) * nx + (wall_point[w, 1] - cy) * ny + (wall_point[w, 2] - cz) * nz)
            w_elastic[row] = energy.plane_contact(volume, depth, p[table.KN], p[table.KS], hist_pw, row)
            w_force[row, 0], w_force[row, 1], w_force[row, 2] = fx, fy, fz
            w_torque[row, 0] = ry * fz - rz * fy
            w_torque[row, 1] = rz * fx - rx * fz
            w_torque[row, 2] = rx * fy - ry * fx


# Rows of a run of bodies (their world frames, facet rows and contacts, wall rows), of pairs and of
# polyhedron-sphere contacts are each a task's own: taken as they come (worksharing.py) by POLY_LANES lanes,
# each with its own clip workspaces, so no result depends on which thread did it. The arrays go in as records
# (records.py), as in stepper.py.
@njit(cache=True, nogil=True, inline="always")
def _body_rows(first, stop, shapes, facet_rows, planes, wall_rows, run, ws, ws_plane, rot):
    """Bodies first..stop-1: world vertices and planes, facet rows and contacts, wall rows (a call a run of
    bodies, not a body: each call passes some twenty arrays)."""
    world_verts, vbeg, radius = shapes.world_vertices, shapes.vbeg, shapes.radius
    pf_start, pf_facet, facet_plane, plane_count = facet_rows.start, facet_rows.facet, facet_rows.plane, \
        facet_rows.plane_count
    facet_normals, facet_offsets = facet_rows.normals, facet_rows.offsets
    update_bodies(first, stop, rot, shapes.pos, shapes.quat, shapes.body_vertices, shapes.body_normals,
                  shapes.body_offsets, vbeg, shapes.fbeg, world_verts, shapes.world_normals, shapes.world_offsets)
    for b in range(first, stop):
        for c in range(pf_start[b], pf_start[b + 1]):
            f = pf_facet[c]
            if plane_count[facet_plane[f]] > 1:
                continue  # by shared plane, below
            if _apart(world_verts, vbeg[b], vbeg[b + 1], facet_normals[f], facet_offsets[f], TOL_REL * radius[b]):
                poly_facet.clear(c, facet_rows.hist, facet_rows.weight, facet_rows.footprint_count,
                                 facet_rows.contact)
                continue
            poly_facet._row(c, b, f, shapes, facet_rows, TOL_REL, ws)
    poly_facet.plane_rows(first, stop, shapes, facet_rows, TOL_REL, ws, ws_plane)
    poly_facet.patches(first, stop, shapes, facet_rows, run.params, run.dt)
    _wall_rows(first, stop, shapes, planes, wall_rows, run, ws)


@njit(cache=True, nogil=True, inline="always")
def _pair_rows(first, stop, shapes, pair_rows, run, ws):
    params, mat = run.params, shapes.material
    for p in range(first, stop):
        a, b = pair_rows.pair_i[p], pair_rows.pair_j[p]
        poly_poly._pair(p, a, b, shapes, params[mat[a], mat[b]], run.dt, TOL_REL, pair_rows, ws)


@njit(cache=True, nogil=True, inline="always")
def _sphere_rows(first, stop, shapes, spheres, cross, run):
    for c in range(first, stop):
        poly_sphere.row(c, shapes, spheres, cross, run.params, run.dt)


# Lanes of the polyhedron regions: each lane owns a set of clip workspaces for the window (POLY_LANES of them
# allocated, zeroed, at its start), so fewer than the sphere pass's; enough for 16 threads.
POLY_LANES = 16
# Tasks per region: enough for the threads to even out bodies of unequal cost, few enough that claiming them
# (an atomic add each) stays small against a body's or a pair's microseconds. A run of bodies takes at least
# BODIES_PER_TASK: its calls pass some twenty arrays each, ~3 us a body when a task was one body (128 rocks: a
# step of 0.41 ms serial took 0.8 ms so).
POLY_TASKS = 256
BODIES_PER_TASK = 8


@njit(cache=True, nogil=True, inline="always")
def _task_size(count, least):
    return max(least, (count + POLY_TASKS - 1) // POLY_TASKS)


@njit(cache=True, nogil=True)
def _rows_serial(pairs_kernels, sphere_kernels, shapes, facet_rows, planes, wall_rows, pair_rows, spheres, cross, run,
                 workspaces):
    _body_rows(0, shapes.pos.shape[0], shapes, facet_rows, planes, wall_rows, run, workspaces.facet, workspaces.plane,
               np.empty((3, 3)))
    if pairs_kernels is not None:
        _pair_rows(0, pair_rows.pair_i.shape[0], shapes, pair_rows, run, workspaces.pair)
    if sphere_kernels is not None:
        _sphere_rows(0, cross.body.shape[0], shapes, spheres, cross, run)


@njit(cache=True, nogil=True, parallel=True)
def _bodies_parallel(shapes, facet_rows, planes, wall_rows, run, bank_facet, bank_plane, rot_bank):
    n = shapes.pos.shape[0]
    size = _task_size(n, BODIES_PER_TASK)
    tasks = (n + size - 1) // size
    taken = worksharing.counter()
    for lane in prange(POLY_LANES):
        ws = clip.lane_workspace(bank_facet, lane)
        ws_plane = clip.lane_workspace(bank_plane, lane)
        t = worksharing.next_block(taken)
        while t < tasks:
            _body_rows(t * size, min(n, (t + 1) * size), shapes, facet_rows, planes, wall_rows, run, ws, ws_plane,
                       rot_bank[lane])
            t = worksharing.next_block(taken)


@njit(cache=True, nogil=True, parallel=True)
def _rows_parallel(pairs_kernels, sphere_kernels, shapes, pair_rows, spheres, cross, run, bank_pair):
    """The pair rows' tasks, then the polyhedron-sphere rows', in one region."""
    m = pair_rows.pair_i.shape[0] if pairs_kernels is not None else 0
    mc = cross.body.shape[0] if sphere_kernels is not None else 0
    size, size_c = _task_size(m, 1), _task_size(mc, 1)
    tasks = (m + size - 1) // size
    tasks_c = (mc + size_c - 1) // size_c
    taken = worksharing.counter()
    for lane in prange(POLY_LANES):
        ws = clip.lane_workspace(bank_pair, lane)
        t = worksharing.next_block(taken)
        while t < tasks + tasks_c:
            if t < tasks:
                if pairs_kernels is not None:
                    _pair_rows(t * size, min(m, (t + 1) * size), shapes, pair_rows, run, ws)
            elif sphere_kernels is not None:
                c = t - tasks
                _sphere_rows(c * size_c, min(mc, (c + 1) * size_c), shapes, spheres, cross, run)
            t = worksharing.next_block(taken)


@njit(cache=True, nogil=True)
def _penetration(owner, cand_facet, pf_contact, world_verts, vbeg, facet_normals, facet_offsets):
    """Deepest point of any body behind the plane of a facet it overlaps."""
    deepest = 0.0
    for c in range(owner.shape[0]):
        if pf_contact[c, 0] <= 0.0:
            continue
        b, f = owner[c], cand_facet[c]
        nx, ny, nz = facet_normals[f, 0, 0], facet_normals[f, 0, 1], facet_normals[f, 0, 2]
        for i in range(vbeg[b], vbeg[b + 1]):
            d = facet_offsets[f, 0] - (nx * world_verts[i, 0] + ny * world_verts[i, 1] + nz * world_verts[i, 2])
            if d > deepest:
                deepest = d
    return deepest


@njit(cache=True, nogil=True)
def advance_window(bodies, body_rows, sphere_record, run, walls, facets, lists, contacts, forces, stop, effects,
                   parallel, spheres, pairs):
    """Advances up to `run.n_steps` steps (the records: records.py); the facets move linearly from u_start to
    u_end across the window, the moving bodies' and the walls' as in stepper.advance_window (a wall that waits
    moves once it starts). sphere_record and the lists, contacts and forces are the spheres' (as
    stepper.advance_window takes them), zero-sized without; facets.depth the facets' depth for spheres (the
    polyhedra's, bodies.poly_depth, is that of much larger bodies). `parallel` as in stepper; `spheres` None for
    a scene that never has spheres, `pairs` None for a scene of one polyhedron (their kernels are then not
    compiled), else True. bodies.energy carries the energy balance (energy.py) from step to step; effects.wear
    the facets' wear (records.Wear, wear.py; None without, and then no wear code is compiled).

    Returns (steps done, stop reason, whether the lists are built, rebuild count, whether a wall started, the
    window's sum of the vertex forces, then the bodies' rows, the spheres' lists and their facet rows' contacts
    as they are now: records.BodyRows, records.Lists, records.Contacts).
    """
    # read once, by name: below, the arrays as the kernels take them
    pos, vel, quat, ang_mom, omega = bodies.p_pos, bodies.p_vel, bodies.p_quat, bodies.p_angmom, bodies.p_omega
    mass, inv_inertia, mat, friction = bodies.p_mass, bodies.p_inv_inertia, bodies.p_material, bodies.p_friction
    body_verts, body_normals, body_offsets = bodies.body_vertices, bodies.body_normals, bodies.body_offsets
    face_start, face_index, vbeg, fbeg, ibeg = bodies.face_start, bodies.face_index, bodies.vbeg, bodies.fbeg, \
        bodies.ibeg
    radius, world_verts, world_normals = bodies.bound_radius, bodies.world_vertices, bodies.world_normals
    world_offsets, ws_facet, ws_pair, balance = bodies.world_offsets, bodies.ws_facet, bodies.ws_pair, bodies.energy
    body_in_group, rest_speed, rest_steps = bodies.p_in_group, bodies.rest_speed, bodies.rest_steps
    rest_stop, peak_stop = bodies.rest_stop, bodies.peak_stop
    wall_active, wall_waits, wall_gap = bodies.wall_active, bodies.wall_waits, bodies.wall_gap
    edge_dir, vertex_partner, facet_neighbours = bodies.edge_dir, bodies.vertex_partner, bodies.facet_neighbours
    depth = bodies.poly_depth
    pp_i, pp_j, hist_pp, pp_cache = body_rows.pp_i, body_rows.pp_j, body_rows.hist_pp, body_rows.pp_cache
    pf_start, pf_facet, hist_pf, hist_pw = body_rows.pf_start, body_rows.pf_facet, body_rows.hist_pf, \
        body_rows.hist_pw
    ref_pos, ps_body, ps_sphere, hist_ps = body_rows.p_ref_pos, body_rows.ps_body, body_rows.ps_sphere, \
        body_rows.hist_ps
    pf_force, pf_weight, pf_contact = body_rows.pf_force, body_rows.pf_weight, body_rows.pf_contact
    footprints, fp_count, body_force_last = body_rows.pf_footprint, body_rows.pf_count, body_rows.p_force_last
    pen, vertex_force_peak, pk_facet = body_rows.pen, body_rows.vertex_force_peak, body_rows.pk_facet
    pk_contact, pk_force, pk_footprint = body_rows.pk_contact, body_rows.pk_force, body_rows.pk_footprint
    pk_count = body_rows.pk_count
    s_pos, s_vel, s_omega = sphere_record.pos, sphere_record.vel, sphere_record.omega
    s_radius = sphere_record.radius
    params, gravity, cundall, dt, n_steps = run.params, run.gravity, run.cundall, run.dt, run.n_steps
    first_step, skin, built = run.first_step, run.skin, run.built
    wall_point, wall_normal, wall_vel, wall_step = walls.wall_point, walls.wall_normal, walls.wall_vel, walls.wall_step
    wall_mat = walls.wall_mat
    vert_ref, u_start, u_end, vert_body = facets.vert_local, facets.u_start, facets.u_end, facets.vert_body
    body_rot, body_centre, body_vel = facets.body_rot, facets.body_centre, facets.body_vel
    body_omega, tri, facet_mat, s_depth = facets.body_omega, facets.tri, facets.facet_mat, facets.depth
    vf_start, vf_list = facets.vf_start, facets.vf_list
    s_ref_pos, ref_vert, ref_wall = lists.ref_pos, lists.ref_vert, lists.ref_wall
    vertex_force_last, wall_force_last = forces.vertex_force_last, forces.wall_force_last
    sphere_force_last = forces.sphere_force_last
    sphere_in_group, wall_in_group, facet_in_group = stop.sphere_in_group, stop.wall_in_group, stop.facet_in_group
    force_limit, check_from_step = stop.force_limit, stop.check_from_step
    facet_wear = effects.wear
    vertex_force_sum = np.zeros(vert_ref.shape)
    n = pos.shape[0]
    nv = vert_ref.shape[0]
    nw = wall_point.shape[0]
    nf = tri.shape[0]
    force = np.empty((n, 3))
    torque = np.empty((n, 3))
    verts = np.empty_like(vert_ref)
    vert_vel = np.empty_like(vert_ref)
    facet_normals = np.empty((nf, poly_facet.PLANES_PER_FACET, 3))
    facet_offsets = np.empty((nf, poly_facet.PLANES_PER_FACET))
    facet_plane = np.empty(nf, np.int64)
    plane_count = np.empty(nf, np.int64)
    ws_plane = poly_facet.plane_workspace(ws_facet)
    workspaces = records.Workspaces(facet=ws_facet, plane=ws_plane, pair=ws_pair)
    if parallel is not None:
        lanes = POLY_LANES if n >= PARALLEL_FROM_BODIES else 0
        bank_facet = clip.workspace_bank(lanes, ws_facet)
        bank_plane = clip.workspace_bank(lanes, ws_plane)
        bank_pair = clip.workspace_bank(lanes, ws_pair)
        rot_bank = np.empty((lanes, 3, 3))
    w_force = np.zeros((n * nw, 3))
    w_torque = np.zeros((n * nw, 3))
    w_elastic = np.zeros(n * nw)
    contact_torque = np.empty((n, 3))
    omega_before = np.empty((n, 3))
    ang_mom_before = np.empty((n, 3))
    omega_after = np.empty((n, 3))
    window = n_steps * dt
    bodies = body_vel.shape[1]
    moving_facets = False
    every_facet = np.ones(nf, np.bool_)
    facet_moving = integrator.moving_facets(tri, vert_body, u_start, u_end)
    pf_owner = collider.candidate_owner(pf_start)
    pair_force = np.zeros((pp_i.shape[0], 3))
    torque_i = np.zeros((pp_i.shape[0], 3))
    torque_j = np.zeros((pp_i.shape[0], 3))
    pp_contact = np.zeros((pp_i.shape[0], 8))
    pf_torque = np.zeros((pf_facet.shape[0], 3))
    pf_members = np.empty(pf_facet.shape[0], np.int64)
    pf_in_patch = np.empty(pf_facet.shape[0], np.bool_)
    ns = s_pos.shape[0]
    # a step's records (records.py): the walls at the velocity they move at this step (wall_vel_now, zero for a
    # wall that waits) and the bodies, for every kernel; the spheres' as stepper.advance_window builds them: the
    # facets with their unit normals, the lists' rows and the spheres' totals
    s_surface = records.Surface(verts=verts, vert_vel=vert_vel, tri=tri, facet_normal=np.empty((nf, 3)),
                                facet_mat=facet_mat, vf_start=vf_start, vf_list=vf_list, depth=s_depth)
    wall_vel_now = np.empty((nw, 3))
    planes = records.Planes(wall_point=wall_point, wall_normal=wall_normal, wall_vel=wall_vel_now, wall_mat=wall_mat)
    shapes = records.Shapes(pos=pos, quat=quat, vel=vel, omega=omega, radius=radius, mass=mass, material=mat,
                            body_vertices=body_verts, body_normals=body_normals, body_offsets=body_offsets,
                            face_start=face_start, face_index=face_index, vbeg=vbeg, fbeg=fbeg, ibeg=ibeg,
                            world_vertices=world_verts, world_normals=world_normals, world_offsets=world_offsets)
    s_rows = stepper.list_rows(ns, lists)
    s_blocks = stepper.sphere_blocks(parallel, s_rows.p_start, lists.wcand_start, lists.cand_start)
    # block_move2 is written by the sphere pass, not read: the move is checked below
    s_totals = records.Totals(force=np.zeros((ns, 3)), torque=np.zeros((ns, 3)), ext_force=np.zeros((ns, 3)),
                              ext_torque=np.zeros((ns, 3)), block_move2=np.zeros(s_blocks.shape[0] - 1))
    contacts = stepper.no_contacts(lists.cand_facet.shape[0])
    ps_force = np.zeros((ps_body.shape[0], 3))
    ps_torque_body = np.zeros((ps_body.shape[0], 3))
    ps_torque_sphere = np.zeros((ps_body.shape[0], 3))
    rebuilds = 0
    done = 0
    reason = NO_STOP
    started = False
    for step in range(n_steps):
        frac = step / n_steps
        integrator.place_facets(vert_ref, u_start, u_end, frac, vert_body, body_rot[step], body_centre[step], verts)
        for w in range(nw):
            for k in range(3):
                wall_vel_now[w, k] = wall_active[w] * wall_vel[step, w, k]
        if step == 0 or bodies:
            moving_facets = integrator.facet_velocities(u_start, u_end, window, vert_body, body_rot[step],
                                                        body_centre[step], body_vel[step], body_omega[step], verts,
                                                        vert_vel)
        if step == 0 or moving_facets:
            # every facet's region at the window's start, then those of the facets that move
            poly_facet.facet_planes(verts, tri, edge_dir, vertex_partner, depth, facet_normals, facet_offsets,
                                    every_facet if step == 0 else facet_moving)
            poly_facet.plane_groups(facet_normals, facet_offsets, facet_plane, plane_count, step == 0)
            if spheres is not None and ns:
                # the sphere kernels' facet normals
                rows.copy_into(s_surface.facet_normal, facet_normals[:, poly_facet.TOP])
        world_omega(quat, ang_mom, inv_inertia, omega)
        move = 0.0
        if built:
            move = np.sqrt(stepper.max_move2(pos, ref_pos)) + np.sqrt(stepper.max_move2(verts, ref_vert))
            if spheres is not None and ns:
                move += np.sqrt(stepper.max_move2(s_pos, s_ref_pos)) + np.sqrt(stepper.max_move2(wall_point, ref_wall))
        if not built or move > 0.5 * skin:
            new_i, new_j = collider.build_pairs(stepper.SERIAL, pos, radius, skin, pp_i.shape[0])
            new_start, new_facet = collider.build_facet_candidates(stepper.SERIAL, pos, radius, verts, tri, depth,
                                                                   skin, pf_facet.shape[0])
            if friction:
                hist_pp = collider.carry_rows(stepper.SERIAL, collider.first_member_start(n, pp_i), pp_j, hist_pp,
                                              collider.first_member_start(n, new_i), new_j)
                hist_pf = collider.carry_rows(stepper.SERIAL, pf_start, pf_facet, hist_pf, new_start, new_facet)
            pp_i, pp_j, pf_start, pf_facet = new_i, new_j, new_start, new_facet
            pf_owner = collider.candidate_owner(pf_start)
            pp_cache = np.zeros(pp_i.shape[0], np.int64)
            m = pp_i.shape[0]
            pair_force = np.zeros((m, 3))
            torque_i = np.zeros((m, 3))
            torque_j = np.zeros((m, 3))
            pp_contact = np.zeros((m, 8))
            nc = pf_facet.shape[0]
            pf_force = np.zeros((nc, 3))
            pf_weight = np.zeros((nc, 3))
            pf_torque = np.zeros((nc, 3))
            pf_members = np.empty(nc, np.int64)
            pf_in_patch = np.empty(nc, np.bool_)
            pf_contact = np.zeros((nc, poly_facet.CONTACT_COLUMNS))
            footprints = np.zeros((nc, footprints.shape[1], 3))
            fp_count = np.zeros(nc, np.int64)
            if spheres is not None and ns:
                lists = stepper.rebuild_lists(parallel, sphere_record, run, planes, s_surface, lists)
                s_rows = stepper.list_rows(ns, lists)
                s_blocks = stepper.sphere_blocks(parallel, s_rows.p_start, lists.wcand_start, lists.cand_start)
                contacts = stepper.no_contacts(lists.cand_facet.shape[0])
                new_b, new_s = collider.build_cross_pairs(pos, radius, s_pos, s_radius, skin)
                if friction:
                    hist_ps = collider.carry_rows(stepper.SERIAL, collider.first_member_start(n, ps_body), ps_sphere,
                                                  hist_ps, collider.first_member_start(n, new_b), new_s)
                ps_body, ps_sphere = new_b, new_s
                ps_force = np.zeros((ps_body.shape[0], 3))
                ps_torque_body = np.zeros((ps_body.shape[0], 3))
                ps_torque_sphere = np.zeros((ps_body.shape[0], 3))
                rows.copy_into(s_ref_pos, s_pos)
                rows.copy_into(ref_wall, wall_point)
            rows.copy_into(ref_pos, pos)
            rows.copy_into(ref_vert, verts)
            built = True
            rebuilds += 1
        facet_rows = records.FacetRows(start=pf_start, facet=pf_facet, plane=facet_plane, plane_count=plane_count,
                                       normals=facet_normals, offsets=facet_offsets, verts=verts, vert_vel=vert_vel,
                                       tri=tri, neighbours=facet_neighbours, facet_mat=facet_mat, hist=hist_pf,
                                       weight=pf_weight, footprints=footprints, footprint_count=fp_count,
                                       contact=pf_contact, force=pf_force, torque=pf_torque, members=pf_members,
                                       in_patch=pf_in_patch)
        wall_rows = records.WallRows(hist=hist_pw, force=w_force, torque=w_torque, elastic=w_elastic)
        pair_rows = records.PolyPairs(pair_i=pp_i, pair_j=pp_j, hist=hist_pp, cache=pp_cache, force=pair_force,
                                      torque_i=torque_i, torque_j=torque_j, contact=pp_contact)
        cross = records.CrossRows(body=ps_body, sphere=ps_sphere, hist=hist_ps, force=ps_force,
                                  torque_body=ps_torque_body, torque_sphere=ps_torque_sphere)
        if parallel is None:
            _rows_serial(pairs, spheres, shapes, facet_rows, planes, wall_rows, pair_rows, sphere_record, cross, run,
                         workspaces)
        elif n >= PARALLEL_FROM_BODIES:
            _bodies_parallel(shapes, facet_rows, planes, wall_rows, run, bank_facet, bank_plane, rot_bank)
            _rows_parallel(pairs, spheres, shapes, pair_rows, sphere_record, cross, run, bank_pair)
        else:
            _rows_serial(pairs, spheres, shapes, facet_rows, planes, wall_rows, pair_rows, sphere_record, cross, run,
                         workspaces)
        wear.polyhedron_rows(facet_wear, pf_facet, pf_force, pf_contact, hist_pf)
        if spheres is not None and ns:
            sphere_sphere.pair_forces(parallel, sphere_record, run, lists, s_rows)
        # gather in a fixed order: pairs, facets, walls, spheres
        for b in range(n):
            for k in range(3):
                force[b, k] = 0.0
                torque[b, k] = 0.0
        for p in range(pp_i.shape[0]):
            a, b = pp_i[p], pp_j[p]
            for k in range(3):
                force[a, k] += pair_force[p, k]
                force[b, k] -= pair_force[p, k]
                torque[a, k] += torque_i[p, k]
                torque[b, k] += torque_j[p, k]
        poly_facet.gather(pf_start, pf_force, pf_torque, force, torque)
        for b in range(n):
            for w in range(nw):
                for k in range(3):
                    force[b, k] += w_force[b * nw + w, k]
                    torque[b, k] += w_torque[b * nw + w, k]
        if spheres is not None and ns:
            poly_sphere.gather(ps_body, ps_sphere, ps_force, ps_torque_body, ps_torque_sphere, force, torque,
                               s_totals.ext_force, s_totals.ext_torque)
        elastic = energy.facet_contacts(pf_facet, pf_owner, pf_contact, facet_normals, facet_offsets, mat, facet_mat,
                                        params, hist_pf)
        for row in range(n * nw):
            elastic += w_elastic[row]
        if pairs is not None:
            elastic += energy.pair_contacts(pp_i, pp_j, pp_contact, mat, params, hist_pp)
        kinetic, potential, contact_power, damping_power = 0.0, 0.0, 0.0, 0.0
        rows.copy_into(contact_torque, torque)
        rows.copy_into(omega_before, omega)
        rows.copy_into(ang_mom_before, ang_mom)
        for b in range(n):
            for k in range(3):
                body_force_last[b, k] = force[b, k]
                force[b, k] += mass[b] * gravity[k]
                potential -= mass[b] * gravity[k] * pos[b, k]
            if cundall > 0.0:
                integrator.cundall_damping(force[b], vel[b], cundall)
                integrator.cundall_damping(torque[b], omega[b], cundall)
            for k in range(3):
                before = vel[b, k]
                vel[b, k] += dt * force[b, k] / mass[b]
                pos[b, k] += dt * vel[b, k]
                centred = 0.5 * (before + vel[b, k])
                kinetic += 0.5 * mass[b] * centred * centred
                contact_power += body_force_last[b, k] * centred
                damping_power += (body_force_last[b, k] + mass[b] * gravity[k] - force[b, k]) * centred
        step_rotation(quat, ang_mom, torque, inv_inertia, dt)
        world_omega(quat, ang_mom, inv_inertia, omega_after)
        for b in range(n):
            for k in range(3):
                centred = 0.5 * (omega_before[b, k] + omega_after[b, k])
                kinetic += 0.125 * (ang_mom_before[b, k] + ang_mom[b, k]) * (omega_before[b, k] + omega_after[b, k])
                contact_power += contact_torque[b, k] * centred
                damping_power += (contact_torque[b, k] - torque[b, k]) * centred
        if spheres is not None and ns:
            stepper.sphere_pass(parallel, s_blocks, sphere_record, run, planes, s_surface, lists, s_rows, contacts,
                                s_totals)
            wear.sphere_rows(sphere_record, run, s_surface, lists, contacts, facet_wear)
        for w in range(nw):
            for k in range(3):
                wall_point[w, k] += wall_active[w] * wall_step[step, w, k]
        vertex_force_last[:] = 0.0
        if nv:
            sphere_facet.reduce_to_vertices(pf_facet, tri, pf_force, pf_weight, vertex_force_last)
            if spheres is not None and ns:
                sphere_facet.reduce_to_vertices(lists.cand_facet, tri, contacts.c_force, contacts.c_weight,
                                                vertex_force_last)
            integrator.add_in_body_frame(vertex_force_sum, vertex_force_last, vert_body, body_rot[step])
        wall_force_last[:] = 0.0
        for b in range(n):
            for w in range(nw):
                for k in range(3):
                    wall_force_last[w, k] -= w_force[b * nw + w, k]
        for c in range(lists.wcand_wall.shape[0]):
            for k in range(3):
                wall_force_last[lists.wcand_wall[c], k] += s_rows.wall_force[c, k]
        wall_power = 0.0
        for v in range(nv):
            for k in range(3):
                wall_power -= vertex_force_last[v, k] * vert_vel[v, k]
        for w in range(nw):
            for k in range(3):
                wall_power -= wall_force_last[w, k] * wall_active[w] * wall_vel[step, w, k]
        energy.add_power(balance, energy.WALL_WORK, wall_power, dt)
        energy.add_power(balance, energy.CONTACT_WORK, contact_power, dt)
        energy.add_power(balance, energy.LOCAL_DAMPING, damping_power, dt)
        energy.sample(balance, kinetic, potential, elastic)
        done = step + 1
        global_step = first_step + step + 1
        if nf:
            pen[PEN_NOW] = _penetration(pf_owner, pf_facet, pf_contact, world_verts, vbeg, facet_normals,
                                        facet_offsets)
            if pen[PEN_NOW] > pen[PEN_MAX]:
                pen[PEN_MAX] = pen[PEN_NOW]
                pen[PEN_STEP] = global_step
                if peak_stop:
                    rows.copy_into(vertex_force_peak, vertex_force_last)
                    pk_facet = pf_facet.copy()
                    pk_contact = pf_contact.copy()
                    pk_force = pf_force.copy()
                    pk_footprint = footprints.copy()
                    pk_count = fp_count.copy()
            if peak_stop and pen[PEN_MAX] > 0.0 and pen[PEN_NOW] < 0.5 * pen[PEN_MAX]:
                reason = STOP_PEAK
        if force_limit > 0.0:
            # in scalars: array temporaries here cost a microsecond a step
            wx, wy, wz = _group_sum(wall_in_group, wall_force_last)
            bx, by, bz = _group_sum(body_in_group, body_force_last)
            sx, sy, sz = _group_sum(sphere_in_group, s_totals.force)
            px, py, pz = _group_rows_sum(pf_facet, facet_in_group, pf_force)
            cx, cy, cz = _group_rows_sum(lists.cand_facet, facet_in_group, contacts.c_force)
            gx, gy, gz = wx + bx + sx - px - cx, wy + by + sy - py - cy, wz + bz + sz - pz - cz
            if np.sqrt(gx ** 2 + gy ** 2 + gz ** 2) >= force_limit:
                reason = STOP_FORCE
        waiting = False
        for w in range(nw):
            if wall_waits[w] and wall_active[w] == 0.0:
                waiting = True
        if (rest_stop or waiting) and global_step >= check_from_step:
            world_omega(quat, ang_mom, inv_inertia, omega)
            # held for rest_steps, so that a bounce's apex (momentarily slow, in the air) is not a rest
            resting = _at_rest(vel, omega, radius, rest_speed) and _at_rest(s_vel, s_omega, s_radius, rest_speed)
            pen[REST_STEPS] = pen[REST_STEPS] + 1.0 if resting else 0.0
            if pen[REST_STEPS] >= rest_steps:
                pen[REST_STEPS] = 0.0
                if waiting:
                    update_world(pos, quat, body_verts, body_normals, body_offsets, vbeg, fbeg,
                                 world_verts, world_normals, world_offsets)
                    for w in range(nw):
                        if wall_waits[w] and wall_active[w] == 0.0:
                            wall_active[w] = 1.0
                            started = True
                            if wall_gap[w] >= 0.0:
                                _place_wall(w, wall_point, wall_normal, world_verts, s_pos, s_radius, wall_gap[w])
                elif rest_stop:
                    reason = STOP_REST
        if reason != NO_STOP:
            break
    update_world(pos, quat, body_verts, body_normals, body_offsets, vbeg, fbeg,
                 world_verts, world_normals, world_offsets)
    world_omega(quat, ang_mom, inv_inertia, omega)
    rows.copy_into(sphere_force_last, s_totals.force)
    return (done, reason, built, rebuilds, started, vertex_force_sum,
            records.BodyRows(pp_i=pp_i, pp_j=pp_j, hist_pp=hist_pp, pp_cache=pp_cache, pf_start=pf_start,
                             pf_facet=pf_facet, hist_pf=hist_pf, hist_pw=hist_pw, p_ref_pos=ref_pos, ps_body=ps_body,
                             ps_sphere=ps_sphere, hist_ps=hist_ps, pf_force=pf_force, pf_weight=pf_weight,
                             pf_contact=pf_contact, pf_footprint=footprints, pf_count=fp_count,
                             p_force_last=body_force_last, pen=pen, vertex_force_peak=vertex_force_peak,
                             pk_facet=pk_facet, pk_contact=pk_contact, pk_force=pk_force, pk_footprint=pk_footprint,
                             pk_count=pk_count),
            lists, contacts)


@njit(cache=True, nogil=True)
def _place_wall(w, wall_point, wall_normal, world_verts, s_pos, s_radius, gap):
    """Moves wall w along its normal so the nearest vertex or sphere surface in front of it is `gap` away."""
    nx, ny, nz = wall_normal[w, 0], wall_normal[w, 1], wall_normal[w, 2]
    nearest = np.inf
    for i in range(world_verts.shape[0]):
        s = ((world_verts[i, 0] - wall_point[w, 0]) * nx + (world_verts[i, 1] - wall_point[w, 1]) * ny
             + (world_verts[i, 2] - wall_point[w, 2]) * nz)
        nearest = min(nearest, s)
    for i in range(s_pos.shape[0]):
        s = ((s_pos[i, 0] - wall_point[w, 0]) * nx + (s_pos[i, 1] - wall_point[w, 1]) * ny
             + (s_pos[i, 2] - wall_point[w, 2]) * nz) - s_radius[i]
        nearest = min(nearest, s)
    shift = nearest - gap
    wall_point[w, 0] += shift * nx
    wall_point[w, 1] += shift * ny
    wall_point[w, 2] += shift * nz
