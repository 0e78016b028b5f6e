"""Neighbour lists with a Verlet skin: linked cells for sphere pairs, a uniform grid for facets.

The lists hold every pair closer than contact plus `skin`, so they stay valid until something has moved
more than skin/2; only then are they rebuilt (cost O(N) by counting sort into cells). Lists are sorted by
(first index, second index), which makes the force accumulation order, and so the results, independent of how
the list was built, and lets the tangential history of the old list be carried to the new one by a merge
(`carry_rows`).
A sphere's part of each list is one task (in parallel unless `parallel` is None), counted in a first sweep
and stored in a second, so the lists are the same whatever the thread count.
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from . import worksharing
from .contacts.sphere_facet import closest_point


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _sphere_pairs(i, search, start, found):
    """Sphere i's partners j > i within reach, sorted: the pair list's search (PairSearch)."""
    pos, radius, skin, dims = search.pos, search.radius, search.skin, search.dims
    cell_start, cell_particles, particle_cell = search.cell_start, search.cell_particles, search.particle_cell
    store = found.shape[0] > 0
    first = start[i]
    count = first
    nx, ny, nz = dims[0], dims[1], dims[2]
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
                            found[count] = j
                        count += 1
    if store:
        _sort_range(found, first, count)
    return count - first


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _sort_range(values, first, stop):
    """Insertion sort of values[first:stop] (a sphere's few neighbours)."""
    for a in range(first + 1, stop):
        v = values[a]
        b = a - 1
        while b >= first and values[b] > v:
            values[b + 1] = values[b]
            b -= 1
        values[b + 1] = v


# The parallel list builds hand out runs of consecutive spheres as the threads ask (worksharing.py): the
# spheres near a tool are usually a run of consecutive indices (a bed's bottom layer), which one thread would
# get whole in equal shares, and consecutive spheres share cells, which one sphere a task would spread over
# every thread's cache (the 250k bed's pair search ran 1.4x longer so on one thread). A sphere's list is its
# own, so who builds it changes no number.
RUNS_PER_LANE = 8


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def sphere_runs(n):
    """Spheres per run, and runs, of n spheres: at least RUNS_PER_LANE runs for each of the work-sharing lanes."""
    run = max(16, n // (worksharing.LANES * RUNS_PER_LANE))
    return run, (n + run - 1) // run


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _room(values, used, needed):
    """values, or a copy twice as long holding its first `used` entries, until `needed` entries fit."""
    if needed <= values.shape[0]:
        return values
    grown = np.empty(max(needed, 2 * values.shape[0]), values.dtype)
    # a loop: `grown[:used] = values[:used]` is ~2.3 s of compile (rows.py)
    for k in range(used):
        grown[k] = values[k]
    return grown


# A list is built in one sweep, each sphere's rows stored as they are found: counting them first, to know
# where each sphere's rows go, sweeps the cells twice (the settled 8k bed's rebuild on one thread: 5.2 ms so,
# 3.0 ms in one sweep). On one thread the rows go into arrays that grow as they go; on several, each run of
# spheres (sphere_runs) has its share of one array, sized from the previous list (`expected` rows), and the
# shares are closed up in run order after: the same list as one thread's. A run that outgrows its share sends
# the whole list back to counting first.
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _most_in_a_cell(cell_start):
    most = 0
    for c in range(cell_start.shape[0] - 1):
        most = max(most, cell_start[c + 1] - cell_start[c])
    return most


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _room_a_run(n, expected, most):
    """Rows of a run's share: twice the expected rows of its spheres, and one sphere's most."""
    run, _ = sphere_runs(n)
    return run * (2 + 2 * expected // max(n, 1)) + most


# The two lists grouped by sphere are built by the same passes (_grouped), from sphere i's rows as its search
# finds them: its partners in the cells (_sphere_pairs), or its facets in the facet grid (_sphere_facets). Each
# counts sphere i's rows and stores them from found[start[i]] where found has room (a counting pass gives an
# empty one: a flag argument instead would compile it twice, once per literal value). The passes take both
# searches, one of them None, and test each where they call it: numba prunes a test `is not None` of an
# argument that is None before it inlines, so each list compiles its own search only (a test inside an inlined
# function is pruned after: the cold compile took 1.7x as long). The records are flat: numba's parallel loops
# take no tuple nested in a tuple.
PairSearch = namedtuple("PairSearch", ("pos", "radius", "skin", "cell_start", "cell_particles", "particle_cell",
                                       "dims"))
FacetSearch = namedtuple("FacetSearch", ("pos", "radius", "depth", "skin", "verts", "tri", "plane_normal",
                                         "plane_norm", "lo", "cell", "dims", "cell_start", "members"))


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
def _each_sphere(n, pairs, facets, start, found, counts):
    run, runs = sphere_runs(n)
    taken = worksharing.counter()
    for _ in prange(worksharing.LANES):
        r = worksharing.next_block(taken)
        while r < runs:
            for i in range(r * run, min(n, (r + 1) * run)):
                if pairs is not None:
                    counts[i] = _sphere_pairs(i, pairs, start, found)
                if facets is not None:
                    counts[i] = _sphere_facets(i, facets, start, found)
            r = worksharing.next_block(taken)


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
def _into_shares(n, pairs, facets, room, most, at, found, counts, overflow):
    run, runs = sphere_runs(n)
    taken = worksharing.counter()
    for _ in prange(worksharing.LANES):
        r = worksharing.next_block(taken)
        while r < runs:
            share_end = (r + 1) * room
            row = r * room
            for i in range(r * run, min(n, (r + 1) * run)):
                if row + most > share_end:
                    overflow[r] = True
                    break
                at[i] = row
                if pairs is not None:
                    counts[i] = _sphere_pairs(i, pairs, at, found)
                if facets is not None:
                    counts[i] = _sphere_facets(i, facets, at, found)
                row += counts[i]
            r = worksharing.next_block(taken)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _grouped(parallel, n, pairs, facets, most, expected):
    """The rows of n spheres grouped by sphere, its CSR starts and its rows; each sphere's are found by one
    task, in parallel unless `parallel` is None. most: the most rows one sphere can have; expected: about how
    many rows there are (the previous list's; 0 for none), which sizes the arrays they are stored into."""
    start = np.zeros(n + 1, np.int64)
    if parallel is None:
        found = np.empty(2 * expected + most, np.int64)
        for i in range(n):
            found = _room(found, start[i], start[i] + most)
            if pairs is not None:
                start[i + 1] = start[i] + _sphere_pairs(i, pairs, start, found)
            if facets is not None:
                start[i + 1] = start[i] + _sphere_facets(i, facets, start, found)
        return start, found[:start[n]].copy()
    counts = np.empty(n, np.int64)
    room = _room_a_run(n, expected, most)
    _, runs = sphere_runs(n)
    at = np.zeros(n + 1, np.int64)
    shares = np.empty(runs * room, np.int64)
    overflow = np.zeros(runs, np.bool_)
    _into_shares(n, pairs, facets, room, most, at, shares, counts, overflow)
    if not overflow.any():
        start = csr_start(counts)
        found = np.empty(start[n], np.int64)
        _close_up(at, counts, start, shares, found)
        return start, found
    for sweep in range(2):
        found = np.empty(start[n], np.int64)
        _each_sphere(n, pairs, facets, start, found, counts)
        if sweep == 0:
            start = csr_start(counts)
    return start, found


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
def _close_up(at, counts, start, shares, out):
    """Each sphere's rows from shares[at[i]:] to out[start[i]:] (its place in the list)."""
    n = counts.shape[0]
    run, runs = sphere_runs(n)
    for r in prange(runs):
        for i in range(r * run, min(n, (r + 1) * run)):
            for k in range(counts[i]):
                out[start[i] + k] = shares[at[i] + k]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def csr_start(counts):
    """Row starts of a list grouped by sphere from each sphere's count."""
    start = np.zeros(counts.shape[0] + 1, np.int64)
    for i in range(counts.shape[0]):
        start[i + 1] = start[i] + counts[i]
    return start


@njit(cache=True, nogil=True)
def build_pairs(parallel, pos, radius, skin, expected):
    """Sphere pairs (i < j) closer than r_i + r_j + skin, sorted by (i, j); each sphere's partners are found
    by one task, in parallel unless `parallel` is None. expected: about how many there are (the previous
    list's length; 0 for none), which sizes the arrays they are stored into."""
    n = pos.shape[0]
    empty = np.empty(0, np.int64)
    if n < 2:
        return empty, empty
    cell_start, cell_particles, particle_cell, dims, _, _ = build_cells(pos, 2.0 * radius.max() + skin)
    search = PairSearch(pos, radius, skin, cell_start, cell_particles, particle_cell, dims)
    most = 27 * _most_in_a_cell(cell_start)  # the spheres in a sphere's 27 cells
    start, pair_j = _grouped(parallel, n, search, None, most, expected)
    return candidate_owner(start), pair_j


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
                # copied back by a loop: a slice assignment is seconds of compile (rows.py)
                in_order = np.sort(out_b[first:count])
                for k in range(count - first):
                    out_b[first + k] = in_order[k]
        if sweep == 0:
            out_a = np.empty(count, np.int64)
            out_b = np.empty(count, np.int64)
    return out_a, out_b


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _planes(verts, tri):
    """Each facet's normal, not normalised (edge cross product), and its length."""
    normal = np.empty((tri.shape[0], 3))
    norm = np.empty(tri.shape[0])
    for f in range(tri.shape[0]):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        e1x, e1y, e1z = verts[b, 0] - verts[a, 0], verts[b, 1] - verts[a, 1], verts[b, 2] - verts[a, 2]
        e2x, e2y, e2z = verts[c, 0] - verts[a, 0], verts[c, 1] - verts[a, 1], verts[c, 2] - verts[a, 2]
        normal[f, 0] = e1y * e2z - e1z * e2y
        normal[f, 1] = e1z * e2x - e1x * e2z
        normal[f, 2] = e1x * e2y - e1y * e2x
        norm[f] = math.sqrt(normal[f, 0] ** 2 + normal[f, 1] ** 2 + normal[f, 2] ** 2)
    return normal, norm


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _height(pos, i, verts, a, b, c):
    """Signed distance of sphere i's centre from the plane of triangle abc (outward side positive)."""
    e1x, e1y, e1z = verts[b, 0] - verts[a, 0], verts[b, 1] - verts[a, 1], verts[b, 2] - verts[a, 2]
    e2x, e2y, e2z = verts[c, 0] - verts[a, 0], verts[c, 1] - verts[a, 1], verts[c, 2] - verts[a, 2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    return ((pos[i, 0] - verts[a, 0]) * nx + (pos[i, 1] - verts[a, 1]) * ny
            + (pos[i, 2] - verts[a, 2]) * nz) / math.sqrt(nx * nx + ny * ny + nz * nz)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _sphere_facets(i, search, start, found):
    """The facets sphere i may touch, in increasing order (the grid's cells list their facets so): the facet
    list's search (FacetSearch)."""
    pos, radius, depth, skin = search.pos, search.radius, search.depth, search.skin
    verts, tri, plane_normal, plane_norm = search.verts, search.tri, search.plane_normal, search.plane_norm
    lo, cell, dims, cell_start, members = search.lo, search.cell, search.dims, search.cell_start, search.members
    store = found.shape[0] > 0
    count = start[i]
    inside = True
    c = 0
    stride = 1
    for k in range(3):
        ck = int(math.floor((pos[i, k] - lo[k]) / cell))
        if ck < 0 or ck >= dims[k]:
            inside = False
        c += ck * stride
        stride *= dims[k]
    if not inside:
        return 0
    limit = depth + skin
    near = radius[i] + skin
    # A facet is no candidate where the centre is farther from its plane than the tests below accept: in front,
    # beyond both r + skin and skin; behind, beyond both r + skin and depth + skin. The plane's distance is a
    # lower bound of the facet's, so this only skips closest points the tests would reject, with a margin
    # against rounding (the lists are the same as without it; the grid's cells hold the 3 layers of a bed
    # nearest the plate, 2 of which are above r + skin).
    reach_front = max(near, skin) * (1.0 + 1e-9)
    reach_behind = max(near, limit) * (1.0 + 1e-9)
    for slot in range(cell_start[c], cell_start[c + 1]):
        f = members[slot]
        a, b, cc = tri[f, 0], tri[f, 1], tri[f, 2]
        height = ((pos[i, 0] - verts[a, 0]) * plane_normal[f, 0] + (pos[i, 1] - verts[a, 1]) * plane_normal[f, 1]
                  + (pos[i, 2] - verts[a, 2]) * plane_normal[f, 2])
        if height > reach_front * plane_norm[f] or -height > reach_behind * plane_norm[f]:
            continue
        wa, wb, wc, _ = closest_point(pos[i, 0], pos[i, 1], pos[i, 2], verts[a, 0], verts[a, 1], verts[a, 2],
                                      verts[b, 0], verts[b, 1], verts[b, 2], verts[cc, 0], verts[cc, 1],
                                      verts[cc, 2])
        d2 = 0.0
        for k in range(3):
            d = pos[i, k] - (wa * verts[a, k] + wb * verts[b, k] + wc * verts[cc, k])
            d2 += d * d
        if d2 >= near * near:
            # only a centre at most skin in front of the plane can fall behind it in time
            if d2 >= limit * limit or _height(pos, i, verts, a, b, cc) >= skin:
                continue
        if store:
            found[count] = f
        count += 1
    return count - start[i]


@njit(cache=True, nogil=True)
def build_facet_candidates(parallel, pos, radius, verts, tri, depth, skin, expected):
    """Facets each sphere may touch before the next rebuild (CSR by sphere, facets in increasing order):
    those within r + skin, and those whose plane the centre is (nearly) behind, within depth + skin.
    expected: about how many rows there are (the previous list's; 0 for none)."""
    n = pos.shape[0]
    # no spheres yet: an inflow's first window of a very short one
    if tri.shape[0] == 0 or n == 0:
        return np.zeros(n + 1, np.int64), np.empty(0, np.int64)
    reach = max(radius.max(), depth) + skin
    lo, cell, dims, cell_start, members = _facet_grid(verts, tri, reach, max(2.0 * reach, 1e-12))
    plane_normal, plane_norm = _planes(verts, tri)
    search = FacetSearch(pos, radius, depth, skin, verts, tri, plane_normal, plane_norm, lo, cell, dims, cell_start,
                         members)
    most = _most_in_a_cell(cell_start)  # a sphere's candidates are facets of its cell
    return _grouped(parallel, n, None, search, most, expected)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def candidate_owner(start):
    owner = np.empty(start[-1], np.int64)
    for i in range(start.shape[0] - 1):
        for c in range(start[i], start[i + 1]):
            owner[c] = i
    return owner


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _carry_sphere(i, old_start, old_b, old_hist, new_start, new_b, hist):
    o = old_start[i]
    for p in range(new_start[i], new_start[i + 1]):
        while o < old_start[i + 1] and old_b[o] < new_b[p]:
            o += 1
        if o < old_start[i + 1] and old_b[o] == new_b[p]:
            for k in range(old_hist.shape[1]):
                hist[p, k] = old_hist[o, k]


@njit(cache=True, nogil=True, parallel=True, no_cpython_wrapper=True)
def _carry_parallel(old_start, old_b, old_hist, new_start, new_b, hist):
    for i in prange(new_start.shape[0] - 1):
        _carry_sphere(i, old_start, old_b, old_hist, new_start, new_b, hist)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def carry_rows(parallel, old_start, old_b, old_hist, new_start, new_b):
    """History rows of a new list grouped by sphere (CSR starts, second members increasing in each sphere's
    rows): the old row of the same contact, zero for a new one; a sphere a task unless `parallel` is None."""
    hist = np.zeros((new_b.shape[0], old_hist.shape[1]))
    if old_hist.shape[0] == 0:
        return hist
    if parallel is None:
        for i in range(new_start.shape[0] - 1):
            _carry_sphere(i, old_start, old_b, old_hist, new_start, new_b, hist)
    else:
        _carry_parallel(old_start, old_b, old_hist, new_start, new_b, hist)
    return hist


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def first_member_start(n, first):
    """CSR starts of a list sorted by its first members (a pair list) over n spheres."""
    start = np.zeros(n + 1, np.int64)
    for p in range(first.shape[0]):
        start[first[p] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    return start
