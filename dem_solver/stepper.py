"""One coupling window of DEM steps, entirely in compiled code.

A step: rebuild the neighbour lists if something moved more than skin/2 since the last build (the spheres'
move as the last sphere pass measured it); pair forces (parallel over chunks of pairs, one row each); then per
block of spheres (parallel, blocks of equal work taken as the threads come): gather its pairs, add walls and
facets, integrate. Facet and wall reactions are reduced serially in contact order. Every sum is taken in a
fixed order, so a run continued from a checkpoint, or on another thread count, repeats the original bit for
bit (docs/threads.md).
"""
import numpy as np
from numba import njit, prange

from . import collider, integrator, records, rows, wear, worksharing
from .contacts import sphere_bond, sphere_facet, sphere_sphere, sphere_wall

NO_STOP, STOP_FORCE, STOP_KINETIC, STOP_UNBALANCED = 0, 1, 2, 3
# The kernels' `parallel` argument: SERIAL (None) or PARALLEL. numba prunes the branch of the other on the
# argument's type, so a scene too small for threads never compiles a parallel loop nor pays for starting one.
SERIAL, PARALLEL = None, True
EQUILIBRIUM_CHECK_EVERY = 10


# The per-sphere loop is inlined into whichever of the serial and parallel passes a scene compiles. It takes
# records, never long argument lists: a call with more than 30 arguments is a star-argument call in Python's
# bytecode, which numba can neither inline nor pass cheaply: called per sphere, such a call cost 7x the whole
# step (8k settled spheres, 1.1 against 7.9 M particle-steps/s). The wall and facet contacts are inlined too: a
# call that passes the records is some 300 machine words wide, and the 8k bed ran 10 % slower for it. The
# arrays the loop itself reads come out of the records once, before it.
@njit(cache=True, nogil=True, inline="always")
def _sphere_steps(block, blocks, spheres, run, planes, surface, lists, rows, contacts, totals):
    """Gathers the contacts of the spheres of block `block` (blocks[block] to blocks[block + 1] - 1; totals'
    ext_force/ext_torque: forces from outside the sphere kernels, e.g. of polyhedra, no rows for none),
    integrates them and keeps the largest squared move since the lists were built in totals.block_move2[block]
    (the next step's skin check, without a pass of its own)."""
    pos, vel, omega, mass, inv_mass = spheres.pos, spheres.vel, spheres.omega, spheres.mass, spheres.inv_mass
    inv_inertia, kinematic = spheres.inv_inertia, spheres.kinematic
    gravity, cundall, dt = run.gravity, run.cundall, run.dt
    ref_pos, wcand_start, cand_start = lists.ref_pos, lists.wcand_start, lists.cand_start
    p_start, p_entries, pair_force, torque_i, torque_j = rows.p_start, rows.p_entries, rows.pair_force, \
        rows.torque_i, rows.torque_j
    ext_force, ext_torque, force, torque = totals.ext_force, totals.ext_torque, totals.force, totals.torque
    block_move2 = totals.block_move2
    # kept in the array as it goes: a local maximum, stored once after the loop, came out 0 in the parallel
    # pass (numba 0.68 took it for a reduction of the prange this body is inlined into)
    block_move2[block] = 0.0
    for i in range(blocks[block], blocks[block + 1]):
        sphere_sphere.gather(i, p_start, p_entries, pair_force, torque_i, torque_j, force, torque)
        if wcand_start[i + 1] > wcand_start[i]:
            sphere_wall.sphere_contacts(i, spheres, run, planes, lists, rows, totals)
        if cand_start[i + 1] > cand_start[i]:
            sphere_facet.sphere_contacts(i, spheres, run, surface, lists, contacts, totals)
        if ext_force.shape[0]:
            for k in range(3):
                force[i, k] += ext_force[i, k]
                torque[i, k] += ext_torque[i, k]
        integrator.step_sphere(i, pos, vel, omega, force, torque, mass, inv_mass, inv_inertia, kinematic, gravity,
                               cundall, dt)
        d0, d1, d2 = pos[i, 0] - ref_pos[i, 0], pos[i, 1] - ref_pos[i, 1], pos[i, 2] - ref_pos[i, 2]
        block_move2[block] = max(block_move2[block], d0 * d0 + d1 * d1 + d2 * d2)


# Relative cost of a sphere's parts in the sphere pass (1 = a pair row gathered), measured on the settled 8k
# bed: integrating a sphere ~15 ns, gathering a pair row ~4 ns, a wall row ~30 ns, a facet row ~250 ns (its
# closest point and the features shared with the neighbouring facets).
COST_SPHERE, COST_PAIR_ROW, COST_WALL_ROW, COST_FACET_ROW = 4, 1, 8, 60
# Blocks of the parallel sphere pass, whatever the thread count (numba's thread count read in a kernel would
# keep it out of the cache), taken by the threads as they come (worksharing.py): enough for 16 threads to
# share evenly, few enough that taking them (an atomic add each) stays a few microseconds a step.
PARALLEL_BLOCKS = 64


@njit(cache=True, nogil=True, inline="always")
def _sphere_cost(i, p_start, wcand_start, cand_start):
    return (COST_SPHERE + COST_PAIR_ROW * (p_start[i + 1] - p_start[i])
            + COST_WALL_ROW * (wcand_start[i + 1] - wcand_start[i])
            + COST_FACET_ROW * (cand_start[i + 1] - cand_start[i]))


@njit(cache=True, nogil=True)
def balanced_blocks(n_blocks, p_start, wcand_start, cand_start):
    """Boundaries of n_blocks runs of consecutive spheres of about equal work in the sphere pass.

    The spheres touching a tool are usually a few consecutive runs of indices (the bottom layer of a bed), and
    their facet rows cost 60 times a sphere's integration: cut into equal counts of spheres, one thread would
    get all of them. Each sphere's result is its own, so where the cuts fall changes no number."""
    n = p_start.shape[0] - 1
    total = 0
    for i in range(n):
        total += _sphere_cost(i, p_start, wcand_start, cand_start)
    bounds = np.full(n_blocks + 1, n, np.int64)
    bounds[0] = 0
    done = 0
    b = 1
    for i in range(n):
        done += _sphere_cost(i, p_start, wcand_start, cand_start)
        while b < n_blocks and done * n_blocks >= b * total:
            bounds[b] = i + 1
            b += 1
    return bounds


@njit(cache=True, nogil=True)
def sphere_blocks(parallel, p_start, wcand_start, cand_start):
    """The sphere pass's blocks for the current lists (one block for the serial kernels)."""
    return balanced_blocks(1 if parallel is None else PARALLEL_BLOCKS, p_start, wcand_start, cand_start)


@njit(cache=True, nogil=True, parallel=True)
def _sphere_pass_parallel(blocks, spheres, run, planes, surface, lists, rows, contacts, totals):
    taken = worksharing.counter()
    for _ in prange(worksharing.LANES):
        b = worksharing.next_block(taken)
        while b < blocks.shape[0] - 1:
            _sphere_steps(b, blocks, spheres, run, planes, surface, lists, rows, contacts, totals)
            b = worksharing.next_block(taken)


@njit(cache=True, nogil=True)
def sphere_pass(parallel, blocks, spheres, run, planes, surface, lists, rows, contacts, totals):
    """Every sphere's contacts gathered and the sphere integrated, a block of `blocks` (`sphere_blocks`) a
    task; `parallel` None compiles the serial loop only (the records: records.py; totals.block_move2, one per
    block: each block's largest squared move from lists.ref_pos after the step). The sphere stepper runs the
    same two branches in its own body (`advance_window`)."""
    if parallel is None:
        _sphere_steps(0, blocks, spheres, run, planes, surface, lists, rows, contacts, totals)
    else:
        _sphere_pass_parallel(blocks, spheres, run, planes, surface, lists, rows, contacts, totals)


@njit(cache=True, nogil=True)
def max_move2(pos, ref):
    """The largest squared distance of a row of pos from the same row of ref."""
    m = 0.0
    for i in range(pos.shape[0]):
        d0, d1, d2 = pos[i, 0] - ref[i, 0], pos[i, 1] - ref[i, 1], pos[i, 2] - ref[i, 2]
        m = max(m, d0 * d0 + d1 * d1 + d2 * d2)
    return m


@njit(cache=True, nogil=True)
def _kinetic(vel, omega, mass, inv_inertia):
    e = 0.0
    for i in range(vel.shape[0]):
        e += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        if inv_inertia[i] > 0.0:  # zero: rotation switched off (dem.rotation = false)
            e += 0.5 / inv_inertia[i] * (omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
    return e


@njit(cache=True, nogil=True)
def _unbalanced(force, mass, gravity, kinematic, n_contact_force):
    """Mean |net force| over mean |contact force| of the free spheres."""
    net = 0.0
    contact = 0.0
    for i in range(force.shape[0]):
        if kinematic[i]:
            continue
        fx = force[i, 0] + mass[i] * gravity[0]
        fy = force[i, 1] + mass[i] * gravity[1]
        fz = force[i, 2] + mass[i] * gravity[2]
        net += np.sqrt(fx * fx + fy * fy + fz * fz)
        contact += np.sqrt(force[i, 0] ** 2 + force[i, 1] ** 2 + force[i, 2] ** 2)
    return net / contact if contact > 0.0 else np.inf


@njit(cache=True, nogil=True)
def _add_loads(loads, step, ext_force):
    """Each load's share onto its spheres at this step's strength (records.Loads; None: the scene has none)."""
    if loads is None:
        return
    sphere_load, load_factor = loads.sphere_load, loads.load_factor
    for load in range(sphere_load.shape[0]):
        factor = load_factor[step, load]
        for i in range(sphere_load.shape[1]):
            for k in range(3):
                ext_force[i, k] += factor * sphere_load[load, i, k]


@njit(cache=True, nogil=True)
def rebuild_lists(parallel, spheres, run, planes, surface, lists):
    """The spheres' neighbour lists built anew (records.Lists, the same ref_* arrays), with the tangential history
    of the contacts that stay."""
    pos, radius, skin = spheres.pos, spheres.radius, run.skin
    pair_i, hist_ss, hist_sf, hist_sw = lists.pair_i, lists.hist_ss, lists.hist_sf, lists.hist_sw
    n = pos.shape[0]
    new_i, new_j = collider.build_pairs(parallel, pos, radius, skin, pair_i.shape[0])
    new_start, new_facet = collider.build_facet_candidates(parallel, pos, radius, surface.verts, surface.tri,
                                                           surface.depth, skin, lists.cand_facet.shape[0])
    new_wstart, new_wall = collider.build_wall_candidates(pos, radius, planes.wall_point, planes.wall_normal, skin)
    if run.friction:
        hist_ss = collider.carry_rows(parallel, collider.first_member_start(n, pair_i), lists.pair_j, hist_ss,
                                      collider.first_member_start(n, new_i), new_j)
        hist_sf = collider.carry_rows(parallel, lists.cand_start, lists.cand_facet, hist_sf, new_start, new_facet)
        hist_sw = collider.carry_rows(parallel, lists.wcand_start, lists.wcand_wall, hist_sw, new_wstart, new_wall)
    return records.Lists(pair_i=new_i, pair_j=new_j, hist_ss=hist_ss, cand_start=new_start, cand_facet=new_facet,
                         hist_sf=hist_sf, wcand_start=new_wstart, wcand_wall=new_wall, hist_sw=hist_sw,
                         ref_pos=lists.ref_pos, ref_vert=lists.ref_vert, ref_wall=lists.ref_wall)


@njit(cache=True, nogil=True)
def list_rows(n, lists):
    """The per-step rows of the lists of n spheres (records.ListRows): their pairs by sphere, and force rows at
    zero."""
    p_start, p_entries = collider.pairs_by_particle(n, lists.pair_i, lists.pair_j)
    m = lists.pair_i.shape[0]
    return records.ListRows(p_start=p_start, p_entries=p_entries, pair_force=np.zeros((m, 3)),
                            torque_i=np.zeros((m, 3)), torque_j=np.zeros((m, 3)),
                            wall_force=np.zeros((lists.wcand_wall.shape[0], 3)))


@njit(cache=True, nogil=True)
def no_contacts(n_facet_rows):
    """records.Contacts at zero for n_facet_rows facet rows: force, point, normal, barycentric weights, overlap."""
    return records.Contacts(c_force=np.zeros((n_facet_rows, 3)), c_point=np.zeros((n_facet_rows, 3)),
                            c_normal=np.zeros((n_facet_rows, 3)), c_weight=np.zeros((n_facet_rows, 3)),
                            c_overlap=np.zeros(n_facet_rows))


@njit(cache=True, nogil=True)
def advance_window(spheres, run, walls, facets, lists, contacts, forces, stop, effects, parallel):
    """Advances up to `run.n_steps` steps (the records: records.py); the facets move linearly from u_start to
    u_end across the window, the moving bodies' (vert_body >= 0) by their rigid motion at each step, the walls
    by wall_step[step] at wall_vel[step]. effects (records.Effects): the facets' wear, the parallel bonds and the
    loads, each None where the scene has not got it (and then none of its code is compiled); a load is spread
    over its spheres by loads.sphere_load at full strength, scaled by loads.load_factor[step, load].

    Returns (steps done, stop reason, whether the lists are built, rebuild count, the window's sum of the
    vertex forces, the lists and the facet rows' contacts as they are now: records.Lists, records.Contacts).
    """
    # read once, by name
    pos, vel, omega, mass = spheres.pos, spheres.vel, spheres.omega, spheres.mass
    kinematic, inv_inertia = spheres.kinematic, spheres.inv_inertia
    gravity, dt, n_steps, first_step, skin, built = run.gravity, run.dt, run.n_steps, run.first_step, run.skin, \
        run.built
    wall_point, wall_vel, wall_step = walls.wall_point, walls.wall_vel, walls.wall_step
    vert_ref, u_start, u_end, vert_body = facets.vert_local, facets.u_start, facets.u_end, facets.vert_body
    body_rot, body_centre, body_vel, body_omega = facets.body_rot, facets.body_centre, facets.body_vel, \
        facets.body_omega
    ref_pos, ref_vert, ref_wall = lists.ref_pos, lists.ref_vert, lists.ref_wall
    vertex_force_last, wall_force_last = forces.vertex_force_last, forces.wall_force_last
    sphere_in_group, wall_in_group, facet_in_group = stop.sphere_in_group, stop.wall_in_group, stop.facet_in_group
    force_limit, kinetic_limit, unbalanced_limit = stop.force_limit, stop.kinetic_limit, stop.unbalanced_limit
    bonds, loads = effects.bonds, effects.loads
    vertex_force_sum = np.zeros(vert_ref.shape)
    n = pos.shape[0]
    nv = vert_ref.shape[0]
    nw = wall_point.shape[0]
    # the facets where they are at each step: placed in place below
    surface = records.Surface(verts=np.empty_like(vert_ref), vert_vel=np.empty_like(vert_ref), tri=facets.tri,
                              facet_normal=np.empty((facets.tri.shape[0], 3)), facet_mat=facets.facet_mat,
                              vf_start=facets.vf_start, vf_list=facets.vf_list, depth=facets.depth)
    verts = surface.verts
    window = n_steps * dt
    bodies = body_vel.shape[1]
    moving_facets = False
    list_rows_now = list_rows(n, lists)
    blocks = sphere_blocks(parallel, list_rows_now.p_start, lists.wcand_start, lists.cand_start)
    nb = sphere_bond.count(bonds)
    bond_forces = records.BondForces(force=np.zeros((nb, 3)), torque_i=np.zeros((nb, 3)), torque_j=np.zeros((nb, 3)))
    loaded = loads is not None
    no_ext = np.zeros((0, 3))
    ext_force, ext_torque = (np.zeros((n, 3)), np.zeros((n, 3))) if nb or loaded else (no_ext, no_ext)
    totals = records.Totals(force=np.empty((n, 3)), torque=np.empty((n, 3)), ext_force=ext_force,
                            ext_torque=ext_torque, block_move2=np.zeros(blocks.shape[0] - 1))
    force = totals.force
    rebuilds = 0
    done = 0
    reason = NO_STOP
    for step in range(n_steps):
        frac = step / n_steps
        integrator.place_facets(vert_ref, u_start, u_end, frac, vert_body, body_rot[step], body_centre[step], verts)
        if step == 0 or bodies:
            moving_facets = integrator.facet_velocities(u_start, u_end, window, vert_body, body_rot[step],
                                                        body_centre[step], body_vel[step], body_omega[step], verts,
                                                        surface.vert_vel)
        if step == 0 or moving_facets:
            sphere_facet.unit_normals(verts, surface.tri, surface.facet_normal)
        planes = records.Planes(wall_point=wall_point, wall_normal=walls.wall_normal, wall_vel=wall_vel[step],
                                wall_mat=walls.wall_mat)
        # the spheres' move as the last sphere pass left it, but at the window's start
        move = np.inf
        if built:
            move = np.sqrt(max_move2(pos, ref_pos) if step == 0 else totals.block_move2.max())
        if nv and built:
            move += np.sqrt(max_move2(verts, ref_vert))
        if nw and built:
            move += np.sqrt(max_move2(wall_point, ref_wall))
        if move > 0.5 * skin:
            lists = rebuild_lists(parallel, spheres, run, planes, surface, lists)
            list_rows_now = list_rows(n, lists)
            blocks = sphere_blocks(parallel, list_rows_now.p_start, lists.wcand_start, lists.cand_start)
            contacts = no_contacts(lists.cand_facet.shape[0])
            rows.copy_into(ref_pos, pos)
            rows.copy_into(ref_vert, verts)
            rows.copy_into(ref_wall, wall_point)
            built = True
            rebuilds += 1
        sphere_sphere.pair_forces(parallel, spheres, run, lists, list_rows_now)
        if nb or loaded:
            ext_force[:] = 0.0
            ext_torque[:] = 0.0
        if nb:
            sphere_bond.bond_forces(spheres, run, planes, bonds, first_step + step, bond_forces)
            sphere_bond.gather(bonds, bond_forces, ext_force, ext_torque)
        _add_loads(loads, step, ext_force)
        # the pass as sphere_pass runs it, its branches pruned here on `parallel`: the serial pass is inlined
        # into this kernel rather than compiled as a function of its own (sphere_pass: the polyhedron stepper's)
        if parallel is None:
            _sphere_steps(0, blocks, spheres, run, planes, surface, lists, list_rows_now, contacts, totals)
        else:
            _sphere_pass_parallel(blocks, spheres, run, planes, surface, lists, list_rows_now, contacts, totals)
        wear.sphere_rows(spheres, run, surface, lists, contacts, effects.wear)
        for w in range(nw):
            for k in range(3):
                wall_point[w, k] += wall_step[step, w, k]
        vertex_force_last[:] = 0.0
        if nv:
            sphere_facet.reduce_to_vertices(lists.cand_facet, surface.tri, contacts.c_force, contacts.c_weight,
                                            vertex_force_last)
            integrator.add_in_body_frame(vertex_force_sum, vertex_force_last, vert_body, body_rot[step])
        wall_force_last[:] = 0.0
        for c in range(lists.wcand_wall.shape[0]):
            for k in range(3):
                wall_force_last[lists.wcand_wall[c], k] += list_rows_now.wall_force[c, k]
        if nw:
            sphere_bond.gather_walls(bonds, bond_forces, wall_force_last)
        done = step + 1
        if force_limit > 0.0:
            g = np.zeros(3)
            for w in range(nw):
                if wall_in_group[w]:
                    for k in range(3):
                        g[k] += wall_force_last[w, k]
            for c in range(lists.cand_facet.shape[0]):
                if facet_in_group[lists.cand_facet[c]]:
                    for k in range(3):
                        g[k] -= contacts.c_force[c, k]
            for i in range(n):
                if sphere_in_group[i]:
                    for k in range(3):
                        g[k] += force[i, k]
            if np.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2) >= force_limit:
                reason = STOP_FORCE
        global_step = first_step + step + 1
        if (kinetic_limit > 0.0 or unbalanced_limit > 0.0) and global_step >= stop.check_from_step \
                and global_step % EQUILIBRIUM_CHECK_EVERY == 0:
            if kinetic_limit > 0.0 and _kinetic(vel, omega, mass, inv_inertia) < kinetic_limit:
                reason = STOP_KINETIC
            if unbalanced_limit > 0.0 and _unbalanced(force, mass, gravity, kinematic, 0) < unbalanced_limit:
                reason = STOP_UNBALANCED
        if reason != NO_STOP:
            break
    rows.copy_into(forces.sphere_force_last, force)
    return done, reason, built, rebuilds, vertex_force_sum, lists, contacts
