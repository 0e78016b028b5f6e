"""Micro-benchmark: microseconds per polyhedron-facet and polyhedron-polyhedron contact evaluation (one thread).

Random 100 mm Voronoi rocks (seeded). Facet: a rock pressed 5 mm into the seed's 200-facet plate, timing each
facet whose region it overlaps; then rows of those facets with their forces, per facet (facet_overlaps) and by the
plate's shared plane (facet_rows), for a rock 5 mm deep and for one resting on its largest face 50 nm deep.
Polyhedron: pairs of rocks at random orientations and distances chosen so that they share 0.001-0.1 % ("shallow",
typical DEM overlaps) or 0.1-5 % ("deep") of a rock's volume, and the deep pairs pulled apart (answered by the
cached separating plane).
Prints one JSON object on its last line.
"""
from __future__ import annotations

import json
import os
import platform
import time

import numpy as np
from numba import njit

from dem_solver import records
from dem_solver.contacts import poly_facet, poly_poly
from dem_solver.laws import table
from dem_solver.laws.volumetric import HISTORY_COLUMNS
from dem_solver.polyhedra.clip import make_workspace, workspace_for
from dem_solver.poly_drop import square_plate
from dem_solver.polyhedra.rotation import quaternion_from_matrix, random_quaternion
from dem_solver.polyhedra.shape import PolyhedronSet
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
def rows_loop(repeats, by_plane, owner, shapes, rows, params, dt, ws, ws_plane):
    """The rows' overlaps by facet or by shared plane, then their contact's forces."""
    for _ in range(repeats):
        if by_plane:
            poly_facet.facet_rows(shapes, rows, 1e-12, ws, ws_plane)
        else:
            poly_facet.facet_overlaps(owner, shapes, rows, 1e-12, ws)
        poly_facet.patch_forces(shapes, rows, params, dt)


def time_rows(rock, quat, sink, pverts, tri, normals, offsets, repeats=5000):
    """µs per candidate row of facet_overlaps (every facet clips the whole rock) and of facet_rows (one cut by the
    plate's plane, then each facet's sides), the rock `sink` below the plate; rows: the facets it overlaps."""
    bodies = PolyhedronSet.build([rock])
    pos = np.zeros((1, 3))
    bodies.update(pos, quat[None])
    pos[0, 2] -= bodies.world_vertices[:, 2].min() + sink
    bodies.update(pos, quat[None])
    m = len(tri)
    plane, count = np.empty(m, np.int64), np.empty(m, np.int64)
    poly_facet.plane_groups(normals, offsets, plane, count, True)
    ws = workspace_for(bodies.vbeg, bodies.fbeg, poly_facet.PLANES_PER_FACET)
    params = np.zeros((1, 1, table.N_COLUMNS))
    params[0, 0, table.KN], params[0, 0, table.KS], params[0, 0, table.MU] = 5e10, 1e10, np.tan(0.5)

    shapes = bodies.shapes(pos, quat[None], np.zeros((1, 3)), np.zeros((1, 3)), np.ones(1), np.zeros(1, np.int64))

    def run(repeats, by_plane, cand):
        n = len(cand)
        rows = records.FacetRows(
            start=np.array([0, n], np.int64), facet=cand, plane=plane, plane_count=count, normals=normals,
            offsets=offsets, verts=pverts, vert_vel=np.zeros_like(pverts), tri=tri,
            neighbours=poly_facet.facet_neighbours(pverts, tri), facet_mat=np.zeros(m, np.int64),
            hist=np.zeros((n, HISTORY_COLUMNS)), weight=np.zeros((n, 3)), footprints=np.zeros((n, 64, 3)),
            footprint_count=np.zeros(n, np.int64), contact=np.zeros((n, poly_facet.CONTACT_COLUMNS)),
            force=np.zeros((n, 3)), torque=np.zeros((n, 3)), members=np.empty(n, np.int64),
            in_patch=np.empty(n, np.bool_))
        rows_loop(repeats, by_plane, np.zeros(n, np.int64), shapes, rows, params, 1.875e-6, ws,
                  poly_facet.plane_workspace(ws))
        return rows.contact

    contact = run(1, False, np.arange(m, dtype=np.int64))
    cand = np.flatnonzero(contact[:, 0] > 0).astype(np.int64)
    run(1, True, cand)
    us = [best_of(lambda: run(repeats, by_plane, cand)) / (repeats * len(cand)) * 1e6 for by_plane in (False, True)]
    return round(us[0], 3), round(us[1], 3), int(len(cand))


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


def face_down(shape):
    """The orientation that puts the rock's largest face on the plate."""
    def area(f):
        p = shape.vertices[shape.face_index[shape.face_start[f]:shape.face_start[f + 1]]]
        return 0.5 * np.linalg.norm(np.cross(p - p[0], np.roll(p, -1, axis=0) - p[0]).sum(axis=0))
    n = shape.face_normal[np.argmax([area(f) for f in range(shape.n_faces)])]
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    body, world = np.array([n, u, np.cross(n, u)]), np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    return quaternion_from_matrix(world.T @ body)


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
    normals, offsets = poly_facet.region_planes(pverts, tri, 0.05)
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

    # Rows of a candidate list, per facet and by the plate's shared plane: the rock above turned another way,
    # 5 mm deep, and resting on its largest face 50 nm deep (the press's rock at rest: a thin part, many facets).
    rows = {"sunk_5mm": time_rows(rock, random_quaternion(np.random.default_rng(5)), 0.005, pverts, tri, normals,
                                  offsets),
            "on_a_face_50nm": time_rows(rock, face_down(rock), 5e-8, pverts, tri, normals, offsets)}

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
        "us_per_facet_row": {k: {"per_facet": v[0], "by_shared_plane": v[1], "rows": v[2]} for k, v in rows.items()},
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
