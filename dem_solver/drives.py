"""Drives with a limit (`motion.force_limit`, `motion.torque_limit`): a kinematic body that cannot push harder.

A moving body (the FE body, a rigid mesh) or wall follows its prescribed motion only while the particles' force
on it (and, for a body, their torque about its centre) stays below its drive's limit; at or above it, the body
holds where it is, at rest, for the next step, and goes on along its motion where it stopped once the force
falls. So it is a press on a load cell or a roller on springs rather than a motion that does any work it is
asked to. A held body's motion runs late: each body keeps the time it has spent held (the solver's
`motion_lag`), and its motion is evaluated at the run's time less that lag. The window's kinematics are tabled
at the motion's own steps (solver._kinematics), and a body held for h steps of a window is at row step - h.
A held body does no work (its surface at rest), so the energy balance needs nothing more.

Rows: the moving bodies first (solver.motions' order), then the walls.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def row_and_speed(drives, j, step):
    """The kinematics' row of drive j at this step and its speed factor (0: held this step, 1: moving); counts a
    held step. drives None (no limits in the scene): every drive at the step's own row, moving."""
    if drives is None:
        return step, 1.0
    row = step - drives.drive_held_steps[j]
    if drives.drive_held[j]:
        drives.drive_held_steps[j] += 1
        return row, 0.0
    return row, 1.0


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def hold(drives, vertex_force, wall_force, verts, vert_body, centre):
    """After a step's forces: which drives hold in the next step (the force on the body, or its torque about
    its centre, at or above the limit)."""
    if drives is None:
        return
    n_bodies = centre.shape[0]
    force = np.zeros((n_bodies, 3))
    torque = np.zeros((n_bodies, 3))
    for v in range(vert_body.shape[0]):
        b = vert_body[v]
        if b < 0:
            continue
        fx, fy, fz = vertex_force[v, 0], vertex_force[v, 1], vertex_force[v, 2]
        rx, ry, rz = verts[v, 0] - centre[b, 0], verts[v, 1] - centre[b, 1], verts[v, 2] - centre[b, 2]
        force[b, 0] += fx
        force[b, 1] += fy
        force[b, 2] += fz
        torque[b, 0] += ry * fz - rz * fy
        torque[b, 1] += rz * fx - rx * fz
        torque[b, 2] += rx * fy - ry * fx
    for b in range(n_bodies):
        drives.drive_force[b] = np.sqrt(force[b, 0] ** 2 + force[b, 1] ** 2 + force[b, 2] ** 2)
        drives.drive_torque[b] = np.sqrt(torque[b, 0] ** 2 + torque[b, 1] ** 2 + torque[b, 2] ** 2)
    for w in range(wall_force.shape[0]):
        drives.drive_force[n_bodies + w] = np.sqrt(wall_force[w, 0] ** 2 + wall_force[w, 1] ** 2
                                                   + wall_force[w, 2] ** 2)
    for j in range(drives.drive_held.shape[0]):
        drives.drive_held[j] = drives.drive_force[j] >= drives.drive_force_limit[j] \
            or drives.drive_torque[j] >= drives.drive_torque_limit[j]


def limits(motions, wall_motions) -> tuple[np.ndarray, np.ndarray] | None:
    """Each drive's force and torque limits (inf: none; the walls' torque none), None where no drive of the
    scene has a limit. `motions`: the moving bodies' RigidMotion, `wall_motions` the walls' (None: at rest)."""
    specs = [m.spec for m in motions] + [m.spec if m is not None else None for m in wall_motions]
    if not any(s is not None and s.limited for s in specs):
        return None

    def limit(value):
        return np.inf if value is None else float(value)
    force = np.array([limit(s.force_limit if s is not None else None) for s in specs])
    torque = np.array([limit(s.torque_limit if s is not None else None) for s in specs])
    return force, torque
