"""Vectorised point-to-triangle projection for building mappings (not on any hot path)."""
from __future__ import annotations

import numpy as np


def closest_on_triangles(points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """For each row: barycentric weights (k, 3) of the nearest point of triangle (a, b, c), and the distance."""
    e1, e2 = b - a, c - a
    normal = np.cross(e1, e2)
    nn = np.einsum("ij,ij->i", normal, normal)
    rel = points - a
    # Barycentrics of the projection onto the triangle's plane (Cramer's rule with the normal).
    wb = np.einsum("ij,ij->i", np.cross(rel, e2), normal) / nn
    wc = np.einsum("ij,ij->i", np.cross(e1, rel), normal) / nn
    bary = np.column_stack([1.0 - wb - wc, wb, wc])
    outside = np.any(bary < 0.0, axis=1)
    if np.any(outside):
        best = np.full(outside.sum(), np.inf)
        best_bary = np.zeros((outside.sum(), 3))
        p = points[outside]
        corners = (a[outside], b[outside], c[outside])
        for i, j in ((0, 1), (1, 2), (2, 0)):
            s, e = corners[i], corners[j]
            d = e - s
            t = np.clip(np.einsum("ij,ij->i", p - s, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
            dist = np.linalg.norm(p - (s + t[:, None] * d), axis=1)
            better = dist < best
            best[better] = dist[better]
            w = np.zeros((better.sum(), 3))
            w[:, i] = 1.0 - t[better]
            w[:, j] = t[better]
            best_bary[better] = w
        bary[outside] = best_bary
    nearest = bary[:, :1] * a + bary[:, 1:2] * b + bary[:, 2:] * c
    return bary, np.linalg.norm(points - nearest, axis=1)
