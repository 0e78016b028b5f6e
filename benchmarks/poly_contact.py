"""Micro-benchmark: microseconds per polyhedron-facet and polyhedron-polyhedron contact evaluation (one thread).

Random 100 mm Voronoi rocks (seeded). Facet: a rock pressed 5 mm into the seed's 200-facet plate, timing each
facet whose region it overlaps. Polyhedron: pairs of rocks at random orientations and distances chosen so that
they share 0.001-0.1 % ("shallow", typical DEM overlaps) or 0.1-5 % ("deep") of a rock's volume, and the deep
pairs pulled apart (answered by the cached separating plane).
Prints one JSON object on its last line.
"""
from __future__ import annotations

import json
import os
import platform
import time

import numpy as np
from numba import njit

from dem_solver.contacts import poly_facet, poly_poly
from dem_solver.polyhedra.clip import make_workspace
from dem_solver.polyhedra.drop import square_plate
from dem_solver.polyhedra.rotation import random_quaternion
from dem_solver.polyhedra.voronoi import voronoi_polyhedron


@njit(cache=True, nogil=True)
def facet_loop(repeats, ws, verts, face_start, face_index, normals, offsets, facets, tol):
    footprint = np.empty((64, 3))
    total = 0.0
    for _ in range(repeats):
        for f in facets:
            total += poly_facet.overlap(ws, verts, face_start, face_index, normals[f], offsets[f], tol, footprint)[0]
    return total


@njit(cache=True, nogil=True)
def pair_loop(repeats, ws, va, fsa, fia, na, da, vb, nb, db, vbeg, fbeg, ibeg, pairs, tol, cache):
    total = 0.0
    for _ in range(repeats):
        for p in range(pairs.shape[0]):
            a, b = pairs[p, 0], pairs[p, 1]
            total += poly_poly.overlap(ws, va[vbeg[a]:vbeg[a + 1]], fsa[fbeg[a] + a:fbeg[a + 1] + a + 1],
                                       fia[ibeg[a]:ibeg[a + 1]], na[fbeg[a]:fbeg[a + 1]], da[fbeg[a]:fbeg[a + 1]],
                                       vb[vbeg[b]:vbeg[b + 1]], nb[fbeg[b]:fbeg[b + 1]], db[fbeg[b]:fbeg[b + 1]],
                                       tol, cache, p)[0]
    return total


def best_of(fn, runs=5):
    """Least CPU time of the process over a few runs (the machine is shared: wall-clock waits are not ours)."""
    times = []
    for _ in range(runs):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return min(times)


def make_pairs(rng, rocks, ws, tol, n_pairs, lo, hi):
    """Pairs of rocks placed so that their common volume is between lo and hi of the smaller rock's."""
    placed_v, placed_n, placed_d, fs, fi, ratios = [], [], [], [], [], []
    while len(ratios) < n_pairs:
        i, j = rng.choice(len(rocks), 2, replace=False)
        qa, qb = random_quaternion(rng), random_quaternion(rng)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        va, (na, da) = rocks[i].world_vertices(np.zeros(3), qa), rocks[i].world_planes(np.zeros(3), qa)
        gap_lo, gap_hi = 0.0, 0.2
        for _ in range(60):                       # bisect the distance for an overlap inside [lo, hi]
            gap = 0.5 * (gap_lo + gap_hi)
            vb = rocks[j].world_vertices(direction * gap, qb)
            nb, db = rocks[j].world_planes(direction * gap, qb)
            v = poly_poly.overlap(ws, va, rocks[i].face_start, rocks[i].face_index, na, da, vb, nb, db, tol,
                                  np.zeros(1, dtype=np.int64), 0)[0]
            ratio = v / min(rocks[i].volume, rocks[j].volume)
            if ratio > hi:
                gap_lo = gap
            elif ratio < lo:
                gap_hi = gap
            else:
                break
        else:
            continue
        ratios.append(ratio)
        for shape, vv, nn, dd in ((rocks[i], va, na, da), (rocks[j], vb, nb, db)):
            placed_v.append(vv)
            placed_n.append(nn)
            placed_d.append(dd)
            fs.append(shape.face_start)
            fi.append(shape.face_index)
    def begin(counts):
        return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return (np.concatenate(placed_v), np.concatenate(placed_n), np.concatenate(placed_d),
            np.concatenate(fs).astype(np.int64), np.concatenate(fi).astype(np.int64),
            begin([len(v) for v in placed_v]), begin([len(n) for n in placed_n]), begin([len(i) for i in fi]),
            np.arange(2 * n_pairs, dtype=np.int64).reshape(-1, 2), float(np.median(ratios)))


def time_pairs(ws, tol, V, N, D, FS, FI, vbeg, fbeg, ibeg, pairs, ratio_median, repeats=200):
    cache = np.zeros(len(pairs), dtype=np.int64)
    pair_loop(1, ws, V, FS, FI, N, D, V, N, D, vbeg, fbeg, ibeg, pairs, tol, cache)
    t = best_of(lambda: pair_loop(repeats, ws, V, FS, FI, N, D, V, N, D, vbeg, fbeg, ibeg, pairs, tol, cache))
    return t / (repeats * len(pairs)) * 1e6, ratio_median


def time_apart(ws, tol, V, N, D, FS, FI, vbeg, fbeg, ibeg, pairs, _ratio, repeats=200):
    """The same pairs with the second rock moved 0.3 m along x: after one pass the cached plane says "no"."""
    V, D = V.copy(), D.copy()
    for b in pairs[:, 1]:
        V[vbeg[b]:vbeg[b + 1], 0] += 0.3
        D[fbeg[b]:fbeg[b + 1]] += 0.3 * N[fbeg[b]:fbeg[b + 1], 0]
    cache = np.zeros(len(pairs), dtype=np.int64)
    pair_loop(1, ws, V, FS, FI, N, D, V, N, D, vbeg, fbeg, ibeg, pairs, tol, cache)
    t = best_of(lambda: pair_loop(repeats, ws, V, FS, FI, N, D, V, N, D, vbeg, fbeg, ibeg, pairs, tol, cache))
    return t / (repeats * len(pairs)) * 1e6, int(np.count_nonzero(cache))


def main():
    rng = np.random.default_rng(2026)
    rocks = [voronoi_polyhedron(rng) for _ in range(8)]
    ws = make_workspace()
    tol = 1e-12 * 0.1

    # Facets: rock sunk 5 mm into the plate.
    pverts, tri = square_plate()
    normals = np.empty((len(tri), 5, 3))
    offsets = np.empty((len(tri), 5))
    poly_facet.facet_planes(pverts, tri, poly_facet.edge_directions(pverts, tri), 0.05, normals, offsets)
    rock = rocks[0]
    verts = rock.world_vertices(np.zeros(3), random_quaternion(rng))
    verts[:, 2] -= verts[:, 2].min() + 0.005
    footprint = np.empty((64, 3))
    hit = np.array([f for f in range(len(tri)) if poly_facet.overlap(ws, verts, rock.face_start, rock.face_index,
                                                                     normals[f], offsets[f], tol, footprint)[0] > 0])
    repeats = 20000
    facet_loop(1, ws, verts, rock.face_start, rock.face_index, normals, offsets, hit, tol)
    t_facet = best_of(lambda: facet_loop(repeats, ws, verts, rock.face_start, rock.face_index, normals, offsets,
                                         hit, tol))
    us_facet = t_facet / (repeats * len(hit)) * 1e6

    us_pair, ratio_median, us_apart, cached, n_pairs = {}, {}, None, None, 200
    for label, (lo, hi) in {"shallow": (1e-5, 1e-3), "deep": (1e-3, 5e-2)}.items():
        pairs_data = make_pairs(rng, rocks, ws, tol, n_pairs, lo, hi)
        us_pair[label], ratio_median[label] = time_pairs(ws, tol, *pairs_data)
        if label == "deep":
            us_apart, cached = time_apart(ws, tol, *pairs_data)

    result = {
        "benchmark": "poly_contact",
        "us_per_poly_facet_contact": round(us_facet, 3),
        "facets_overlapped": int(len(hit)),
        "us_per_poly_poly_contact_shallow": round(us_pair["shallow"], 3),
        "us_per_poly_poly_contact_deep": round(us_pair["deep"], 3),
        "overlap_volume_ratio_median": ratio_median,
        "us_per_poly_poly_separated_cached": round(us_apart, 3),
        "separated_pairs_with_cached_plane": cached,
        "pairs": n_pairs,
        "rock_vertices_mean": float(np.mean([len(r.vertices) for r in rocks])),
        "rock_faces_mean": float(np.mean([r.n_faces for r in rocks])),
        "target_us": 5.0,
        "load": os.getloadavg()[0],
        "machine": platform.processor() or platform.machine(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
