"""Linked cells: a uniform grid of cells at least one particle diameter wide, rebuilt by counting sort.

Only particles in neighbouring cells can touch, so the pair search costs O(N). The grid spans the
particles' bounding box; where that box is large and sparse the cells are widened instead of allocating
more than a few cells per particle.
"""

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def build_cells(pos, min_cell_size):
    n = pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = pos[0, k]
        hi[k] = pos[0, k]
    for i in range(1, n):
        for k in range(3):
            lo[k] = min(lo[k], pos[i, k])
            hi[k] = max(hi[k], pos[i, k])
    cell = min_cell_size
    max_cells = max(64, 8 * n)
    while True:
        cells = 1
        for k in range(3):
            cells *= int((hi[k] - lo[k]) / cell) + 1
        if cells <= max_cells:
            break
        cell *= 1.5
    dims = np.empty(3, np.int64)
    for k in range(3):
        dims[k] = int((hi[k] - lo[k]) / cell) + 1
    n_cells = dims[0] * dims[1] * dims[2]
    particle_cell = np.empty(n, np.int64)
    counts = np.zeros(n_cells + 1, np.int64)
    for i in range(n):
        cx = min(int((pos[i, 0] - lo[0]) / cell), dims[0] - 1)
        cy = min(int((pos[i, 1] - lo[1]) / cell), dims[1] - 1)
        cz = min(int((pos[i, 2] - lo[2]) / cell), dims[2] - 1)
        c = cx + dims[0] * (cy + dims[1] * cz)
        particle_cell[i] = c
        counts[c + 1] += 1
    for c in range(n_cells):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    fill = counts[:-1].copy()
    cell_particles = np.empty(n, np.int64)
    for i in range(n):
        c = particle_cell[i]
        cell_particles[fill[c]] = i
        fill[c] += 1
    return cell_start, cell_particles, particle_cell, dims
