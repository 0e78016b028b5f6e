"""Neighbour lists with a Verlet skin: linked cells for sphere pairs, a uniform grid for facets.

The lists hold every pair closer than contact plus `skin`, so they stay valid until something has moved
more than skin/2; only then are they rebuilt (cost O(N) by counting sort into cells). Lists are sorted by
(first index, second index), which makes the force accumulation order, and so the results, independent of how
the list was built, and lets the tangential history of the old list be carried to the new one by a merge.
"""

import math

import numpy as np
from numba import njit

from .contacts.sphere_facet import closest_point


@njit(cache=True, nogil=True)
def build_cells(pos, min_cell_size):
    """Counting sort of the particles into cells at least `min_cell_size` wide over their bounding box; also
    returns the grid (cells per axis, lower corner, cell width)."""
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
    return cell_start, cell_particles, particle_cell, dims, lo, cell


@njit(cache=True, nogil=True)
def _near_pairs(pos, radius, skin, cell_start, cell_particles, particle_cell, dims, out_i, out_j):
    """Counts the pairs, and stores them where out_i/out_j have room (a counting pass gives empty ones: a flag
    argument instead would compile this twice, once per literal value)."""
    store = out_i.shape[0] > 0
    n = pos.shape[0]
    nx, ny, nz = dims[0], dims[1], dims[2]
    count = 0
    for i in range(n):
        first = count
        ci = particle_cell[i]
        cx = ci % nx
        cy = (ci // nx) % ny
        cz = ci // (nx * ny)
        for z in range(max(cz - 1, 0), min(cz + 2, nz)):
            for y in range(max(cy - 1, 0), min(cy + 2, ny)):
                for x in range(max(cx - 1, 0), min(cx + 2, nx)):
                    cell = x + nx * (y + ny * z)
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_particles[slot]
                        if j <= i:
                            continue
                        d0 = pos[j, 0] - pos[i, 0]
                        d1 = pos[j, 1] - pos[i, 1]
                        d2 = pos[j, 2] - pos[i, 2]
                        reach = radius[i] + radius[j] + skin
                        if d0 * d0 + d1 * d1 + d2 * d2 < reach * reach:
                            if store:
                                out_i[count] = i
                                out_j[count] = j
                            count += 1
        if store:
            for a in range(first + 1, count):
                v = out_j[a]
                b = a - 1
                while b >= first and out_j[b] > v:
                    out_j[b + 1] = out_j[b]
                    b -= 1
                out_j[b + 1] = v
    return count


@njit(cache=True, nogil=True)
def build_pairs(pos, radius, skin):
    """Sphere pairs (i < j) closer than r_i + r_j + skin, sorted by (i, j)."""
    empty = np.empty(0, np.int64)
    if pos.shape[0] < 2:
        return empty, empty
    cell_start, cell_particles, particle_cell, dims, _, _ = build_cells(pos, 2.0 * radius.max() + skin)
    count = _near_pairs(pos, radius, skin, cell_start, cell_particles, particle_cell, dims, empty, empty)
    pair_i = np.empty(count, np.int64)
    pair_j = np.empty(count, np.int64)
    _near_pairs(pos, radius, skin, cell_start, cell_particles, particle_cell, dims, pair_i, pair_j)
    return pair_i, pair_j


@njit(cache=True, nogil=True)
def build_cross_pairs(pos_a, radius_a, pos_b, radius_b, skin):
    """Pairs (a, b) of two sets (polyhedra and spheres) closer than r_a + r_b + skin, sorted by (a, b).

    The cells are sized by the b set (the small spheres), and each a looks through every cell its reach
    covers, so that a few large bodies among many small ones cost O(N), not the O(N^2) that cells sized by
    the largest body would.
    """
    empty = np.empty(0, np.int64)
    if pos_a.shape[0] == 0 or pos_b.shape[0] == 0:
        return empty, empty
    r_b = radius_b.max()
    cell_start, cell_particles, _, dims, lo, cell = build_cells(pos_b, 2.0 * r_b + skin)
    out_a = empty
    out_b = empty
    for sweep in range(2):
        count = 0
        for a in range(pos_a.shape[0]):
            first = count
            reach = radius_a[a] + r_b + skin
            c_lo = np.empty(3, np.int64)
            c_hi = np.empty(3, np.int64)
            for k in range(3):
                # a's reach clipped to the grid, which holds every b
                c_lo[k] = min(max(int(math.floor((pos_a[a, k] - reach - lo[k]) / cell)), 0), dims[k] - 1)
                c_hi[k] = min(max(int(math.floor((pos_a[a, k] + reach - lo[k]) / cell)), 0), dims[k] - 1)
            for z in range(c_lo[2], c_hi[2] + 1):
                for y in range(c_lo[1], c_hi[1] + 1):
                    for x in range(c_lo[0], c_hi[0] + 1):
                        c = x + dims[0] * (y + dims[1] * z)
                        for slot in range(cell_start[c], cell_start[c + 1]):
                            b = cell_particles[slot]
                            d2 = 0.0
                            for k in range(3):
                                d2 += (pos_b[b, k] - pos_a[a, k]) ** 2
                            near = radius_a[a] + radius_b[b] + skin
                            if d2 < near * near:
                                if sweep == 1:
                                    out_a[count] = a
                                    out_b[count] = b
                                count += 1
            if sweep == 1:
                out_b[first:count] = np.sort(out_b[first:count])
        if sweep == 0:
            out_a = np.empty(count, np.int64)
            out_b = np.empty(count, np.int64)
    return out_a, out_b


@njit(cache=True, nogil=True)
def pairs_by_particle(n, pair_i, pair_j):
    """CSR of each particle's pairs in increasing pair order; an entry is 2*pair + (0: first, 1: second)."""
    start = np.zeros(n + 1, np.int64)
    for p in range(pair_i.shape[0]):
        start[pair_i[p] + 1] += 1
        start[pair_j[p] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    entries = np.empty(2 * pair_i.shape[0], np.int64)
    for p in range(pair_i.shape[0]):
        i, j = pair_i[p], pair_j[p]
        entries[fill[i]] = 2 * p
        fill[i] += 1
        entries[fill[j]] = 2 * p + 1
        fill[j] += 1
    return start, entries


@njit(cache=True, nogil=True)
def carry_history(old_a, old_b, old_hist, new_a, new_b):
    """History rows of the new sorted list: the old row of the same pair, zero for a new pair."""
    hist = np.zeros((new_a.shape[0], old_hist.shape[1]))
    if old_hist.shape[0] == 0:
        return hist
    o = 0
    for p in range(new_a.shape[0]):
        while o < old_a.shape[0] and (old_a[o] < new_a[p] or (old_a[o] == new_a[p] and old_b[o] < new_b[p])):
            o += 1
        if o < old_a.shape[0] and old_a[o] == new_a[p] and old_b[o] == new_b[p]:
            for k in range(old_hist.shape[1]):
                hist[p, k] = old_hist[o, k]
    return hist


@njit(cache=True, nogil=True)
def _facet_grid(verts, tri, reach, cell):
    nf = tri.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = verts[tri[0, 0], k]
        hi[k] = lo[k]
    for f in range(nf):
        for c in range(3):
            for k in range(3):
                lo[k] = min(lo[k], verts[tri[f, c], k])
                hi[k] = max(hi[k], verts[tri[f, c], k])
    for k in range(3):
        lo[k] -= reach
        hi[k] += reach
    while True:
        # counted in floating point: facets far apart (a stand-in far away beside a tool) overflow an int64
        total = 1.0
        for k in range(3):
            total *= math.floor((hi[k] - lo[k]) / cell) + 1.0
        if total <= max(64, 16 * nf):
            break
        cell *= 1.5
    dims = np.empty(3, np.int64)
    for k in range(3):
        dims[k] = int((hi[k] - lo[k]) / cell) + 1
    n_cells = dims[0] * dims[1] * dims[2]
    counts = np.zeros(n_cells + 1, np.int64)
    for sweep in range(2):
        if sweep == 1:
            for c in range(n_cells):
                counts[c + 1] += counts[c]
            fill = counts[:-1].copy()
            members = np.empty(counts[n_cells], np.int64)
        for f in range(nf):
            c0 = np.empty(3, np.int64)
            c1 = np.empty(3, np.int64)
            for k in range(3):
                a = min(verts[tri[f, 0], k], verts[tri[f, 1], k], verts[tri[f, 2], k]) - reach
                b = max(verts[tri[f, 0], k], verts[tri[f, 1], k], verts[tri[f, 2], k]) + reach
                c0[k] = max(0, int((a - lo[k]) / cell))
                c1[k] = min(dims[k] - 1, int((b - lo[k]) / cell))
            for z in range(c0[2], c1[2] + 1):
                for y in range(c0[1], c1[1] + 1):
                    for x in range(c0[0], c1[0] + 1):
                        c = x + dims[0] * (y + dims[1] * z)
                        if sweep == 0:
                            counts[c + 1] += 1
                        else:
                            members[fill[c]] = f
                            fill[c] += 1
    return lo, cell, dims, counts, members


@njit(cache=True, nogil=True)
def _height(pos, i, verts, a, b, c):
    """Signed distance of sphere i's centre from the plane of triangle abc (outward side positive)."""
    e1 = verts[b] - verts[a]
    e2 = verts[c] - verts[a]
    nx = e1[1] * e2[2] - e1[2] * e2[1]
    ny = e1[2] * e2[0] - e1[0] * e2[2]
    nz = e1[0] * e2[1] - e1[1] * e2[0]
    return ((pos[i, 0] - verts[a, 0]) * nx + (pos[i, 1] - verts[a, 1]) * ny
            + (pos[i, 2] - verts[a, 2]) * nz) / math.sqrt(nx * nx + ny * ny + nz * nz)


@njit(cache=True, nogil=True)
def build_facet_candidates(pos, radius, verts, tri, depth, skin):
    """Facets each sphere may touch before the next rebuild (CSR by sphere, facets in increasing order):
    those within r + skin, and those whose plane the centre is (nearly) behind, within depth + skin."""
    n = pos.shape[0]
    start = np.zeros(n + 1, np.int64)
    # no spheres yet: an inflow's first window of a very short one
    if tri.shape[0] == 0 or n == 0:
        return start, np.empty(0, np.int64)
    reach = max(radius.max(), depth) + skin
    lo, cell, dims, cell_start, members = _facet_grid(verts, tri, reach, max(2.0 * reach, 1e-12))
    found = np.empty(0, np.int64)
    for sweep in range(2):
        count = 0
        for i in range(n):
            inside = True
            c = 0
            stride = 1
            for k in range(3):
                ck = int(math.floor((pos[i, k] - lo[k]) / cell))
                if ck < 0 or ck >= dims[k]:
                    inside = False
                c += ck * stride
                stride *= dims[k]
            if inside:
                limit = depth + skin
                for slot in range(cell_start[c], cell_start[c + 1]):
                    f = members[slot]
                    a, b, cc = tri[f, 0], tri[f, 1], tri[f, 2]
                    wa, wb, wc, _ = closest_point(pos[i, 0], pos[i, 1], pos[i, 2],
                                                  verts[a, 0], verts[a, 1], verts[a, 2],
                                                  verts[b, 0], verts[b, 1], verts[b, 2],
                                                  verts[cc, 0], verts[cc, 1], verts[cc, 2])
                    d2 = 0.0
                    for k in range(3):
                        d = pos[i, k] - (wa * verts[a, k] + wb * verts[b, k] + wc * verts[cc, k])
                        d2 += d * d
                    near = radius[i] + skin
                    if d2 >= near * near:
                        # only a centre at most skin in front of the plane can fall behind it in time
                        if d2 >= limit * limit or _height(pos, i, verts, a, b, cc) >= skin:
                            continue
                    if sweep == 1:
                        found[count] = f
                    count += 1
            if sweep == 0:
                start[i + 1] = count
        if sweep == 0:
            found = np.empty(count, np.int64)
    return start, found


@njit(cache=True, nogil=True)
def candidate_owner(start):
    owner = np.empty(start[-1], np.int64)
    for i in range(start.shape[0] - 1):
        for c in range(start[i], start[i + 1]):
            owner[c] = i
    return owner


@njit(cache=True, nogil=True)
def build_wall_candidates(pos, radius, wall_point, wall_normal, skin):
    """Walls each sphere may touch before the next rebuild (CSR by sphere, walls in increasing order)."""
    n = pos.shape[0]
    nw = wall_point.shape[0]
    start = np.zeros(n + 1, np.int64)
    found = np.empty(n * nw, np.int64)
    count = 0
    for i in range(n):
        for w in range(nw):
            gap = 0.0
            for k in range(3):
                gap += (pos[i, k] - wall_point[w, k]) * wall_normal[w, k]
            if gap < radius[i] + skin:
                found[count] = w
                count += 1
        start[i + 1] = count
    return start, found[:count].copy()
