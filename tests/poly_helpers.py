"""Shapes and placements shared by the polyhedron tests."""
import numpy as np

from dem_solver import records
from dem_solver.contacts import poly_facet
from dem_solver.polyhedra.rotation import matrix_from_quaternion, quaternion_from_matrix
from dem_solver.polyhedra.shape import Polyhedron, PolyhedronSet

UNIT_CUBE = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])


def box(lo, hi) -> Polyhedron:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return Polyhedron.from_vertices(lo + UNIT_CUBE * (hi - lo))


def rotation(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def placed(shape: Polyhedron, rot=np.eye(3), position=None):
    """World vertices and planes of `shape` turned by `rot` about its centroid and moved to `position`."""
    q = quaternion_from_matrix(rot @ matrix_from_quaternion(shape.orientation))
    pos = shape.centroid if position is None else np.asarray(position, float)
    return shape.world_vertices(pos, q), *shape.world_planes(pos, q)



def shapes_record(bodies: PolyhedronSet, pos=None, quat=None, vel=None, omega=None, mass=None,
                  material=None) -> records.Shapes:
    """bodies.shapes, with what is not given zero (at rest, unit masses, material 0): the overlap kernels read
    only the world frames."""
    n = len(bodies.vbeg) - 1
    zeros = np.zeros((n, 3))
    return bodies.shapes(zeros if pos is None else pos, np.zeros((n, 4)) if quat is None else quat,
                         zeros if vel is None else vel, zeros if omega is None else omega,
                         np.ones(n) if mass is None else mass,
                         np.zeros(n, np.int64) if material is None else material)


def facet_rows_record(verts, tri, normals, offsets, start, cand, outputs, plane=None, plane_count=None):
    """The polyhedron facet rows' record (start: rows by body; cand: each row's facet) over outputs = [hist,
    weight, footprints, footprint counts, contact]; the facets at rest, of material 0, joined as
    poly_facet.facet_neighbours joins them, each its own plane group unless plane and plane_count are given."""
    m, nf = len(cand), len(tri)
    hist, weight, footprints, counts, contact = outputs
    return records.FacetRows(
        start=start, facet=cand, plane=np.arange(nf) if plane is None else plane,
        plane_count=np.ones(nf, np.int64) if plane_count is None else plane_count, normals=normals,
        offsets=offsets, verts=verts, vert_vel=np.zeros_like(verts), tri=tri,
        neighbours=poly_facet.facet_neighbours(verts, tri), facet_mat=np.zeros(nf, np.int64), hist=hist,
        weight=weight, footprints=footprints, footprint_count=counts, contact=contact, force=np.zeros((m, 3)),
        torque=np.zeros((m, 3)), members=np.empty(m, np.int64), in_patch=np.empty(m, np.bool_))
