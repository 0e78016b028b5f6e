"""Polyhedron contacts: exact overlaps of boxes, the facet plate, degenerate configurations."""
import math

import numpy as np
import pytest

from dem_solver.contacts import poly_facet, poly_poly, poly_sphere, poly_wall
from dem_solver.laws.volumetric import contact_force
from dem_solver.polyhedra.clip import make_workspace
from dem_solver.polyhedra.rotation import matrix_from_quaternion, random_quaternion
from dem_solver.polyhedra.voronoi import voronoi_polyhedron
from poly_helpers import box, placed, rotation

WS = make_workspace()
TOL = 1e-12


def pair(a, b, cache=None):
    va, na, da, shape_a = a
    vb, nb, db, _ = b
    cache = np.zeros(1, dtype=np.int64) if cache is None else cache
    return poly_poly.overlap(WS, va, shape_a.face_start, shape_a.face_index, na, da, vb, nb, db, TOL, cache, 0)


def body(shape, rot=np.eye(3), position=None):
    return (*placed(shape, rot, position), shape)


def test_two_unit_cubes_with_a_known_offset():
    offset = np.array([0.3, 0.2, 0.1])
    v, cx, cy, cz, nx, ny, nz, area = pair(body(box([0, 0, 0], [1, 1, 1])), body(box(offset, offset + 1)))
    assert v == pytest.approx(0.7 * 0.8 * 0.9, abs=1e-12)
    np.testing.assert_allclose([cx, cy, cz], (offset + 1) / 2, atol=1e-12)
    grad = -np.array([0.8 * 0.9, 0.7 * 0.9, 0.7 * 0.8])   # -dV/d(offset of A): out of B into A
    np.testing.assert_allclose([nx, ny, nz], grad / np.linalg.norm(grad), atol=1e-12)
    assert area == pytest.approx(np.linalg.norm(grad), abs=1e-12)


def test_cubes_with_coplanar_faces():
    v, cx, cy, cz, nx, ny, nz, _ = pair(body(box([0, 0, 0], [1, 1, 1])), body(box([0.25, 0, 0], [1.25, 1, 1])))
    assert v == pytest.approx(0.75, abs=1e-12)
    np.testing.assert_allclose([cx, cy, cz], [0.625, 0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose([nx, ny, nz], [-1, 0, 0], atol=1e-12)


def test_rotated_cubes_against_a_wall():
    cube = box([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5])
    h = 0.2
    # Edge down (45 degrees about x): the part below the plane is a triangular prism of cross-section h^2.
    verts, _, _ = placed(cube, rotation([1, 0, 0], math.pi / 4), [0.3, -0.1, 0.0])
    lowest = verts[:, 2].min()
    v, cx, cy, cz, area = poly_wall.overlap(WS, verts, cube.face_start, cube.face_index,
                                            np.array([0, 0, lowest + h]), np.array([0, 0, 1.0]), TOL)
    assert v == pytest.approx(h * h, abs=1e-12)
    np.testing.assert_allclose([cx, cy, cz], [0.3, -0.1, lowest + 2 * h / 3], atol=1e-12)
    assert area == pytest.approx(2 * h, abs=1e-12)
    # Vertex down (body diagonal vertical): a corner tetrahedron with legs h*sqrt(3), centroid 3h/4 up.
    diag = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    axis = np.cross(diag, [0, 0, -1])
    rot = rotation(axis, math.acos(-diag[2]))
    verts, _, _ = placed(cube, rot, [0.0, 0.0, 0.0])
    low = np.argmin(verts[:, 2])
    v, cx, cy, cz, _ = poly_wall.overlap(WS, verts, cube.face_start, cube.face_index,
                                         np.array([0, 0, verts[low, 2] + h]), np.array([0, 0, 1.0]), TOL)
    assert v == pytest.approx((h * math.sqrt(3)) ** 3 / 6, abs=1e-12)
    np.testing.assert_allclose([cx, cy, cz], verts[low] + [0, 0, 0.75 * h], atol=1e-12)


def plate(n=10, side=0.3, jitter=0.0, seed=0):
    """A flat plate at z = 0 cut into 2 n^2 triangles, optionally with its interior nodes moved in the plane."""
    g = np.linspace(-side / 2, side / 2, n + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    verts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    if jitter:
        inner = (np.abs(verts[:, 0]) < side / 2 - 1e-9) & (np.abs(verts[:, 1]) < side / 2 - 1e-9)
        verts[inner, :2] += np.random.default_rng(seed).uniform(-jitter, jitter, (inner.sum(), 2)) * side / n
    tri = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
            tri += [[a, b, c], [a, c, d]] if (i + j) % 2 else [[a, b, d], [b, c, d]]
    return verts, np.array(tri, dtype=np.int64)


def facet_overlaps(shape, verts, pverts, tri, depth):
    normals, offsets = poly_facet.region_planes(pverts, tri, depth)
    footprint = np.empty((64, 3))
    rows = []
    for f in range(len(tri)):
        v, cx, cy, cz, area, m = poly_facet.overlap(WS, verts, shape.face_start, shape.face_index,
                                                    normals[f], offsets[f], TOL, footprint)
        assert np.all(np.isfinite([v, cx, cy, cz, area]))
        rows.append((v, cx, cy, cz, area, footprint[:m].copy()))
    return rows, normals


@pytest.mark.parametrize("jitter", [0.0, 0.4])
def test_facet_plate_overlaps_add_up_to_the_volume_below_the_plate(jitter):
    rock = voronoi_polyhedron(np.random.default_rng(7))
    pverts, tri = plate(jitter=jitter)
    verts, _, _ = placed(rock, rotation([1, 1, 0], 0.3), [0.013, -0.021, 0.0])
    verts[:, 2] -= verts[:, 2].min() + 0.012        # 12 mm into the plate
    rows, normals = facet_overlaps(rock, verts, pverts, tri, depth=0.05)
    np.testing.assert_allclose(normals[:, 0], np.tile([0, 0, 1.0], (len(tri), 1)), atol=1e-15)
    v_wall, wx, wy, wz, a_wall = poly_wall.overlap(WS, verts, rock.face_start, rock.face_index,
                                                   np.zeros(3), np.array([0, 0, 1.0]), TOL)
    volumes = np.array([r[0] for r in rows])
    assert np.count_nonzero(volumes) > 3
    assert volumes.sum() == pytest.approx(v_wall, rel=1e-12)
    moment = sum(r[0] * np.array(r[1:4]) for r in rows)
    np.testing.assert_allclose(moment / volumes.sum(), [wx, wy, wz], atol=1e-12)
    assert sum(r[4] for r in rows) == pytest.approx(a_wall, rel=1e-12)
    for v, *_, area, fp in rows:
        if v > 0:
            np.testing.assert_allclose(fp[:, 2], 0.0, atol=1e-12)     # footprint lies in the facet plane
            shoelace = 0.5 * np.sum(fp[:, 0] * np.roll(fp[:, 1], -1) - np.roll(fp[:, 0], -1) * fp[:, 1])
            assert shoelace == pytest.approx(area, rel=1e-9, abs=1e-15)   # counter-clockwise about +z


def test_facet_depth_stops_the_prism_and_a_deep_centre_is_still_pushed_out():
    cube = box([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5])
    verts, _, _ = placed(cube, np.eye(3), [0.0, 0.0, -0.3])   # centre below the plane, top 0.2 above it
    pverts = np.array([[-2, -2, 0], [2, -2, 0], [0, 3, 0.0]])
    tri = np.array([[0, 1, 2]])
    rows, normals = facet_overlaps(cube, verts, pverts, tri, depth=0.5)
    v, cx, cy, cz, area, fp = rows[0]
    assert v == pytest.approx(0.5, abs=1e-12)          # z from -0.5 to 0: the whole depth that the cube reaches
    assert cz == pytest.approx(-0.25, abs=1e-12)
    assert normals[0, 0, 2] == 1.0 and len(fp) == 4


def test_separating_plane_is_cached_and_dropped_when_bodies_meet():
    a = box([0, 0, 0], [1, 1, 1])
    cache = np.zeros(1, dtype=np.int64)
    assert pair(body(a), body(box([1.5, 0, 0], [2.5, 1, 1])), cache)[0] == 0.0
    assert cache[0] != 0
    assert pair(body(a), body(box([1.2, 0.1, 0], [2.2, 1.1, 1])), cache)[0] == 0.0   # the cached plane still works
    v = pair(body(a), body(box([0.9, 0, 0], [1.9, 1, 1])), cache)[0]
    assert v == pytest.approx(0.1, abs=1e-12) and cache[0] == 0


def _finite_contact(result):
    assert np.all(np.isfinite(result))
    v, *_ = result
    f = contact_force(v, 0.0, *(result[4:7] if len(result) == 8 else (0.0, 0.0, 1.0)), 0.1, 0.0, 0.0, 1.0, 5e10,
                      1e10, 0.5, 0.0, 1.0, 1e-6, np.zeros((1, 6)), 0)
    assert np.all(np.isfinite(f))
    return v


def test_degenerate_touching_and_coplanar_faces():
    a = body(box([0, 0, 0], [1, 1, 1]))
    assert _finite_contact(pair(a, body(box([0, 0, 1], [1, 1, 2])))) == 0.0            # face on face
    assert _finite_contact(pair(a, body(box([0.5, 0.5, 1], [1.5, 1.5, 2])))) == 0.0    # partly face on face
    assert _finite_contact(pair(a, body(box([0, 0, 0], [1, 1, 1])))) == pytest.approx(1.0, abs=1e-12)  # identical
    assert _finite_contact(pair(a, body(box([1, 1, 1], [2, 2, 2])))) == 0.0            # corner on corner


def test_degenerate_vertex_on_face_and_edge_on_edge():
    a = body(box([0, 0, 0], [1, 1, 1]))
    cube = box([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5])
    diag = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    rot = rotation(np.cross(diag, [0, 0, -1]), math.acos(-diag[2]))
    vertex_down = body(cube, rot, [0.5, 0.5, 1 + math.sqrt(3) / 2])        # its lowest vertex on a's top face
    assert _finite_contact(pair(a, vertex_down)) == pytest.approx(0.0, abs=1e-15)
    assert _finite_contact(pair(vertex_down, a)) == pytest.approx(0.0, abs=1e-15)
    # Edge on edge: a cube turned 45 degrees about x (top edge along x) under one turned about y (bottom edge
    # along y); sunk by delta, the overlap is the tetrahedron spanned by the two crossing edges, 2 delta^3 / 3.
    half_diag = math.sqrt(0.5)
    lower = body(cube, rotation([1, 0, 0], math.pi / 4), [0.0, 0.0, 0.0])
    def upper(delta):
        return body(cube, rotation([0, 1, 0], math.pi / 4), [0.0, 0.0, 2 * half_diag - delta])
    assert _finite_contact(pair(lower, upper(0.0))) == 0.0
    for delta in (1e-3, 1e-6):
        result = pair(lower, upper(delta))
        assert _finite_contact(result) == pytest.approx(2 * delta ** 3 / 3, rel=1e-6)
        np.testing.assert_allclose(result[1:4], [0, 0, half_diag - 0.5 * delta], atol=1e-12)
        np.testing.assert_allclose(result[4:7], [0, 0, -1], atol=1e-9)


def test_overlaps_of_1e_minus_15_of_the_volume():
    cube = box([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5])
    diag = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    rot = rotation(np.cross(diag, [0, 0, -1]), math.acos(-diag[2]))
    target = 1e-15
    h = (6 * target) ** (1 / 3) / math.sqrt(3)      # corner tetrahedron of volume 1e-15
    verts, n, d = placed(cube, rot, [0.0, 0.0, 0.0])
    wall = np.array([0, 0, verts[:, 2].min() + h])
    v, *c, area = poly_wall.overlap(WS, verts, cube.face_start, cube.face_index, wall, np.array([0, 0, 1.0]), TOL)
    assert v == pytest.approx(target, rel=1e-6)
    assert np.all(np.isfinite(c)) and area > 0
    ground = body(box([-1, -1, -1], [1, 1, 0]))
    moved = (verts - [0, 0, wall[2]], n, d - n[:, 2] * wall[2], cube)
    result = pair(moved, ground)
    assert _finite_contact(result) == pytest.approx(target, rel=1e-6)
    np.testing.assert_allclose(result[4:7], [0, 0, 1], atol=1e-9)
    # A face sunk by 1e-15 of the size lies within the tolerance: no overlap, no noise.
    flat = body(box([0, 0, -1e-15], [1, 1, 1]))
    assert _finite_contact(pair(flat, ground)) == 0.0


def test_random_pairs_are_symmetric_and_bounded():
    rng = np.random.default_rng(11)
    rocks = [voronoi_polyhedron(rng) for _ in range(4)]
    hits = 0
    for trial in range(60):
        i, j = rng.choice(4, 2, replace=False)
        a = body(rocks[i], matrix_from_quaternion(random_quaternion(rng)), [0, 0, 0])
        b = body(rocks[j], matrix_from_quaternion(random_quaternion(rng)), rng.uniform(-0.08, 0.08, 3))
        ab, ba = pair(a, b), pair(b, a)
        assert np.all(np.isfinite(ab)) and np.all(np.isfinite(ba))
        assert ab[0] == pytest.approx(ba[0], rel=1e-10, abs=1e-18)
        assert ab[0] <= min(rocks[i].volume, rocks[j].volume) * (1 + 1e-12)
        if ab[0] > 1e-9:
            hits += 1
            np.testing.assert_allclose(ab[1:4], ba[1:4], atol=1e-12)
            np.testing.assert_allclose(ab[4:7], -np.array(ba[4:7]), atol=1e-9)
            assert ab[7] == pytest.approx(ba[7], rel=1e-9)
    assert hits > 20


def test_random_overlap_against_monte_carlo():
    rng = np.random.default_rng(2)
    ra, rb = voronoi_polyhedron(rng), voronoi_polyhedron(rng)
    a, b = body(ra, np.eye(3), [0, 0, 0]), body(rb, rotation([0, 1, 1], 1.0), [0.03, 0.02, -0.01])
    v, cx, cy, cz, *_ = pair(a, b)
    pts = rng.uniform(-0.1, 0.1, (400_000, 3))
    inside = np.all(pts @ a[1].T <= a[2], axis=1) & np.all(pts @ b[1].T <= b[2], axis=1)
    v_mc = inside.mean() * 0.2 ** 3
    assert v == pytest.approx(v_mc, rel=0.02)
    np.testing.assert_allclose([cx, cy, cz], pts[inside].mean(axis=0), atol=1e-3)


def test_sphere_on_a_face_is_the_exact_cap_and_finite_everywhere():
    cube = box([0, 0, 0], [1, 1, 1])
    verts, n, d = placed(cube)
    r, h = 0.2, 0.05
    v, cx, cy, cz, nx, ny, nz = poly_sphere.overlap(verts, cube.face_start, cube.face_index, n, d,
                                                    np.array([0.5, 0.5, 1 + r - h]), r)
    assert v == pytest.approx(math.pi * h * h * (3 * r - h) / 3, rel=1e-12)
    np.testing.assert_allclose([nx, ny, nz], [0, 0, -1], atol=1e-15)
    assert 1 - h < cz < 1
    for centre in ([0.5, 0.5, 1.0], [1.1, 1.1, 1.1], [1.1, 0.5, 1.1], [0.5, 0.5, 0.5], [1.0, 1.0, 1.0]):
        result = poly_sphere.overlap(verts, cube.face_start, cube.face_index, n, d, np.array(centre), r)
        assert np.all(np.isfinite(result)) and result[0] > 0
    far = poly_sphere.overlap(verts, cube.face_start, cube.face_index, n, d, np.array([1.2, 1.2, 1.2]), r)
    assert far[0] == 0.0
