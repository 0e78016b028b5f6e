"""Polyhedron-facet rows by shared plane (poly_facet.facet_rows): one cut of the body by the top and bottom planes
its facets share, then each facet's side planes, must give the per-facet overlap up to rounding; facets that are
not exactly coplanar keep the per-facet path."""
import numpy as np
import pytest

from dem_solver.contacts import poly_facet
from dem_solver.laws.volumetric import HISTORY_COLUMNS
from dem_solver.polyhedra.clip import workspace_for
from dem_solver.poly_drop import square_plate
from dem_solver.polyhedra.rotation import quaternion_from_matrix, random_quaternion
from dem_solver.polyhedra.shape import PolyhedronSet
from dem_solver.polyhedra.voronoi import voronoi_polyhedron
from poly_helpers import facet_rows_record, shapes_record

TOL_REL = 1e-12


def planes(verts, tri):
    m = len(tri)
    normals, offsets = poly_facet.region_planes(verts, tri, 0.05)
    plane, count = np.empty(m, np.int64), np.empty(m, np.int64)
    poly_facet.plane_groups(normals, offsets, plane, count, True)
    return normals, offsets, plane, count


def rock(seed, depth, face_down=False):
    """A Voronoi rock at a random orientation (or resting on its largest face, as the press's rock comes to rest),
    its lowest point `depth` below z = 0."""
    rng = np.random.default_rng(seed)
    shape = voronoi_polyhedron(rng)
    bodies = PolyhedronSet.build([shape])
    quat = random_quaternion(rng)
    if face_down:
        n = shape.face_normal[np.argmax([face_area(shape, f) for f in range(shape.n_faces)])]
        u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        body, world = np.array([n, u, np.cross(n, u)]), np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0, -1.0, 0]])
        quat = quaternion_from_matrix(world.T @ body)           # n -> -z
    pos, quat = np.array([[0.013, -0.021, 0.0]]), np.array([quat])
    bodies.update(pos, quat)
    pos[0, 2] -= bodies.world_vertices[:, 2].min() + depth
    bodies.update(pos, quat)
    return bodies


def face_area(shape, f):
    p = shape.vertices[shape.face_index[shape.face_start[f]:shape.face_start[f + 1]]]
    return 0.5 * np.linalg.norm(np.cross(p - p[0], np.roll(p, -1, axis=0) - p[0]).sum(axis=0))


def outputs(m, fill=0.0):
    """hist, weight, footprints, footprint counts, contact: what the row paths write."""
    return [np.full((m, HISTORY_COLUMNS), fill), np.full((m, 3), fill), np.full((m, 32, 3), fill),
            np.zeros(m, np.int64), np.full((m, poly_facet.CONTACT_COLUMNS), fill)]


def both_paths(verts, tri, bodies):
    """(per-facet rows, rows by shared plane with the lone facets' rows from the per-facet path, groups)."""
    normals, offsets, plane, count = planes(verts, tri)
    m = len(tri)
    owner, cand = np.zeros(m, np.int64), np.arange(m, dtype=np.int64)
    ws = workspace_for(bodies.vbeg, bodies.fbeg, poly_facet.PLANES_PER_FACET)
    shapes = shapes_record(bodies)
    start = np.array([0, m], np.int64)
    per_facet = outputs(m)
    per_facet[0][:] = 1e-9                                   # a shear history, carried where still touching
    poly_facet.facet_overlaps(owner, shapes, facet_rows_record(verts, tri, normals, offsets, start, cand, per_facet),
                              TOL_REL, ws)
    grouped = [a.copy() for a in per_facet]
    shared = count[plane] > 1
    for a in grouped:                                        # every shared row must be written again
        a[shared] = -1 if a.dtype == np.int64 else np.nan
    grouped[0][shared] = 1e-9                                # the history they started from
    poly_facet.facet_rows(shapes, facet_rows_record(verts, tri, normals, offsets, start, cand, grouped, plane, count),
                          TOL_REL, ws, poly_facet.plane_workspace(ws))
    return per_facet, grouped, shared


def assert_same_rows(a, b, rows, radius):
    hist, weight, footprint, count, contact = a
    volume, area = contact[rows, 0].max(), contact[rows, 7].max()
    assert volume > 0
    # Both paths place their cut points to rounding of the rock's size, so a part thinner than the rock (a rock
    # resting on a face: 50 nm of 100 mm) carries a larger relative error in either: 1e-12, or that.
    r = max(1e-12, 1e-16 * radius * area / volume)
    np.testing.assert_allclose(b[4][rows, 0], contact[rows, 0], rtol=0, atol=r * volume)
    touching = rows & (contact[:, 0] > 1e-6 * volume)
    np.testing.assert_allclose(b[4][touching, 1:4], contact[touching, 1:4], rtol=0, atol=1e-12 * radius)
    np.testing.assert_array_equal(b[4][touching, 4:7], contact[touching, 4:7])
    np.testing.assert_allclose(b[4][rows, 7], contact[rows, 7], rtol=0, atol=1e-12 * area)
    np.testing.assert_allclose(b[1][touching], weight[touching], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(b[0][rows], hist[rows])       # kept where touching, reset elsewhere
    np.testing.assert_array_equal(b[3][touching], count[touching])
    for c in np.flatnonzero(touching):                       # the same polygon, maybe from another first vertex
        n = count[c]
        p, q = footprint[c, :n], b[2][c, :n]
        shift = int(np.argmin(np.linalg.norm(q - p[0], axis=1)))
        np.testing.assert_allclose(np.roll(q, -shift, axis=0), p, rtol=0, atol=1e-12 * radius)


def test_flat_plate_facets_form_one_plane_group():
    verts, tri = square_plate()
    _, _, plane, count = planes(verts, tri)
    assert np.all(plane == 0) and count[0] == len(tri) and count.sum() == len(tri)


@pytest.mark.parametrize("rebuild", [True, False])
def test_a_lifted_vertex_takes_its_facets_out_of_the_group(rebuild):
    verts, tri = square_plate()
    normals, offsets, plane, count = planes(verts, tri)     # one group
    lifted = 60                                              # an inner vertex, 6 facets around it
    verts[lifted, 2] += 1e-9
    normals, offsets = poly_facet.region_planes(verts, tri, 0.05)
    poly_facet.plane_groups(normals, offsets, plane, count, rebuild)   # afresh, or as a moving plate does
    around = np.any(tri == lifted, axis=1)
    assert around.sum() == 6
    assert np.all(count[plane[around]] == 1) and np.all(plane[around] == np.flatnonzero(around))
    assert np.all(plane[~around] == 0) and count[0] == len(tri) - 6 and count.sum() == len(tri)


@pytest.mark.parametrize("seed,depth,face_down", [(3, 4e-3, False), (5, 4e-3, False), (7, 5e-8, True)])
def test_rows_by_shared_plane_equal_the_per_facet_rows_on_a_flat_plate(seed, depth, face_down):
    verts, tri = square_plate()
    bodies = rock(seed, depth, face_down)
    per_facet, grouped, shared = both_paths(verts, tri, bodies)
    assert shared.all() and np.count_nonzero(per_facet[4][:, 0]) >= (20 if face_down else 4)
    assert_same_rows(per_facet, grouped, shared, bodies.radius[0])


def test_facets_off_the_plane_keep_the_per_facet_path():
    verts, tri = square_plate()
    bodies = rock(3, 4e-3)
    # lift the vertex nearest the deepest point of the rock a little: its facets leave the plate's plane
    deepest = bodies.world_vertices[np.argmin(bodies.world_vertices[:, 2])]
    lifted = int(np.argmin(np.linalg.norm(verts[:, :2] - deepest[:2], axis=1)))
    verts[lifted, 2] += 1e-7
    per_facet, grouped, shared = both_paths(verts, tri, bodies)
    alone = ~shared
    assert alone.sum() == np.any(tri == lifted, axis=1).sum() and per_facet[4][alone, 0].max() > 0
    for a, b in zip(per_facet, grouped):                     # left alone: bit for bit
        np.testing.assert_array_equal(b[alone], a[alone])
    assert_same_rows(per_facet, grouped, shared, bodies.radius[0])
