"""Parallel bonds between spheres (`dem.bonds`): the one owner of their layout, how they are made at the start,
their critical step, their energy and their summary. The step's kernel is contacts/sphere_bond.py.

Arrays the solver owns (zero rows without bonds, and no bond kernel runs):
    bond_pair (nb, 2) the spheres i < j, or the sphere i and -1 - w for a bond to wall w (`to = "walls"`), or
        -1 - n_walls - f for a bond to facet f (`to = "meshes"`, the FE body's facets among them);
    bond_weight (nb, 3) a facet bond's anchor on its facet: barycentric weights, fixed at the start;
    bond_param (nb, PARAM_COLUMNS) geometry, stiffness, strengths;
    bond_state (nb, STATE_COLUMNS) forces, moments and the last normal;  bond_intact (nb,) 1 or 0;
    bond_log (2,) the broken count and the step of the first break (-1: none yet).
"""
from __future__ import annotations

import math

import numpy as np

from .sphere_sizes import smallest_spheres

# bond_param columns
RADIUS, AREA, INERTIA, POLAR, KN, KS, TENSILE, SHEAR = range(8)
PARAM_COLUMNS = 8
# bond_state columns: F_n (compression positive), F_s on i (3), M_t on i about n, M_b on i (3), the last normal
NORMAL_FORCE, SHEAR_FORCE, TWIST, BENDING, NORMAL = 0, 1, 4, 5, 8
STATE_COLUMNS = 11
# bond_log entries
BROKEN, FIRST_BREAK = 0, 1

# The bonds a sphere can hold at once in the critical step's estimate: the kissing number of equal spheres. A
# packing of unequal ones gives a small sphere fewer (its bonds meet larger neighbours), a large one more, for
# its larger mass.
BONDS_PER_SPHERE = 12


def empty() -> dict[str, np.ndarray]:
    return {"bond_pair": np.zeros((0, 2), np.int64), "bond_param": np.zeros((0, PARAM_COLUMNS)),
            "bond_state": np.zeros((0, STATE_COLUMNS)), "bond_intact": np.zeros(0, np.int64),
            "bond_log": np.array([0, -1], np.int64), "bond_weight": np.zeros((0, 3))}


def _sphere_pairs(dem, pos, radius, material, names):
    """Candidate sphere pairs (i < j, sorted), and per sphere-bond spec the mask of those it bonds."""
    specs = [b for b in dem.bonds if b.to == "spheres"]
    if not specs or len(pos) < 2:
        return np.zeros((0, 2), np.int64), []
    from scipy.spatial import cKDTree
    reach = 2.0 * float(radius.max()) + max(b.gap for b in specs)
    pairs = cKDTree(pos).query_pairs(reach, output_type="ndarray")
    if not len(pairs):
        return np.zeros((0, 2), np.int64), []
    pairs = np.sort(pairs, axis=1)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    i, j = pairs[:, 0], pairs[:, 1]
    surface_gap = np.linalg.norm(pos[j] - pos[i], axis=1) - radius[i] - radius[j]
    chosen = []
    for spec in specs:
        a, b = (names.index(m) for m in spec.materials)
        chosen.append((spec, (((material[i] == a) & (material[j] == b)) | ((material[i] == b) & (material[j] == a)))
                       & (surface_gap <= spec.gap)))
    return pairs, chosen


def _wall_pairs(dem, pos, radius, material, names, wall_point, wall_normal):
    """Per wall-bond spec the (sphere, -1 - wall) pairs it glues: spheres of its first material whose surface is
    at most its gap from a wall of its second (in front of the wall, or overlapping it)."""
    out = []
    for spec in (b for b in dem.bonds if b.to == "walls"):
        sphere_material = names.index(spec.materials[0])
        pairs = []
        for w, wall in enumerate(dem.walls):
            if wall.material != spec.materials[1]:
                continue
            height = (pos - wall_point[w]) @ wall_normal[w]
            near = np.flatnonzero((material == sphere_material) & (height > 0.0) & (height - radius <= spec.gap))
            pairs.append(np.column_stack([near, np.full(len(near), -1 - w)]))
        out.append((spec, np.concatenate(pairs).astype(np.int64) if pairs else np.zeros((0, 2), np.int64)))
    return out


def _closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Barycentric weights (m, 3) of the points of triangles (a, b, c: (m, 3)) closest to points p (m, 3): the
    projection, clamped to the triangle (its nearest edge's closest point where it falls outside)."""
    best = np.full(len(p), np.inf)
    weights = np.zeros((len(p), 3))
    e1, e2 = b - a, c - a
    g11, g12, g22 = (np.einsum("ij,ij->i", u, v) for u, v in ((e1, e1), (e1, e2), (e2, e2)))
    rel = p - a
    r1, r2 = np.einsum("ij,ij->i", rel, e1), np.einsum("ij,ij->i", rel, e2)
    det = g11 * g22 - g12 * g12
    wb, wc = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
    inside = (wb >= 0.0) & (wc >= 0.0) & (wb + wc <= 1.0)
    candidates = [np.column_stack([1.0 - wb - wc, wb, wc])]
    for (u, v), (iu, iv) in (((a, b), (0, 1)), ((b, c), (1, 2)), ((c, a), (2, 0))):
        t = np.clip(np.einsum("ij,ij->i", p - u, v - u) / np.einsum("ij,ij->i", v - u, v - u), 0.0, 1.0)
        w = np.zeros((len(p), 3))
        w[:, iu], w[:, iv] = 1.0 - t, t
        candidates.append(w)
    for k, w in enumerate(candidates):
        point = w[:, :1] * a + w[:, 1:2] * b + w[:, 2:] * c
        d = np.linalg.norm(p - point, axis=1)
        take = (d < best) & (inside if k == 0 else ~inside)
        best[take], weights[take] = d[take], w[take]
    return weights


def _facet_pairs(dem, pos, radius, material, names, n_walls, facets):
    """Per mesh-bond spec the (sphere, -1 - n_walls - facet) pairs it glues and their anchors' barycentric
    weights: each sphere of its first material glued to the one facet of its second material nearest to it, if
    its surface is at most the gap from the facet, in front of it (the facets: vertices, triangles, material
    indices, unit normals)."""
    verts, tri, facet_material, normals = facets
    out = []
    for spec in (b for b in dem.bonds if b.to == "meshes"):
        glue = np.flatnonzero(facet_material == names.index(spec.materials[1]))
        spheres = np.flatnonzero(material == names.index(spec.materials[0]))
        pairs, weights = np.zeros((0, 2), np.int64), np.zeros((0, 3))
        if len(glue) and len(spheres):
            i = np.repeat(spheres, len(glue))
            f = np.tile(glue, len(spheres))
            corners = verts[tri[f]]
            w = _closest_on_triangles(pos[i], corners[:, 0], corners[:, 1], corners[:, 2])
            anchor = np.einsum("mk,mkj->mj", w, corners)
            distance = np.linalg.norm(pos[i] - anchor, axis=1)
            height = np.einsum("ij,ij->i", pos[i] - anchor, normals[f])
            distance = np.where((height > 0.0) & (distance - radius[i] <= spec.gap), distance, np.inf)
            nearest = distance.reshape(len(spheres), len(glue)).argmin(axis=1)
            rows = np.arange(len(spheres)) * len(glue) + nearest
            rows = rows[np.isfinite(distance[rows])]
            pairs = np.column_stack([i[rows], -1 - n_walls - f[rows]]).astype(np.int64)
            weights = w[rows]
        out.append((spec, pairs, weights))
    return out


def _params(spec, r: np.ndarray) -> np.ndarray:
    p = np.zeros((len(r), PARAM_COLUMNS))
    p[:, RADIUS], p[:, AREA] = r, math.pi * r ** 2
    p[:, INERTIA] = math.pi * r ** 4 / 4.0
    p[:, POLAR] = 2.0 * p[:, INERTIA]
    p[:, KN], p[:, KS] = spec.normal_stiffness, spec.shear_stiffness
    p[:, TENSILE], p[:, SHEAR] = spec.tensile_strength, spec.shear_strength
    return p


def make(dem, pos: np.ndarray, radius: np.ndarray, material: np.ndarray, names: list[str], wall_point: np.ndarray,
         wall_normal: np.ndarray, facets: tuple) -> dict[str, np.ndarray]:
    """The bonds of the scene's spheres as they are placed: each pair of a bonded material pair whose surfaces
    are at most its `gap` apart (the sphere pairs in pair order), then each sphere glued to a wall (`to =
    "walls"`, in spec, wall and sphere order; the walls' unit normals), then to a facet (`to = "meshes"`, in spec
    and sphere order; `facets`: as _facet_pairs takes them). A bond to a wall or a facet has the fraction of the
    sphere's radius."""
    out = empty()
    if not dem.bonds:
        return out
    pairs, chosen = _sphere_pairs(dem, pos, radius, material, names)
    rows, params = [], []
    for spec, mask in chosen:
        i, j = pairs[mask, 0], pairs[mask, 1]
        rows.append(np.flatnonzero(mask))
        params.append(_params(spec, spec.radius_fraction * np.minimum(radius[i], radius[j])))
    bond_pair = np.zeros((0, 2), np.int64)
    if rows:
        order = np.concatenate(rows)
        keep = np.argsort(order, kind="stable")
        bond_pair, params = pairs[order[keep]], [np.concatenate(params)[keep]]
    for spec, glued in _wall_pairs(dem, pos, radius, material, names, wall_point, wall_normal):
        bond_pair = np.concatenate([bond_pair, glued])
        params.append(_params(spec, spec.radius_fraction * radius[glued[:, 0]]))
    weights = np.zeros((len(bond_pair), 3))
    for spec, glued, anchors in _facet_pairs(dem, pos, radius, material, names, len(wall_point), facets):
        bond_pair = np.concatenate([bond_pair, glued])
        weights = np.concatenate([weights, anchors])
        params.append(_params(spec, spec.radius_fraction * radius[glued[:, 0]]))
    if not len(bond_pair):
        return out
    out["bond_weight"] = np.ascontiguousarray(weights)
    out["bond_pair"] = np.ascontiguousarray(bond_pair, dtype=np.int64)
    out["bond_param"] = np.ascontiguousarray(np.concatenate(params))
    state = np.zeros((len(bond_pair), STATE_COLUMNS))
    state[:, NORMAL:NORMAL + 3] = _normals(pos, out["bond_pair"], np.concatenate([wall_normal.reshape(-1, 3),
                                                                                   facets[3]]))
    out["bond_state"] = state
    out["bond_intact"] = np.ones(len(bond_pair), np.int64)
    return out


def _normals(pos: np.ndarray, pair: np.ndarray, wall_normal: np.ndarray) -> np.ndarray:
    """Each bond's unit normal from its sphere i towards its partner (for a wall or a facet: against its normal;
    wall_normal: the walls' normals, then the facets')."""
    n = np.zeros((len(pair), 3))
    spheres = pair[:, 1] >= 0
    d = pos[pair[spheres, 1]] - pos[pair[spheres, 0]]
    n[spheres] = d / np.linalg.norm(d, axis=1)[:, None]
    n[~spheres] = -wall_normal[-1 - pair[~spheres, 1]]
    return n


def wall_ends(pos: np.ndarray, pair: np.ndarray, wall_point: np.ndarray, wall_normal: np.ndarray) -> np.ndarray:
    """The wall bonds' other ends, in bond order, for drawing: the foot of the sphere's centre on its wall as the
    wall is now (unit normals)."""
    glued = np.flatnonzero((pair[:, 1] < 0) & (-1 - pair[:, 1] < len(wall_point)))
    i, w = pair[glued, 0], -1 - pair[glued, 1]
    height = np.einsum("ij,ij->i", pos[i] - wall_point[w], wall_normal[w])
    return pos[i] - height[:, None] * wall_normal[w]


def loaded_spheres(in_box: np.ndarray, pair: np.ndarray) -> np.ndarray:
    """The spheres a load in a bonded scene acts on: those in its box (`in_box`, free spheres) of the bonded body
    with the most of them there, a body being the spheres joined to each other by bonds (a sphere glued to a
    wall alone is one). A loose grain or a cluster bonded to nothing else is no part of the body, and loaded it
    would fly off."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    n = len(in_box)
    spheres = pair[pair[:, 1] >= 0]
    graph = coo_matrix((np.ones(len(spheres)), (spheres[:, 0], spheres[:, 1])), shape=(n, n))
    _, body = connected_components(graph, directed=False)
    bonded = np.zeros(n, bool)
    bonded[spheres.ravel()] = True
    bonded[pair[:, 0]] = True
    candidates = body[in_box & bonded]
    if not len(candidates):
        return np.zeros(0, np.int64)
    chosen = np.bincount(candidates).argmax()
    return np.flatnonzero(in_box & (body == chosen))


def critical_dt(dem) -> float:
    """The step a bonded sphere needs, per bonded material: its smallest sphere holding BONDS_PER_SPHERE bonds of
    the largest radius its pair allows, in translation (k_n A or k_s A each) and in rotation (k_n I or k_s J, and
    k_s A r^2, the shear force's arm); 2 / omega as for a contact spring. inf without bonds."""
    smallest = smallest_spheres(dem)
    best = math.inf
    for spec in dem.bonds:
        for name in set(spec.materials):
            if name not in smallest:
                continue
            r, density = smallest[name]
            mass = 4.0 / 3.0 * math.pi * r ** 3 * density
            rb = spec.radius_fraction * r
            area, inertia = math.pi * rb ** 2, math.pi * rb ** 4 / 4.0
            k_move = BONDS_PER_SPHERE * max(spec.normal_stiffness, spec.shear_stiffness) * area
            k_turn = BONDS_PER_SPHERE * (max(spec.normal_stiffness, 2.0 * spec.shear_stiffness) * inertia
                                         + spec.shear_stiffness * area * r * r)
            omega = max(math.sqrt(k_move / mass), math.sqrt(k_turn / (0.4 * mass * r * r)))
            best = min(best, 2.0 / omega)
    return best


def elastic_energy(param: np.ndarray, state: np.ndarray, intact: np.ndarray) -> float:
    """The energy the intact bonds' springs hold: F_n^2/2k_nA + |F_s|^2/2k_sA + M_t^2/2k_sJ + |M_b|^2/2k_nI."""
    p, s = param[intact == 1], state[intact == 1]
    return float(np.sum(s[:, NORMAL_FORCE] ** 2 / (2.0 * p[:, KN] * p[:, AREA])
                        + np.sum(s[:, SHEAR_FORCE:SHEAR_FORCE + 3] ** 2, axis=1) / (2.0 * p[:, KS] * p[:, AREA])
                        + s[:, TWIST] ** 2 / (2.0 * p[:, KS] * p[:, POLAR])
                        + np.sum(s[:, BENDING:BENDING + 3] ** 2, axis=1) / (2.0 * p[:, KN] * p[:, INERTIA])))


def summary(intact: np.ndarray, log: np.ndarray, time_at) -> dict:
    """The bonds' count, how many broke, and when the first did (time_at: the time after a number of steps)."""
    return {"count": int(len(intact)), "intact": int(intact.sum()), "broken": int(log[BROKEN]),
            "first_break_time": None if log[FIRST_BREAK] < 0 else float(time_at(int(log[FIRST_BREAK]) + 1))}


def facet_ends(pair: np.ndarray, weight: np.ndarray, n_walls: int, verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """The mesh bonds' other ends, in bond order, for drawing: their anchors on the facets as they are now."""
    glued = np.flatnonzero(-1 - pair[:, 1] >= n_walls)
    f = -1 - n_walls - pair[glued, 1]
    return np.einsum("mk,mkj->mj", weight[glued], verts[tri[f]])
