"""The coupling master: starts the solvers a scene needs, owns time and the mapping, writes the results."""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim_common import checkpoint
from cosim_common.transport import MasterTransport, SolverFault

from . import processes, specimen
from . import scene as scene_mod
from .compliance import InterfaceCompliance
from .mapping import MAPPINGS, Mapping, faces
from .results import ResultsDir
from .scene import Scene
from .schemes import SCHEMES
from .schemes.two_way_implicit import CouplingDiverged

ACCEPT_TIMEOUT_S = 60.0
MAPPING_TOLERANCE = 1e-9
# A facet mesh of the scene's own lies on the FE surface to the files' precision only: this fraction of its size.
OWN_FACET_MESH_TOLERANCE = 1e-3
# The FE set-up (SuperLU's factorization above all) holds the GIL for up to minutes on a large mesh, and with
# it the heartbeat thread: its silence then is not a hang. A killed FE process is still noticed at once.
FEM_SETUP_PATIENCE_S = 900.0


@dataclass
class RunOptions:
    out: Path
    threads: int | None = None
    quiet: bool = False
    bind: str = "tcp://127.0.0.1:0"
    wait_for_solvers: bool = False
    resume: Path | None = None
    plots: bool = True
    curve_keys: Path | None = None
    argv: list[str] = field(default_factory=list)


@dataclass
class Exchange:
    """The last force exchange: what the DEM put on the facets and what the FE body received."""
    dem_force: np.ndarray
    fe_force: np.ndarray
    force_error: float
    moment_error: float


class Coupling:
    """What a coupling scheme works with: the two solvers, the mapping, the window clock, the outputs."""

    def __init__(self, scene: Scene, transport: MasterTransport, results: ResultsDir, quiet: bool):
        self.scene = scene
        self.transport = transport
        self.results = results
        self.quiet = quiet
        self.has_fem = scene.fem is not None
        self.window = 0
        self.time = 0.0
        self.mapping: Mapping | None = None
        self.compliance: InterfaceCompliance | None = None
        self.last_dem_reply = None
        self.last_exchange: Exchange | None = None
        self.exchanges = 0
        self.displacement_messages = 0
        self.events = {"peak_facet_force": 0.0}
        self.energy = None    # the DEM's energy balance (scenes of polyhedra), as of the last window
        self.wear = None      # the facets' wear so far ([dem.wear])
        self.bonds = None     # the bonds' count and breaks so far ([[dem.bonds]])
        self.loads = None     # each load's force and its spheres' mean displacement ([[dem.loads]])
        self.dem_info: dict = {}
        self.dem_threads_chosen_by = ""
        self.fem_info: dict = {}
        self.dem_time = 0.0
        self.fem_time = 0.0
        self.compile_time = 0.0
        self.fault_context = "during start-up"
        self.stopped = False
        self.n_facet_vertices = 0
        self.interface_nodes: np.ndarray | None = None
        self.interface_triangles: np.ndarray | None = None
        self.fe_facet_nodes: np.ndarray | None = None   # the FE surface nodes that are the DEM facets' vertices
        self.iterations_total = 0
        self.max_iterations_in_window = 0
        self.unconverged_windows: list[int] = []
        self.window_halvings = 0
        self.facet_displacement: np.ndarray | None = None   # two-way: the facets' displacement the DEM ran with
        self.smallest_window = scene.coupling.window
        self.interface_residual: float | None = None
        self._started = time.perf_counter()
        self._last_progress = 0.0

    # ---------------------------------------------------------------- set-up
    def initialise(self) -> None:
        """Sets both solvers up. The DEM compiles its kernels, where it has to, while the FE body is built."""
        arrays, fields = {}, {}
        fe_facets = self.scene.dem.facet_mesh is None     # the DEM meets the FE body on its surface's own facets
        dem_section = scene_mod.to_dict(self.scene.dem)
        kernels = self.transport.request("dem", "kernels", {"dem": dem_section}).fields
        compiling = None
        if not kernels["compiled"]:
            if not self.quiet:
                length = f"about {kernels['estimate_s']} s on 2 cores; " if kernels["estimate_s"] else ""
                print(f"compiling the DEM's kernels for this scene ({kernels['variant']}: {length}once for these "
                      "sources, later runs load them from the cache; `cosim warmup` compiles them ahead)",
                      file=sys.stderr, flush=True)
            compiling = self.transport.send("dem", "compile", {"dem": dem_section, "fe_body": self.has_fem})
        if self.has_fem:
            fem_started = time.perf_counter()
            reply = self.transport.request("fem", "init", {"fem": scene_mod.to_dict(self.scene.fem),
                                                           "window": self.scene.coupling.window},
                                           patience=FEM_SETUP_PATIENCE_S)
            self.fem_time += time.perf_counter() - fem_started
            self.fem_info = reply.fields
            coords = np.array(reply["interface_coords"])
            triangles = np.array(reply["interface_triangles"])
            self.interface_nodes, self.interface_triangles = np.array(reply["interface_nodes"]), triangles
            if fe_facets:
                self.fe_facet_nodes, dem_triangles = faces.dem_facets(triangles)
                arrays = {"facet_vertices": coords[self.fe_facet_nodes], "facet_triangles": dem_triangles}
            fields["fe_motion"] = scene_mod.to_dict(self.scene.fem.motion)
            # 6-node faces of the FE surface are loaded from the contacts (`mapping.faces`)
            fields["contacts_output"] = (MAPPINGS[self.scene.coupling.mapping].NEEDS_CONTACTS
                                         or (fe_facets and faces.is_quadratic(triangles)))
        if compiling is not None:
            self.compile_time = self.transport.wait("dem", compiling).fields["seconds"]
        reply = self.transport.request("dem", "init", {"dem": dem_section,
                                                       "window": self.scene.coupling.window, **fields}, arrays)
        self.dem_info = reply.fields
        if self.has_fem:
            size = float(np.linalg.norm(np.ptp(coords, axis=0)))
            tolerance = MAPPING_TOLERANCE if fe_facets else OWN_FACET_MESH_TOLERANCE * size
            dem_vertices = np.array(reply["facet_vertices"])
            self.mapping = MAPPINGS[self.scene.coupling.mapping].for_coupling(dem_vertices, coords, triangles,
                                                                               tolerance, size, fe_facets)
            self.n_facet_vertices = len(dem_vertices)
            self.compliance = InterfaceCompliance(self, self.n_facet_vertices)

    def tool_displacement(self) -> list[float]:
        """The FE body's rigid displacement now (zero for a body at rest)."""
        return self.scene.fem.motion.displacement(self.time) if self.has_fem else [0.0, 0.0, 0.0]

    # ---------------------------------------------------------------- steps the schemes use
    def advance_dem(self, u_end: np.ndarray | None = None, tangent: str | None = None, steps: int | None = None):
        """One DEM window (of `steps` DEM steps; None: the coupling window) with the FE facets moving to u_end;
        with `tangent` (the load, window-end or window-mean), the reply also carries the contact tangent of
        those forces."""
        self.fault_context = f"in window {self.window + 1} (t = {self.time:.6g} s)"
        started = time.perf_counter()
        arrays = {} if u_end is None else {"u_end": u_end}
        self.displacement_messages += u_end is not None
        fields = ({"window": self.window} | ({"tangent": tangent} if tangent else {})
                  | ({"steps": steps} if steps is not None else {}))
        reply = self.transport.request("dem", "advance", fields, arrays)
        self.dem_time += time.perf_counter() - started
        self.last_dem_reply = reply
        return reply

    def checkpoint_dem(self) -> None:
        self.transport.request("dem", "checkpoint", {"window": self.window})

    def restore_dem(self) -> None:
        self.transport.request("dem", "restore", {"window": self.window})

    def log_iteration(self, iteration: int, residual: float, measure: float, relaxation, converged: bool,
                      window_size: float) -> None:
        self.results.convergence_row({"window": self.window + 1, "iteration": iteration, "residual_norm": residual,
                                      "measure": measure, "relaxation": "" if relaxation is None else relaxation,
                                      "converged": int(converged), "window_size": window_size})

    def window_iterations(self, iterations: int, converged: bool) -> None:
        self.iterations_total += iterations
        self.max_iterations_in_window = max(self.max_iterations_in_window, iterations)
        if not converged:
            self.unconverged_windows.append(self.window + 1)

    def exchange(self, dem_force: np.ndarray) -> np.ndarray:
        """Maps DEM vertex forces (or, footprint mapping, the last step's contacts) to the FE body, solves it,
        returns the displacement of the DEM vertices."""
        dem_force, fe_force, force_error, moment_error = self.mapping.loads(dem_force, self.last_dem_reply)
        started = time.perf_counter()
        # the DEM's forces are in the FE body's own axes; its frame's loads are taken at the window's end
        reply = self.transport.request("fem", "solve", {"window": self.window,
                                                        "time": float(self.last_dem_reply.fields["time"])},
                                       {"interface_force": fe_force})
        self.fem_time += time.perf_counter() - started
        self.last_exchange = Exchange(dem_force, fe_force, force_error, moment_error)
        self.exchanges += 1
        return self.mapping.displacements_to_dem(np.array(reply["interface_displacement"]))

    def end_window(self, reply, scheme) -> None:
        """Bookkeeping after the DEM finished a window: history, events, outputs, progress."""
        self.window += 1
        self.time = float(reply.fields["time"])
        for key in ("particles", "total_mass"):                    # an inflow adds particles as it runs
            self.dem_info[key] = reply.fields[key]
        facet_force = np.array(reply.fields["tool_force"] if reply.fields.get("tool_force") is not None
                               else [0.0, 0.0, 0.0])
        self.events["peak_facet_force"] = max(self.events["peak_facet_force"], float(np.linalg.norm(facet_force)))
        if "max_penetration" in reply.fields:
            self.events["max_penetration"] = max(self.events.get("max_penetration", 0.0),
                                                 float(reply.fields["max_penetration"]))
        if reply.fields.get("energy") is not None:
            self.energy = reply.fields["energy"]
        if reply.fields.get("wear") is not None:
            self.wear = reply.fields["wear"]
        if reply.fields.get("bonds") is not None:
            self.bonds = reply.fields["bonds"]
        if reply.fields.get("loads") is not None:
            self.loads = reply.fields["loads"]
        if reply.fields.get("stopped"):
            self.stopped = True
            self.events["stop_reason"] = reply.fields["stop_reason"]
            self.events["wall_force"] = float(np.linalg.norm(reply.fields["wall_force"]))
        out = self.scene.output
        if self.window % out.history_every == 0 or self.window == self.scene.n_windows or self.stopped:
            wall = reply.fields["wall_force"]
            row = {"time": self.time, "window": self.window, "kinetic_energy": reply.fields["kinetic_energy"],
                   "facet_force_x": facet_force[0], "facet_force_y": facet_force[1], "facet_force_z": facet_force[2],
                   "wall_force_x": wall[0], "wall_force_y": wall[1], "wall_force_z": wall[2]}
            for k, force in enumerate(reply.fields.get("grip_forces") or []):
                row.update(zip((f"grip{k}_force_x", f"grip{k}_force_y", f"grip{k}_force_z"), force))
            for k, load in enumerate(reply.fields.get("loads") or []):
                row.update(zip((f"load{k}_force_x", f"load{k}_force_y", f"load{k}_force_z"), load["force"]))
                row.update(zip((f"load{k}_displacement_x", f"load{k}_displacement_y", f"load{k}_displacement_z"),
                               load["displacement"]))
            if reply.fields.get("tool_torque") is not None:
                row.update(zip(("tool_torque_x", "tool_torque_y", "tool_torque_z"), reply.fields["tool_torque"]))
            if self.energy is not None:
                row.update(elastic_energy=self.energy["elastic"],
                           dissipated_energy=self.energy["dissipated_in_contacts"]
                           + self.energy["dissipated_by_local_damping"],
                           energy_error=self.energy["error"])
            if self.scene.coupling.mode != "one-way":
                # the largest displacement of a facet vertex the DEM ran with (0 while auto runs one-way)
                u = self.facet_displacement
                row["facet_displacement_max"] = 0.0 if u is None else float(np.linalg.norm(u, axis=1).max(initial=0.0))
            if self.scene.coupling.adapt:
                row["window_size"] = self.smallest_window      # the shortest piece this window was run in
            self.results.history_row(row)
        if out.every and self.window % out.every == 0 and self.window != self.scene.n_windows:
            self.write_outputs()
        if out.checkpoint_every and self.window % out.checkpoint_every == 0 and self.window != self.scene.n_windows:
            self.write_checkpoint(scheme)
        self._progress()

    # ---------------------------------------------------------------- restart
    def write_checkpoint(self, scheme) -> None:
        tmp = checkpoint.begin(self.results.path, self.window)
        self.transport.request("dem", "checkpoint", {"path": str(tmp / "dem.npz")})
        if self.has_fem:
            self.transport.request("fem", "checkpoint", {"path": str(tmp / "fem.npz")})
        arrays = {f"scheme_{k}": np.asarray(v) for k, v in scheme.state().items()}
        ex = self.last_exchange
        if ex is not None:
            arrays.update(exchange_dem_force=ex.dem_force, exchange_fe_force=ex.fe_force)
        state = {"window": self.window, "time": self.time, "exchanges": self.exchanges,
                 "displacement_messages": self.displacement_messages,
                 "iterations_total": self.iterations_total,
                 "max_iterations_in_window": self.max_iterations_in_window,
                 "unconverged_windows": self.unconverged_windows, "events": self.events,
                 "window_halvings": self.window_halvings,
                 "interface_residual": self.interface_residual,
                 "outputs": self.results.outputs_state(), "dem_time": self.dem_time, "fem_time": self.fem_time,
                 "exchange_errors": None if ex is None else [ex.force_error, ex.moment_error]}
        checkpoint.commit(self.results.path, tmp, state, arrays)

    def resume_from(self, path: Path, scheme) -> None:
        state, arrays = checkpoint.load(path)
        self.transport.request("dem", "restore", {"path": str(path / "dem.npz")})
        if self.has_fem:
            self.transport.request("fem", "restore", {"path": str(path / "fem.npz")})
        for key in ("window", "time", "exchanges", "displacement_messages", "iterations_total",
                    "max_iterations_in_window",
                    "unconverged_windows", "events", "dem_time", "fem_time", "interface_residual",
                    "window_halvings"):
            setattr(self, key, state[key])
        if state["exchange_errors"] is not None:
            self.last_exchange = Exchange(arrays["exchange_dem_force"], arrays["exchange_fe_force"],
                                          *state["exchange_errors"])
        scheme.load_state({k[len("scheme_"):]: v for k, v in arrays.items() if k.startswith("scheme_")})
        self.results.resume(self.window, state["outputs"])

    def write_outputs(self) -> None:
        index = self.results.output_count()
        depth = None
        for role in (["dem"] + (["fem"] if self.has_fem and self.exchanges else [])):
            name = "fe_body" if role == "fem" else "dem"
            fields = {"path": str(self.results.path / f"{name}_{index:04d}")}
            arrays = {}
            if role == "fem":
                # Written where the body is now, so it lines up with the particles and facets.
                fields["time"] = self.time
                if depth is not None:
                    arrays = {"wear_depth_nodes": self.interface_nodes[self.fe_facet_nodes], "wear_depth": depth}
            reply = self.transport.request(role, "output", fields, arrays)
            if role == "dem":
                # the FE facets' worn depth at their vertices, the FE surface nodes the facets are made of (a
                # facet mesh of its own, dem.facet_mesh, is not drawn on the FE body)
                depth = (np.asarray(reply["fe_vertex_wear_depth"])
                         if "fe_vertex_wear_depth" in reply.arrays and self.fe_facet_nodes is not None else None)
            for file_name in reply.fields["files"]:
                series = "fe_body" if role == "fem" else file_name.split("_")[-1].removesuffix(".vtu")
                self.results.add_output(series, self.time, file_name)

    def _progress(self) -> None:
        """A progress line with ETA: redrawn in place on a terminal, every 10 % into a log."""
        total = self.scene.n_windows
        tty = sys.stderr.isatty()
        if self.quiet or (not tty and self.window % max(1, total // 10) and self.window != total):
            return
        now = time.perf_counter()
        if tty and self.window != total and now - self._last_progress < 0.2:
            return
        self._last_progress = now
        elapsed = now - self._started
        eta = elapsed / self.window * (total - self.window)
        done = self.window / total
        bar = "#" * int(30 * done) + "-" * (30 - int(30 * done))
        line = (f"[{bar}] {100 * done:5.1f}%  window {self.window}/{total}  t = {self.time:.4g} s  "
                f"iterations {self.iterations_total}  ETA {eta:.0f} s")
        print(("\r" + line) if tty else line, end="\n" if not tty or self.window == total else "",
              file=sys.stderr, flush=True)

    # ---------------------------------------------------------------- summary
    def summary(self, wall_time: float) -> dict:
        info = self.dem_info
        summary = {"scene": self.scene.name, "mode": self.scene.coupling.mode, "wall_time_s": wall_time,
                   "dem": {"steps": self.window * info["steps_per_window"], "dt": info["dt"],
                           "critical_dt": info["critical_dt"], "particles": info["particles"],
                           "facets": info["facets"], "total_mass": info["total_mass"],
                           "effects": info["effects"],
                           "threading": {**info["threading"], "chosen_by": self.dem_threads_chosen_by},
                           "compile_time_s": self.compile_time, "wall_time_s": self.dem_time},
                   "processes": ["dem-solver"] + (["fem-solver"] if self.has_fem else [])}
        if self.last_dem_reply is not None:
            reply = self.last_dem_reply.fields
            summary["dem"]["tangential_history_rows"] = reply["tangential_history_rows"]
            # what a large bed costs: the state's arrays, and the DEM process's peak (code and set-up included)
            summary["dem"]["state_mb"] = reply["state_mb"]
            summary["dem"]["memory_peak_mb"] = reply["memory_peak_mb"]
        coupling = {"windows": self.window, "window": self.scene.coupling.window, "exchanges": self.exchanges,
                    "displacement_messages": self.displacement_messages,
                    "iterations_total": self.iterations_total,
                    "max_iterations_in_window": self.max_iterations_in_window,
                    "converged": not self.unconverged_windows}
        if self.unconverged_windows:
            coupling["unconverged_windows"] = self.unconverged_windows
        if self.scene.coupling.adapt:
            coupling["window_halvings"] = self.window_halvings
        if self.interface_residual is not None:
            coupling["interface_residual"] = self.interface_residual
        if self.has_fem and self.exchanges:
            started = time.perf_counter()
            fem = self.transport.request("fem", "results").fields
            self.fem_time += time.perf_counter() - started
            fem["wall_time_s"] = self.fem_time
            fem["solver_threads"] = self.fem_info["solver_threads"]
            summary["fem"] = fem
            ex = self.last_exchange
            coupling.update(force_total=ex.dem_force.sum(axis=0).tolist(),
                            force_conservation_error=ex.force_error, moment_conservation_error=ex.moment_error)
        summary["coupling"] = coupling
        summary["events"] = dict(self.events)
        if self.energy is not None:
            summary["energy"] = dict(self.energy)
        if self.wear is not None:
            summary["wear"] = dict(self.wear)
        if self.bonds is not None:
            summary["bonds"] = dict(self.bonds)
        if self.loads is not None:
            summary["loads"] = [dict(load) for load in self.loads]
        if self.has_fem and self.scene.fem.motion.moves:
            summary["events"]["tool_displacement"] = self.tool_displacement()
        return summary


def write_plots(c: Coupling) -> list[Path]:
    from . import plots
    path, name = c.results.path, c.scene.name
    made = [plots.force_history(path, name)]
    if c.scene.coupling.mode in ("two-way-implicit", "auto"):
        made.append(plots.convergence(path, name, c.scene.coupling.convergence.tolerance))
    fe_files = c.results.series("fe_body")
    if fe_files:
        made.append(plots.surface_von_mises(path, path / fe_files[-1], c.interface_nodes, c.interface_triangles,
                                            name))
    facet_files = c.results.series("facets")
    if c.scene.dem.wear is not None and facet_files:
        made.append(plots.wear_map(path, path / facet_files[-1], name))
    if specimen.applies(c.scene):
        made.append(plots.stress_strain(path, name))
    return [p for p in made if p is not None]


def run(scene: Scene, options: RunOptions) -> dict:
    started = time.perf_counter()
    transport = MasterTransport(options.bind, curve_keys=options.curve_keys)
    results = ResultsDir(options.out)
    if options.resume is None:
        results.write_scene(scene)
    roles = ["dem"] + (["fem"] if scene.fem is not None else [])
    dem_threads, dem_threads_chosen_by = processes.dem_threads(scene, options.threads)
    if options.wait_for_solvers:
        dem_threads_chosen_by = "the DEM process's own command line"
    started_procs: dict = {}
    coupling = None
    faulted: tuple[str, ...] = ()
    try:
        if options.wait_for_solvers:
            print(f"waiting for solvers {', '.join(roles)} at {transport.endpoint}", file=sys.stderr, flush=True)
        else:
            for role in roles:
                threads = processes.fem_threads(scene.fem.solver, options.threads) if role == "fem" \
                    else dem_threads
                proc = processes.start_solver(role, transport.endpoint, options.out / "logs" / f"{role}.log",
                                              threads, options.curve_keys)
                started_procs[role] = proc
                transport.watch_process(role, proc)
        transport.accept(roles, timeout=ACCEPT_TIMEOUT_S * (10 if options.wait_for_solvers else 1))
        results.write_manifest(options.argv, scene, options.threads, {
            "endpoint": transport.endpoint, "processes": {r: p.pid for r, p in transport.peers.items()},
            "resumed_from": None if options.resume is None else str(options.resume)},
            name="manifest.json" if options.resume is None else "manifest.resumed.json")
        coupling = Coupling(scene, transport, results, options.quiet)
        coupling.dem_threads_chosen_by = dem_threads_chosen_by
        coupling.initialise()
        scheme = SCHEMES[scene.coupling.mode].Scheme(coupling)
        if options.resume is not None:
            coupling.resume_from(options.resume, scheme)
        try:
            scheme.run()
        except CouplingDiverged as exc:
            summary = coupling.summary(time.perf_counter() - started)
            summary["coupling"]["converged"] = False
            summary["error"] = str(exc)
            results.write_json("summary.json", summary)
            raise
        coupling.fault_context = "while writing the results"
        coupling.write_outputs()
        summary = coupling.summary(time.perf_counter() - started)
        if specimen.applies(scene):
            summary["specimen"] = specimen.write(results.path, scene)
        results.write_json("summary.json", summary)
        if options.plots:
            coupling.fault_context = "while drawing the plots"
            write_plots(coupling)
        return summary
    except SolverFault as fault:
        faulted = (fault.role,)
        where = coupling.fault_context if coupling else "during start-up"
        last = f"; last good state: window {coupling.window}, t = {coupling.time:.6g} s" if coupling else ""
        log = options.out / "logs" / f"{fault.role}.log"
        tail = processes.log_tail(log)
        raise SolverFault(fault.role, f"{fault.detail} {where}{last}"
                          + (f"\n  last lines of {log}:\n    " + tail.replace("\n", "\n    ") if tail else "")) from None
    finally:
        for role in transport.peers:
            proc = started_procs.get(role)
            if role in faulted or (proc is not None and proc.poll() is not None):
                continue
            try:
                transport.send(role, "shutdown")
            except SolverFault:
                pass
        processes.stop(started_procs, kill=faulted)
        transport.close()
        results.close()
