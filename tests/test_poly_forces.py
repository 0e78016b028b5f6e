"""Force kernels over contact lists: action and reaction, torques, per-row history, facet vertex reactions."""
import numpy as np
import pytest

from dem_solver.contacts import poly_facet, poly_poly
from dem_solver.polyhedra.clip import make_workspace
from dem_solver.polyhedra.drop import square_plate
from dem_solver.polyhedra.rotation import random_quaternion
from dem_solver.polyhedra.shape import PolyhedronSet
from dem_solver.polyhedra.voronoi import voronoi_polyhedron

KN, KS, TAN_PHI, DT = 5e10, 1e10, np.tan(0.5), 1e-6


def rocks_set(n, rng):
    shapes = [voronoi_polyhedron(rng) for _ in range(n)]
    bodies = PolyhedronSet.build(shapes)
    return shapes, bodies


@pytest.mark.parametrize("friction", [True, False])
def test_pair_forces_balance_and_keep_history_per_row(friction):
    rng = np.random.default_rng(8)
    shapes, bodies = rocks_set(3, rng)
    pos = np.array([[0.0, 0.0, 0.0], [0.07, 0.01, 0.0], [0.5, 0.0, 0.0]])
    quat = np.array([random_quaternion(rng) for _ in range(3)])
    bodies.update(pos, quat)
    vel = rng.normal(size=(3, 3)) * 0.1
    omega = rng.normal(size=(3, 3))
    pairs = np.array([[0, 1], [0, 2], [1, 2]], dtype=np.int64)
    rows = 3 if friction else 0
    shear, prev = np.zeros((rows, 3)), np.zeros((rows, 3))
    cache = np.zeros(3, dtype=np.int64)
    force, torque = np.zeros((3, 3)), np.zeros((3, 3))
    touching = poly_poly.add_forces(pairs, bodies.world_vertices, bodies.world_normals, bodies.world_offsets,
                                    bodies.face_start, bodies.face_index, bodies.vbeg, bodies.fbeg, bodies.ibeg,
                                    pos, vel, omega, bodies.radius, KN, KS, TAN_PHI, DT, 1e-12, shear, prev,
                                    cache, force, torque, make_workspace())
    assert touching == 1
    assert np.all(force[2] == 0) and np.all(torque[2] == 0)
    np.testing.assert_allclose(force.sum(axis=0), 0.0, atol=1e-9 * np.abs(force).max())
    # Both forces act at one point: the total moment about the origin vanishes.
    moment = np.cross(pos, force).sum(axis=0) + torque.sum(axis=0)
    np.testing.assert_allclose(moment, 0.0, atol=1e-9 * np.abs(force).max())
    assert force[0] @ (pos[0] - pos[1]) > 0          # pushes the bodies apart
    if friction:
        assert np.any(shear[0] != 0) and not shear[1:].any()
        assert abs(shear[0] @ prev[0]) < 1e-9 * np.linalg.norm(shear[0])   # tangential


def test_facet_forces_and_their_vertex_reactions():
    rng = np.random.default_rng(9)
    shapes, bodies = rocks_set(1, rng)
    pos = np.array([[0.01, -0.02, 0.0]])
    quat = np.array([random_quaternion(rng)])
    bodies.update(pos, quat)
    lowest = bodies.world_vertices[:, 2].min()
    pos[0, 2] -= lowest + 0.004                         # 4 mm into the plate
    bodies.update(pos, quat)
    verts, tri = square_plate()
    normals, offsets = np.empty((len(tri), 5, 3)), np.empty((len(tri), 5))
    poly_facet.facet_planes(verts, tri, poly_facet.edge_directions(verts, tri), 0.05, normals, offsets)
    candidates = np.array([[0, f] for f in range(len(tri))], dtype=np.int64)
    shear, prev = np.zeros((len(tri), 3)), np.zeros((len(tri), 3))
    force, torque = np.zeros((1, 3)), np.zeros((1, 3))
    vertex_force = np.zeros((len(verts), 3))
    footprints = np.zeros((len(tri), 32, 3))
    counts = np.zeros(len(tri), dtype=np.int64)
    touching = poly_facet.add_forces(candidates, bodies.world_vertices, bodies.face_start, bodies.face_index,
                                     bodies.vbeg, bodies.fbeg, bodies.ibeg, pos, np.zeros((1, 3)),
                                     np.zeros((1, 3)), normals, offsets, verts, tri, np.zeros_like(verts), KN, KS,
                                     TAN_PHI, DT, 1e-14, shear, prev, force, torque, vertex_force, footprints,
                                     counts, make_workspace())
    assert touching >= 2 and np.count_nonzero(counts) == touching
    np.testing.assert_allclose(vertex_force.sum(axis=0), -force[0], rtol=1e-12)
    assert force[0, 2] > 0 and abs(force[0, 0]) < 1e-9 * force[0, 2]   # at rest: normal forces only
    # Reactions act at the contact points' projections: their moment about the rock balances its torque.
    moment = np.cross(verts, vertex_force).sum(axis=0)
    arm = np.cross(pos[0], force[0]) + torque[0]
    np.testing.assert_allclose(moment[:2], -arm[:2], rtol=1e-9, atol=1e-9 * force[0, 2])
