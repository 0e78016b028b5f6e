"""Polyhedron geometry: hull faces, exact mass properties, Voronoi grains."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay

from dem_solver.polyhedra.rotation import matrix_from_quaternion
from dem_solver.polyhedra.shape import Polyhedron, PolyhedronSet, mass_properties
from dem_solver.polyhedra.voronoi import voronoi_polyhedron
from poly_helpers import UNIT_CUBE, rotation


def test_unit_cube_mass_properties():
    cube = Polyhedron.from_vertices(UNIT_CUBE)
    assert cube.n_faces == 6
    assert all(np.diff(cube.face_start) == 4)
    assert cube.volume == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(cube.centroid, [0.5, 0.5, 0.5], atol=1e-14)
    np.testing.assert_allclose(cube.inertia, np.eye(3) / 6.0, atol=1e-14)


def test_tetrahedron_full_inertia_tensor():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    volume, centroid, inertia = mass_properties(pts, np.array([0, 3, 6, 9, 12]),
                                                np.array([0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]))
    assert volume == pytest.approx(1 / 6, abs=1e-15)
    np.testing.assert_allclose(centroid, [0.25] * 3, atol=1e-15)
    # About the centroid: integral x^2 dV = 1/160, integral xy dV = -1/480 (from 1/60 and 1/120 about the origin).
    expected = np.full((3, 3), 1 / 480) + np.eye(3) * (2 / 160 - 1 / 480)
    np.testing.assert_allclose(inertia, expected, atol=1e-15)
    tet = Polyhedron.from_vertices(pts)
    np.testing.assert_allclose(np.sort(tet.inertia.diagonal()), np.linalg.eigvalsh(expected), atol=1e-15)


def test_rotated_box_gives_the_rotated_inertia_and_the_principal_frame():
    sides = np.array([0.3, 0.2, 0.1])
    rot = rotation([1, 2, 3], 0.7)
    pts = (UNIT_CUBE * sides - sides / 2) @ rot.T + [1.0, -2.0, 0.5]
    box = Polyhedron.from_vertices(pts)
    v = sides.prod()
    diag = v / 12 * np.array([sides[1] ** 2 + sides[2] ** 2, sides[0] ** 2 + sides[2] ** 2,
                              sides[0] ** 2 + sides[1] ** 2])
    np.testing.assert_allclose(box.centroid, [1.0, -2.0, 0.5], atol=1e-14)
    np.testing.assert_allclose(np.sort(box.inertia.diagonal()), np.sort(diag), rtol=1e-12)
    assert np.count_nonzero(np.abs(box.inertia - np.diag(box.inertia.diagonal())) > 1e-18) == 0
    axes = matrix_from_quaternion(box.orientation)
    np.testing.assert_allclose(axes @ box.inertia @ axes.T, rot @ np.diag(diag) @ rot.T, atol=1e-15)
    np.testing.assert_allclose(box.world_vertices()[np.lexsort(box.world_vertices().T)],
                               pts[np.lexsort(pts.T)], atol=1e-14)


def _check_closed_convex(poly):
    verts = poly.vertices
    for f in range(poly.n_faces):
        idx = poly.face_index[poly.face_start[f]:poly.face_start[f + 1]]
        assert len(idx) >= 3
        n, d = poly.face_normal[f], poly.face_offset[f]
        np.testing.assert_allclose(verts[idx] @ n, d, atol=1e-12)
        assert np.all(verts @ n <= d + 1e-12)
        area = 0.5 * sum(np.cross(verts[idx[k]] - verts[idx[0]], verts[idx[k + 1]] - verts[idx[0]])
                         for k in range(1, len(idx) - 1))
        assert area @ n > 0.0   # counter-clockwise seen from outside


@pytest.mark.parametrize("size", [0.1, (0.1, 0.1, 0.2)])
def test_voronoi_grain_size_and_convexity(size):
    grain = voronoi_polyhedron(np.random.default_rng(3), size=size)
    np.testing.assert_allclose(np.ptp(grain.world_vertices(), axis=0), np.broadcast_to(size, (3,)), rtol=1e-12)
    assert grain.n_faces >= 8
    _check_closed_convex(grain)
    assert grain.volume == pytest.approx(ConvexHull(grain.vertices).volume, rel=1e-12)
    # Centroid and inertia against an independent decomposition (Delaunay tetrahedra about their own centroids).
    tets = grain.vertices[Delaunay(grain.vertices).simplices]
    vol = np.abs(np.einsum("ij,ij->i", tets[:, 1] - tets[:, 0],
                           np.cross(tets[:, 2] - tets[:, 0], tets[:, 3] - tets[:, 0]))) / 6
    np.testing.assert_allclose((vol[:, None] * tets.mean(axis=1)).sum(0) / vol.sum(), 0.0, atol=1e-15)
    s = tets.sum(axis=1)
    second = sum(v / 20 * (np.einsum("ki,kj->ij", t, t) + np.outer(q, q)) for v, t, q in zip(vol, tets, s))
    np.testing.assert_allclose(grain.inertia, np.trace(second) * np.eye(3) - second, rtol=1e-10, atol=1e-18)


def test_voronoi_reproducible_from_seed():
    a = voronoi_polyhedron(np.random.default_rng(42))
    b = voronoi_polyhedron(np.random.default_rng(42))
    c = voronoi_polyhedron(np.random.default_rng(43))
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.face_index, b.face_index)
    assert a.volume == b.volume
    assert len(a.vertices) != len(c.vertices) or not np.allclose(a.vertices, c.vertices)


def test_polyhedron_set_world_update_matches_the_shapes():
    rng = np.random.default_rng(5)
    shapes = [voronoi_polyhedron(rng), Polyhedron.from_vertices(UNIT_CUBE)]
    bodies = PolyhedronSet.build(shapes)
    pos = np.array([[0.1, 0.2, 0.3], [-1.0, 0.0, 2.0]])
    quat = np.array([shapes[0].orientation, [0.5, 0.5, 0.5, 0.5]])
    bodies.update(pos, quat)
    for b, s in enumerate(shapes):
        sl = slice(bodies.vbeg[b], bodies.vbeg[b + 1])
        np.testing.assert_allclose(bodies.world_vertices[sl], s.world_vertices(pos[b], quat[b]), atol=1e-15)
        n, d = s.world_planes(pos[b], quat[b])
        np.testing.assert_allclose(bodies.world_normals[bodies.fbeg[b]:bodies.fbeg[b + 1]], n, atol=1e-15)
        np.testing.assert_allclose(bodies.world_offsets[bodies.fbeg[b]:bodies.fbeg[b + 1]], d, atol=1e-15)
        fs = bodies.face_start[bodies.fbeg[b] + b:bodies.fbeg[b + 1] + b + 1]
        np.testing.assert_array_equal(fs, s.face_start)
