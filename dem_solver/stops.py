"""The stops of a run, each for every shape, evaluated in one place after each step (engine.py).

- force_limit: the force on a group (walls, facets, spheres and polyhedra of `stop.force_group`) reaches it;
- kinetic_energy_below / unbalanced_force_below: the particles have settled (every EQUILIBRIUM_CHECK_EVERY
  steps: a sum over every particle);
- penetration_peak: the deepest penetration into a facet has passed its peak (fallen below half of it); the
  contacts of the deepest step are kept (records.Peak);
- at_rest: every particle slower than rest_speed for rest_steps steps, so that a bounce's apex (momentarily
  slow, in the air) is no rest; the same rule starts the walls that wait for it (and then the run goes on).
All of them from stop.min_time on (check_from_step) but the force limit and the peak.
"""
import numpy as np
from numba import njit

NO_STOP, STOP_FORCE, STOP_KINETIC, STOP_UNBALANCED, STOP_REST, STOP_PEAK = 0, 1, 2, 3, 4, 5
# pen[]: deepest penetration so far, this step's, the step it happened at; steps every particle has been at rest
PEN_MAX, PEN_NOW, PEN_STEP, REST_STEPS = 0, 1, 2, 3
EQUILIBRIUM_CHECK_EVERY = 10


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def group_sum(in_group, force):
    """Sum of the rows of `force` whose own index is in the group (walls, bodies, spheres)."""
    x, y, z = 0.0, 0.0, 0.0
    for r in range(force.shape[0]):
        if in_group[r]:
            x += force[r, 0]
            y += force[r, 1]
            z += force[r, 2]
    return x, y, z


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def group_rows_sum(facet, in_group, force):
    """Sum of the contact rows whose facet is in the group."""
    x, y, z = 0.0, 0.0, 0.0
    for r in range(force.shape[0]):
        if in_group[facet[r]]:
            x += force[r, 0]
            y += force[r, 1]
            z += force[r, 2]
    return x, y, z


# The stops' sums, each a call of the engine's rather than inlined into it: numba's compile of one function grows
# faster than its length (the engine with them inlined compiled 8 s longer in a scene of spheres).
@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def sphere_group_force(stop, totals, lists, contacts):
    """The force limit's sums of the spheres: the group's spheres' contact forces and the group's facets' forces
    from the spheres (to be taken off)."""
    sx, sy, sz = group_sum(stop.sphere_in_group, totals.force)
    cx, cy, cz = group_rows_sum(lists.cand_facet, stop.facet_in_group, contacts.c_force)
    return sx, sy, sz, cx, cy, cz


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def body_group_force(stop, body_rows, poly_lists):
    """The force limit's sums of the polyhedra, as sphere_group_force's."""
    bx, by, bz = group_sum(stop.body_in_group, body_rows.p_force_last)
    px, py, pz = group_rows_sum(poly_lists.pf_facet, stop.facet_in_group, poly_lists.pf_force)
    return bx, by, bz, px, py, pz


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def sphere_settling(spheres, totals, gravity):
    """The spheres' kinetic energy, and their sums of |net force| and |contact force| (the free ones)."""
    net, contact = unbalanced_sums(totals.force, spheres.mass, gravity, spheres.kinematic, True)
    return kinetic(spheres.vel, spheres.omega, spheres.mass, spheres.inv_inertia), net, contact


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def body_settling(bodies, body_rows, gravity):
    """The polyhedra's, as sphere_settling's."""
    net, contact = unbalanced_sums(body_rows.p_force_last, bodies.p_mass, gravity, bodies.p_mass, False)
    return body_kinetic(bodies.p_vel, bodies.p_omega, bodies.p_angmom, bodies.p_mass), net, contact


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def walls_waiting(walls):
    """Whether a wall waits for the particles to rest."""
    for w in range(walls.wall_point.shape[0]):
        if walls.wall_waits[w] and walls.wall_active[w] == 0.0:
            return True
    return False


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def kinetic(vel, omega, mass, inv_inertia):
    """Kinetic energy of spheres (inv_inertia (n,): zero where rotation is off)."""
    e = 0.0
    for i in range(vel.shape[0]):
        e += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        if inv_inertia[i] > 0.0:
            e += 0.5 / inv_inertia[i] * (omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
    return e


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def body_kinetic(vel, omega, ang_mom, mass):
    """Kinetic energy of polyhedra: translation and (omega . L) / 2."""
    e = 0.0
    for b in range(vel.shape[0]):
        e += 0.5 * mass[b] * (vel[b, 0] ** 2 + vel[b, 1] ** 2 + vel[b, 2] ** 2)
        e += 0.5 * (omega[b, 0] * ang_mom[b, 0] + omega[b, 1] * ang_mom[b, 1] + omega[b, 2] * ang_mom[b, 2])
    return e


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def unbalanced_sums(force, mass, gravity, kinematic, some_held):
    """(sum of |net force|, sum of |contact force|) over the particles (contact force in `force`) but those held
    (kinematic[i], read where some_held)."""
    net = 0.0
    contact = 0.0
    for i in range(force.shape[0]):
        if some_held and kinematic[i]:
            continue
        fx = force[i, 0] + mass[i] * gravity[0]
        fy = force[i, 1] + mass[i] * gravity[1]
        fz = force[i, 2] + mass[i] * gravity[2]
        net += np.sqrt(fx * fx + fy * fy + fz * fz)
        contact += np.sqrt(force[i, 0] ** 2 + force[i, 1] ** 2 + force[i, 2] ** 2)
    return net, contact


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def at_rest(vel, omega, radius, rest_speed):
    """Whether every particle's centre and every point of it move slower than rest_speed."""
    for b in range(vel.shape[0]):
        v = np.sqrt(vel[b, 0] ** 2 + vel[b, 1] ** 2 + vel[b, 2] ** 2)
        w = np.sqrt(omega[b, 0] ** 2 + omega[b, 1] ** 2 + omega[b, 2] ** 2) * radius[b]
        if v >= rest_speed or w >= rest_speed:
            return False
    return True


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def place_wall(w, wall_point, wall_normal, world_verts, s_pos, s_radius, gap):
    """Moves wall w along its normal so the nearest polyhedron vertex or sphere surface in front of it is `gap`
    away."""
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def deepest_overlap(overlap):
    deepest = 0.0
    for c in range(overlap.shape[0]):
        deepest = max(deepest, overlap[c])
    return deepest
