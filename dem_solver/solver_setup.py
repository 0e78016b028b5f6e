"""The DEM solver's set-up from a scene's [dem]: the materials' law table, the facets (the FE body's and the
meshes') with their rigid motions, the walls, the spheres (placed, from files, generated, packed, held by
grips), the polyhedra, the time step, and the state's arrays at the start (solver.STATE)."""
from __future__ import annotations

import math
import sys

import numba
import numpy as np

from cosim_common import spherefiles
from cosim_common.scene import DemSpec
from cosim_common.scene.motion import MotionSpec, RigidMotion

from . import bonds, drives, energy, generate, packing, records, wear
from .guard import CHECKS as GUARD_CHECKS, Finding, Guard
from .contacts import poly_facet
from .kernels import kernel_choice
from .laws import table
from .loads import LoadSet
from .laws.volumetric import HISTORY_COLUMNS
from .laws.volumetric import SLIP as POLYHEDRON_SLIP
from .polyhedra.bodies import shapes_of
from .polyhedra.clip import workspace_for
from .polyhedra.rotation import rotation_matrix
from .polyhedra.shape import PolyhedronSet
from .shapes import FacetMesh, Spheres, Walls, read_surface
from .timestep import plan

# the arrays that change during a run (a checkpoint's): the engine's records' (records.py), then the inflows'
# count and the counters
STATE = records.STATE_FIELDS + ("inflow_done", "counters", "clock", "guard_worst", "rescue", "motion_lag")
RESCUE_LEVEL, RESCUE_CALM, RESCUE_HALVINGS = 0, 1, 2
FOOTPRINT_SLACK = 8


class SetUp:
    def __init__(self, spec: DemSpec, fe_facets: FacetMesh, window: float, contacts_output: bool = False,
                 fe_motion: MotionSpec | None = None):
        # The engine runs parallel kernels inside serial ones. Loaded from the cache, a serial kernel does not
        # start numba's threads as compiling it would, and its parallel part then crashes (signal 11 in a
        # solver process whose kernels another process had compiled): start them here.
        numba.get_num_threads()
        self.spec = spec
        self.contacts_output = contacts_output
        self.laws = table.build(spec)
        names, self.params = self.laws.names, self.laws.params
        self.material_index = {name: i for i, name in enumerate(names)}
        self.friction = self.laws.friction_used()
        self.rolling = self.laws.rolling_used()
        self.rotation = spec.rotation
        self.n_fe_vertices = len(fe_facets.vertices)
        self.n_fe_facets = len(fe_facets.triangles)
        fe_facets.material[:] = self.material_index[spec.facet_material]
        # the bodies that move rigidly (the FE body, rigid meshes), each its vertices' rigid motion
        self.motions: list[RigidMotion] = []
        self.motion_keys: list[str] = []

        def body_of(motion: MotionSpec | None, n: int, key: str) -> np.ndarray:
            if motion is None or not motion.moves:
                return np.full(n, -1, np.int64)
            self.motions.append(RigidMotion(motion))
            self.motion_keys.append(key)
            return np.full(n, len(self.motions) - 1, np.int64)

        fe_facets.body[:] = body_of(fe_motion, len(fe_facets.vertices), "fem.motion")
        meshes = [fe_facets]
        for i, m in enumerate(spec.meshes):
            verts, tri = read_surface(m.file, m.scale, m.offset, m.flip_normals)
            meshes.append(FacetMesh.build(verts, tri, np.full(len(tri), self.material_index[m.material]),
                                          body_of(m.rigid_motion, len(verts), f"dem.meshes[{i}].motion"),
                                          [m.group] * len(tri)))
        self.facets = FacetMesh.concatenate(meshes)
        centres = np.array([m.center for m in self.motions]).reshape(-1, 3)
        moving = self.facets.body >= 0
        # a moving vertex relative to its body's centre, as the scene draws it
        self.vert_local = self.facets.vertices.copy()
        self.vert_local[moving] -= centres[self.facets.body[moving]]
        self.walls = Walls.from_specs(spec.walls, self.material_index)
        self.wall_waits = np.array([w.start == "at_rest" for w in spec.walls], bool).reshape(-1)
        self.wall_gap = np.array([-1.0 if w.start_gap is None else w.start_gap for w in spec.walls]).reshape(-1)
        self.wall_motions = [RigidMotion(w.rigid_motion) if w.rigid_motion.moves else None for w in spec.walls]
        self.drive_limits = drives.limits(self.motions, self.wall_motions)
        self.drive_keys = self.motion_keys + [f"dem.walls[{w}].motion" for w in range(len(spec.walls))]
        # wear on: the facets' hardness, and the polyhedra's facet rows' histories one column longer for the slip
        # (wear.py)
        self.wear_coefficient = spec.wear.coefficient if spec.wear is not None else 0.0
        hardness = [spec.material(name).hardness or 0.0 for name in names]
        self.facet_hardness = (np.array([hardness[m] for m in self.facets.material], dtype=float)
                               if spec.wear is not None else np.zeros(0))
        self.poly_facet_columns = POLYHEDRON_SLIP + 1 if spec.wear is not None else HISTORY_COLUMNS
        self.spheres = self._initial_spheres()
        self.inflows = [g for g in spec.generate if g.rate > 0.0]
        self.gravity = np.array(spec.gravity, dtype=float)
        self.parallel, self.has_spheres, self.has_pairs = kernel_choice(spec)
        self._init_polyhedra()
        r_all = np.concatenate([self.spheres.radius, [g.radius_min for g in spec.generate],
                                [g.radius_max for g in spec.generate], self.poly.radius if self.poly else []])
        self.skin = spec.skin if spec.skin is not None else 0.2 * r_all.min()
        # Each kind its own depth behind the facets: a grain's centre as far behind a facet as a rock's would be
        # pushed out through it.
        r_spheres = r_all[:len(r_all) - (len(self.poly.radius) if self.poly else 0)]
        self.depth = spec.facet_depth if spec.facet_depth is not None else 2.0 * r_spheres.max(initial=0.0)
        self.poly_depth = (spec.facet_depth if spec.facet_depth is not None
                           else 2.0 * self.poly.radius.max() if self.poly else 0.0)
        steps = plan(spec, window, self.laws)
        if steps.above_critical and not spec.allow_unstable_dt:
            # a solver started without the master's scene check
            raise ValueError(f"{steps.above_critical} (set dem.allow_unstable_dt = true to run anyway)")
        if steps.above_critical:
            print(f"warning: {steps.above_critical} (allowed by dem.allow_unstable_dt)", file=sys.stderr, flush=True)
        self.critical_dt, self.dt, self.steps_per_window = steps.critical_dt, steps.dt, steps.steps_per_window
        self.planned_dt = self.dt
        self.window = window
        stop = spec.stop
        self.force_limit = stop.force_limit or 0.0
        self.wall_in_group = np.array([g == stop.force_group and self.force_limit > 0 for g in self.walls.group],
                                      dtype=bool)
        self.facet_in_group = np.array([g == stop.force_group and self.force_limit > 0 for g in self.facets.group],
                                       dtype=bool)
        nv, nw = len(self.facets.vertices), len(self.walls.point)
        s = self.spheres
        self.state = {
            "pos": s.pos, "vel": s.vel, "omega": s.omega, "radius": s.radius, "mass": s.mass,
            "material": s.material, "kinematic": s.kinematic,
            "sphere_in_group": np.array([g == stop.force_group and self.force_limit > 0 for g in s.group], bool),
            "wall_point": self.walls.point.copy(), "u_start": np.zeros((nv, 3)),
            "pair_i": np.zeros(0, np.int64), "pair_j": np.zeros(0, np.int64), "hist_ss": np.zeros((0, 3)),
            "cand_start": np.zeros(len(s.radius) + 1, np.int64), "cand_facet": np.zeros(0, np.int64),
            "hist_sf": np.zeros((0, 3)),
            "wear": np.zeros((len(self.facets.triangles) if spec.wear is not None else 0, wear.COLUMNS)),
            "wcand_start": np.zeros(len(s.radius) + 1, np.int64), "wcand_wall": np.zeros(0, np.int64),
            "hist_sw": np.zeros((0, 3)),
            "ref_pos": s.pos.copy(), "ref_vert": np.zeros((nv, 3)), "ref_wall": self.walls.point.copy(),
            "vertex_force_last": np.zeros((nv, 3)), "wall_force_last": np.zeros((nw, 3)),
            "sphere_force_last": np.zeros((len(s.radius), 3)),
            "c_force": np.zeros((0, 3)), "c_point": np.zeros((0, 3)), "c_normal": np.zeros((0, 3)),
            "c_weight": np.zeros((0, 3)), "c_overlap": np.zeros(0),
            "inflow_done": np.zeros(len(self.inflows), np.int64),
            # steps, rebuilds, stop reason, lists built
            "counters": np.zeros(4, np.int64),
            # the clock: time = t0 + (steps - steps0) dt, restarted where the step changes (a resumed run's, the
            # guard's rescue), with the step and the planned step it runs at
            "clock": np.array([0.0, 0.0, self.dt, self.dt]),
            # the guard's rescue: the step's halvings now, the calm windows since, the halvings so far
            "rescue": np.zeros(3),
            "guard_worst": np.zeros(len(GUARD_CHECKS)),
            "wall_active": np.array([0.0 if w.start == "at_rest" else 1.0 for w in spec.walls]).reshape(-1),
            # the drives (drives.py; the moving bodies, then the walls): the last step's force and torque on them,
            # held in the next step, held steps this window, and the time each has been held, by which its motion
            # runs late
            "drive_force": np.zeros(len(self.motions) + nw), "drive_torque": np.zeros(len(self.motions) + nw),
            "drive_held": np.zeros(len(self.motions) + nw, bool),
            "drive_held_steps": np.zeros(len(self.motions) + nw, np.int64),
            "motion_lag": np.zeros(len(self.motions) + nw),
            # the stops' record (stops.py) and the spheres' facet rows at the deepest penetration
            "pen": np.zeros(4), "vertex_force_peak": np.zeros((nv, 3)),
            "pk_cand_start": np.zeros(0, np.int64), "pk_cand_facet": np.zeros(0, np.int64),
            "pk_c_force": np.zeros((0, 3)), "pk_c_point": np.zeros((0, 3)), "pk_c_normal": np.zeros((0, 3)),
            "pk_c_weight": np.zeros((0, 3)), "pk_c_overlap": np.zeros(0),
        }
        self.state.update(self._polyhedra_state(nv, nw))
        made = bonds.make(spec, s.pos, s.radius, s.material, names, self.walls.point, self.walls.normal,
                          (self.facets.vertices, self.facets.triangles, self.facets.material,
                           _unit_normals(self.facets.vertices, self.facets.triangles)))
        # a facet bond's anchor is fixed from the start: no state
        self.bond_weight = made.pop("bond_weight")
        self.state.update(made)
        # each grip's spheres: those it made kinematic at the start (inflows come later, outside every grip)
        self.grip_members = [np.flatnonzero(s.kinematic & np.all((s.pos >= g.lo) & (s.pos <= g.hi), axis=1))
                             for g in spec.grips]
        for k, members in enumerate(self.grip_members):
            if not len(members):
                raise ValueError(f"dem.grips[{k}] holds no sphere: no sphere's centre is in its box at the start")
        self.loads = LoadSet.build(spec.loads, self.state, bool(spec.bonds))
        self.guard = Guard(spec.guard, self) if spec.guard.enabled else None
        self.guard_trip: Finding | None = None
        self.memory_checkpoint: dict | None = None
        self.last_steps = self.steps_per_window

    def _init_polyhedra(self) -> None:
        """Static arrays of the polyhedra (geometry, mass properties); their state is in _polyhedra_state."""
        spec = self.spec
        self.poly = None
        if not spec.polyhedra:
            return
        placed = shapes_of(spec)
        shapes = [p[0] for p in placed]
        self.poly = PolyhedronSet.build(shapes)
        density = np.array([spec.material(p.material).density for p in spec.polyhedra])
        self.p_mass = density * self.poly.volume
        inertia = density[:, None, None] * self.poly.inertia
        # dem.rotation = false: a zero inverse inertia keeps omega = I^-1 L at zero, as for spheres
        self.p_inv_inertia = (np.ascontiguousarray(np.linalg.inv(inertia)) if spec.rotation
                              else np.zeros_like(inertia))
        self.p_material = np.array([self.material_index[p.material] for p in spec.polyhedra], np.int64)
        self.p_in_group = np.array([p.group == spec.stop.force_group and (spec.stop.force_limit or 0.0) > 0
                                    for p in spec.polyhedra], bool)
        self.p_initial = placed
        self.p_friction = self.laws.volumetric_friction_used()
        most_faces = int(np.diff(self.poly.fbeg).max())
        self.ws_facet = workspace_for(self.poly.vbeg, self.poly.fbeg, poly_facet.PLANES_PER_FACET)
        self.ws_pair = workspace_for(self.poly.vbeg, self.poly.fbeg, most_faces)
        self.footprint_size = most_faces + FOOTPRINT_SLACK
        has_facets = len(self.facets.triangles) > 0
        self.edge_dir = (poly_facet.edge_directions(self.facets.vertices, self.facets.triangles)
                         if has_facets else np.zeros((0, 3, 3)))
        self.vertex_partner, self.facet_neighbours = (
            (poly_facet.vertex_partners(self.facets.vertices, self.facets.triangles),
             poly_facet.facet_neighbours(self.facets.vertices, self.facets.triangles)) if has_facets
            else (np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64)))

    def _polyhedra_state(self, nv: int, nw: int) -> dict:
        n = len(self.spec.polyhedra)
        k = self.footprint_size if self.poly else 1
        st = {"p_pos": np.zeros((n, 3)), "p_vel": np.zeros((n, 3)), "p_quat": np.zeros((n, 4)),
              "p_angmom": np.zeros((n, 3)), "p_omega": np.zeros((n, 3)), "p_ref_pos": np.zeros((n, 3)),
              "pp_i": np.zeros(0, np.int64), "pp_j": np.zeros(0, np.int64),
              "hist_pp": np.zeros((0, HISTORY_COLUMNS)), "pp_cache": np.zeros(0, np.int64),
              "pf_start": np.zeros(n + 1, np.int64), "pf_facet": np.zeros(0, np.int64),
              "hist_pf": np.zeros((0, self.poly_facet_columns)),
              "hist_pw": np.zeros((n * nw if self.poly and self.p_friction else 0, HISTORY_COLUMNS)),
              "p_force_last": np.zeros((n, 3)), "pf_force": np.zeros((0, 3)), "pf_weight": np.zeros((0, 3)),
              "pf_contact": np.zeros((0, poly_facet.CONTACT_COLUMNS)), "pf_footprint": np.zeros((0, k, 3)),
              "pf_count": np.zeros(0, np.int64),
              "energy": np.zeros(energy.SIZE), "pk_facet": np.zeros(0, np.int64),
              "pk_contact": np.zeros((0, poly_facet.CONTACT_COLUMNS)), "pk_force": np.zeros((0, 3)),
              "pk_footprint": np.zeros((0, k, 3)), "pk_count": np.zeros(0, np.int64),
              "ps_body": np.zeros(0, np.int64), "ps_sphere": np.zeros(0, np.int64),
              "hist_ps": np.zeros((0, HISTORY_COLUMNS))}
        rot = np.empty((3, 3))
        for b, (p, (shape, pos, quat)) in enumerate(zip(self.spec.polyhedra, self.p_initial if self.poly else [])):
            st["p_pos"][b], st["p_quat"][b], st["p_vel"][b] = pos, quat, p.velocity
            rotation_matrix(quat, rot)
            # L = R I_b R^T omega, the state the rotation integrator carries
            st["p_angmom"][b] = rot @ (self.spec.material(p.material).density * shape.inertia) @ rot.T \
                @ np.array(p.angular_velocity, dtype=float)
            st["p_omega"][b] = p.angular_velocity
        if self.poly:
            self.poly.update(st["p_pos"], st["p_quat"])
        return st

    def _initial_spheres(self) -> Spheres:
        """The spheres at the start, in this order: placed, read from files, generated, packed; then the grips
        make those in their boxes kinematic. Built as arrays a source at a time: a bed read from a file makes no
        Python object per sphere."""
        spec = self.spec
        parts = []

        def add(pos, vel, omega, radius, density, material, kinematic=False, group=""):
            n = len(radius)
            parts.append({"pos": np.asarray(pos, dtype=float).reshape(n, 3),
                          "vel": np.broadcast_to(np.asarray(vel, dtype=float), (n, 3)),
                          "omega": np.broadcast_to(np.asarray(omega, dtype=float), (n, 3)),
                          "radius": np.asarray(radius, dtype=float),
                          "density": np.broadcast_to(np.asarray(density, dtype=float), (n,)),
                          "material": np.broadcast_to(np.asarray(material, dtype=np.int64), (n,)),
                          "kinematic": np.broadcast_to(np.asarray(kinematic, dtype=bool), (n,)),
                          "group": [group] * n if isinstance(group, str) else list(group)})

        if spec.spheres:
            add([s.position for s in spec.spheres], [s.velocity for s in spec.spheres],
                [s.angular_velocity for s in spec.spheres], [s.radius for s in spec.spheres],
                [s.density or spec.material(s.material).density for s in spec.spheres],
                [self.material_index[s.material] for s in spec.spheres], [s.kinematic for s in spec.spheres],
                [s.group for s in spec.spheres])
        for f in spec.sphere_files:
            table = spherefiles.read(f.file, f.offset)
            add(table.position, table.velocity, table.angular_velocity, table.radius,
                f.density or spec.material(f.material).density, self.material_index[f.material], group=f.group)
        for g in spec.generate:
            if g.rate > 0.0:
                continue
            old_pos = np.concatenate([p["pos"] for p in parts]) if parts else np.zeros((0, 3))
            old_radius = np.concatenate([p["radius"] for p in parts]) if parts else np.zeros(0)
            centres, radii = self._generate(g, g.count, old_pos, old_radius, g.seed)
            add(centres, g.velocity, [0.0, 0.0, 0.0], radii, spec.material(g.material).density,
                self.material_index[g.material])
        for g in spec.pack:
            centres, radii = packing.pack(g, f"dem.pack[{spec.pack.index(g)}]")
            add(centres, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], radii, spec.material(g.material).density,
                self.material_index[g.material])
        if not parts:
            return Spheres.build(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), [], [], [], [], [])
        columns = {key: np.concatenate([p[key] for p in parts]) for key in parts[0] if key != "group"}
        group = [name for p in parts for name in p["group"]]
        for grip in spec.grips:
            held = np.flatnonzero(np.all((columns["pos"] >= grip.lo) & (columns["pos"] <= grip.hi), axis=1))
            columns["vel"][held] = grip.velocity
            columns["omega"][held] = 0.0
            columns["kinematic"][held] = True
            for i in held:
                group[i] = grip.group
        return Spheres.build(columns["pos"], columns["vel"], columns["omega"], columns["radius"],
                             columns["density"], columns["material"], columns["kinematic"], group)

    def _generate(self, g, count, old_pos, old_radius, seed):
        verts = tri = None
        lo, hi = g.lo, g.hi
        if g.region == "mesh":
            verts, tri = read_surface(g.file)
            lo, hi = verts.min(axis=0), verts.max(axis=0)
        wanted = generate.radii(count, g.radius_min, g.radius_max, seed)
        centres, radii = generate.fill(lo, hi, wanted, seed, old_pos, old_radius, verts, tri)
        if len(centres) < count and g.rate == 0.0:
            print(f"warning: dem.generate placed {len(centres)} of {count} spheres (the region is full)",
                  file=sys.stderr, flush=True)
        return centres, radii

    def _insert_inflow(self, steps: int) -> None:
        st = self.state
        t_end = self.time_at(st["counters"][0] + steps)
        for k, g in enumerate(self.inflows):
            due = min(g.count, int(g.rate * t_end)) - int(st["inflow_done"][k])
            if due <= 0:
                continue
            seed = g.seed + int(st["inflow_done"][k]) + 1
            centres, radii = self._generate(g, due, st["pos"], st["radius"], seed)
            st["inflow_done"][k] += len(centres)
            if not len(centres):
                continue
            m = len(centres)
            density = self.spec.material(g.material).density
            grow = {"pos": centres, "vel": np.tile(g.velocity, (m, 1)), "omega": np.zeros((m, 3)),
                    "radius": radii, "mass": 4.0 / 3.0 * math.pi * radii ** 3 * density,
                    "material": np.full(m, self.material_index[g.material], np.int64),
                    "kinematic": np.zeros(m, bool), "sphere_in_group": np.zeros(m, bool),
                    "ref_pos": centres, "sphere_force_last": np.zeros((m, 3))}
            for key, extra in grow.items():
                st[key] = np.ascontiguousarray(np.concatenate([st[key], extra]))
            for key in ("cand_start", "wcand_start"):
                st[key] = np.concatenate([st[key], np.full(m, st[key][-1])])
            st["counters"][3] = 0
            # what they bring in counts with the energy at the start (energy.py)
            energy.add_inflow(st["energy"],
                              float(np.sum(0.5 * grow["mass"] * np.einsum("ij,ij->i", grow["vel"], grow["vel"]))),
                              float(np.sum(-grow["mass"] * (centres @ self.gravity))))


def _unit_normals(verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    n = np.cross(verts[tri[:, 1]] - verts[tri[:, 0]], verts[tri[:, 2]] - verts[tri[:, 0]]).reshape(-1, 3)
    return n / np.linalg.norm(n, axis=1)[:, None]
