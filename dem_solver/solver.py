"""The DEM solver's state and its window-by-window advance (no transport here).

Everything that evolves lives in the arrays of `STATE` (particles, moving walls and facets, neighbour lists
with their tangential histories, the last step's forces), so a checkpoint is a copy of those arrays and a
restore puts them back: the run then continues bit for bit as it did the first time.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numba
import numpy as np
import scipy.sparse as sparse

from cosim_common import spherefiles
from cosim_common.checkpoint import save_npz
from cosim_common.scene import DemSpec
from cosim_common.scene.motion import MotionSpec, RigidMotion

from . import bonds, energy, engine, generate, packing, poly_phases, records, sphere_phases, stops, tangent, wear
from .contacts import poly_facet
from .laws import table
from .laws.volumetric import HISTORY_COLUMNS
from .laws.volumetric import SLIP as POLYHEDRON_SLIP
from .polyhedra.bodies import shapes_of
from .polyhedra.clip import workspace_for
from .polyhedra.rotation import rotation_matrix
from .polyhedra.shape import PolyhedronSet
from .shapes import FacetMesh, Spheres, Walls, read_surface
from .timestep import plan, sphere_count

STOP_REASONS = {stops.STOP_FORCE: "force_limit", stops.STOP_KINETIC: "kinetic_energy",
                stops.STOP_UNBALANCED: "unbalanced_force", stops.STOP_REST: "at_rest", stops.STOP_PEAK: "penetration_peak"}
# the arrays that change during a run (a checkpoint's): the engine's records' (records.py), then the inflows'
# count and the counters
STATE = records.STATE_FIELDS + ("inflow_done", "counters")
FOOTPRINT_SLACK = 8
# Below this many spheres a step is too short for threads to win back what starting them costs each step
# (BENCHMARKS.md, "Serial or parallel kernels"): such scenes run, and compile, the serial kernels only, unless
# they have poly_phases.PARALLEL_FROM_BODIES polyhedra.
PARALLEL_FROM_SPHERES = 2000


def kernel_choice(spec: DemSpec) -> tuple:
    """The engine's compile-time choices for a scene: (sphere_phases.SERIAL or PARALLEL, None when the scene
    never has spheres else True, None when it has fewer than two polyhedra else True)."""
    n = sphere_count(spec)
    many = n >= PARALLEL_FROM_SPHERES or len(spec.polyhedra) >= poly_phases.PARALLEL_FROM_BODIES
    parallel = sphere_phases.PARALLEL if many and numba.get_num_threads() > 1 else sphere_phases.SERIAL
    return parallel, (None if n == 0 else True), (None if len(spec.polyhedra) < 2 else True)


def kernel_variant(spec: DemSpec) -> str:
    """A name for the set of kernels a scene compiles (the same name, the same compiled code): its kind, serial or
    parallel, and the effects whose kernels it compiles (records.Effects)."""
    parallel, spheres, pairs = kernel_choice(spec)
    kind = "spheres"
    if spec.polyhedra:
        kind = "polyhedra" + ("-pairs" if pairs else "") + ("-spheres" if spheres else "")
    effects = "".join(f"+{name}" for name, on in (("wear", spec.wear is not None), ("bonds", bool(spec.bonds)),
                                                   ("loads", bool(spec.loads))) if on)
    return f"dem-{kind}-{'serial' if parallel is None else 'parallel'}{effects}"


class DemSolver:
    def __init__(self, spec: DemSpec, fe_facets: FacetMesh, window: float, contacts_output: bool = False,
                 fe_motion: MotionSpec | None = None):
        # The engine runs parallel kernels inside serial ones. Loaded from the cache, a serial kernel does not
        # start numba's threads as compiling it would, and its parallel part then crashes (signal 11 in a
        # solver process whose kernels another process had compiled): start them here.
        numba.get_num_threads()
        self.spec = spec
        self.contacts_output = contacts_output
        names, self.params = table.build(spec)
        self.material_index = {name: i for i, name in enumerate(names)}
        self.friction = table.friction_used(self.params)
        self.rolling = table.rolling_used(self.params)
        self.rotation = spec.rotation
        self.n_fe_vertices = len(fe_facets.vertices)
        self.n_fe_facets = len(fe_facets.triangles)
        fe_facets.material[:] = self.material_index[spec.facet_material]
        # the bodies that move rigidly (the FE body, rigid meshes), each its vertices' rigid motion
        self.motions: list[RigidMotion] = []

        def body_of(motion: MotionSpec | None, n: int) -> np.ndarray:
            if motion is None or not motion.moves:
                return np.full(n, -1, np.int64)
            self.motions.append(RigidMotion(motion))
            return np.full(n, len(self.motions) - 1, np.int64)

        fe_facets.body[:] = body_of(fe_motion, len(fe_facets.vertices))
        meshes = [fe_facets]
        for m in spec.meshes:
            verts, tri = read_surface(m.file, m.scale, m.offset, m.flip_normals)
            meshes.append(FacetMesh.build(verts, tri, np.full(len(tri), self.material_index[m.material]),
                                          body_of(m.rigid_motion, len(verts)), [m.group] * len(tri)))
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
        steps = plan(spec, window)
        if steps.above_critical and not spec.allow_unstable_dt:
            # a solver started without the master's scene check
            raise ValueError(f"{steps.above_critical} (set dem.allow_unstable_dt = true to run anyway)")
        if steps.above_critical:
            print(f"warning: {steps.above_critical} (allowed by dem.allow_unstable_dt)", file=sys.stderr, flush=True)
        self.critical_dt, self.dt, self.steps_per_window = steps.critical_dt, steps.dt, steps.steps_per_window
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
            "wall_active": np.array([0.0 if w.start == "at_rest" else 1.0 for w in spec.walls]).reshape(-1),
            # the stops' record (stops.py) and the spheres' facet rows at the deepest penetration
            "pen": np.zeros(4), "vertex_force_peak": np.zeros((nv, 3)),
            "pk_cand_start": np.zeros(0, np.int64), "pk_cand_facet": np.zeros(0, np.int64),
            "pk_c_force": np.zeros((0, 3)), "pk_c_point": np.zeros((0, 3)), "pk_c_normal": np.zeros((0, 3)),
            "pk_c_weight": np.zeros((0, 3)), "pk_c_overlap": np.zeros(0),
        }
        self.state.update(self._polyhedra_state(nv, nw))
        self.state.update(bonds.make(spec, s.pos, s.radius, s.material, names, self.walls.point, self.walls.normal))
        # each grip's spheres: those it made kinematic at the start (inflows come later, outside every grip)
        self.grip_members = [np.flatnonzero(s.kinematic & np.all((s.pos >= g.lo) & (s.pos <= g.hi), axis=1))
                             for g in spec.grips]
        for k, members in enumerate(self.grip_members):
            if not len(members):
                raise ValueError(f"dem.grips[{k}] holds no sphere: no sphere's centre is in its box at the start")
        # each load's spheres, and their mean position then
        in_boxes = [np.all((s.pos >= g.lo) & (s.pos <= g.hi), axis=1) & ~s.kinematic for g in spec.loads]
        self.load_members = [bonds.loaded_spheres(in_box, self.state["bond_pair"]) if spec.bonds
                             else np.flatnonzero(in_box) for in_box in in_boxes]
        # and each load's polyhedra: those with their centroid in its box
        p_pos = self.state["p_pos"]
        self.load_bodies = [np.flatnonzero(np.all((p_pos >= g.lo) & (p_pos <= g.hi), axis=1)) for g in spec.loads]
        for k, (members, bodies_in) in enumerate(zip(self.load_members, self.load_bodies)):
            if not len(members) and not len(bodies_in):
                raise ValueError(f"dem.loads[{k}] acts on no particle: no free sphere's centre and no polyhedron's "
                                 "centroid is in its box at the start")
        self.load_origin = [np.concatenate([s.pos[members], p_pos[bodies_in]]).mean(axis=0)
                            for members, bodies_in in zip(self.load_members, self.load_bodies)]
        self.memory_checkpoint: dict | None = None
        self.last_steps = self.steps_per_window

    # ------------------------------------------------------------------ set-up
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
        self.p_friction = table.volumetric_friction_used(self.params)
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
        t_end = (st["counters"][0] + steps) * self.dt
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

    # ------------------------------------------------------------------ stepping
    def _kinematics(self, steps: int) -> tuple:
        """The moving bodies' poses and velocities at each step of the coming window (rotation, centre, the
        centre's velocity, angular velocity: (steps, n_bodies, ...)) and the walls' velocity and displacement
        over each step ((steps, nw, 3)); at rest, no bodies and zeros."""
        times = (int(self.state["counters"][0]) + np.arange(steps)) * self.dt
        nb, nw = len(self.motions), len(self.wall_motions)
        rot, centre = np.empty((steps, nb, 3, 3)), np.empty((steps, nb, 3))
        velocity, omega = np.empty((steps, nb, 3)), np.empty((steps, nb, 3))
        for b, motion in enumerate(self.motions):
            rot[:, b], d, velocity[:, b], omega[:, b] = motion.at(times)
            centre[:, b] = motion.center + d
        wall_vel, wall_step = np.zeros((steps, nw, 3)), np.zeros((steps, nw, 3))
        for w, motion in enumerate(self.wall_motions):
            if motion is None:
                continue
            if not (motion.spec.oscillation or motion.spec.table):
                # a constant velocity, as a wall that waits has it: the same step whenever it starts
                wall_vel[:, w] = motion.spec.velocity
                wall_step[:, w] = self.dt * np.asarray(motion.spec.velocity, dtype=float)
                continue
            _, d, wall_vel[:, w], _ = motion.at(times)
            wall_step[:, w] = motion.at(times + self.dt)[1] - d
        return rot, centre, velocity, omega, wall_vel, wall_step

    def advance(self, u_end: np.ndarray | None, steps: int | None = None) -> np.ndarray:
        """One window (of `steps` DEM steps; left out, the scene's window) with the FE facets moving to `u_end`;
        returns the window's mean FE vertex forces."""
        st = self.state
        steps = self.steps_per_window if steps is None else int(steps)
        self.last_steps = steps
        if self.inflows:
            self._insert_inflow(steps)
        target = st["u_start"].copy()
        if u_end is not None:
            target[:self.n_fe_vertices] = np.ascontiguousarray(u_end, dtype=float).reshape(-1, 3)
        if st["counters"][2] != 0:
            return self.coupling_force_last
        done, reason, built, rebuilds, started, force_sum, polyhedra, lists, contacts, peak = engine.advance_window(
            self.parallel, self.has_pairs, *self._window_records(target, steps))
        st.update(lists._asdict())
        st.update(contacts._asdict())
        st.update(peak._asdict())
        if polyhedra is not None:
            st.update(polyhedra.rows._asdict())
        if started:
            print(f"dem: particles at rest at t = {(st['counters'][0] + done) * self.dt:.6g} s; the waiting walls "
                  "start", file=sys.stderr, flush=True)
        return self._end_window(target, force_sum, done, reason, built, rebuilds, steps)

    def _window_records(self, target: np.ndarray, steps: int) -> tuple:
        """The engine's records for the coming window, built from the state by name (records.py): the facets
        move to `target`; the spheres' and the polyhedra's None where the scene never has them."""
        st, sp, f, w, c = self.state, self.spec, self.facets, self.walls, self.state["counters"]
        stop = sp.stop
        rot, centre, velocity, omega, wall_vel, wall_step = self._kinematics(steps)
        spheres = (records.from_state(records.Spheres, st, inv_mass=1.0 / st["mass"],
                                      inv_inertia=self._sphere_inv_inertia()) if self.has_spheres else None)
        return (
            spheres, self._polyhedra_records(),
            records.Run(params=self.params, gravity=self.gravity, cundall=sp.cundall_damping, dt=self.dt,
                        n_steps=steps, first_step=int(c[0]), skin=self.skin, rolling=self.rolling,
                        friction=self.friction, built=bool(c[3])),
            records.from_state(records.Walls, st, wall_normal=w.normal, wall_vel=wall_vel, wall_step=wall_step,
                               wall_mat=w.material, wall_waits=self.wall_waits, wall_gap=self.wall_gap),
            records.from_state(records.Facets, st, vert_local=self.vert_local, u_end=target, vert_body=f.body,
                               body_rot=rot, body_centre=centre, body_vel=velocity, body_omega=omega,
                               tri=f.triangles, facet_mat=f.material, vf_start=f.vf_start, vf_list=f.vf_list,
                               depth=self.depth),
            records.from_state(records.Lists, st), records.from_state(records.Contacts, st),
            records.from_state(records.Forces, st),
            records.from_state(records.Stop, st, wall_in_group=self.wall_in_group, facet_in_group=self.facet_in_group,
                               body_in_group=self.p_in_group if self.poly else np.zeros(0, bool),
                               force_limit=self.force_limit, kinetic_limit=stop.kinetic_energy_below or 0.0,
                               unbalanced_limit=stop.unbalanced_force_below or 0.0, rest_speed=stop.rest_speed,
                               rest_steps=max(1, math.ceil(stop.rest_duration / self.dt)), rest_stop=stop.at_rest,
                               peak_stop=stop.penetration_peak, check_from_step=math.ceil(stop.min_time / self.dt),
                               peak=records.from_state(records.Peak, st)),
            self._effects(steps))

    def _polyhedra_records(self) -> records.Polyhedra | None:
        """The polyhedra's records for the coming window (None: the scene has none)."""
        if not self.poly:
            return None
        st, b = self.state, self.poly
        return records.Polyhedra(
            bodies=records.from_state(
                records.Bodies, st, p_mass=self.p_mass, p_inv_inertia=self.p_inv_inertia, p_material=self.p_material,
                p_friction=self.p_friction, body_vertices=b.body_vertices, body_normals=b.body_normals,
                body_offsets=b.body_offsets, face_start=b.face_start, face_index=b.face_index, vbeg=b.vbeg,
                fbeg=b.fbeg, ibeg=b.ibeg, bound_radius=b.radius, world_vertices=b.world_vertices,
                world_normals=b.world_normals, world_offsets=b.world_offsets, ws_facet=self.ws_facet,
                ws_pair=self.ws_pair, edge_dir=self.edge_dir, vertex_partner=self.vertex_partner,
                facet_neighbours=self.facet_neighbours, poly_depth=self.poly_depth),
            rows=records.from_state(records.BodyRows, st))

    def _effects(self, steps: int) -> records.Effects:
        """The records of the effects the scene switches on, None for those it does not (records.Effects)."""
        st, sp = self.state, self.spec
        return records.Effects(
            wear=records.from_state(records.Wear, st, wear_coefficient=self.wear_coefficient,
                                    facet_hardness=self.facet_hardness) if sp.wear is not None else None,
            bonds=records.from_state(records.Bonds, st) if sp.bonds else None,
            loads=records.Loads(*self._loads(steps)) if sp.loads else None)

    def _end_window(self, target, force_sum, done, reason, built, rebuilds, steps) -> np.ndarray:
        """Counters and the facets' start for the next window (where a stop cut this one short, the facets got
        that far); returns the window's mean FE vertex forces."""
        st, c = self.state, self.state["counters"]
        frac = done / steps
        st["u_start"] = st["u_start"] + frac * (target - st["u_start"])
        c[0] += done
        c[1] += rebuilds
        c[2] = reason
        c[3] = int(built)
        return force_sum[:self.n_fe_vertices] / max(done, 1)

    def _sphere_inv_inertia(self) -> np.ndarray:
        # No rotation: a zero inverse inertia leaves the angular velocities at zero (the scene check makes sure
        # they start there), so no torque turns a particle.
        st = self.state
        return 1.0 / (0.4 * st["mass"] * st["radius"] ** 2) if self.rotation else np.zeros_like(st["mass"])

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self, path: str | None = None) -> None:
        """Keeps a copy of the state in memory, or writes it to an .npz file (plain arrays, no pickle)."""
        arrays = {key: np.array(self.state[key], copy=True) for key in STATE}
        if path is None:
            self.memory_checkpoint = arrays
            return
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_npz(path, arrays)

    def restore(self, path: str | None = None) -> None:
        if path is None:
            if self.memory_checkpoint is None:
                raise ValueError("restore without a path, but no checkpoint was kept in memory")
            arrays = self.memory_checkpoint
        else:
            with np.load(path, allow_pickle=False) as data:
                missing = [key for key in STATE if key not in data.files]
                if missing:
                    raise ValueError(f"{path} is not a DEM checkpoint (no {', '.join(missing)})")
                arrays = {key: data[key] for key in STATE}
        for key in STATE:
            have = self.state[key]
            if arrays[key].dtype != have.dtype or arrays[key].shape[1:] != have.shape[1:]:
                raise ValueError(f"checkpoint array '{key}' does not fit this scene")
        self.state = {key: np.array(arrays[key], copy=True) for key in STATE}

    # ------------------------------------------------------------------ results
    @property
    def steps(self) -> int:
        return int(self.state["counters"][0])

    @property
    def time(self) -> float:
        return self.steps * self.dt

    @property
    def stop_reason(self) -> str:
        return STOP_REASONS.get(int(self.state["counters"][2]), "")

    @property
    def at_peak(self) -> bool:
        return int(self.state["counters"][2]) == stops.STOP_PEAK

    @property
    def vertex_force_last(self) -> np.ndarray:
        """The last step's facet vertex forces; after a penetration_peak stop, those of the deepest step."""
        key = "vertex_force_peak" if self.at_peak else "vertex_force_last"
        return self.state[key][:self.n_fe_vertices]

    @property
    def coupling_force_last(self) -> np.ndarray:
        """vertex_force_last in the FE body's own axes (the frame its elastic solve and its displacements are in:
        turned by the last step's rotation when the body turns), as the coupling exchanges them."""
        return self._in_fe_axes(self.vertex_force_last)

    def _in_fe_axes(self, vectors: np.ndarray) -> np.ndarray:
        """Vectors (n, 3) of the world turned into the FE body's axes as the last step had them (R^T v)."""
        body = self.facets.body[0] if self.n_fe_vertices else -1
        if body < 0:
            return np.array(vectors, dtype=float, copy=True)
        return np.asarray(vectors, dtype=float) @ self._poses(self.time - self.dt)[0][body]

    @property
    def vertex_force_last_all(self) -> np.ndarray:
        """vertex_force_last over every facet (FE and rigid meshes)."""
        return self.state["vertex_force_peak" if self.at_peak else "vertex_force_last"]

    @property
    def n_particles(self) -> int:
        return int(len(self.state["radius"]) + len(self.state["p_pos"]))

    @property
    def total_mass(self) -> float:
        return float(self.state["mass"].sum() + (self.p_mass.sum() if self.poly else 0.0))

    @property
    def max_penetration(self) -> float:
        """Deepest penetration into a facet so far (polyhedra), or the largest sphere-facet overlap now (with
        both: the larger)."""
        st = self.state
        spheres = float(st["c_overlap"].max()) if len(st["c_overlap"]) else 0.0
        return (max(float(st["pen"][stops.PEN_MAX]), spheres) if self.poly or self.spec.stop.penetration_peak
                else spheres)

    def kinetic_energy(self) -> float:
        st = self.state
        m, r = st["mass"], st["radius"]
        spheres = float(0.5 * np.sum(m * np.einsum("ij,ij->i", st["vel"], st["vel"]))
                        + 0.5 * np.sum(0.4 * m * r ** 2 * np.einsum("ij,ij->i", st["omega"], st["omega"])))
        if not self.poly:
            return spheres
        return spheres + float(0.5 * np.sum(self.p_mass * np.einsum("ij,ij->i", st["p_vel"], st["p_vel"]))
                               + 0.5 * np.sum(np.einsum("ij,ij->i", st["p_omega"], st["p_angmom"])))

    def energy_balance(self) -> dict | None:
        """The energy balance at the last step (energy.py; spheres: sphere_energy.py), None before the first
        step."""
        if not self.state["energy"][energy.STARTED]:
            return None
        return energy.balance(self.state["energy"])

    def tool_torque(self) -> list[float] | None:
        """The moment of the last step's forces on the FE body's facets about its motion's centre (as it is at
        that step; the origin for a body at rest), None without FE facets."""
        if not self.n_fe_facets:
            return None
        at = self.time - self.dt
        points = self.facet_positions(at)[:self.n_fe_vertices]
        body = self.facets.body[0] if self.n_fe_vertices else -1
        centre = self._poses(at)[1][body] if body >= 0 else np.zeros(3)
        force = self.vertex_force_last
        return np.cross(points - centre, force).sum(axis=0).tolist()

    def _loads(self, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each load's share per sphere and per polyhedron at full strength ((n_loads, n, 3), (n_loads, n_bodies,
        3): equal shares of its particles) and its strength at each of the window's steps, from its ramp (steps,
        n_loads)."""
        loads, n, nb = self.spec.loads, len(self.state["radius"]), len(self.state["p_pos"])
        share, body_share = np.zeros((len(loads), n, 3)), np.zeros((len(loads), nb, 3))
        for k, (load, members, bodies_in) in enumerate(zip(loads, self.load_members, self.load_bodies)):
            each = np.asarray(load.force) / (len(members) + len(bodies_in))
            share[k, members] = each
            body_share[k, bodies_in] = each
        times = (int(self.state["counters"][0]) + np.arange(steps)) * self.dt
        factor = np.array([np.minimum(1.0, times / load.ramp) if load.ramp > 0.0 else np.ones(steps)
                           for load in loads]).T.reshape(steps, len(loads))
        return share, body_share, np.ascontiguousarray(factor)

    def load_states(self) -> list[dict] | None:
        """Each load's force now and its particles' mean displacement since the start (None without dem.loads)."""
        if not self.spec.loads:
            return None
        t = (int(self.state["counters"][0]) - 1) * self.dt
        out = []
        for load, members, bodies_in, origin in zip(self.spec.loads, self.load_members, self.load_bodies,
                                                    self.load_origin):
            factor = min(1.0, max(t, 0.0) / load.ramp) if load.ramp > 0.0 else 1.0
            where = np.concatenate([self.state["pos"][members], self.state["p_pos"][bodies_in]])
            out.append({"force": (factor * np.asarray(load.force)).tolist(),
                        "displacement": (where.mean(axis=0) - origin).tolist()})
        return out

    def grip_forces(self) -> list[list[float]] | None:
        """The last step's force on each grip's spheres from the rest (None without dem.grips)."""
        if not self.grip_members:
            return None
        force = self.state["sphere_force_last"]
        return [force[members].sum(axis=0).tolist() for members in self.grip_members]

    def bond_summary(self) -> dict | None:
        """The bonds' count, how many broke and when the first did (bonds.py), None without dem.bonds."""
        if not self.spec.bonds:
            return None
        st = self.state
        return bonds.summary(st["bond_intact"], st["bond_log"], self.dt)

    def wear_summary(self) -> dict | None:
        """The facets' wear so far (wear.py), None without [dem.wear]."""
        if self.spec.wear is None:
            return None
        return wear.summary(self.state["wear"], self.facet_areas())

    def fe_vertex_wear_depth(self) -> np.ndarray:
        """The FE facets' worn depth at their vertices: the mean of the touching facets' depths weighted by their
        areas (the worn volume over the area around the vertex)."""
        tri = self.facets.triangles[:self.n_fe_facets]
        areas = self.facet_areas()[:self.n_fe_facets]
        volume, around = np.zeros(self.n_fe_vertices), np.zeros(self.n_fe_vertices)
        for k in range(3):
            np.add.at(volume, tri[:, k], self.state["wear"][:self.n_fe_facets, wear.VOLUME])
            np.add.at(around, tri[:, k], areas)
        return volume / np.where(around > 0.0, around, np.inf)

    def facet_areas(self) -> np.ndarray:
        corners = self.facet_positions()[self.facets.triangles]
        return 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)

    def facet_positions(self, time: float | None = None) -> np.ndarray:
        """The facet vertices at `time` (left out: now), as the engine places them."""
        rot, centre = self._poses(self.time if time is None else time)
        x = self.vert_local + self.state["u_start"]
        body = self.facets.body
        moving = body >= 0
        x[moving] = np.einsum("vij,vj->vi", rot[body[moving]], x[moving]) + centre[body[moving]]
        return x

    def _poses(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """(rotation (nb, 3, 3), centre (nb, 3)) of the moving bodies at `time`."""
        rot, centre = np.empty((len(self.motions), 3, 3)), np.empty((len(self.motions), 3))
        for b, motion in enumerate(self.motions):
            r, d, _, _ = motion.at(np.array([time]))
            rot[b], centre[b] = r[0], motion.center + d[0]
        return rot, centre

    def _in_body_frame(self, points: np.ndarray, facets: np.ndarray) -> np.ndarray:
        """Points on facets (m, 3), as the last step saw them, in the frame of the facets' body as the scene
        draws it (their rigid motion taken off)."""
        rot, centre = self._poses(self.time - self.dt)
        body = self.facets.body[self.facets.triangles[facets, 0]]
        out = np.array(points, dtype=float, copy=True).reshape(-1, 3)
        moving = body >= 0
        if np.any(moving):
            b = body[moving]
            local = np.einsum("mji,mj->mi", rot[b], out[moving] - centre[b])
            out[moving] = local + np.array([m.center for m in self.motions])[b]
        return out

    def facet_contacts(self, fe_only: bool = False) -> dict[str, np.ndarray]:
        """The last step's facet contacts (with `fe_only`, those on the FE body's facets): point, force on the
        facet, facet, the barycentric weights of the point on it (those its force went to the facet's vertices
        with), contact radius, normal, and the point in the frame of its facet mesh (its kinematic rigid motion
        taken off).

        A polyhedron's contact point is its overlap's centroid projected on the facet plane, its radius that of
        the disc as large as its footprint, and its footprint polygon contact c's rows polygon_start[c]:
        polygon_start[c + 1] of contact_polygon_body (none for a sphere: its footprint is the disc). Polyhedra's
        contacts come first, then the spheres'."""
        parts = ([self._polyhedron_facet_contacts(fe_only)] if self.poly else []) \
            + [self._sphere_facet_contacts(fe_only)]
        out = {key: np.concatenate([p[key] for p in parts]) for key in parts[0] if key != "contact_polygon_start"}
        counts = np.concatenate([np.diff(p["contact_polygon_start"]) for p in parts])
        out["contact_polygon_start"] = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return out

    def _polyhedron_facet_contacts(self, fe_only: bool) -> dict[str, np.ndarray]:
        st = self.state
        facet, contact, force, polygon, count = (
            (st["pk_facet"], st["pk_contact"], st["pk_force"], st["pk_footprint"], st["pk_count"]) if self.at_peak
            else (st["pf_facet"], st["pf_contact"], st["pf_force"], st["pf_footprint"], st["pf_count"]))
        live = contact[:, 0] > 0.0
        if fe_only:
            live &= facet < self.n_fe_facets
        live = np.flatnonzero(live)
        normal = contact[live, 4:7]
        corners = self.facets.triangles[facet[live]]
        on_plane = self.facet_positions()[corners[:, 0]]
        centroid = contact[live, 1:4]
        point = centroid - np.einsum("ij,ij->i", centroid - on_plane, normal)[:, None] * normal
        sizes = np.where(count[live] >= 3, count[live], 0)
        polygons = [self._in_body_frame(polygon[c, :k], np.full(k, facet[c])) for c, k in zip(live, sizes)]
        # the deepest step kept no weights: the point's on the facet as it is now, which it was projected on
        weight = _barycentric(point, self.facet_positions()[corners]) if self.at_peak else st["pf_weight"][live]
        return {"contact_point": point, "contact_force": -force[live],
                "contact_facet": facet[live].astype(np.int64), "contact_weight": weight,
                "contact_point_body": self._in_body_frame(point, facet[live]),
                "contact_radius": np.sqrt(np.maximum(contact[live, 7], 0.0) / math.pi),
                "contact_normal": normal,
                "contact_polygon_start": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
                "contact_polygon_body": np.concatenate(polygons) if polygons else np.zeros((0, 3))}

    def _sphere_facet_contacts(self, fe_only: bool) -> dict[str, np.ndarray]:
        st = self.state
        # after a penetration_peak stop: the deepest step's rows
        start, facets, force, point, weight, normal, overlap = (
            (st[f"pk_{key}"] for key in ("cand_start", "cand_facet", "c_force", "c_point", "c_weight", "c_normal",
                                         "c_overlap")) if self.at_peak else
            (st[key] for key in ("cand_start", "cand_facet", "c_force", "c_point", "c_weight", "c_normal",
                                 "c_overlap")))
        live = overlap > 0.0
        if fe_only:
            live &= facets < self.n_fe_facets
        live = np.flatnonzero(live)
        owner = np.repeat(np.arange(len(start) - 1), np.diff(start))[live]
        facet = facets[live].astype(np.int64)
        return {"contact_point": point[live], "contact_force": -force[live], "contact_facet": facet,
                "contact_weight": weight[live],
                "contact_point_body": self._in_body_frame(point[live], facet),
                "contact_radius": np.sqrt(st["radius"][owner] * overlap[live]),
                "contact_normal": normal[live],
                "contact_polygon_start": np.zeros(len(live) + 1, np.int64),
                "contact_polygon_body": np.zeros((0, 3))}

    def coupling_contacts(self) -> dict[str, np.ndarray]:
        """The last step's contacts on the FE body's facets (facet_contacts), their forces and normals in the
        body's own axes, as the coupling's mappings load the FE body with them."""
        out = self.facet_contacts(fe_only=True)
        for key in ("contact_force", "contact_normal"):
            out[key] = self._in_fe_axes(out[key])
        return out

    def facet_tangent(self, load: str):
        """K_c of the FE facets' vertex forces against their end-of-window displacement (`tangent.py`), from the
        last step's contacts: a CSR matrix over 3 x the FE facet vertices, in the FE body's own axes (R^T K R,
        the last step's rotation R)."""
        k = tangent.facet_tangent(self._tangent_contacts(), self.facets.triangles, self.n_fe_vertices, load,
                                  self.last_steps, self.last_steps * self.dt)
        body = self.facets.body[0] if self.n_fe_vertices else -1
        if body < 0 or not self.motions[body].spec.turns:
            return k
        turn = sparse.kron(sparse.identity(self.n_fe_vertices), self._poses(self.time - self.dt)[0][body],
                           format="csr")
        return (turn.T @ k @ turn).tocsr()

    def _tangent_contacts(self) -> list[tangent.FacetContacts]:
        st, material = self.state, self.facets.material
        live = np.flatnonzero((st["c_overlap"] > 0.0) & (st["cand_facet"] < self.n_fe_facets))
        owner = np.repeat(np.arange(len(st["radius"])), np.diff(st["cand_start"]))[live]
        facet = st["cand_facet"][live]
        mass = st["mass"][owner]
        mobile = np.where(st["kinematic"][owner], np.inf, np.maximum(mass, self._carried_mass(st["c_force"][live])))
        # a sphere that rolls gives way at its contact point as a mass m / (1 + m R^2 / I) = m / 3.5
        parts = [tangent.FacetContacts(
            facet, st["c_weight"][live], tangent.point_spread(st["c_weight"][live]), st["c_normal"][live],
            st["c_force"][live], self.params[st["material"][owner], material[facet]], st["c_overlap"][live],
            np.zeros(len(live)), np.ones(len(live)), np.arange(len(live)), st["radius"][owner], mass, mobile,
            mobile / 3.5 if self.rotation else mobile, self.friction)]
        if self.poly:
            contact = st["pf_contact"]
            live = np.flatnonzero((contact[:, poly_facet.VOLUME] > 0.0) & (st["pf_facet"] < self.n_fe_facets))
            owner = np.repeat(np.arange(len(st["p_pos"])), np.diff(st["pf_start"]))[live]
            facet = st["pf_facet"][live]
            # the footprints are the last step's: the facets one step's kinematic motion back
            at_step = self.facet_positions(self.time - self.dt)
            spread = tangent.point_spread(st["pf_weight"][live])
            for row, c in enumerate(live):
                if st["pf_count"][c] >= 3:
                    spread[row] = tangent.footprint_spread(at_step[self.facets.triangles[facet[row]]],
                                                           st["pf_footprint"][c, :st["pf_count"][c]])
            parts.append(tangent.FacetContacts(
                facet, st["pf_weight"][live], spread, contact[live, poly_facet.NORMAL:poly_facet.NORMAL + 3],
                st["pf_force"][live], self.params[self.p_material[owner], material[facet]],
                contact[live, poly_facet.VOLUME], contact[live, poly_facet.AREA],
                contact[live, poly_facet.VOLUME] / contact[live, poly_facet.PATCH_VOLUME],
                contact[live, poly_facet.PATCH].astype(np.int64), self.poly.radius[owner], self.p_mass[owner],
                np.maximum(self.p_mass[owner], self._carried_mass(st["pf_force"][live])), self.p_mass[owner],
                bool(self.p_friction)))
        return parts

    def _carried_mass(self, force: np.ndarray) -> np.ndarray:
        """The mass a contact holds up against gravity, |F| / |g| (none without gravity): a grain at the bottom
        of a heap carries the grains above it, and they move with it when the tool gives way slowly."""
        g = float(np.linalg.norm(self.gravity))
        return np.linalg.norm(force, axis=1) / g if g > 0.0 else np.zeros(len(force))

    def footprints(self) -> tuple[list[np.ndarray], np.ndarray]:
        """The last step's (after a penetration_peak stop: the deepest step's) polyhedron-facet footprint polygons
        (3 or more points) and their contacts' forces on the facets."""
        st = self.state
        contact, force, polygon, count = ((st["pk_contact"], st["pk_force"], st["pk_footprint"], st["pk_count"])
                                          if self.at_peak else
                                          (st["pf_contact"], st["pf_force"], st["pf_footprint"], st["pf_count"]))
        live = [c for c in np.flatnonzero(contact[:, 0] > 0.0) if count[c] >= 3]
        return [polygon[c, :count[c]].copy() for c in live], -force[live].reshape(-1, 3)

    def facet_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Loaded facets: index, centroid, total force on the facet (the last step's)."""
        contacts = self.facet_contacts()
        nf = len(self.facets.triangles)
        total = np.zeros((nf, 3))
        np.add.at(total, contacts["contact_facet"], contacts["contact_force"])
        loaded = np.unique(contacts["contact_facet"])
        centroid = self.facet_positions()[self.facets.triangles[loaded]].mean(axis=1)
        return loaded, centroid, total[loaded]

    def effects(self) -> dict[str, bool]:
        """The effects this solver built in, as it decided them from its own tables."""
        return {"gravity": bool(np.any(self.gravity != 0.0)),
                "friction": self.friction or bool(self.poly and self.p_friction),
                "rolling_resistance": self.rolling, "damping": self.spec.cundall_damping > 0.0,
                "rotation": self.rotation, "wear": self.spec.wear is not None, "bonds": bool(self.spec.bonds)}

    def state_bytes(self) -> int:
        """The bytes of the arrays that evolve (what a checkpoint holds)."""
        return sum(self.state[key].nbytes for key in STATE)

    def tangential_history_rows(self) -> int:
        st = self.state
        return int(len(st["hist_ss"]) + len(st["hist_sf"]) + len(st["hist_sw"]) + len(st["hist_pp"])
                   + len(st["hist_pf"]) + len(st["hist_pw"]) + len(st["hist_ps"]))

    def check_finite(self) -> None:
        """NaN or infinity anywhere in the evolving state ends the run, naming the first body that has it."""
        st = self.state
        for name, what, arr in (("position", "particle", st["pos"]), ("velocity", "particle", st["vel"]),
                                ("angular velocity", "particle", st["omega"]),
                                ("contact force", "particle", st["sphere_force_last"]),
                                ("position", "wall", st["wall_point"]),
                                ("contact force", "wall", st["wall_force_last"]),
                                ("displacement", "facet vertex", st["u_start"]),
                                ("contact force", "facet vertex", st["vertex_force_last"]),
                                ("position", "polyhedron", st["p_pos"]), ("velocity", "polyhedron", st["p_vel"]),
                                ("angular velocity", "polyhedron", st["p_omega"])):
            finite = np.isfinite(arr)
            bad = np.flatnonzero(~(finite.all(axis=1) if arr.ndim > 1 else finite))
            if len(bad):
                raise FloatingPointError(f"non-finite {name} of {what} {bad[0]} ({len(bad)} {what}s) at "
                                         f"t = {self.time:.6g} s")
        with np.errstate(over="ignore"):
            energy = st["mass"] * np.einsum("ij,ij->i", st["vel"], st["vel"])
        bad = np.flatnonzero(~np.isfinite(energy))
        if len(bad):
            raise FloatingPointError(f"non-finite kinetic energy of particle {bad[0]} (velocity component "
                                     f"{np.abs(st['vel'][bad[0]]).max():.3g} m/s; {len(bad)} particles) at "
                                     f"t = {self.time:.6g} s")


def _barycentric(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Barycentric weights (m, 3) of points (m, 3) in the planes of triangles (m, 3, 3) they lie on."""
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    rel = points - corners[:, 0]
    g11, g12, g22 = (np.einsum("ij,ij->i", u, v) for u, v in ((e1, e1), (e1, e2), (e2, e2)))
    r1, r2 = np.einsum("ij,ij->i", rel, e1), np.einsum("ij,ij->i", rel, e2)
    det = g11 * g22 - g12 * g12
    wb, wc = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
    return np.column_stack([1.0 - wb - wc, wb, wc])
