"""Micro-benchmark: microseconds per polyhedron-facet and polyhedron-polyhedron contact evaluation (one thread).

Random 100 mm Voronoi rocks (seeded). Facet: a rock pressed into the seed's 200-facet plate, timing each facet
whose region it overlaps. Polyhedron: pairs of rocks at random orientations and offsets chosen so that they
overlap (about 0.1-5 % of a rock's volume), and the same pairs pulled apart (the cached separating plane).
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
from dem_solver.polyhedra.rotation import matrix_from_quaternion, quaternion_from_matrix, random_quaternion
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

    # Pairs of rocks.
    n_pairs = 200
    placed_v, placed_n, placed_d, fs, fi = [], [], [], [], []
    pairs, ratios = [], []
    for p in range(n_pairs):
        i, j = rng.choice(len(rocks), 2, replace=False)
        for _attempt in range(100):
            qa, qb = random_quaternion(rng), random_quaternion(rng)
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            gap = rng.uniform(0.05, 0.09)
            va = rocks[i].world_vertices(np.zeros(3), qa)
            vb = rocks[j].world_vertices(direction * gap, qb)
            na, da = rocks[i].world_planes(np.zeros(3), qa)
            nb, db = rocks[j].world_planes(direction * gap, qb)
            v = poly_poly.overlap(ws, va, rocks[i].face_start, rocks[i].face_index, na, da, vb, nb, db, tol,
                                  np.zeros(1, dtype=np.int64), 0)[0]
            ratio = v / min(rocks[i].volume, rocks[j].volume)
            if 1e-3 < ratio < 0.05:
                break
        ratios.append(ratio)
        for shape, vv, nn, dd in ((rocks[i], va, na, da), (rocks[j], vb, nb, db)):
            placed_v.append(vv)
            placed_n.append(nn)
            placed_d.append(dd)
            fs.append(shape.face_start)
            fi.append(shape.face_index)
        pairs.append((2 * p, 2 * p + 1))
    begin = lambda counts: np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    vbeg = begin([len(v) for v in placed_v])
    fbeg = begin([len(n) for n in placed_n])
    ibeg = begin([len(i) for i in fi])
    V, N, D = np.concatenate(placed_v), np.concatenate(placed_n), np.concatenate(placed_d)
    FS, FI = np.concatenate(fs).astype(np.int64), np.concatenate(fi).astype(np.int64)
    pairs = np.array(pairs, dtype=np.int64)
    cache = np.zeros(n_pairs, dtype=np.int64)
    repeats = 200
    pair_loop(1, ws, V, FS, FI, N, D, V, N, D, vbeg, fbeg, ibeg, pairs, tol, cache)
    t_pair = best_of(lambda: pair_loop(repeats, ws, V, FS, FI, N, D, V, N, D, vbeg, fbeg, ibeg, pairs, tol, cache))
    us_pair = t_pair / (repeats * n_pairs) * 1e6

    # Same pairs pulled 0.3 m apart: after the first pass, the cached plane answers "no" (or SAT finds none).
    shift = np.zeros(len(V))
    shift[np.concatenate([np.arange(vbeg[b], vbeg[b + 1]) for b in range(1, 2 * n_pairs, 2)])] = 0.3
    V_apart = V.copy()
    V_apart[:, 0] += shift
    D_apart = D.copy()
    for b in range(1, 2 * n_pairs, 2):
        D_apart[fbeg[b]:fbeg[b + 1]] += 0.3 * N[fbeg[b]:fbeg[b + 1], 0]
    cache[:] = 0
    pair_loop(1, ws, V_apart, FS, FI, N, D_apart, V_apart, N, D_apart, vbeg, fbeg, ibeg, pairs, tol, cache)
    cached = int(np.count_nonzero(cache))
    t_apart = best_of(lambda: pair_loop(repeats, ws, V_apart, FS, FI, N, D_apart, V_apart, N, D_apart, vbeg, fbeg,
                                        ibeg, pairs, tol, cache))
    us_apart = t_apart / (repeats * n_pairs) * 1e6

    result = {
        "benchmark": "poly_contact",
        "us_per_poly_facet_contact": round(us_facet, 3),
        "facets_overlapped": int(len(hit)),
        "us_per_poly_poly_contact": round(us_pair, 3),
        "us_per_poly_poly_separated_cached": round(us_apart, 3),
        "separated_pairs_with_cached_plane": cached,
        "pairs": n_pairs,
        "overlap_volume_ratio_median": float(np.median(ratios)),
        "rock_vertices_mean": float(np.mean([len(r.vertices) for r in rocks])),
        "rock_faces_mean": float(np.mean([r.n_faces for r in rocks])),
        "target_us": 5.0,
        "load": os.getloadavg()[0],
        "machine": platform.processor() or platform.machine(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
