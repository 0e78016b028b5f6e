"""Quaternion orientation and rigid-body rotation with the full inertia tensor.

Quaternions are (w, x, y, z) and map the body frame to the world frame. The rotation state of a body is its
orientation q and its angular momentum L in the world frame, kept half a step behind (leapfrog, like the
velocities of the translational integrator), so a free body keeps L exactly and its energy to O(dt^2) with no
drift. The update is the second-order scheme of Johnson, Williams & Cleary (2008): predict the orientation at
the half step, then rotate by the body-frame angular velocity evaluated there (Euler's equations are implicit
in omega_b = I_b^-1 R^T L).
"""
import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def rotation_matrix(q, out):
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _times_exp(q, ox, oy, oz, h, out):
    """out = q * exp(omega_body h / 2): q advanced by the body-frame rotation vector omega h, normalised."""
    ax, ay, az = ox * h, oy * h, oz * h
    angle = math.sqrt(ax * ax + ay * ay + az * az)
    c = math.cos(0.5 * angle)
    s = 0.5 if angle == 0.0 else math.sin(0.5 * angle) / angle
    pw, px, py, pz = c, s * ax, s * ay, s * az
    w, x, y, z = q[0], q[1], q[2], q[3]
    rw = w * pw - x * px - y * py - z * pz
    rx = w * px + x * pw + y * pz - z * py
    ry = w * py - x * pz + y * pw + z * px
    rz = w * pz + x * py - y * px + z * pw
    norm = math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    out[0] = rw / norm
    out[1] = rx / norm
    out[2] = ry / norm
    out[3] = rz / norm


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _body_omega(q, lx, ly, lz, inv_inertia, rot):
    """Body-frame angular velocity I_b^-1 R^T L."""
    rotation_matrix(q, rot)
    bx = rot[0, 0] * lx + rot[1, 0] * ly + rot[2, 0] * lz
    by = rot[0, 1] * lx + rot[1, 1] * ly + rot[2, 1] * lz
    bz = rot[0, 2] * lx + rot[1, 2] * ly + rot[2, 2] * lz
    return (inv_inertia[0, 0] * bx + inv_inertia[0, 1] * by + inv_inertia[0, 2] * bz,
            inv_inertia[1, 0] * bx + inv_inertia[1, 1] * by + inv_inertia[1, 2] * bz,
            inv_inertia[2, 0] * bx + inv_inertia[2, 1] * by + inv_inertia[2, 2] * bz)


@njit(cache=True, nogil=True)
def step_rotation(quat, ang_mom, torque, inv_inertia_body, dt):
    """Advances every body's orientation by dt under its world-frame torque.

    quat (n, 4), ang_mom (n, 3) world frame at t - dt/2 (updated to t + dt/2), torque (n, 3) world frame at t,
    inv_inertia_body (n, 3, 3) inverse of the full body-frame inertia tensor.
    """
    rot = np.empty((3, 3))
    half = np.empty(4)
    for i in range(quat.shape[0]):
        lx = ang_mom[i, 0] + 0.5 * dt * torque[i, 0]
        ly = ang_mom[i, 1] + 0.5 * dt * torque[i, 1]
        lz = ang_mom[i, 2] + 0.5 * dt * torque[i, 2]
        ox, oy, oz = _body_omega(quat[i], lx, ly, lz, inv_inertia_body[i], rot)
        _times_exp(quat[i], ox, oy, oz, 0.5 * dt, half)
        for k in range(3):
            ang_mom[i, k] += dt * torque[i, k]
        ox, oy, oz = _body_omega(half, ang_mom[i, 0], ang_mom[i, 1], ang_mom[i, 2], inv_inertia_body[i], rot)
        _times_exp(quat[i], ox, oy, oz, dt, quat[i])


@njit(cache=True, nogil=True)
def world_omega(quat, ang_mom, inv_inertia_body, out):
    """World-frame angular velocity R I_b^-1 R^T L of every body."""
    rot = np.empty((3, 3))
    for i in range(quat.shape[0]):
        ox, oy, oz = _body_omega(quat[i], ang_mom[i, 0], ang_mom[i, 1], ang_mom[i, 2], inv_inertia_body[i], rot)
        for k in range(3):
            out[i, k] = rot[k, 0] * ox + rot[k, 1] * oy + rot[k, 2] * oz


def quaternion_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a proper rotation matrix (Shepperd's method, stable for any angle)."""
    m = np.asarray(rot, dtype=float)
    trace = np.trace(m)
    candidates = [trace, m[0, 0], m[1, 1], m[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def matrix_from_quaternion(q) -> np.ndarray:
    out = np.empty((3, 3))
    rotation_matrix(np.asarray(q, dtype=float), out)
    return out


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    """Uniformly distributed orientation (Shoemake's method)."""
    u1, u2, u3 = rng.random(3)
    a, b = math.sqrt(1.0 - u1), math.sqrt(u1)
    return np.array([b * math.cos(2 * math.pi * u3), a * math.sin(2 * math.pi * u2),
                     a * math.cos(2 * math.pi * u2), b * math.sin(2 * math.pi * u3)])
