"""A standalone driver: one polyhedron under gravity on a facet plate and/or walls (volumetric law, Cundall
damping), stepped by numba kernels. It checks the polyhedron kernels as the DEM stepper will use them, and
times them; it is not the solver (dem_solver/engine.py is).
"""
from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from . import records
from .contacts import poly_facet, poly_wall
from .integrator import cundall_damping
from .laws.columns import DAMP, KN, KS, MU, N_COLUMNS
from .laws.volumetric import HISTORY_COLUMNS, contact_force, critical_time_step, reset_history
from .polyhedra.clip import make_workspace
from .polyhedra.rotation import step_rotation, world_omega
from .polyhedra.shape import Polyhedron, update_world


# The drop's records beside records.Shapes (its one body), records.FacetRows (a row per facet) and records.Planes
# (its walls): the body's rotation (angular momentum, world inverse inertia) and the law and integration
# (params: the (1, 1) law table of the body's material against the facets' and walls'; tol a length, as in
# poly_facet.overlap)
Spin = namedtuple("Spin", ("ang_mom", "inv_inertia"))
DropRun = namedtuple("DropRun", ("params", "damping", "gravity", "dt", "tol"))


@njit(cache=True, nogil=True)
def advance(n_steps, shapes, spin, facet_rows, facet_lo, facet_hi, planes, run, ws, hist, contact_force_out):
    """n_steps of one body; contact slots: facets first (their overlaps joined into contacts as the stepper
    joins them, poly_facet.patch_forces; facet_lo, facet_hi: each facet region's bounding box), then walls.
    facet_rows' hist and force are the first rows of hist and contact_force_out, which get each slot's history
    and force on the body at the last step. Returns the number of steps that had a contact."""
    pos, vel, quat, omega = shapes.pos, shapes.vel, shapes.quat, shapes.omega
    mass = shapes.mass[0]
    world_verts, face_start, face_index = shapes.world_vertices, shapes.face_start, shapes.face_index
    ang_mom, inv_inertia = spin.ang_mom, spin.inv_inertia
    facet_normals, facet_offsets, footprints = facet_rows.normals, facet_rows.offsets, facet_rows.footprints
    hist_facets, weight, footprint_count, contact = facet_rows.hist, facet_rows.weight, facet_rows.footprint_count, \
        facet_rows.contact
    wall_point, wall_normal = planes.wall_point, planes.wall_normal
    params, damping, gravity, dt, tol = run.params, run.damping, run.gravity, run.dt, run.tol
    n_facets = facet_normals.shape[0]
    p = params[0, 0]
    force = np.empty(3)
    torque = np.empty((1, 3))
    touching = 0
    for _ in range(n_steps):
        update_world(pos, quat, shapes.body_vertices, shapes.body_normals, shapes.body_offsets, shapes.vbeg,
                     shapes.fbeg, world_verts, shapes.world_normals, shapes.world_offsets)
        world_omega(quat, ang_mom, inv_inertia, omega)
        lo = np.empty(3)
        hi = np.empty(3)
        for k in range(3):
            lo[k] = world_verts[:, k].min()
            hi[k] = world_verts[:, k].max()
        for k in range(3):
            force[k] = mass * gravity[k]
            torque[0, k] = 0.0
        for slot in range(n_facets):
            if (lo[0] > facet_hi[slot, 0] or hi[0] < facet_lo[slot, 0] or lo[1] > facet_hi[slot, 1]
                    or hi[1] < facet_lo[slot, 1] or lo[2] > facet_hi[slot, 2] or hi[2] < facet_lo[slot, 2]):
                poly_facet.clear(slot, hist_facets, weight, footprint_count, contact)
                continue
            volume, cx, cy, cz, area, count = poly_facet.overlap(ws, world_verts, face_start, face_index,
                                                                 facet_normals[slot], facet_offsets[slot], tol,
                                                                 footprints[slot])
            poly_facet._row_overlap(slot, slot, volume, cx, cy, cz, area, count, facet_rows)
        poly_facet.patch_forces(shapes, facet_rows, params, dt)
        any_contact = False
        for slot in range(n_facets):
            if contact[slot, poly_facet.VOLUME] > 0.0:
                any_contact = True
                for k in range(3):
                    force[k] += contact_force_out[slot, k]
                    torque[0, k] += facet_rows.torque[slot, k]
        for w in range(wall_point.shape[0]):
            slot = n_facets + w
            for k in range(3):
                contact_force_out[slot, k] = 0.0
            volume, cx, cy, cz, area = poly_wall.overlap(ws, world_verts, face_start, face_index,
                                                         wall_point[w], wall_normal[w], tol)
            if volume <= 0.0:
                reset_history(hist, slot)
                continue
            nx, ny, nz = wall_normal[w, 0], wall_normal[w, 1], wall_normal[w, 2]
            any_contact = True
            rx, ry, rz = cx - pos[0, 0], cy - pos[0, 1], cz - pos[0, 2]
            vx = vel[0, 0] + omega[0, 1] * rz - omega[0, 2] * ry
            vy = vel[0, 1] + omega[0, 2] * rx - omega[0, 0] * rz
            vz = vel[0, 2] + omega[0, 0] * ry - omega[0, 1] * rx
            twist = 0.5 * (omega[0, 0] * nx + omega[0, 1] * ny + omega[0, 2] * nz)
            fx, fy, fz = contact_force(volume, area, nx, ny, nz, vx, vy, vz, twist, p[KN], p[KS], p[MU], p[DAMP], mass,
                                       dt, hist, slot)
            contact_force_out[slot, 0] = fx
            contact_force_out[slot, 1] = fy
            contact_force_out[slot, 2] = fz
            force[0] += fx
            force[1] += fy
            force[2] += fz
            torque[0, 0] += ry * fz - rz * fy
            torque[0, 1] += rz * fx - rx * fz
            torque[0, 2] += rx * fy - ry * fx
        if any_contact:
            touching += 1
        if damping > 0.0:
            cundall_damping(force, vel[0], damping)
            cundall_damping(torque[0], omega[0], damping)
        for k in range(3):
            vel[0, k] += dt * force[k] / mass
            pos[0, k] += dt * vel[0, k]
        step_rotation(quat, ang_mom, torque, inv_inertia, dt)
    return touching


def square_plate(side=0.3, n=10, z=0.0):
    """The seed's plate: n x n squares, each cut into two triangles, normals +z."""
    g = np.linspace(-side / 2, side / 2, n + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    verts = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)
    tri = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
            tri += [[a, b, c], [a, c, d]]
    return verts, np.array(tri, dtype=np.int64)


@dataclass
class Drop:
    """One polyhedron (density rho) over a facet plate and/or walls; all state in arrays."""
    shape: Polyhedron
    density: float = 2700.0
    kn: float = 5e10
    ks: float = 1e10
    friction_angle: float = 0.5
    damping: float = 0.3
    gravity: tuple = (0.0, 0.0, -9.81)
    plate: tuple | None = None           # (vertices, triangles)
    facet_depth: float = 0.05
    walls: list = field(default_factory=list)   # [(point, normal)]
    safety: float = 0.2

    def __post_init__(self):
        s = self.shape
        self.mass = self.density * s.volume
        inertia = self.density * s.inertia
        self.inv_inertia = np.linalg.inv(inertia).reshape(1, 3, 3)
        self.pos = s.centroid.reshape(1, 3).copy()
        self.vel = np.zeros((1, 3))
        self.quat = s.orientation.reshape(1, 4).copy()
        self.ang_mom = np.zeros((1, 3))
        self._arrays = (s.vertices, s.face_normal, s.face_offset, s.face_start, s.face_index,
                        np.array([0, len(s.vertices)]), np.array([0, s.n_faces]))
        self.world = (s.vertices.copy(), s.face_normal.copy(), s.face_offset.copy())
        if self.plate is not None:
            verts, tri = self.plate
            self.facets = (np.asarray(verts, float), np.asarray(tri, np.int64),
                           poly_facet.facet_neighbours(verts, tri))
            self.facet_normals, self.facet_offsets = poly_facet.region_planes(verts, tri, self.facet_depth)
            corners = verts[tri]                                   # (nf, 3, 3)
            n = self.facet_normals[:, 0]
            self.facet_lo = np.minimum(corners.min(axis=1), (corners - self.facet_depth * n[:, None]).min(axis=1))
            self.facet_hi = np.maximum(corners.max(axis=1), (corners - self.facet_depth * n[:, None]).max(axis=1))
        else:
            self.facets = (np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64))
            self.facet_normals = np.zeros((0, poly_facet.PLANES_PER_FACET, 3))
            self.facet_offsets = np.zeros((0, poly_facet.PLANES_PER_FACET))
            self.facet_lo = self.facet_hi = np.zeros((0, 3))
        self.wall_point = np.array([w[0] for w in self.walls], dtype=float).reshape(-1, 3)
        self.wall_normal = np.array([w[1] for w in self.walls], dtype=float).reshape(-1, 3)
        n_slots = len(self.facet_normals) + len(self.wall_point)
        self.hist = np.zeros((n_slots if self.friction_angle > 0 and self.ks > 0 else 0, HISTORY_COLUMNS))
        self.contact_forces = np.zeros((n_slots, 3))
        self.params = np.zeros((1, 1, N_COLUMNS))
        self.params[0, 0, KN], self.params[0, 0, KS] = self.kn, self.ks
        self.params[0, 0, MU] = math.tan(self.friction_angle)
        self.ws = make_workspace(4 * len(s.vertices) + 64, 2 * s.n_faces + 32)
        self.tol = 1e-12 * s.radius
        r = s.radius
        shear_stiffness = 3.0 * self.ks if self.friction_angle > 0 else 0.0
        self.dt = self.safety * critical_time_step(self.mass, float(np.min(np.diag(inertia))), r, self.kn,
                                                   math.pi * r * r, shear_stiffness)

    def place(self, position, quaternion=None, velocity=(0.0, 0.0, 0.0)):
        self.pos[0] = position
        if quaternion is not None:
            self.quat[0] = quaternion
        self.vel[0] = velocity

    def lowest_point(self) -> float:
        return float(self.shape.world_vertices(self.pos[0], self.quat[0])[:, 2].min())

    def run(self, n_steps: int) -> int:
        s = self.shape
        body_vertices, face_normal, face_offset, face_start, face_index, vbeg, fbeg = self._arrays
        world_vertices, world_normals, world_offsets = self.world
        shapes = records.Shapes(pos=self.pos, quat=self.quat, vel=self.vel, omega=np.empty((1, 3)),
                                radius=np.array([s.radius]), mass=np.array([self.mass]),
                                material=np.zeros(1, np.int64), body_vertices=body_vertices,
                                body_normals=face_normal, body_offsets=face_offset, face_start=face_start,
                                face_index=face_index, vbeg=vbeg, fbeg=fbeg, ibeg=np.array([0, len(face_index)]),
                                world_vertices=world_vertices, world_normals=world_normals,
                                world_offsets=world_offsets)
        verts, tri, neighbours = self.facets
        nf = len(tri)
        facet_rows = records.FacetRows(
            start=np.array([0, nf]), facet=np.arange(nf), plane=np.arange(nf), plane_count=np.ones(nf, np.int64),
            normals=self.facet_normals, offsets=self.facet_offsets, verts=verts, vert_vel=np.zeros_like(verts),
            tri=tri, neighbours=neighbours, facet_mat=np.zeros(nf, np.int64),
            hist=self.hist[:nf] if len(self.hist) else self.hist, weight=np.zeros((nf, 3)),
            footprints=np.empty((nf, 64, 3)), footprint_count=np.zeros(nf, np.int64),
            contact=np.zeros((nf, poly_facet.CONTACT_COLUMNS)), force=self.contact_forces[:nf],
            torque=np.zeros((nf, 3)), members=np.empty(nf, np.int64), in_patch=np.empty(nf, np.bool_))
        walls = len(self.wall_point)
        planes = records.Planes(wall_point=self.wall_point, wall_normal=self.wall_normal,
                                wall_vel=np.zeros_like(self.wall_point), wall_mat=np.zeros(walls, np.int64))
        run = DropRun(params=self.params, damping=self.damping, gravity=np.asarray(self.gravity, dtype=float),
                      dt=self.dt, tol=self.tol)
        return advance(n_steps, shapes, Spin(ang_mom=self.ang_mom, inv_inertia=self.inv_inertia), facet_rows,
                       self.facet_lo, self.facet_hi, planes, run, self.ws, self.hist, self.contact_forces)

    def omega(self) -> np.ndarray:
        out = np.empty((1, 3))
        world_omega(self.quat, self.ang_mom, self.inv_inertia, out)
        return out[0]

    def energy(self) -> float:
        """Kinetic plus gravitational energy (the contact's elastic energy is zero out of contact)."""
        w = self.omega()
        kinetic = 0.5 * self.mass * float(self.vel[0] @ self.vel[0]) + 0.5 * float(w @ self.ang_mom[0])
        return kinetic - self.mass * float(np.asarray(self.gravity) @ self.pos[0])

    def settle(self, speed=1e-4, max_steps=2_000_000, chunk=2000) -> int:
        """Steps until the centre and every vertex move slower than `speed`; returns the steps taken."""
        steps = 0
        r = self.shape.radius
        while steps < max_steps:
            self.run(chunk)
            steps += chunk
            if np.linalg.norm(self.vel[0]) < speed and np.linalg.norm(self.omega()) * r < speed:
                return steps
        return steps
