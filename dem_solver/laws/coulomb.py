"""Coulomb friction with a tangential spring whose elongation is kept per contact.

The elongation `xi` lives in the contact's history row. Each step it is first turned into the current tangent
plane (keeping its length: the contact frame rotated), then grows by the tangential slip; the spring force is
capped at mu*F_n, and on sliding the elongation is shortened to match the cap.
"""
import math

from numba import njit


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def tangential_force(hist, row, nx, ny, nz, vtx, vty, vtz, kt, mu, fn, dt):
    """Tangential force on the first body (opposing its slip velocity vt relative to the second)."""
    hx, hy, hz = hist[row, 0], hist[row, 1], hist[row, 2]
    old = math.sqrt(hx * hx + hy * hy + hz * hz)
    hn = hx * nx + hy * ny + hz * nz
    hx, hy, hz = hx - hn * nx, hy - hn * ny, hz - hn * nz
    new = math.sqrt(hx * hx + hy * hy + hz * hz)
    if new > 0.0:
        scale = old / new
        hx, hy, hz = hx * scale, hy * scale, hz * scale
    hx += vtx * dt
    hy += vty * dt
    hz += vtz * dt
    fx, fy, fz = -kt * hx, -kt * hy, -kt * hz
    f = math.sqrt(fx * fx + fy * fy + fz * fz)
    cap = mu * fn
    if f > cap:
        scale = cap / f
        fx, fy, fz = fx * scale, fy * scale, fz * scale
        hx, hy, hz = hx * scale, hy * scale, hz * scale
    hist[row, 0], hist[row, 1], hist[row, 2] = hx, hy, hz
    return fx, fy, fz


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def rolling_torque(wx, wy, wz, mu_r, r_star, fn):
    """Constant rolling-resistance torque on the first body against the relative angular velocity w."""
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w == 0.0 or mu_r == 0.0:
        return 0.0, 0.0, 0.0
    m = mu_r * r_star * fn / w
    return -m * wx, -m * wy, -m * wz
