"""The `footprint` mapping: each contact force spread over its footprint on the FE surface with the contact's own
pressure.

A contact's footprint is a disc (for a sphere: the Hertz contact circle, radius a, centred at the contact point,
in the plane normal to the contact normal), taken as the regular polygon of equal area, or the polygon itself
where the DEM has one (a polyhedron's overlap where it meets the facet plane). Each FE surface triangle
under it is projected onto the disc's plane, the polygon is clipped by it, the clipped piece is cut into a fan of
triangles, and a degree-2 rule on each (exact for the 6-node shape functions times a linear traction)
integrates the traction with the shape functions of all the face's nodes. On a disc the pressure is Hertz's,
p0 sqrt(1 - r^2/a^2) (a linear-law sphere's too, over its overlap circle): each fan triangle is cut into 16 for
it. On a polygon it is the volumetric law's k_n d(x), linear in the depth d of a flat face under the facet: the
linear traction below with its resultant at the overlap's centroid. Where the disc overhangs the surface,
or the surface curves, the quadrature weights are corrected by the smallest linear traction variation that
makes the resultant act at the contact point again, so total force and total moment are exact (as for a point
load), and the stress under a contact converges under mesh refinement, which a point load's never does.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .surface import FeSurface, conservation, triangle_shape_functions
from .vertex import VertexMapping

NAME = "footprint"
DOC = ("each contact's force as its own pressure over its contact circle (Hertz) or polygon: stresses under "
       "contacts converge; one-way only")
NEEDS_CONTACTS = True
# A contact point lies on the FE surface to the DEM's precision only: this fraction of the surface's size.
TOLERANCE = 1e-3

# Degree-2 rule on a triangle: barycentric points and weights (sum 1).
_RULE_POINTS = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])
_RULE_WEIGHTS = np.full(3, 1 / 3)


def _subdivided_rule(levels: int) -> tuple[np.ndarray, np.ndarray]:
    """The degree-2 rule on the 4^levels triangles of a triangle cut at its edges' midpoints, levels times."""
    triangles = [np.eye(3)]
    for _ in range(levels):
        finer = []
        for t in triangles:
            ab, bc, ca = (t[0] + t[1]) / 2, (t[1] + t[2]) / 2, (t[2] + t[0]) / 2
            finer += [np.stack(c) for c in ((t[0], ab, ca), (ab, t[1], bc), (ca, bc, t[2]), (ab, bc, ca))]
        triangles = finer
    points = np.concatenate([_RULE_POINTS @ t for t in triangles])
    return points, np.tile(_RULE_WEIGHTS, len(triangles)) / len(triangles)


# Hertz's pressure has an infinite slope at the disc's rim: a finer rule there.
_DISC_POINTS, _DISC_WEIGHTS = _subdivided_rule(2)


def _cross2(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def _frame(normal: np.ndarray):
    n = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1), n


def _clip(polygon: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of a convex 2-D polygon left of the directed line a -> b."""
    if len(polygon) == 0:
        return polygon
    d = b - a
    side = d[0] * (polygon[:, 1] - a[1]) - d[1] * (polygon[:, 0] - a[0])
    out = []
    n = len(polygon)
    for i in range(n):
        p, q = polygon[i], polygon[(i + 1) % n]
        sp_, sq = side[i], side[(i + 1) % n]
        if sp_ >= 0:
            out.append(p)
        if (sp_ >= 0) != (sq >= 0):
            out.append(p + (q - p) * (sp_ / (sp_ - sq)))
    return np.array(out) if out else np.zeros((0, 2))


@dataclass
class FootprintMapping:
    surface: FeSurface
    tolerance: float
    sides: int = 48
    hertz: bool = True          # a disc's pressure: Hertz's (a sphere's contact), else uniform (a pad of pressure)

    @classmethod
    def build(cls, fe_coords: np.ndarray, fe_triangles: np.ndarray, tolerance: float | None = None,
              sides: int = 48, hertz: bool = True) -> "FootprintMapping":
        surface = FeSurface(fe_coords, fe_triangles)
        return cls(surface, 1e-9 * surface.size if tolerance is None else tolerance, sides, hertz)

    def _unit_polygon(self) -> np.ndarray:
        angles = 2 * np.pi * np.arange(self.sides) / self.sides
        # Radius of the regular polygon with the circle's area.
        scale = np.sqrt(2 * np.pi / (self.sides * np.sin(2 * np.pi / self.sides)))
        return scale * np.column_stack([np.cos(angles), np.sin(angles)])

    def quadrature(self, point, radius, normal, polygon=None):
        """Surface triangles (q,), barycentric coordinates (q, 3) and weights (q,) (summing to 1) of one
        footprint, the weighted points' centroid at `point`. polygon: the footprint's corners (k >= 3, 3), a
        convex polygon around the point; without, the disc of `radius`."""
        s = self.surface
        tri0, bary0, _ = s.place(point[None], self.tolerance, "contact point")
        has_polygon = polygon is not None and len(polygon) >= 3
        if radius <= 0.0 and not has_polygon:
            return tri0, bary0, np.ones(1)
        normal = s.normals[tri0[0]] if not np.any(normal) else np.asarray(normal, float)
        e1, e2, n = _frame(normal)
        facing = np.sign(np.dot(s.normals[tri0[0]], n)) or 1.0
        if has_polygon:
            rel = np.asarray(polygon, float) - point
            disc = np.column_stack([rel @ e1, rel @ e2])
            if sum(_cross2(disc[i], disc[(i + 1) % len(disc)]) for i in range(len(disc))) < 0.0:
                disc = disc[::-1]          # counter-clockwise about n, as the clipping expects
            radius = float(np.linalg.norm(disc, axis=1).max())
            if radius <= 0.0:
                return tri0, bary0, np.ones(1)
        else:
            disc = radius * self._unit_polygon()
            hertz_radius = radius
        shaped = self.hertz and not has_polygon
        rule_points, rule_weights = (_DISC_POINTS, _DISC_WEIGHTS) if shaped else (_RULE_POINTS, _RULE_WEIGHTS)
        near = np.asarray(s.tree.query_ball_point(point, radius * 1.1 + s.reach.max()), dtype=np.int64)
        near = near[facing * (s.normals[near] @ n) > 0.2]
        tris, barys, weights = [], [], []
        for t in near:
            corners = np.stack([s.a[t], s.b[t], s.c[t]]) - point
            flat = np.column_stack([corners @ e1, corners @ e2])
            area2 = _cross2(flat[1] - flat[0], flat[2] - flat[0])
            if abs(area2) < 1e-14 * radius ** 2:
                continue
            order = [0, 1, 2] if area2 > 0 else [0, 2, 1]
            piece = disc
            for i in range(3):
                piece = _clip(piece, flat[order[i]], flat[order[(i + 1) % 3]])
                if len(piece) < 3:
                    break
            if len(piece) < 3:
                continue
            # Affine map 2-D -> barycentric coordinates of the (projected) triangle.
            T = np.column_stack([flat[1] - flat[0], flat[2] - flat[0]])
            Tinv = np.linalg.inv(T)
            for k in range(1, len(piece) - 1):
                fan = np.stack([piece[0], piece[k], piece[k + 1]])
                sub_area = 0.5 * abs(_cross2(fan[1] - fan[0], fan[2] - fan[0]))
                if sub_area == 0.0:
                    continue
                q2 = rule_points @ fan                                        # (q, 2)
                lb = (q2 - flat[0]) @ Tinv.T                                  # (q, 2): weights of corners 1, 2
                bary = np.clip(np.column_stack([1 - lb.sum(axis=1), lb]), 0.0, 1.0)
                bary /= bary.sum(axis=1, keepdims=True)
                tris.append(np.full(len(q2), t))
                barys.append(bary)
                pressure = (np.sqrt(np.maximum(0.0, 1.0 - (q2 ** 2).sum(axis=1) / hertz_radius ** 2)) if shaped
                            else 1.0)
                weights.append(sub_area * rule_weights * pressure)
        if not tris:
            return tri0, bary0, np.ones(1)
        tri = np.concatenate(tris)
        bary = np.vstack(barys)
        w = np.concatenate(weights)
        # Smallest linear variation of the traction (weights w * (1 + G.lam)) that puts the resultant at the
        # contact point: sum w' (x - point) = 0 with sum w' unchanged.
        rel = s.point_on(tri, bary) - point
        G = np.column_stack([np.ones(len(w)), rel / radius])
        rhs = -np.r_[0.0, (w @ rel) / radius]
        lam = np.linalg.lstsq((G * w[:, None]).T @ G, rhs, rcond=1e-12)[0]
        w = w * (1.0 + G @ lam)
        return tri, bary, w / w.sum()

    def forces_to_fe(self, points: np.ndarray, forces: np.ndarray, radii: np.ndarray,
                     normals: np.ndarray | None = None, polygon_start: np.ndarray | None = None,
                     polygon_points: np.ndarray | None = None) -> np.ndarray:
        """FE nodal loads (n_fe_nodes, 3) of contact forces (nc, 3) acting on the surface at points (nc, 3)
        over footprints of radii (nc,) normal to normals (nc, 3; zero rows or None: the surface normal).
        Footprint polygons, where there are: contact c's corners are polygon_points[polygon_start[c]:
        polygon_start[c + 1]] (fewer than 3: its disc)."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        forces = np.atleast_2d(np.asarray(forces, dtype=float))
        radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(points),))
        normals = np.zeros_like(points) if normals is None else np.atleast_2d(np.asarray(normals, float))
        s = self.surface
        out = np.zeros((len(s.coords), 3))
        n_nodes = s.n_nodes_per_triangle
        for c, (p, f, r, nrm) in enumerate(zip(points, forces, radii, normals)):
            polygon = None if polygon_start is None else polygon_points[polygon_start[c]:polygon_start[c + 1]]
            tri, bary, w = self.quadrature(p, float(r), nrm, polygon)
            phi = triangle_shape_functions(bary, n_nodes) * w[:, None]       # (q, nodes)
            np.add.at(out, s.triangles[tri].ravel(), (phi.ravel()[:, None] * f[None, :]))
        return out

    def conservation(self, points, forces, fe_force) -> tuple[float, float]:
        return conservation(np.atleast_2d(points), np.atleast_2d(forces), self.surface.coords, fe_force)


@dataclass
class ContactFootprints:
    """The coupling's footprint mapping: forces from the DEM's contacts of the window's last step, the
    displacements back through the vertex mapping H."""
    footprints: FootprintMapping
    vertices: VertexMapping

    def loads(self, vertex_force: np.ndarray, dem_reply) -> tuple[np.ndarray, np.ndarray, float, float]:
        contact_force = np.array(dem_reply["contact_force"])
        # The FE body is solved in its own frame: contact points without the rigid motion.
        points = np.array(dem_reply["contact_point_body"])
        fe_force = self.footprints.forces_to_fe(points, contact_force, np.array(dem_reply["contact_radius"]),
                                                np.array(dem_reply["contact_normal"]),
                                                np.array(dem_reply["contact_polygon_start"]),
                                                np.array(dem_reply["contact_polygon_body"]))
        return (contact_force, fe_force) + self.footprints.conservation(points, contact_force, fe_force)

    def displacements_to_dem(self, fe_displacement: np.ndarray) -> np.ndarray:
        return self.vertices.displacements_to_dem(fe_displacement)

    def vertex_forces_to_fe(self, vertex_force: np.ndarray) -> np.ndarray:
        return self.vertices.vertex_forces_to_fe(vertex_force)


def for_coupling(dem_vertices, fe_coords, fe_triangles, tolerance: float, size: float,
                 fe_facets: bool = False) -> ContactFootprints:
    """fe_facets (whether the DEM's facets are the FE surface's own) makes no difference: the footprints are
    integrated over the FE faces themselves, with their 3 or 6 shape functions."""
    return ContactFootprints(FootprintMapping.build(fe_coords, fe_triangles, TOLERANCE * size),
                             VertexMapping.build(dem_vertices, fe_coords, fe_triangles, tolerance))

