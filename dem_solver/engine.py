"""One coupling window of DEM steps for every shape, entirely in compiled code: the DEM's one window loop.

A step is a fixed order of phases, in the manner of Yade's engine list or LAMMPS's Verlet with its fix hooks:
1. kinematics: the facets placed (the FE displacement interpolated across the window, a rigid body's motion at
   this step), their velocities and normals (for polyhedra their regions, poly_phases.facet_regions), the
   walls' velocity at this step (zero for a wall that waits);
2. the list check: everything's move since the lists were built (the spheres' as the last sphere pass measured
   it), and with more than skin/2 the lists built anew for every shape;
3. contacts: polyhedra (world frames, facet, wall, pair and polyhedron-sphere rows), sphere pairs, bonds;
4. loads and the gather: bonds, loads and the polyhedron-sphere rows onto the spheres' outside forces, the
   polyhedra's rows onto each body;
5. integration: the polyhedra (with their energy's powers), then the sphere pass (each sphere's facet and wall
   contacts, its gather and its integration, the skin check's move);
6. effects and reactions: wear, the walls moved, the facets' vertex forces and the walls' forces, the energy;
7. the stops (stops.py), every one for every shape.
A shape the scene has not got is None (spheres, polyhedra), as an effect it has not got is (records.Effects):
numba prunes the branches on the argument's type, so a scene compiles the code of its own shapes and effects
only. Every sum is taken in a fixed order, so a run continued from a checkpoint, or on another thread count,
repeats the original bit for bit (docs/threads.md).
"""
import numpy as np
from numba import njit

from . import drives, energy, integrator, poly_phases, records, rows, sphere_energy, sphere_phases, stops, wear
from .contacts import poly_facet, sphere_bond, sphere_facet, sphere_sphere
from .polyhedra.rotation import world_omega
from .polyhedra.shape import update_world


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _sphere_move(spheres, lists, totals, step):
    """The spheres' largest move since the lists were built: as the last sphere pass measured it, but at the
    window's start (None: no spheres)."""
    if spheres is None:
        return 0.0
    return np.sqrt(sphere_phases.max_move2(spheres.pos, lists.ref_pos) if step == 0 else totals.block_move2.max())


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _load_power(loads, step, vel):
    """The power of the loads on the spheres at this step's strength for velocities `vel` (None: no loads)."""
    if loads is None:
        return 0.0
    sphere_load, load_factor = loads.sphere_load, loads.load_factor
    power = 0.0
    for load in range(sphere_load.shape[0]):
        factor = load_factor[step, load]
        for i in range(sphere_load.shape[1]):
            for k in range(3):
                power += factor * sphere_load[load, i, k] * vel[i, k]
    return power


@njit(cache=True, nogil=True)
def advance_window(parallel, pairs, spheres, polyhedra, run, walls, facets, lists, contacts, forces, stop, effects):
    """Advances up to `run.n_steps` steps (the records: records.py). The facets move linearly from u_start to
    u_end across the window, the moving bodies' (vert_body >= 0) by their rigid motion at each step, the walls
    by wall_step[step] at wall_vel[step] once they are active. `parallel`: sphere_phases.SERIAL or PARALLEL;
    `pairs` None for a scene of fewer than two polyhedra (no pair kernels), else True; `spheres`
    (records.Spheres) None for a scene that never has spheres, `polyhedra` (records.Polyhedra) for one without
    polyhedra; lists and contacts are the spheres' (zero-sized without). effects (records.Effects): the facets'
    wear, the parallel bonds and the loads, each None where the scene has not got it.

    Returns (steps done, stop reason, whether the lists are built, rebuild count, whether a waiting wall
    started, the window's sum of the vertex forces, the polyhedra with their rows as they are now
    (records.Polyhedra; None without), the spheres' lists and facet rows' contacts as they are now, the deepest
    step's contacts (records.Peak)).

    numba prunes a branch on a shape or an effect only where it is None: `if polyhedra is None:` is typed (not
    run) in a scene of polyhedra, so what it holds must type there too.
    """
    gravity, dt, n_steps, first_step, skin, built = run.gravity, run.dt, run.n_steps, run.first_step, run.skin, \
        run.built
    wall_point, wall_vel, wall_step, wall_active = walls.wall_point, walls.wall_vel, walls.wall_step, \
        walls.wall_active
    vert_ref, u_start, u_end, vert_body = facets.vert_local, facets.u_start, facets.u_end, facets.vert_body
    body_rot, body_centre, body_vel, body_omega = facets.body_rot, facets.body_centre, facets.body_vel, \
        facets.body_omega
    ref_vert, ref_wall = lists.ref_vert, lists.ref_wall
    vertex_force_last, wall_force_last = forces.vertex_force_last, forces.wall_force_last
    pen, peak = stop.pen, stop.peak
    bonds, loads = effects.bonds, effects.loads
    vertex_force_sum = np.zeros(vert_ref.shape)
    nv, nw, nf = vert_ref.shape[0], wall_point.shape[0], facets.tri.shape[0]
    window = n_steps * dt
    rigid_bodies = body_vel.shape[1]
    # the facets and the walls where they are at each step: written in place below
    surface = records.Surface(verts=np.empty_like(vert_ref), vert_vel=np.empty_like(vert_ref),
                              vert_omega=np.zeros_like(vert_ref), tri=facets.tri,
                              facet_normal=np.empty((nf, 3)), facet_mat=facets.facet_mat, vf_start=facets.vf_start,
                              vf_list=facets.vf_list, depth=facets.depth)
    verts = surface.verts
    wall_vel_now, wall_step_now = np.empty((nw, 3)), np.empty((nw, 3))
    rot_now, centre_now = np.empty((rigid_bodies, 3, 3)), np.empty((rigid_bodies, 3))
    vel_now, omega_now = np.empty((rigid_bodies, 3)), np.empty((rigid_bodies, 3))
    planes = records.Planes(wall_point=wall_point, wall_normal=walls.wall_normal, wall_vel=wall_vel_now,
                            wall_mat=walls.wall_mat)
    ns = 0
    totals = records.Totals(force=np.empty((0, 3)), torque=np.empty((0, 3)), ext_force=np.zeros((0, 3)),
                            ext_torque=np.zeros((0, 3)), block_move2=np.zeros(0),
                            block_energy=np.zeros((0, sphere_energy.BLOCK_COLUMNS)))
    balance = forces.energy
    sphere_elastic = 0.0
    if spheres is not None:
        ns = spheres.pos.shape[0]
        s_rows = sphere_phases.list_rows(ns, lists)
        blocks = sphere_phases.sphere_blocks(s_rows.p_start, lists.wcand_start, lists.cand_start)
        # forces from outside the sphere kernels: rows only where the scene has something to put there
        outside = ns if sphere_bond.count(bonds) or loads is not None or polyhedra is not None else 0
        ext_force, ext_torque = np.zeros((outside, 3)), np.zeros((outside, 3))
        totals = records.Totals(force=np.empty((ns, 3)), torque=np.empty((ns, 3)), ext_force=ext_force,
                                ext_torque=ext_torque, block_move2=np.zeros(blocks.shape[0] - 1),
                                block_energy=np.zeros((blocks.shape[0] - 1, sphere_energy.BLOCK_COLUMNS)))
        nb = sphere_bond.count(bonds)
        bond_rows = records.BondForces(force=np.zeros((nb, 3)), torque_i=np.zeros((nb, 3)),
                                       torque_j=np.zeros((nb, 3)))
    if polyhedra is not None:
        bodies, body_rows = polyhedra.bodies, polyhedra.rows
        n_bodies = bodies.p_pos.shape[0]
        work = poly_phases.window_work(parallel, bodies, facets, nw)
        poly_lists = poly_phases.lists_of(body_rows)
    moving_facets = False
    rebuilds = 0
    done = 0
    reason = stops.NO_STOP
    started = False
    for step in range(n_steps):
        # 1. kinematics: each drive at its row of the window's motion (drives.py: a held one stays)
        for b in range(rigid_bodies):
            row, speed = drives.row_and_speed(effects.drives, b, step)
            rows.copy_into(rot_now[b], body_rot[row, b])
            for k in range(3):
                centre_now[b, k] = body_centre[row, b, k]
                vel_now[b, k] = speed * body_vel[row, b, k]
                omega_now[b, k] = speed * body_omega[row, b, k]
        integrator.place_facets(vert_ref, u_start, u_end, step / n_steps, vert_body, rot_now, centre_now, verts)
        for w in range(nw):
            row, speed = drives.row_and_speed(effects.drives, rigid_bodies + w, step)
            for k in range(3):
                wall_vel_now[w, k] = wall_active[w] * speed * wall_vel[row, w, k]
                wall_step_now[w, k] = wall_active[w] * speed * wall_step[row, w, k]
        if step == 0 or rigid_bodies:
            moving_facets = integrator.facet_velocities(u_start, u_end, window, vert_body, rot_now, centre_now,
                                                        vel_now, omega_now, verts, surface.vert_vel,
                                                        surface.vert_omega)
        if step == 0 or moving_facets:
            if polyhedra is None:
                sphere_facet.unit_normals(verts, surface.tri, surface.facet_normal)
            else:
                poly_phases.facet_regions(surface, bodies, work, step == 0)
                rows.copy_into(surface.facet_normal, work.facet_normals[:, poly_facet.TOP])
        if polyhedra is not None:
            world_omega(bodies.p_quat, bodies.p_angmom, bodies.p_inv_inertia, bodies.p_omega)
        # 2. the list check (the sums' order is each kind's since its first loop: it decides a rebuild's step)
        move = np.inf
        if built:
            if polyhedra is None:
                move = _sphere_move(spheres, lists, totals, step)
                move += np.sqrt(sphere_phases.max_move2(verts, ref_vert))
                move += np.sqrt(sphere_phases.max_move2(wall_point, ref_wall))
            else:
                move = (np.sqrt(sphere_phases.max_move2(bodies.p_pos, body_rows.p_ref_pos))
                        + np.sqrt(sphere_phases.max_move2(verts, ref_vert)))
                if ns:
                    move += _sphere_move(spheres, lists, totals, step) \
                        + np.sqrt(sphere_phases.max_move2(wall_point, ref_wall))
        if move > 0.5 * skin:
            if polyhedra is not None:
                poly_lists = poly_phases.rebuild(bodies, surface, skin, poly_lists, spheres)
                rows.copy_into(body_rows.p_ref_pos, bodies.p_pos)
            if spheres is not None:
                if polyhedra is None or ns:
                    old_lists = lists
                    lists = sphere_phases.rebuild_lists(parallel, spheres, run, planes, surface, lists)
                    s_rows = sphere_phases.list_rows(ns, lists)
                    blocks = sphere_phases.sphere_blocks(s_rows.p_start, lists.wcand_start, lists.cand_start)
                    contacts = sphere_phases.rebuilt_contacts(parallel, old_lists, lists, contacts)
                    rows.copy_into(lists.ref_pos, spheres.pos)
                    rows.copy_into(ref_wall, wall_point)
            rows.copy_into(ref_vert, verts)
            built = True
            rebuilds += 1
        # 3. contacts
        if polyhedra is not None:
            poly_phases.contact_rows(parallel, pairs, spheres, bodies, body_rows, poly_lists, work, surface, planes,
                                     run)
            wear.polyhedron_rows(effects.wear, poly_lists.pf_facet, poly_lists.pf_force, poly_lists.pf_contact,
                                 poly_lists.hist_pf)
        if spheres is not None:
            sphere_sphere.pair_forces(parallel, spheres, run, lists, s_rows)
            # 4. the spheres' outside forces: bonds, loads, polyhedra
            if totals.ext_force.shape[0]:
                totals.ext_force[:] = 0.0
                totals.ext_torque[:] = 0.0
            if nb:
                sphere_bond.bond_forces(spheres, run, planes, surface, bonds, first_step + step, bond_rows)
                sphere_bond.gather(bonds, bond_rows, totals.ext_force, totals.ext_torque)
            _add_loads(loads, step, totals.ext_force)
        # 5. integration
        if polyhedra is not None:
            poly_phases.gather(spheres, poly_lists, work, nw, totals)
            elastic = poly_phases.contact_energy(pairs, bodies, poly_lists, work, surface, run)
            kinetic, potential, contact_power, damping_power, body_load_power = poly_phases.integrate(
                bodies, work, run, body_rows.p_force_last, loads, step)
        if spheres is not None:
            load_power = _load_power(loads, step, spheres.vel)
            # the sphere pass as sphere_phases.sphere_pass runs it, its branches pruned here on `parallel`
            if parallel is None:
                for b in range(blocks.shape[0] - 1):
                    sphere_phases.sphere_steps(b, blocks, spheres, run, planes, surface, lists, s_rows, contacts,
                                               totals)
            else:
                sphere_phases.sphere_pass_parallel(blocks, spheres, run, planes, surface, lists, s_rows, contacts,
                                                   totals)
            load_power = 0.5 * (load_power + _load_power(loads, step, spheres.vel))
            wear.sphere_rows(spheres, run, surface, lists, contacts, effects.wear)
            if balance[energy.STARTED] == 0.0:
                sphere_elastic = (sphere_energy.elastic(spheres, run, lists, contacts, walls, surface, -1)
                                  + sphere_energy.bond_energy(bonds))
        # 6. the walls moved, the reactions, the energy
        for w in range(nw):
            for k in range(3):
                wall_point[w, k] += wall_step_now[w, k]
        vertex_force_last[:] = 0.0
        if nv:
            if polyhedra is not None:
                sphere_facet.reduce_to_vertices(poly_lists.pf_facet, surface.tri, poly_lists.pf_force,
                                                poly_lists.pf_weight, vertex_force_last)
            if spheres is not None:
                sphere_facet.reduce_to_vertices(lists.cand_facet, surface.tri, contacts.c_force, contacts.c_weight,
                                                vertex_force_last)
                if nb:
                    sphere_bond.gather_facets(bonds, bond_rows, surface.tri, nw, vertex_force_last)
            integrator.add_in_body_frame(vertex_force_sum, vertex_force_last, vert_body, rot_now)
        wall_force_last[:] = 0.0
        if polyhedra is not None:
            for b in range(n_bodies):
                for w in range(nw):
                    for k in range(3):
                        wall_force_last[w, k] -= work.w_force[b * nw + w, k]
        if spheres is not None:
            for c in range(lists.wcand_wall.shape[0]):
                for k in range(3):
                    wall_force_last[lists.wcand_wall[c], k] += s_rows.wall_force[c, k]
            if nw:
                sphere_bond.gather_walls(bonds, bond_rows, wall_force_last)
        drives.hold(effects.drives, vertex_force_last, wall_force_last, verts, vert_body, centre_now)
        wall_power = energy.wall_power(vertex_force_last, surface.vert_vel, wall_force_last, wall_vel_now)
        if polyhedra is None:
            kinetic, potential, elastic, contact_power, damping_power, body_load_power = 0.0, 0.0, 0.0, 0.0, 0.0, \
                0.0
        if spheres is not None:
            s_kinetic, s_potential, s_contact, s_damping, s_driven = sphere_energy.step_sums(totals)
            kinetic += s_kinetic
            potential += s_potential
            elastic += sphere_elastic
            contact_power += s_contact
            damping_power += s_damping
            wall_power += s_driven + load_power
        energy.add_power(balance, energy.WALL_WORK, wall_power + body_load_power, dt)
        energy.add_power(balance, energy.CONTACT_WORK, contact_power, dt)
        energy.add_power(balance, energy.LOCAL_DAMPING, damping_power, dt)
        energy.sample(balance, kinetic, potential, elastic)
        done = step + 1
        global_step = first_step + step + 1
        # 7. the stops
        if nf and (polyhedra is not None or stop.peak_stop):
            deepest = 0.0
            if polyhedra is not None:
                deepest = poly_phases.penetration(bodies, poly_lists, work)
            if spheres is not None:
                if stop.peak_stop:
                    deepest = max(deepest, stops.deepest_overlap(contacts.c_overlap))
            pen[stops.PEN_NOW] = deepest
            if deepest > pen[stops.PEN_MAX]:
                pen[stops.PEN_MAX] = deepest
                pen[stops.PEN_STEP] = global_step
                if stop.peak_stop:
                    if polyhedra is None:
                        peak = _sphere_peak(lists, contacts, vertex_force_last, peak)
                    else:
                        peak = _peak(poly_lists, lists, contacts, vertex_force_last)
            if stop.peak_stop and pen[stops.PEN_MAX] > 0.0 and pen[stops.PEN_NOW] < 0.5 * pen[stops.PEN_MAX]:
                reason = stops.STOP_PEAK
        if stop.force_limit > 0.0:
            # in scalars: array temporaries here cost a microsecond a step
            gx, gy, gz = stops.group_sum(stop.wall_in_group, wall_force_last)
            # (each sum in the order the force limit has always taken it: its rounding decides the stop's step)
            if polyhedra is not None:
                bx, by, bz, px, py, pz = stops.body_group_force(stop, body_rows, poly_lists)
                gx, gy, gz = gx + bx - px, gy + by - py, gz + bz - pz
            if spheres is not None:
                sx, sy, sz, cx, cy, cz = stops.sphere_group_force(stop, totals, lists, contacts)
                gx, gy, gz = gx + sx - cx, gy + sy - cy, gz + sz - cz
            if np.sqrt(gx ** 2 + gy ** 2 + gz ** 2) >= stop.force_limit:
                reason = stops.STOP_FORCE
        if (stop.kinetic_limit > 0.0 or stop.unbalanced_limit > 0.0) and global_step >= stop.check_from_step \
                and global_step % stops.EQUILIBRIUM_CHECK_EVERY == 0:
            kinetic_now, net, contact = 0.0, 0.0, 0.0
            if spheres is not None:
                s_kinetic, s_net, s_contact = stops.sphere_settling(spheres, totals, gravity)
                kinetic_now += s_kinetic
                net += s_net
                contact += s_contact
            if polyhedra is not None:
                b_kinetic, b_net, b_contact = stops.body_settling(bodies, body_rows, gravity)
                kinetic_now += b_kinetic
                net += b_net
                contact += b_contact
            if stop.kinetic_limit > 0.0 and kinetic_now < stop.kinetic_limit:
                reason = stops.STOP_KINETIC
            if stop.unbalanced_limit > 0.0 and (net / contact if contact > 0.0 else np.inf) < stop.unbalanced_limit:
                reason = stops.STOP_UNBALANCED
        waiting = stops.walls_waiting(walls)
        if (stop.rest_stop or waiting) and global_step >= stop.check_from_step:
            resting = True
            if polyhedra is not None:
                world_omega(bodies.p_quat, bodies.p_angmom, bodies.p_inv_inertia, bodies.p_omega)
                resting = stops.at_rest(bodies.p_vel, bodies.p_omega, bodies.bound_radius, stop.rest_speed)
            if spheres is not None:
                resting = resting and stops.at_rest(spheres.vel, spheres.omega, spheres.radius, stop.rest_speed)
            pen[stops.REST_STEPS] = pen[stops.REST_STEPS] + 1.0 if resting else 0.0
            if pen[stops.REST_STEPS] >= stop.rest_steps:
                pen[stops.REST_STEPS] = 0.0
                if waiting:
                    started = True
                    _start_walls(polyhedra, spheres, walls)
                elif stop.rest_stop:
                    reason = stops.STOP_REST
        if reason != stops.NO_STOP:
            break
    if spheres is not None:
        rows.copy_into(forces.sphere_force_last, totals.force)
        if done:
            # what the springs hold at the last step (the walls one step back)
            poly_elastic = elastic - sphere_elastic
            sphere_elastic = (sphere_energy.elastic(spheres, run, lists, contacts, walls, surface, done - 1)
                              + sphere_energy.bond_energy(bonds))
            energy.sample(balance, kinetic, potential, poly_elastic + sphere_elastic)
    # (a branch on a shape that is not None is typed and compiled both ways: the two returns are of one type)
    if polyhedra is None:
        return done, reason, built, rebuilds, started, vertex_force_sum, polyhedra, lists, contacts, peak
    update_world(bodies.p_pos, bodies.p_quat, bodies.body_vertices, bodies.body_normals, bodies.body_offsets,
                 bodies.vbeg, bodies.fbeg, bodies.world_vertices, bodies.world_normals, bodies.world_offsets)
    world_omega(bodies.p_quat, bodies.p_angmom, bodies.p_inv_inertia, bodies.p_omega)
    rows_now = poly_phases.rows_of(poly_lists, body_rows.hist_pw, body_rows.p_ref_pos, body_rows.p_force_last)
    return (done, reason, built, rebuilds, started, vertex_force_sum,
            records.Polyhedra(bodies=bodies, rows=rows_now), lists, contacts, peak)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _sphere_peak(lists, contacts, vertex_force_last, peak):
    """records.Peak of this step in a scene of spheres: copies of their facet contacts."""
    return records.Peak(vertex_force_peak=vertex_force_last.copy(), pk_facet=peak.pk_facet,
                            pk_contact=peak.pk_contact, pk_force=peak.pk_force, pk_footprint=peak.pk_footprint,
                            pk_count=peak.pk_count, pk_cand_start=lists.cand_start.copy(),
                            pk_cand_facet=lists.cand_facet.copy(), pk_c_force=contacts.c_force.copy(),
                            pk_c_point=contacts.c_point.copy(), pk_c_normal=contacts.c_normal.copy(),
                            pk_c_weight=contacts.c_weight.copy(), pk_c_overlap=contacts.c_overlap.copy())


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _peak(poly_lists, lists, contacts, vertex_force_last):
    """records.Peak of this step: copies of the polyhedra's and the spheres' facet contacts."""
    return records.Peak(vertex_force_peak=vertex_force_last.copy(), pk_facet=poly_lists.pf_facet.copy(),
                        pk_contact=poly_lists.pf_contact.copy(), pk_force=poly_lists.pf_force.copy(),
                        pk_footprint=poly_lists.footprints.copy(), pk_count=poly_lists.fp_count.copy(),
                        pk_cand_start=lists.cand_start.copy(), pk_cand_facet=lists.cand_facet.copy(),
                        pk_c_force=contacts.c_force.copy(), pk_c_point=contacts.c_point.copy(),
                        pk_c_normal=contacts.c_normal.copy(), pk_c_weight=contacts.c_weight.copy(),
                        pk_c_overlap=contacts.c_overlap.copy())


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _start_walls(polyhedra, spheres, walls):
    """Every waiting wall started, each placed its start gap (wall_gap; negative: none) from the particles."""
    world_verts = np.zeros((0, 3))
    if polyhedra is not None:
        b = polyhedra.bodies
        update_world(b.p_pos, b.p_quat, b.body_vertices, b.body_normals, b.body_offsets, b.vbeg, b.fbeg,
                     b.world_vertices, b.world_normals, b.world_offsets)
        world_verts = b.world_vertices
    s_pos, s_radius = np.zeros((0, 3)), np.zeros(0)
    if spheres is not None:
        s_pos, s_radius = spheres.pos, spheres.radius
    for w in range(walls.wall_point.shape[0]):
        if walls.wall_waits[w] and walls.wall_active[w] == 0.0:
            walls.wall_active[w] = 1.0
            if walls.wall_gap[w] >= 0.0:
                stops.place_wall(w, walls.wall_point, walls.wall_normal, world_verts, s_pos, s_radius,
                                 walls.wall_gap[w])
