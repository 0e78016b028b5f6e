"""Shapes and placements shared by the polyhedron tests."""
import numpy as np

from dem_solver import records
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



def shapes_record(bodies: PolyhedronSet, pos, quat, vel, omega, mass, material=None) -> records.Shapes:
    """The contact kernels' record of a set's bodies placed (bodies.update) at pos, quat."""
    material = np.zeros(len(pos), np.int64) if material is None else material
    return records.Shapes(pos=pos, quat=quat, vel=vel, omega=omega, radius=bodies.radius, mass=mass,
                          material=material, body_vertices=bodies.body_vertices, body_normals=bodies.body_normals,
                          body_offsets=bodies.body_offsets, face_start=bodies.face_start,
                          face_index=bodies.face_index, vbeg=bodies.vbeg, fbeg=bodies.fbeg, ibeg=bodies.ibeg,
                          world_vertices=bodies.world_vertices, world_normals=bodies.world_normals,
                          world_offsets=bodies.world_offsets)
