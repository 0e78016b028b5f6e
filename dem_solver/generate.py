"""Particle generation: spheres of a size distribution placed without overlaps, reproducibly from a seed.

Random sequential addition, largest first, into a box or the inside of a closed surface mesh (inside by the
winding number, at least a radius from the surface), avoiding any spheres already present (for inflow).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .contacts.sphere_facet import closest_point

ATTEMPTS_PER_SPHERE = 2000


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _winding_and_clearance(p, verts, tri):
    """Generalised winding number of the closed surface about p, and p's distance to it."""
    total = 0.0
    best = np.inf
    for f in range(tri.shape[0]):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        ax, ay, az = verts[a, 0] - p[0], verts[a, 1] - p[1], verts[a, 2] - p[2]
        bx, by, bz = verts[b, 0] - p[0], verts[b, 1] - p[1], verts[b, 2] - p[2]
        cx, cy, cz = verts[c, 0] - p[0], verts[c, 1] - p[1], verts[c, 2] - p[2]
        la = math.sqrt(ax * ax + ay * ay + az * az)
        lb = math.sqrt(bx * bx + by * by + bz * bz)
        lc = math.sqrt(cx * cx + cy * cy + cz * cz)
        det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
        den = la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la \
            + (cx * ax + cy * ay + cz * az) * lb
        total += 2.0 * math.atan2(det, den)
        wa, wb, wc, _ = closest_point(p[0], p[1], p[2], verts[a, 0], verts[a, 1], verts[a, 2],
                                      verts[b, 0], verts[b, 1], verts[b, 2], verts[c, 0], verts[c, 1], verts[c, 2])
        d2 = 0.0
        for k in range(3):
            d = p[k] - (wa * verts[a, k] + wb * verts[b, k] + wc * verts[c, k])
            d2 += d * d
        best = min(best, math.sqrt(d2))
    return total / (4.0 * math.pi), best


@njit(cache=True, nogil=True)
def _place(lo, hi, radii, old_pos, old_radius, verts, tri, seed, attempts):
    np.random.seed(seed)
    r_max = max(radii.max(), old_radius.max() if old_radius.shape[0] else 0.0)
    cell = 2.0 * r_max
    dims = np.empty(3, np.int64)
    for k in range(3):
        dims[k] = max(1, int((hi[k] - lo[k]) / cell) + 1)
    head = -np.ones(dims[0] * dims[1] * dims[2], np.int64)
    total = old_pos.shape[0] + radii.shape[0]
    nxt = -np.ones(total, np.int64)
    pos = np.empty((total, 3))
    rad = np.empty(total)
    count = 0
    for i in range(old_pos.shape[0]):
        inside = True
        c = 0
        stride = 1
        for k in range(3):
            ck = int((old_pos[i, k] - lo[k]) // cell)
            if ck < -1 or ck > dims[k]:
                inside = False
            ck = min(max(ck, 0), dims[k] - 1)
            c += ck * stride
            stride *= dims[k]
        if inside:
            for k in range(3):  # not `pos[count] = old_pos[i]`: a row copy is seconds of compile (rows.py)
                pos[count, k] = old_pos[i, k]
            rad[count] = old_radius[i]
            nxt[count] = head[c]
            head[c] = count
            count += 1
    placed = np.empty((radii.shape[0], 3))
    placed_r = np.empty(radii.shape[0])
    n_placed = 0
    p = np.empty(3)
    for s in range(radii.shape[0]):
        r = radii[s]
        for _ in range(attempts):
            for k in range(3):
                p[k] = lo[k] + r + np.random.random() * (hi[k] - lo[k] - 2.0 * r)
            ok = True
            cc = np.empty(3, np.int64)
            for k in range(3):
                cc[k] = min(max(int((p[k] - lo[k]) // cell), 0), dims[k] - 1)
            for z in range(max(cc[2] - 1, 0), min(cc[2] + 2, dims[2])):
                for y in range(max(cc[1] - 1, 0), min(cc[1] + 2, dims[1])):
                    for x in range(max(cc[0] - 1, 0), min(cc[0] + 2, dims[0])):
                        j = head[x + dims[0] * (y + dims[1] * z)]
                        while j >= 0 and ok:
                            d2 = (p[0] - pos[j, 0]) ** 2 + (p[1] - pos[j, 1]) ** 2 + (p[2] - pos[j, 2]) ** 2
                            if d2 < (r + rad[j]) ** 2:
                                ok = False
                            j = nxt[j]
            if ok and tri.shape[0]:
                winding, clearance = _winding_and_clearance(p, verts, tri)
                ok = winding > 0.5 and clearance >= r
            if ok:
                c = cc[0] + dims[0] * (cc[1] + dims[1] * cc[2])
                pos[count] = p
                rad[count] = r
                nxt[count] = head[c]
                head[c] = count
                count += 1
                placed[n_placed] = p
                placed_r[n_placed] = r
                n_placed += 1
                break
    return placed[:n_placed], placed_r[:n_placed]


def radii(count: int, r_min: float, r_max: float, seed: int) -> np.ndarray:
    """Uniformly distributed radii, largest first (they are the hardest to place)."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.uniform(r_min, r_max, count))[::-1].copy()


def fill(lo, hi, sphere_radii, seed, old_pos=None, old_radius=None, verts=None, tri=None):
    """Centres for as many of `sphere_radii` (in order) as fit, skipping the ones that find no place in
    ATTEMPTS_PER_SPHERE tries; returns (centres, their radii)."""
    old_pos = np.zeros((0, 3)) if old_pos is None else np.ascontiguousarray(old_pos, dtype=float)
    old_radius = np.zeros(0) if old_radius is None else np.ascontiguousarray(old_radius, dtype=float)
    verts = np.zeros((0, 3)) if verts is None else np.ascontiguousarray(verts, dtype=float)
    tri = np.zeros((0, 3), np.int64) if tri is None else np.ascontiguousarray(tri, dtype=np.int64)
    sphere_radii = np.ascontiguousarray(sphere_radii, dtype=float)
    return _place(np.asarray(lo, float), np.asarray(hi, float), sphere_radii, old_pos, old_radius,
                  verts, tri, seed, ATTEMPTS_PER_SPHERE)
