"""Convex polyhedra as arrays: geometry in the principal body frame, exact mass properties, world update.

Body frame: origin at the centroid, axes along the principal axes of inertia (a right-handed frame), so the
body-frame inertia tensor is diagonal; the kernels nevertheless take the full 3x3 tensor. Faces are CSR lists
of vertex indices, counter-clockwise seen from outside, with planes n.x = d (n outward, unit).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import records
from .rotation import quaternion_from_matrix, rotation_matrix


@dataclass
class Polyhedron:
    vertices: np.ndarray      # (nv, 3) body frame, m
    face_start: np.ndarray    # (nf + 1,) int64
    face_index: np.ndarray    # (sum of face sizes,) int64, vertex indices
    face_normal: np.ndarray   # (nf, 3) outward unit normals, body frame
    face_offset: np.ndarray   # (nf,) n.x = d for points of the face, m
    volume: float             # m^3
    inertia: np.ndarray       # (3, 3) body-frame inertia tensor per unit density, m^5 (diagonal)
    centroid: np.ndarray      # (3,) where the input geometry had its centroid, m
    orientation: np.ndarray   # (4,) quaternion taking the body frame to the input geometry's frame

    @property
    def n_faces(self) -> int:
        return len(self.face_start) - 1

    @property
    def radius(self) -> float:
        """Bounding-sphere radius about the centroid."""
        return float(np.max(np.linalg.norm(self.vertices, axis=1)))

    def world_vertices(self, position=None, quaternion=None) -> np.ndarray:
        rot = np.empty((3, 3))
        rotation_matrix(np.asarray(self.orientation if quaternion is None else quaternion, dtype=float), rot)
        pos = self.centroid if position is None else np.asarray(position, dtype=float)
        return self.vertices @ rot.T + pos

    def world_planes(self, position=None, quaternion=None) -> tuple[np.ndarray, np.ndarray]:
        rot = np.empty((3, 3))
        rotation_matrix(np.asarray(self.orientation if quaternion is None else quaternion, dtype=float), rot)
        pos = self.centroid if position is None else np.asarray(position, dtype=float)
        normals = self.face_normal @ rot.T
        return normals, self.face_offset + normals @ pos

    @classmethod
    def from_vertices(cls, points, coplanar_tol: float = 1e-9) -> "Polyhedron":
        """The convex hull of the points (coplanar hull triangles merged into polygon faces)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        scale = float(np.max(np.ptp(points, axis=0)))
        faces, normals, offsets = _hull_faces(points, coplanar_tol, scale)
        used = np.unique(np.concatenate(faces))
        renumber = -np.ones(len(points), dtype=np.int64)
        renumber[used] = np.arange(len(used))
        pts = points[used]
        faces = [renumber[f] for f in faces]
        face_start = np.zeros(len(faces) + 1, dtype=np.int64)
        face_start[1:] = np.cumsum([len(f) for f in faces])
        face_index = np.concatenate(faces).astype(np.int64)
        volume, centroid, inertia = mass_properties(pts, face_start, face_index)
        moments, axes = np.linalg.eigh(inertia)
        if np.linalg.det(axes) < 0.0:
            axes[:, 2] = -axes[:, 2]
        body = (pts - centroid) @ axes
        body_normals = normals @ axes
        body_offsets = offsets - normals @ centroid
        return cls(vertices=body, face_start=face_start, face_index=face_index, face_normal=body_normals,
                   face_offset=body_offsets, volume=volume, inertia=np.diag(moments), centroid=centroid,
                   orientation=quaternion_from_matrix(axes))


def _hull_faces(points, coplanar_tol, scale):
    # scipy.spatial on first use: importing it costs a sphere scene's solver 0.3 s of start-up for nothing
    from scipy.spatial import ConvexHull
    hull = ConvexHull(points)
    groups: list[list[int]] = []
    planes = np.empty((len(hull.equations), 4))
    n_planes = 0
    for simplex, eq in zip(hull.simplices, hull.equations):
        # the first plane this hull triangle lies in, if any (coplanar triangles make one polygon face)
        same = np.flatnonzero((np.linalg.norm(planes[:n_planes, :3] - eq[:3], axis=1) < coplanar_tol)
                              & (np.abs(planes[:n_planes, 3] - eq[3]) < coplanar_tol * scale))
        if len(same):
            groups[same[0]].extend(simplex)
        else:
            planes[n_planes] = eq
            n_planes += 1
            groups.append(list(simplex))
    planes = planes[:n_planes]
    faces, normals, offsets = [], [], []
    for members, plane in zip(groups, planes):
        idx = np.unique(members)
        n = plane[:3] / np.linalg.norm(plane[:3])
        centre = points[idx].mean(axis=0)
        u = points[idx[0]] - centre
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        rel = points[idx] - centre
        order = np.argsort(np.arctan2(rel @ w, rel @ u))
        faces.append(idx[order])
        normals.append(n)
        offsets.append(float(np.mean(points[idx] @ n)))
    return faces, np.array(normals), np.array(offsets)


def mass_properties(points, face_start, face_index):
    """Volume, centroid and inertia tensor about the centroid (unit density), exact for a closed polyhedron.

    Tetrahedra (reference point, face fan triangle); for each, the second moment about the reference point is
    V/20 (sum_k v_k v_k^T + s s^T) with s the sum of its four vertices (the reference is the origin).
    """
    ref = points.mean(axis=0)
    p = points - ref
    volume = 0.0
    first = np.zeros(3)
    second = np.zeros((3, 3))
    for f in range(len(face_start) - 1):
        idx = face_index[face_start[f]:face_start[f + 1]]
        a = p[idx[0]]
        for k in range(1, len(idx) - 1):
            b, c = p[idx[k]], p[idx[k + 1]]
            v = np.dot(a, np.cross(b, c)) / 6.0
            s = a + b + c
            volume += v
            first += v * s / 4.0
            second += v / 20.0 * (np.outer(a, a) + np.outer(b, b) + np.outer(c, c) + np.outer(s, s))
    centre = first / volume
    second_c = second - volume * np.outer(centre, centre)
    inertia = np.trace(second_c) * np.eye(3) - second_c
    return volume, ref + centre, inertia


@dataclass
class PolyhedronSet:
    """Many polyhedra in concatenated arrays: body b owns vertices vbeg[b]:vbeg[b+1], faces fbeg[b]:fbeg[b+1],
    its CSR offsets face_start[fbeg[b] + b : fbeg[b+1] + b + 1] (local, from 0) and face_index[ibeg[b]:ibeg[b+1]]."""
    body_vertices: np.ndarray
    body_normals: np.ndarray
    body_offsets: np.ndarray
    face_start: np.ndarray
    face_index: np.ndarray
    vbeg: np.ndarray
    fbeg: np.ndarray
    ibeg: np.ndarray
    volume: np.ndarray
    inertia: np.ndarray       # (n, 3, 3) body frame, per unit density
    radius: np.ndarray
    world_vertices: np.ndarray
    world_normals: np.ndarray
    world_offsets: np.ndarray

    @classmethod
    def build(cls, shapes: list[Polyhedron]) -> "PolyhedronSet":
        nv = np.array([len(s.vertices) for s in shapes])
        nf = np.array([s.n_faces for s in shapes])
        ni = np.array([len(s.face_index) for s in shapes])
        def begin(counts):
            return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        verts = np.concatenate([s.vertices for s in shapes])
        normals = np.concatenate([s.face_normal for s in shapes])
        offsets = np.concatenate([s.face_offset for s in shapes])
        return cls(body_vertices=verts, body_normals=normals, body_offsets=offsets,
                   face_start=np.concatenate([s.face_start for s in shapes]).astype(np.int64),
                   face_index=np.concatenate([s.face_index for s in shapes]).astype(np.int64),
                   vbeg=begin(nv), fbeg=begin(nf), ibeg=begin(ni),
                   volume=np.array([s.volume for s in shapes]),
                   inertia=np.array([s.inertia for s in shapes]),
                   radius=np.array([s.radius for s in shapes]),
                   world_vertices=verts.copy(), world_normals=normals.copy(), world_offsets=offsets.copy())

    def update(self, pos, quat):
        update_world(pos, quat, self.body_vertices, self.body_normals, self.body_offsets, self.vbeg, self.fbeg,
                     self.world_vertices, self.world_normals, self.world_offsets)

    def shapes(self, pos, quat, vel, omega, mass, material) -> records.Shapes:
        """The contact kernels' record of the bodies at pos, quat, moving at vel, omega (their world frames as
        `update` left them)."""
        return records.Shapes(pos=pos, quat=quat, vel=vel, omega=omega, radius=self.radius, mass=mass,
                              material=material, body_vertices=self.body_vertices, body_normals=self.body_normals,
                              body_offsets=self.body_offsets, face_start=self.face_start,
                              face_index=self.face_index, vbeg=self.vbeg, fbeg=self.fbeg, ibeg=self.ibeg,
                              world_vertices=self.world_vertices, world_normals=self.world_normals,
                              world_offsets=self.world_offsets)


@njit(cache=True, nogil=True)
def update_world(pos, quat, body_vertices, body_normals, body_offsets, vbeg, fbeg,
                 world_vertices, world_normals, world_offsets):
    """World-frame vertices and face planes of every body from its centroid position and orientation."""
    update_bodies(0, pos.shape[0], np.empty((3, 3)), pos, quat,
                  records.Frames(body_vertices, body_normals, body_offsets, vbeg, fbeg, world_vertices, world_normals,
                                 world_offsets))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def update_bodies(first, stop, rot, pos, quat, frames):
    """update_world of bodies first..stop-1 (rot: (3, 3) scratch; frames: records.Frames), so runs of bodies can
    go side by side."""
    body_vertices, body_normals, body_offsets, vbeg, fbeg = frames.body_vertices, frames.body_normals, \
        frames.body_offsets, frames.vbeg, frames.fbeg
    world_vertices, world_normals, world_offsets = frames.world_vertices, frames.world_normals, frames.world_offsets
    for b in range(first, stop):
        rotation_matrix(quat[b], rot)
        for i in range(vbeg[b], vbeg[b + 1]):
            for k in range(3):
                world_vertices[i, k] = (rot[k, 0] * body_vertices[i, 0] + rot[k, 1] * body_vertices[i, 1]
                                        + rot[k, 2] * body_vertices[i, 2] + pos[b, k])
        for f in range(fbeg[b], fbeg[b + 1]):
            d = body_offsets[f]
            for k in range(3):
                world_normals[f, k] = (rot[k, 0] * body_normals[f, 0] + rot[k, 1] * body_normals[f, 1]
                                       + rot[k, 2] * body_normals[f, 2])
                d += world_normals[f, k] * pos[b, k]
            world_offsets[f] = d
