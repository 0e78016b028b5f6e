"""The DEM solver's window-by-window advance, its checkpoints and restores (no transport here).

Everything that evolves lives in the arrays of `STATE` (particles, moving walls and facets, neighbour lists
with their tangential histories, the last step's forces), so a checkpoint is a copy of those arrays and a
restore puts them back: the run then continues bit for bit as it did the first time. The set-up is
solver_setup.py's, the reports solver_reports.py's.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from cosim_common.checkpoint import save_npz
from cosim_common.steps import whole_steps

from . import engine, records, stops
from .guard import GuardTrip
from .solver_reports import Reports
from .solver_setup import RESCUE_CALM, RESCUE_HALVINGS, RESCUE_LEVEL, STATE, SetUp

STOP_REASONS = {stops.STOP_FORCE: "force_limit", stops.STOP_KINETIC: "kinetic_energy",
                stops.STOP_UNBALANCED: "unbalanced_force", stops.STOP_REST: "at_rest", stops.STOP_PEAK: "penetration_peak"}


class DemSolver(SetUp, Reports):
    """A scene's DEM: set up from its [dem] (SetUp, solver_setup.py), advanced a window at a time through the
    engine (engine.py), checkpointed and restored; what it reports is Reports' (solver_reports.py)."""

    # ------------------------------------------------------------------ stepping
    def _kinematics(self, steps: int) -> tuple:
        """The moving bodies' poses at each step of the coming window (rotation, centre: (steps, n_bodies, ...))
        and their velocity field at the half step before it (the velocity at the half step of the body's point
        at the step's centre, the angular velocity), and the walls' velocity at that half step and displacement
        over each step ((steps, nw, 3)); at rest, no bodies and zeros.

        A contact at step n meets a particle's leapfrog velocity, the one of the half step before, so it is
        compared with the tool's surface velocity there and then (the contact kernels move the contact point back
        by the particle's half step, sphere_facet); the tool's velocity at step n instead let a particle stuck
        on a turning tool creep towards its axis at omega^2 r dt / 2."""
        times = self.time_at(int(self.state["counters"][0]) + np.arange(steps))
        # each drive at its own motion's time, late by the time it was held (drives.py)
        lag = self.state["motion_lag"]
        nb, nw = len(self.motions), len(self.wall_motions)
        rot, centre = np.empty((steps, nb, 3, 3)), np.empty((steps, nb, 3))
        velocity, omega = np.empty((steps, nb, 3)), np.empty((steps, nb, 3))
        for b, motion in enumerate(self.motions):
            own = times - lag[b]
            rot[:, b], d = motion.at(own)[:2]
            centre[:, b] = motion.center + d
            _, d_half, v_half, omega[:, b] = motion.at(own - 0.5 * self.dt)
            velocity[:, b] = v_half + np.cross(omega[:, b], d - d_half)
        wall_vel, wall_step = np.zeros((steps, nw, 3)), np.zeros((steps, nw, 3))
        for w, motion in enumerate(self.wall_motions):
            if motion is None:
                continue
            if not (motion.spec.oscillation or motion.spec.table):
                # a constant velocity, as a wall that waits has it: the same step whenever it starts
                wall_vel[:, w] = motion.spec.velocity
                wall_step[:, w] = self.dt * np.asarray(motion.spec.velocity, dtype=float)
                continue
            own = times - lag[nb + w]
            wall_vel[:, w] = motion.at(own - 0.5 * self.dt)[2]
            wall_step[:, w] = motion.at(own + self.dt)[1] - motion.at(own)[1]
        return rot, centre, velocity, omega, wall_vel, wall_step

    def advance(self, u_end: np.ndarray | None, steps: int | None = None) -> np.ndarray:
        """One window (of `steps` of the scene's DEM steps; left out, the scene's window) with the FE facets
        moving to `u_end`; returns the window's mean FE vertex forces. With the guard on, a window it finds blown
        up is undone (the state back at its start): with dem.guard.on_trip = "halve_step" it is run again at half
        the step, down to min_step, else it raises GuardTrip (guard_trip says what it found)."""
        st = self.state
        steps = self.steps_per_window if steps is None else int(steps)
        if self.inflows:
            self._insert_inflow(steps * self.step_division)
        target = st["u_start"].copy()
        if u_end is not None:
            target[:self.n_fe_vertices] = np.ascontiguousarray(u_end, dtype=float).reshape(-1, 3)
        if st["counters"][2] != 0:
            return self.coupling_force_last
        if self.guard is None:
            return self._run_window(target, steps)
        while True:
            start = {key: self.state[key].copy() for key in STATE}
            forces = self._run_window(target, steps * self.step_division)
            self.guard_trip = self.guard.inspect(self)
            if self.guard_trip is None:
                self._calm_window()
                return forces
            # what the guard saw stays with the state it undid
            start["guard_worst"] = self.state["guard_worst"]
            self.state = start
            if not self._halve_step():
                raise GuardTrip(self.guard_message())

    def _run_window(self, target: np.ndarray, steps: int) -> np.ndarray:
        st = self.state
        self.last_steps = steps
        kinematics = self._kinematics(steps)
        if self.guard is not None:
            self.guard.drive(kinematics, float(np.linalg.norm(target - st["u_start"], axis=1).max(initial=0.0))
                             / (steps * self.dt))
        done, reason, built, rebuilds, started, force_sum, polyhedra, lists, contacts, peak = engine.advance_window(
            self.parallel, self.has_pairs, *self._window_records(target, steps, kinematics))
        st.update(lists._asdict())
        st.update(contacts._asdict())
        st.update(peak._asdict())
        if polyhedra is not None:
            st.update(polyhedra.rows._asdict())
        if started:
            print(f"dem: particles at rest at t = {self.time_at(st['counters'][0] + done):.6g} s; the waiting walls "
                  "start", file=sys.stderr, flush=True)
        return self._end_window(target, force_sum, done, reason, built, rebuilds, steps)

    # ------------------------------------------------------------------ the guard's rescue: the step halved
    @property
    def step_division(self) -> int:
        """How many of the run's steps make one of the scene's planned ones now (the rescue's halvings)."""
        return 2 ** int(self.state["rescue"][RESCUE_LEVEL])

    def _set_step(self, level: int) -> None:
        """The step at 1/2^level of the planned one, the clock restarted at this time so that what follows is
        timed at the new step."""
        rescue = self.state["rescue"]
        now = self.time
        rescue[RESCUE_LEVEL] = level
        self.dt = self.planned_dt / self.step_division
        self.state["clock"] = np.array([now, float(self.steps), self.dt, self.planned_dt])

    def _halve_step(self) -> bool:
        """After a trip: the step halved, if the guard may rescue and the half is not below min_step."""
        spec, rescue = self.spec.guard, self.state["rescue"]
        if spec.on_trip != "halve_step" or self.dt / 2.0 < spec.min_step * self.planned_dt * (1.0 - 1e-12):
            return False
        rescue[RESCUE_HALVINGS] += 1
        rescue[RESCUE_CALM] = 0
        self._set_step(int(rescue[RESCUE_LEVEL]) + 1)
        print(f"dem: the stability guard halved the step to {self.dt:.3g} s at t = {self.time:.6g} s "
              f"({self.guard_trip.check})", file=sys.stderr, flush=True)
        self.guard_trip = None
        return True

    def _calm_window(self) -> None:
        """A window without a trip: after grow_after of them in a row the step doubles back towards the plan."""
        rescue = self.state["rescue"]
        if rescue[RESCUE_LEVEL] == 0:
            return
        rescue[RESCUE_CALM] += 1
        if rescue[RESCUE_CALM] >= self.spec.guard.grow_after:
            rescue[RESCUE_CALM] = 0
            self._set_step(int(rescue[RESCUE_LEVEL]) - 1)

    # ------------------------------------------------------------------ the window map's noise floor
    def jitter(self, u_end: np.ndarray, steps: int | None, eps: float, load: str, answer: np.ndarray) -> np.ndarray:
        """How far the window's load (`answer`: its forces at `u_end`, just computed) is from a smooth function of
        the facets' displacement at the scale eps (m): half the second difference of the load under u_end +- eps e
        (e a fixed unit direction over the FE vertices' displacements). A smooth map gives O(eps^2), a force that
        jumps on a 1e-9 m change the jump.

        Each re-run starts from the checkpoint in memory as an iteration's run does (restore: the state with its
        clock and rescue level, the step that level gives) and goes through advance as the answer did (the guard,
        its rescue). Afterwards everything is as `answer`'s window left it: the state (clock, rescue level, the
        guard's worst), the step, the guard's finding and the scene speed it has seen, the window's step count.
        NaN where the guard undid a re-run's window (no load to compare: the jitter is not measured)."""
        # as the guard's undo keeps a window's start: a copy of the state's arrays
        after = ({key: self.state[key].copy() for key in STATE}, self.guard_trip, self.last_steps,
                 None if self.guard is None else self.guard.scene_speed)
        shape = (self.n_fe_vertices, 3)
        direction = np.random.default_rng(int(self.state["counters"][0])).standard_normal(shape)
        direction *= eps / np.linalg.norm(direction)
        answers = []
        try:
            for sign in (1.0, -1.0):
                self.restore()
                try:
                    mean = self.advance(np.reshape(u_end, shape) + sign * direction, steps)
                except GuardTrip:
                    return np.full_like(np.asarray(answer, dtype=float), np.nan)
                answers.append(mean if load == "window-mean" else self.coupling_force_last)
        finally:
            self.state, self.guard_trip, self.last_steps, speed = after
            # the step of the rescue's level the answer's window ended at, as restore sets it
            self.dt = self.planned_dt / self.step_division
            if self.guard is not None:
                self.guard.scene_speed = speed
        return 0.5 * (answers[0] + answers[1]) - answer

    def _window_records(self, target: np.ndarray, steps: int, kinematics: tuple) -> tuple:
        """The engine's records for the coming window, built from the state by name (records.py): the facets
        move to `target`, the moving bodies and walls as `kinematics` (_kinematics) has them; the spheres' and
        the polyhedra's None where the scene never has them."""
        st, sp, f, w, c = self.state, self.spec, self.facets, self.walls, self.state["counters"]
        stop = sp.stop
        rot, centre, velocity, omega, wall_vel, wall_step = kinematics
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
                               rest_steps=whole_steps(stop.rest_duration, self.dt), rest_stop=stop.at_rest,
                               peak_stop=stop.penetration_peak, check_from_step=self._step_at(stop.min_time),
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
            bonds=records.from_state(records.Bonds, st, bond_weight=self.bond_weight) if sp.bonds else None,
            loads=self.loads.record(st, self.time_at(int(st["counters"][0]) + np.arange(steps))) if sp.loads
            else None,
            drives=records.from_state(records.Drives, st, drive_force_limit=self.drive_limits[0],
                                      drive_torque_limit=self.drive_limits[1]) if self.drive_limits else None)

    def _end_window(self, target, force_sum, done, reason, built, rebuilds, steps) -> np.ndarray:
        """Counters and the facets' start for the next window (where a stop cut this one short, the facets got
        that far); returns the window's mean FE vertex forces."""
        st, c = self.state, self.state["counters"]
        frac = done / steps
        st["u_start"] = st["u_start"] + frac * (target - st["u_start"])
        st["motion_lag"] += st["drive_held_steps"] * self.dt
        st["drive_held_steps"][:] = 0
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
        start, start_steps, dt_before, planned_before = self.state["clock"]
        if planned_before != self.planned_dt:
            # resumed with another step (after the guard stopped the run, say): on from the checkpoint's time at
            # the new one
            self.state["clock"] = np.array([start + (self.steps - start_steps) * dt_before, float(self.steps),
                                            self.planned_dt, self.planned_dt])
            self.state["rescue"][RESCUE_LEVEL] = 0
        self.dt = self.planned_dt / self.step_division

    # ------------------------------------------------------------------ results
    @property
    def steps(self) -> int:
        return int(self.state["counters"][0])

    @property
    def time(self) -> float:
        return float(self.time_at(self.steps))

    def time_at(self, steps):
        """The time after `steps` steps of the run (an array of them too), by the clock."""
        start, start_steps = self.state["clock"][:2]
        return start + (steps - start_steps) * self.dt

    def _step_at(self, time: float) -> int:
        """The first step of the run at or after `time`, by the clock."""
        start, start_steps = self.state["clock"][:2]
        return int(start_steps) + whole_steps(max(time - start, 0.0), self.dt)

    @property
    def stop_reason(self) -> str:
        return STOP_REASONS.get(int(self.state["counters"][2]), "")

    def guard_message(self) -> str:
        """The guard's finding in the last window, in one line ("": none); the state is back at its start."""
        f = self.guard_trip
        if f is None:
            return ""
        return (f"{f.check} ({f.ratio:.3g} x its limit, dem.guard) in the window from t = {self.time:.6g} s: "
                f"{f.line}; try {f.advice}")

    @property
    def at_peak(self) -> bool:
        return int(self.state["counters"][2]) == stops.STOP_PEAK
