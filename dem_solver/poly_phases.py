"""The polyhedra's phases of a DEM step (volumetric law; engine.py runs them).

The facets' regions for polyhedra; the lists (bounding spheres, as for spheres) built anew with their shear
histories; the rows: world vertices and planes of every body, polyhedron-facet rows, whose overlaps on facets
joined by an edge make one contact each (poly_facet.patch_forces), polyhedron-wall rows, polyhedron pairs and
polyhedron-sphere rows, each contact with its own shear history; the gather per body in row order (the
spheres' share of the polyhedron-sphere rows into their outside forces); Cundall damping and the integration
(translation: symplectic Euler; rotation: the full inertia tensor, rotation.py) with the energy's powers.
Every sum is taken in a fixed order, so a run continued from a checkpoint repeats the original bit for bit.
"""
import numpy as np
from numba import njit, prange

from . import collider, energy, integrator, records, rows, worksharing
from .contacts import poly_facet, poly_poly, poly_sphere, poly_wall
from .laws import table
from .laws.volumetric import contact_force, reset_history
from .polyhedra.rotation import step_rotation, world_omega
from .polyhedra import clip
from .polyhedra.shape import update_bodies
from .sphere_phases import SERIAL
TOL_REL = 1e-12
# From this many polyhedra on, the parallel kernels share a step's polyhedron rows among the threads; below,
# a region's start and join cost more than it saves (BENCHMARKS.md, "Threads (issue 19)").
PARALLEL_FROM_BODIES = 64


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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
# (records.py), as in sphere_phases.py.
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _body_rows(first, stop, shapes, facet_rows, planes, wall_rows, run, ws, ws_plane, rot):
    """Bodies first..stop-1: world vertices and planes, facet rows and contacts, wall rows (a call a run of
    bodies, not a body: each call passes some twenty arrays)."""
    world_verts, vbeg, radius = shapes.world_vertices, shapes.vbeg, shapes.radius
    pf_start, pf_facet, facet_plane, plane_count = facet_rows.start, facet_rows.facet, facet_rows.plane, \
        facet_rows.plane_count
    facet_normals, facet_offsets = facet_rows.normals, facet_rows.offsets
    update_bodies(first, stop, rot, shapes.pos, shapes.quat,
                  records.Frames(shapes.body_vertices, shapes.body_normals, shapes.body_offsets, vbeg, shapes.fbeg,
                                 world_verts, shapes.world_normals, shapes.world_offsets))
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


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _pair_rows(first, stop, shapes, pair_rows, run, ws):
    params, mat = run.params, shapes.material
    for p in range(first, stop):
        a, b = pair_rows.pair_i[p], pair_rows.pair_j[p]
        poly_poly._pair(p, a, b, shapes, params[mat[a], mat[b]], run.dt, TOL_REL, pair_rows, ws)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _task_size(count, least):
    return max(least, (count + POLY_TASKS - 1) // POLY_TASKS)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _rows_serial(pairs_kernels, sphere_kernels, shapes, facet_rows, planes, wall_rows, pair_rows, spheres, cross, run,
                 workspaces):
    _body_rows(0, shapes.pos.shape[0], shapes, facet_rows, planes, wall_rows, run, workspaces.facet, workspaces.plane,
               np.empty((3, 3)))
    if pairs_kernels is not None:
        _pair_rows(0, pair_rows.pair_i.shape[0], shapes, pair_rows, run, workspaces.pair)
    if sphere_kernels is not None:
        _sphere_rows(0, cross.body.shape[0], shapes, spheres, cross, run)


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def shapes_of(bodies):
    """The bodies as the contact kernels read them (records.Shapes)."""
    return records.Shapes(pos=bodies.p_pos, quat=bodies.p_quat, vel=bodies.p_vel, omega=bodies.p_omega,
                          radius=bodies.bound_radius, mass=bodies.p_mass, material=bodies.p_material,
                          body_vertices=bodies.body_vertices, body_normals=bodies.body_normals,
                          body_offsets=bodies.body_offsets, face_start=bodies.face_start,
                          face_index=bodies.face_index, vbeg=bodies.vbeg, fbeg=bodies.fbeg, ibeg=bodies.ibeg,
                          world_vertices=bodies.world_vertices, world_normals=bodies.world_normals,
                          world_offsets=bodies.world_offsets)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def window_work(parallel, bodies, facets, n_walls):
    """The window's arrays of the polyhedra's phases (records.PolyWork); `parallel` as sphere_phases has it."""
    n = bodies.p_pos.shape[0]
    nf = facets.tri.shape[0]
    ws_facet, ws_pair = bodies.ws_facet, bodies.ws_pair
    ws_plane = poly_facet.plane_workspace(ws_facet)
    lanes = POLY_LANES if parallel is not None and n >= PARALLEL_FROM_BODIES else 0
    return records.PolyWork(
        force=np.empty((n, 3)), torque=np.empty((n, 3)), contact_torque=np.empty((n, 3)),
        omega_before=np.empty((n, 3)), ang_mom_before=np.empty((n, 3)), omega_after=np.empty((n, 3)),
        w_force=np.zeros((n * n_walls, 3)), w_torque=np.zeros((n * n_walls, 3)), w_elastic=np.zeros(n * n_walls),
        facet_normals=np.empty((nf, poly_facet.PLANES_PER_FACET, 3)),
        facet_offsets=np.empty((nf, poly_facet.PLANES_PER_FACET)), facet_plane=np.empty(nf, np.int64),
        plane_count=np.empty(nf, np.int64), every_facet=np.ones(nf, np.bool_),
        facet_moving=integrator.moving_facets(facets.tri, facets.vert_body, facets.u_start, facets.u_end),
        workspaces=records.Workspaces(facet=ws_facet, plane=ws_plane, pair=ws_pair),
        bank_facet=clip.workspace_bank(lanes, ws_facet), bank_plane=clip.workspace_bank(lanes, ws_plane),
        bank_pair=clip.workspace_bank(lanes, ws_pair), rot_bank=np.empty((lanes, 3, 3)))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def facet_regions(surface, bodies, work, first):
    """The facets' regions for polyhedra where they are now (every facet's at the window's start, `first`; then
    those of the facets that move) and their groups by shared plane."""
    poly_facet.facet_planes(surface.verts, surface.tri, bodies.edge_dir, bodies.vertex_partner, bodies.poly_depth,
                            work.facet_normals, work.facet_offsets, work.every_facet if first else work.facet_moving)
    poly_facet.plane_groups(work.facet_normals, work.facet_offsets, work.facet_plane, work.plane_count, first)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _lists(pairs, facet_rows, cross):
    """records.PolyLists of these list arrays, their step arrays at zero: pairs (pp_i, pp_j, hist, cache), facet
    rows (start, facet, hist, force, weight, contact, footprints, footprint count), polyhedron-sphere rows (body,
    sphere, hist)."""
    pp_i, pp_j, hist_pp, pp_cache = pairs
    pf_start, pf_facet, hist_pf, pf_force, pf_weight, pf_contact, footprints, fp_count = facet_rows
    ps_body, ps_sphere, hist_ps = cross
    m, nc, mc = pp_i.shape[0], pf_facet.shape[0], ps_body.shape[0]
    return records.PolyLists(pp_i=pp_i, pp_j=pp_j, hist_pp=hist_pp, pp_cache=pp_cache, pair_force=np.zeros((m, 3)),
                             torque_i=np.zeros((m, 3)), torque_j=np.zeros((m, 3)), pp_contact=np.zeros((m, 8)),
                             pf_start=pf_start, pf_facet=pf_facet, pf_owner=collider.candidate_owner(pf_start),
                             hist_pf=hist_pf, pf_force=pf_force, pf_weight=pf_weight, pf_torque=np.zeros((nc, 3)),
                             pf_members=np.empty(nc, np.int64), pf_in_patch=np.empty(nc, np.bool_),
                             pf_contact=pf_contact, footprints=footprints, fp_count=fp_count, ps_body=ps_body,
                             ps_sphere=ps_sphere, hist_ps=hist_ps, ps_force=np.zeros((mc, 3)),
                             ps_torque_body=np.zeros((mc, 3)), ps_torque_sphere=np.zeros((mc, 3)))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def lists_of(body_rows):
    """The lists as the last window left them (the facet rows' last forces and footprints kept: the solver
    reports them)."""
    r = body_rows
    return _lists((r.pp_i, r.pp_j, r.hist_pp, r.pp_cache),
                  (r.pf_start, r.pf_facet, r.hist_pf, r.pf_force, r.pf_weight, r.pf_contact, r.pf_footprint,
                   r.pf_count), (r.ps_body, r.ps_sphere, r.hist_ps))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def rebuild(bodies, surface, skin, lists, spheres):
    """The polyhedra's lists built anew (pairs, facet rows, and with `spheres` (records.Spheres, None: the scene
    has none) polyhedron-sphere rows) with the shear histories of the contacts that stay."""
    pos, radius, friction = bodies.p_pos, bodies.bound_radius, bodies.p_friction
    n = pos.shape[0]
    pp_i, pp_j, hist_pp, pf_start, pf_facet, hist_pf = lists.pp_i, lists.pp_j, lists.hist_pp, lists.pf_start, \
        lists.pf_facet, lists.hist_pf
    ps_body, ps_sphere, hist_ps = lists.ps_body, lists.ps_sphere, lists.hist_ps
    new_i, new_j = collider.build_pairs(SERIAL, pos, radius, skin, pp_i.shape[0])
    new_start, new_facet = collider.build_facet_candidates(SERIAL, pos, radius, surface.verts, surface.tri,
                                                           bodies.poly_depth, skin, pf_facet.shape[0])
    if friction:
        hist_pp = collider.carry_rows(SERIAL, collider.first_member_start(n, pp_i), pp_j, hist_pp,
                                      collider.first_member_start(n, new_i), new_j)
        hist_pf = collider.carry_rows(SERIAL, pf_start, pf_facet, hist_pf, new_start, new_facet)
    if spheres is not None:
        if spheres.pos.shape[0]:
            new_b, new_s = collider.build_cross_pairs(pos, radius, spheres.pos, spheres.radius, skin)
            if friction:
                hist_ps = collider.carry_rows(SERIAL, collider.first_member_start(n, ps_body), ps_sphere, hist_ps,
                                              collider.first_member_start(n, new_b), new_s)
            ps_body, ps_sphere = new_b, new_s
    nc = new_facet.shape[0]
    return _lists((new_i, new_j, hist_pp, np.zeros(new_i.shape[0], np.int64)),
                  (new_start, new_facet, hist_pf, np.zeros((nc, 3)), np.zeros((nc, 3)),
                   np.zeros((nc, poly_facet.CONTACT_COLUMNS)), np.zeros((nc, lists.footprints.shape[1], 3)),
                   np.zeros(nc, np.int64)), (ps_body, ps_sphere, hist_ps))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def contact_rows(parallel, pairs, spheres, bodies, body_rows, lists, work, surface, planes, run):
    """Every polyhedron's rows of this step: world frames, facet, wall, pair and polyhedron-sphere contacts
    (`pairs` None: a scene of one polyhedron, no pair kernels compiled; `spheres` None: no spheres)."""
    shapes = shapes_of(bodies)
    facet_rows = records.FacetRows(start=lists.pf_start, facet=lists.pf_facet, plane=work.facet_plane,
                                   plane_count=work.plane_count, normals=work.facet_normals,
                                   offsets=work.facet_offsets, verts=surface.verts, vert_vel=surface.vert_vel,
                                   tri=surface.tri, neighbours=bodies.facet_neighbours, facet_mat=surface.facet_mat,
                                   hist=lists.hist_pf, weight=lists.pf_weight, footprints=lists.footprints,
                                   footprint_count=lists.fp_count, contact=lists.pf_contact, force=lists.pf_force,
                                   torque=lists.pf_torque, members=lists.pf_members, in_patch=lists.pf_in_patch)
    wall_rows = records.WallRows(hist=body_rows.hist_pw, force=work.w_force, torque=work.w_torque,
                                 elastic=work.w_elastic)
    pair_rows = records.PolyPairs(pair_i=lists.pp_i, pair_j=lists.pp_j, hist=lists.hist_pp, cache=lists.pp_cache,
                                  force=lists.pair_force, torque_i=lists.torque_i, torque_j=lists.torque_j,
                                  contact=lists.pp_contact)
    cross = records.CrossRows(body=lists.ps_body, sphere=lists.ps_sphere, hist=lists.hist_ps, force=lists.ps_force,
                              torque_body=lists.ps_torque_body, torque_sphere=lists.ps_torque_sphere)
    if parallel is not None and shapes.pos.shape[0] >= PARALLEL_FROM_BODIES:
        _bodies_parallel(shapes, facet_rows, planes, wall_rows, run, work.bank_facet, work.bank_plane, work.rot_bank)
        _rows_parallel(pairs, spheres, shapes, pair_rows, spheres, cross, run, work.bank_pair)
    else:
        _rows_serial(pairs, spheres, shapes, facet_rows, planes, wall_rows, pair_rows, spheres, cross, run,
                     work.workspaces)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def gather(spheres, lists, work, n_walls, outside):
    """Each body's force and torque from its rows in a fixed order (pairs, facets, walls, spheres); the
    polyhedron-sphere rows' reactions go onto the spheres' forces from outside (`outside`, records.Totals)."""
    force, torque = work.force, work.torque
    pp_i, pp_j, pair_force, torque_i, torque_j = lists.pp_i, lists.pp_j, lists.pair_force, lists.torque_i, \
        lists.torque_j
    w_force, w_torque = work.w_force, work.w_torque
    n = force.shape[0]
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
    poly_facet.gather(lists.pf_start, lists.pf_force, lists.pf_torque, force, torque)
    for b in range(n):
        for w in range(n_walls):
            for k in range(3):
                force[b, k] += w_force[b * n_walls + w, k]
                torque[b, k] += w_torque[b * n_walls + w, k]
    if spheres is not None:
        poly_sphere.gather(lists.ps_body, lists.ps_sphere, lists.ps_force, lists.ps_torque_body,
                           lists.ps_torque_sphere, force, torque, outside.ext_force, outside.ext_torque)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def contact_energy(pairs, bodies, lists, work, surface, run):
    """U of the polyhedra's contacts now (energy.py)."""
    elastic = energy.facet_contacts(lists.pf_facet, lists.pf_owner, lists.pf_contact, work.facet_normals,
                                    work.facet_offsets, bodies.p_material, surface.facet_mat, run.params,
                                    lists.hist_pf)
    for row in range(work.w_elastic.shape[0]):
        elastic += work.w_elastic[row]
    if pairs is not None:
        elastic += energy.pair_contacts(lists.pp_i, lists.pp_j, lists.pp_contact, bodies.p_material, run.params,
                                        lists.hist_pp)
    return elastic


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _load(loads, step, b, k):
    """Component k of the loads on body b at this step's strength."""
    total = 0.0
    for load in range(loads.body_load.shape[0]):
        total += loads.load_factor[step, load] * loads.body_load[load, b, k]
    return total


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def integrate(bodies, work, run, contact_force_last, loads, step):
    """Damps and integrates the bodies a step from their gathered forces (the contact force kept in
    contact_force_last) and the loads at this step's strength (records.Loads, None: the scene has none);
    returns the kinetic energy at the time-centred velocities, the gravitational energy, and the powers of the
    contacts (the loads' with them), of the damping and of the loads."""
    pos, vel, quat, ang_mom, omega = bodies.p_pos, bodies.p_vel, bodies.p_quat, bodies.p_angmom, bodies.p_omega
    mass, inv_inertia = bodies.p_mass, bodies.p_inv_inertia
    force, torque, contact_torque = work.force, work.torque, work.contact_torque
    omega_before, ang_mom_before, omega_after = work.omega_before, work.ang_mom_before, work.omega_after
    gravity, cundall, dt = run.gravity, run.cundall, run.dt
    kinetic, potential, contact_power, damping_power, load_power = 0.0, 0.0, 0.0, 0.0, 0.0
    rows.copy_into(contact_torque, torque)
    rows.copy_into(omega_before, omega)
    rows.copy_into(ang_mom_before, ang_mom)
    for b in range(pos.shape[0]):
        for k in range(3):
            contact_force_last[b, k] = force[b, k]
            force[b, k] += mass[b] * gravity[k]
            potential -= mass[b] * gravity[k] * pos[b, k]
            if loads is not None:
                force[b, k] += _load(loads, step, b, k)
        if cundall > 0.0:
            integrator.cundall_damping(force[b], vel[b], cundall)
            integrator.cundall_damping(torque[b], omega[b], cundall)
        for k in range(3):
            before = vel[b, k]
            vel[b, k] += dt * force[b, k] / mass[b]
            pos[b, k] += dt * vel[b, k]
            centred = 0.5 * (before + vel[b, k])
            kinetic += 0.5 * mass[b] * centred * centred
            contact_power += contact_force_last[b, k] * centred
            if loads is not None:
                load = _load(loads, step, b, k)
                load_power += load * centred
                # the balance takes a load's work as a wall's: put in from outside (load_power) and done on the
                # body beside the contacts' (contact_power)
                contact_power += load * centred
                damping_power += (contact_force_last[b, k] + mass[b] * gravity[k] + load - force[b, k]) * centred
            else:
                damping_power += (contact_force_last[b, k] + mass[b] * gravity[k] - force[b, k]) * centred
    step_rotation(quat, ang_mom, torque, inv_inertia, dt)
    world_omega(quat, ang_mom, inv_inertia, omega_after)
    for b in range(pos.shape[0]):
        for k in range(3):
            centred = 0.5 * (omega_before[b, k] + omega_after[b, k])
            kinetic += 0.125 * (ang_mom_before[b, k] + ang_mom[b, k]) * (omega_before[b, k] + omega_after[b, k])
            contact_power += contact_torque[b, k] * centred
            damping_power += (contact_torque[b, k] - torque[b, k]) * centred
    return kinetic, potential, contact_power, damping_power, load_power


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def penetration(bodies, lists, work):
    """Deepest point of any body behind the plane of a facet it overlaps."""
    return _penetration(lists.pf_owner, lists.pf_facet, lists.pf_contact, bodies.world_vertices, bodies.vbeg,
                        work.facet_normals, work.facet_offsets)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def rows_of(lists, hist_pw, ref_pos, force_last):
    """records.BodyRows of the lists as they are now (the checkpointed state)."""
    return records.BodyRows(pp_i=lists.pp_i, pp_j=lists.pp_j, hist_pp=lists.hist_pp, pp_cache=lists.pp_cache,
                            pf_start=lists.pf_start, pf_facet=lists.pf_facet, hist_pf=lists.hist_pf, hist_pw=hist_pw,
                            p_ref_pos=ref_pos, ps_body=lists.ps_body, ps_sphere=lists.ps_sphere,
                            hist_ps=lists.hist_ps, pf_force=lists.pf_force, pf_weight=lists.pf_weight,
                            pf_contact=lists.pf_contact, pf_footprint=lists.footprints, pf_count=lists.fp_count,
                            p_force_last=force_last)
