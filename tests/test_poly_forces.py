"""Force kernels over contact lists: action and reaction, torques, per-row history, facet vertex reactions."""
import numpy as np
import pytest

from dem_solver import records
from dem_solver.contacts import poly_facet, poly_poly
from dem_solver.laws import table
from dem_solver.laws.volumetric import HISTORY_COLUMNS
from dem_solver.polyhedra.clip import workspace_for
from poly_helpers import facet_rows_record, shapes_record
from dem_solver.poly_drop import square_plate
from dem_solver.polyhedra.rotation import random_quaternion
from dem_solver.polyhedra.shape import PolyhedronSet
from dem_solver.polyhedra.voronoi import voronoi_polyhedron

KN, KS, TAN_PHI, DT = 5e10, 1e10, np.tan(0.5), 1e-6


def law_table():
    """One material pair's row of the volumetric law (laws.table's columns)."""
    params = np.zeros((1, 1, table.N_COLUMNS))
    params[0, 0, table.KN], params[0, 0, table.KS], params[0, 0, table.MU] = KN, KS, TAN_PHI
    return params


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
    pi, pj = np.array([0, 0, 1], dtype=np.int64), np.array([1, 2, 2], dtype=np.int64)
    hist = np.zeros((3 if friction else 0, HISTORY_COLUMNS))
    cache = np.zeros(3, dtype=np.int64)
    pair_force, torque_i, torque_j = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    contact = np.zeros((3, 8))
    shapes = shapes_record(bodies, pos, quat, vel, omega, np.ones(len(pos)))
    pairs = records.PolyPairs(pair_i=pi, pair_j=pj, hist=hist, cache=cache, force=pair_force, torque_i=torque_i,
                              torque_j=torque_j, contact=contact)
    poly_poly.pair_forces(shapes, law_table()[0, 0], DT, 1e-12, pairs,
                          workspace_for(bodies.vbeg, bodies.fbeg, int(np.diff(bodies.fbeg).max())))
    assert np.count_nonzero(contact[:, 0]) == 1 and contact[0, 0] > 0
    force, torque = np.zeros((3, 3)), np.zeros((3, 3))
    for p in range(3):
        force[pi[p]] += pair_force[p]
        force[pj[p]] -= pair_force[p]
        torque[pi[p]] += torque_i[p]
        torque[pj[p]] += torque_j[p]
    assert np.all(force[2] == 0) and np.all(torque[2] == 0)
    # Both forces act at one point: the total moment about the origin vanishes.
    moment = np.cross(pos, force).sum(axis=0) + torque.sum(axis=0)
    np.testing.assert_allclose(moment, 0.0, atol=1e-9 * np.abs(force).max())
    assert force[0] @ (pos[0] - pos[1]) > 0          # pushes the bodies apart
    if friction:
        shear, prev = hist[:, 0:3], hist[:, 3:6]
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
    m = len(tri)
    normals, offsets = poly_facet.region_planes(verts, tri, 0.05)
    owner, cand = np.zeros(m, dtype=np.int64), np.arange(m, dtype=np.int64)
    hist = np.zeros((m, HISTORY_COLUMNS))
    c_weight, footprints = np.zeros((m, 3)), np.zeros((m, 32, 3))
    counts = np.zeros(m, dtype=np.int64)
    contact = np.zeros((m, poly_facet.CONTACT_COLUMNS))
    start = np.array([0, m], dtype=np.int64)
    rows = facet_rows_record(verts, tri, normals, offsets, start, cand, [hist, c_weight, footprints, counts, contact])
    shapes = shapes_record(bodies, pos, quat)
    poly_facet.facet_overlaps(owner, shapes, rows, 1e-14,
                              workspace_for(bodies.vbeg, bodies.fbeg, poly_facet.PLANES_PER_FACET))
    poly_facet.patch_forces(shapes, rows, law_table(), DT)
    c_force, c_torque = rows.force, rows.torque
    touching = np.count_nonzero(contact[:, 0])
    assert touching >= 2 and np.count_nonzero(counts) == touching
    force, torque = np.zeros((1, 3)), np.zeros((1, 3))
    poly_facet.gather(start, c_force, c_torque, force, torque)
    # one contact over the plate's joined facets: k_n times the whole overlap, along the plate's normal
    assert force[0, 2] == pytest.approx(KN * contact[:, poly_facet.VOLUME].sum(), rel=1e-12)
    vertex_force = np.zeros((len(verts), 3))
    for c in range(m):
        for k in range(3):
            vertex_force[tri[c, k]] -= c_weight[c, k] * c_force[c]
    np.testing.assert_allclose(vertex_force.sum(axis=0), -force[0], rtol=1e-12)
    assert force[0, 2] > 0 and abs(force[0, 0]) < 1e-9 * force[0, 2]   # at rest: normal forces only
    # Reactions act at the contact points' projections: their moment about the rock balances its torque.
    moment = np.cross(verts, vertex_force).sum(axis=0)
    arm = np.cross(pos[0], force[0]) + torque[0]
    np.testing.assert_allclose(moment[:2], -arm[:2], rtol=1e-9, atol=1e-9 * force[0, 2])
    # The footprints lie in the plate's plane and cover the contact areas.
    assert np.allclose(footprints[counts > 0][:, :, 2][np.arange(32)[None, :] < counts[counts > 0][:, None]], 0.0)
