"""One coupling window of DEM steps, entirely in compiled code."""
import numpy as np
from numba import njit

from . import collider, integrator
from .contacts import sphere_facet, sphere_sphere, sphere_wall


@njit(cache=True, nogil=True)
def advance_window(pos, vel, radius, mass, inv_mass, gravity, stiffness, damping_ratio,
                   wall_point, wall_normal, vert_ref, tri, vf_start, vf_list, depth,
                   u_start, u_end, dt, n_steps,
                   vertex_force_sum, vertex_force_last, wall_force_last):
    """Advances `n_steps` steps; the facets move linearly from u_start to u_end across the window.

    Returns nothing: the particle state is updated in place, the facet vertex forces are summed over the
    steps into `vertex_force_sum`, and the last step's forces are left in the `*_last` arrays.
    """
    n = pos.shape[0]
    force = np.empty((n, 3))
    verts = np.empty_like(vert_ref)
    vert_vel = (u_end - u_start) / (n_steps * dt)
    cell_size = 2.0 * radius.max()
    for step in range(n_steps):
        frac = step / n_steps
        for v in range(vert_ref.shape[0]):
            for k in range(3):
                verts[v, k] = vert_ref[v, k] + u_start[v, k] + frac * (u_end[v, k] - u_start[v, k])
        force[:] = 0.0
        vertex_force_last[:] = 0.0
        wall_force_last[:] = 0.0
        cell_start, cell_particles, particle_cell, dims = collider.build_cells(pos, cell_size)
        sphere_sphere.add_forces(pos, vel, radius, mass, cell_start, cell_particles, particle_cell, dims,
                                 stiffness, damping_ratio, force)
        sphere_wall.add_forces(pos, vel, radius, mass, wall_point, wall_normal, stiffness, damping_ratio,
                               force, wall_force_last)
        sphere_facet.add_forces(pos, vel, radius, mass, verts, vert_vel, tri, vf_start, vf_list, depth,
                                stiffness, damping_ratio, force, vertex_force_last)
        integrator.step_translation(pos, vel, force, inv_mass, gravity, dt)
        vertex_force_sum += vertex_force_last
