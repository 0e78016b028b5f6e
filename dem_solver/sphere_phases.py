"""The spheres' phases of a DEM step (engine.py runs them): the neighbour lists and their rows, and the sphere
pass.

The pair forces run parallel over chunks of pairs, one row each (contacts/sphere_sphere.py); the sphere pass
then, per block of spheres (parallel, blocks of equal work taken as the threads come), gathers its pairs, adds
walls and facets and what came from outside the sphere kernels (bonds, loads, polyhedra), and integrates. Every
sum is taken in a fixed order, so a run continued from a checkpoint, or on another thread count, repeats the
original bit for bit (docs/threads.md).
"""
import numpy as np
from numba import njit, prange

from . import collider, integrator, records, sphere_energy, worksharing
from .contacts import sphere_facet, sphere_sphere, sphere_wall

# The kernels' `parallel` argument: SERIAL (None) or PARALLEL. numba prunes the branch of the other on the
# argument's type, so a scene too small for threads never compiles a parallel loop nor pays for starting one.
SERIAL, PARALLEL = None, True


# The per-sphere loop is inlined into whichever of the serial and parallel passes a scene compiles. It takes
# records, never long argument lists: a call with more than 30 arguments is a star-argument call in Python's
# bytecode, which numba can neither inline nor pass cheaply: called per sphere, such a call cost 7x the whole
# step (8k settled spheres, 1.1 against 7.9 M particle-steps/s). The wall and facet contacts are inlined too: a
# call that passes the records is some 300 machine words wide, and the 8k bed ran 10 % slower for it. The
# arrays the loop itself reads come out of the records once, before it.
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def sphere_steps(block, blocks, spheres, run, planes, surface, lists, rows, contacts, totals):
    """Gathers the contacts of the spheres of block `block` (blocks[block] to blocks[block + 1] - 1; totals'
    ext_force/ext_torque: forces from outside the sphere kernels, e.g. of polyhedra, no rows for none),
    integrates them and keeps the largest squared move since the lists were built in totals.block_move2[block]
    (the next step's skin check, without a pass of its own) and the block's energies and powers in
    totals.block_energy[block] (sphere_energy.py)."""
    pos, vel, omega, mass, inv_mass = spheres.pos, spheres.vel, spheres.omega, spheres.mass, spheres.inv_mass
    inv_inertia, kinematic = spheres.inv_inertia, spheres.kinematic
    gravity, cundall, dt = run.gravity, run.cundall, run.dt
    ref_pos, wcand_start, cand_start = lists.ref_pos, lists.wcand_start, lists.cand_start
    p_start, p_entries, pair_force, torque_i, torque_j = rows.p_start, rows.p_entries, rows.pair_force, \
        rows.torque_i, rows.torque_j
    ext_force, ext_torque, force, torque = totals.ext_force, totals.ext_torque, totals.force, totals.torque
    block_move2, energy = totals.block_move2, totals.block_energy
    # kept in the array as it goes: a local maximum, stored once after the loop, came out 0 in the parallel
    # pass (numba 0.68 took it for a reduction of the prange this body is inlined into)
    block_move2[block] = 0.0
    for k in range(sphere_energy.BLOCK_COLUMNS):
        energy[block, k] = 0.0
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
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
        x0, x1, x2 = pos[i, 0], pos[i, 1], pos[i, 2]
        v0, v1, v2 = vel[i, 0], vel[i, 1], vel[i, 2]
        w0, w1, w2 = omega[i, 0], omega[i, 1], omega[i, 2]
        integrator.step_sphere(i, pos, vel, omega, force, torque, mass, inv_mass, inv_inertia, kinematic, gravity,
                               cundall, dt)
        d0, d1, d2 = pos[i, 0] - ref_pos[i, 0], pos[i, 1] - ref_pos[i, 1], pos[i, 2] - ref_pos[i, 2]
        block_move2[block] = max(block_move2[block], d0 * d0 + d1 * d1 + d2 * d2)
        # the energy at the time-centred velocities, and the powers: of the contacts, and of the damping as
        # what the contacts and gravity put in that the motion did not take
        c0, c1, c2 = 0.5 * (v0 + vel[i, 0]), 0.5 * (v1 + vel[i, 1]), 0.5 * (v2 + vel[i, 2])
        o0, o1, o2 = 0.5 * (w0 + omega[i, 0]), 0.5 * (w1 + omega[i, 1]), 0.5 * (w2 + omega[i, 2])
        power = (force[i, 0] * c0 + force[i, 1] * c1 + force[i, 2] * c2
                 + torque[i, 0] * o0 + torque[i, 1] * o1 + torque[i, 2] * o2)
        if kinematic[i]:
            energy[block, sphere_energy.DRIVEN_POWER] -= power
            continue
        m = mass[i]
        spin = 0.0
        if inv_inertia[i] > 0.0:
            inertia = 1.0 / inv_inertia[i]
            spin = inertia * (o0 * o0 + o1 * o1 + o2 * o2)
            power_rotation = inertia / dt * ((omega[i, 0] - w0) * o0 + (omega[i, 1] - w1) * o1
                                             + (omega[i, 2] - w2) * o2)
        else:
            power_rotation = 0.0
        energy[block, sphere_energy.CONTACT_POWER] += power
        energy[block, sphere_energy.DAMPING_POWER] += (
            power + m * (gx * c0 + gy * c1 + gz * c2)
            - m / dt * ((vel[i, 0] - v0) * c0 + (vel[i, 1] - v1) * c1 + (vel[i, 2] - v2) * c2) - power_rotation)
        energy[block, sphere_energy.KINETIC] += 0.5 * (m * (c0 * c0 + c1 * c1 + c2 * c2) + spin)
        energy[block, sphere_energy.GRAVITY] -= m * (gx * x0 + gy * x1 + gz * x2)


# Relative cost of a sphere's parts in the sphere pass (1 = a pair row gathered), measured on the settled 8k
# bed: integrating a sphere ~15 ns, gathering a pair row ~4 ns, a wall row ~30 ns, a facet row ~250 ns (its
# closest point and the features shared with the neighbouring facets).
COST_SPHERE, COST_PAIR_ROW, COST_WALL_ROW, COST_FACET_ROW = 4, 1, 8, 60
# Blocks of the sphere pass, whatever the thread count (numba's thread count read in a kernel would keep it out
# of the cache), taken by the threads as they come (worksharing.py): enough for 16 threads to share evenly,
# few enough that taking them (an atomic add each) stays a few microseconds a step. The serial pass runs the
# same blocks one after the other, so that the energy's sums over blocks are the same bits.
BLOCKS = 64


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _sphere_cost(i, p_start, wcand_start, cand_start):
    return (COST_SPHERE + COST_PAIR_ROW * (p_start[i + 1] - p_start[i])
            + COST_WALL_ROW * (wcand_start[i + 1] - wcand_start[i])
            + COST_FACET_ROW * (cand_start[i + 1] - cand_start[i]))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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
def sphere_blocks(p_start, wcand_start, cand_start):
    """The sphere pass's blocks for the current lists."""
    return balanced_blocks(BLOCKS, p_start, wcand_start, cand_start)


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
def sphere_pass_parallel(blocks, spheres, run, planes, surface, lists, rows, contacts, totals):
    taken = worksharing.counter()
    for _ in prange(worksharing.LANES):
        b = worksharing.next_block(taken)
        while b < blocks.shape[0] - 1:
            sphere_steps(b, blocks, spheres, run, planes, surface, lists, rows, contacts, totals)
            b = worksharing.next_block(taken)


@njit(cache=True, nogil=True)
def sphere_pass(parallel, blocks, spheres, run, planes, surface, lists, rows, contacts, totals):
    """Every sphere's contacts gathered and the sphere integrated, a block of `blocks` (`sphere_blocks`) a
    task; `parallel` None compiles the serial loop only (the records: records.py; totals.block_move2, one per
    block: each block's largest squared move from lists.ref_pos after the step). The engine runs the same two
    branches in its own body (engine.advance_window), so that the serial pass is inlined there; this is the
    pass alone, for the benchmarks."""
    if parallel is None:
        for b in range(blocks.shape[0] - 1):
            sphere_steps(b, blocks, spheres, run, planes, surface, lists, rows, contacts, totals)
    else:
        sphere_pass_parallel(blocks, spheres, run, planes, surface, lists, rows, contacts, totals)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def max_move2(pos, ref):
    """The largest squared distance of a row of pos from the same row of ref."""
    m = 0.0
    for i in range(pos.shape[0]):
        d0, d1, d2 = pos[i, 0] - ref[i, 0], pos[i, 1] - ref[i, 1], pos[i, 2] - ref[i, 2]
        m = max(m, d0 * d0 + d1 * d1 + d2 * d2)
    return m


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
def rebuilt_contacts(parallel, old_lists, lists, contacts):
    """records.Contacts at zero for the rebuilt lists' facet rows, but for each row's last contact normal, carried
    as its history is: a row that loses its contact at a rebuild hands its history on by it
    (sphere_facet._hand_over)."""
    n = lists.cand_facet.shape[0]
    normal = collider.carry_rows(parallel, old_lists.cand_start, old_lists.cand_facet, contacts.c_normal,
                                 lists.cand_start, lists.cand_facet)
    return records.Contacts(c_force=np.zeros((n, 3)), c_point=np.zeros((n, 3)), c_normal=normal,
                            c_weight=np.zeros((n, 3)), c_overlap=np.zeros(n))
