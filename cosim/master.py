"""The coupling master: starts the solvers a scene needs, owns time and the mapping, writes the results."""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim_common import checkpoint, replies
from cosim_common.transport import MasterTransport, SolverFault

from . import processes, specimen
from . import scene as scene_mod
from .compliance import InterfaceCompliance
from .failures import GuardTripped
from .mapping import MAPPINGS, Mapping, faces
from .progress import Progress
from .results import ResultsDir
from .run_record import RunRecord
from .scene import Scene
from .schemes import SCHEMES
from .schemes.two_way_implicit import CouplingDiverged
from .solver_clients import DemClient, FemClient

ACCEPT_TIMEOUT_S = 60.0
MAPPING_TOLERANCE = 1e-9
# A facet mesh of the scene's own lies on the FE surface to the files' precision only: this fraction of its size.
OWN_FACET_MESH_TOLERANCE = 1e-3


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
    """What a coupling scheme works with: the two solvers, the mapping, the run's record, the outputs."""

    def __init__(self, scene: Scene, transport: MasterTransport, results: ResultsDir, quiet: bool):
        self.scene = scene
        self.results = results
        self.quiet = quiet
        self.record = RunRecord()
        self.dem = DemClient(transport, self.record)
        self.fem = FemClient(transport, self.record) if scene.fem is not None else None
        self.has_fem = self.fem is not None
        self.mapping: Mapping | None = None
        self.compliance: InterfaceCompliance | None = None
        self.dem_setup: replies.DemStarted | None = None
        self.fem_setup: replies.FemStarted | None = None
        self.last_dem_reply: replies.DemWindow | None = None    # the last window the DEM ran, trials included
        self.last_window: replies.DemWindow | None = None       # the last window accepted
        self.last_exchange: Exchange | None = None
        self.dem_threads_chosen_by = ""
        self.compile_time = 0.0
        self.fault_context = "during start-up"
        self.stopped = False
        self.n_facet_vertices = 0
        self.interface_nodes: np.ndarray | None = None
        self.interface_triangles: np.ndarray | None = None
        self.fe_facet_nodes: np.ndarray | None = None   # the FE surface nodes that are the DEM facets' vertices
        self.facet_displacement: np.ndarray | None = None   # two-way: the facets' displacement the DEM ran with
        self.smallest_window = scene.coupling.window
        self.progress = Progress(scene.n_windows, quiet)

    # ---------------------------------------------------------------- set-up
    def initialise(self) -> None:
        """Sets both solvers up. The DEM compiles its kernels, where it has to, while the FE body is built."""
        arrays, fields = {}, {}
        fe_facets = self.scene.dem.facet_mesh is None     # the DEM meets the FE body on its surface's own facets
        dem_section = scene_mod.to_dict(self.scene.dem)
        kernels = self.dem.kernels(dem_section)
        compiling = None
        if not kernels.compiled:
            if not self.quiet:
                length = f"about {kernels.estimate_s} s on 2 cores; " if kernels.estimate_s else ""
                print(f"compiling the DEM's kernels for this scene ({kernels.variant}: {length}once for these "
                      "sources, later runs load them from the cache; `cosim warmup` compiles them ahead)",
                      file=sys.stderr, flush=True)
            compiling = self.dem.start_compiling(dem_section, self.has_fem)
        if self.has_fem:
            self.fem_setup = fe = self.fem.init(scene_mod.to_dict(self.scene.fem), self.scene.coupling.window)
            coords = np.array(fe["interface_coords"])
            triangles = np.array(fe["interface_triangles"])
            self.interface_nodes, self.interface_triangles = np.array(fe["interface_nodes"]), triangles
            if fe_facets:
                self.fe_facet_nodes, dem_triangles = faces.dem_facets(triangles)
                arrays = {"facet_vertices": coords[self.fe_facet_nodes], "facet_triangles": dem_triangles}
            fields["fe_motion"] = scene_mod.to_dict(self.scene.fem.motion)
            # 6-node faces of the FE surface are loaded from the contacts (`mapping.faces`)
            fields["contacts_output"] = (MAPPINGS[self.scene.coupling.mapping].NEEDS_CONTACTS
                                         or (fe_facets and faces.is_quadratic(triangles)))
        if compiling is not None:
            self.compile_time = self.dem.compiled(compiling)
        self.dem_setup = self.dem.init(dem_section, self.scene.coupling.window, fields, arrays)
        if self.has_fem:
            size = float(np.linalg.norm(np.ptp(coords, axis=0)))
            tolerance = MAPPING_TOLERANCE if fe_facets else OWN_FACET_MESH_TOLERANCE * size
            dem_vertices = np.array(self.dem_setup["facet_vertices"])
            self.mapping = MAPPINGS[self.scene.coupling.mapping].for_coupling(dem_vertices, coords, triangles,
                                                                               tolerance, size, fe_facets)
            self.n_facet_vertices = len(dem_vertices)
            self.compliance = InterfaceCompliance(self, self.n_facet_vertices)

    def tool_displacement(self) -> list[float]:
        """The FE body's rigid displacement now (zero for a body at rest)."""
        return self.scene.fem.motion.displacement(self.record.time) if self.has_fem else [0.0, 0.0, 0.0]

    # ---------------------------------------------------------------- steps the schemes use
    def advance_dem(self, u_end: np.ndarray | None = None, tangent: str | None = None,
                    steps: int | None = None, jitter: tuple[float, str] | None = None) -> replies.DemWindow:
        """One DEM window (of `steps` DEM steps; None: the coupling window) with the FE facets moving to u_end;
        with `tangent` (the load, window-end or window-mean), the reply also carries the contact tangent of
        those forces; with `jitter` (eps, the load), the load's jitter at the scale eps (noise_floor)."""
        window = self.record.windows_done
        self.fault_context = f"in window {window + 1} (t = {self.record.time:.6g} s)"
        self.record.displacement_messages += u_end is not None
        self.last_dem_reply = self.dem.advance(window, u_end, tangent, steps, jitter)
        if self.last_dem_reply.guard_trip:
            raise GuardTripped(f"the DEM's stability guard stopped the run: {self.last_dem_reply.guard_trip}")
        return self.last_dem_reply

    def noise_floor(self, reply: replies.DemWindow) -> float | None:
        """The window map's noise floor (m) from a reply that carries force_jitter: the FE interface's answer to
        the DEM's force jitter, |S df| (one solve with the factorization in hand, the FE state untouched). None
        where the DEM did not measure it (a window that stopped, a re-run its stability guard undid)."""
        jitter = reply.arrays.get("force_jitter")
        if jitter is None or not np.all(np.isfinite(jitter)):
            return None
        return float(np.linalg.norm(self.compliance.apply(np.asarray(jitter).ravel())))

    def checkpoint_dem(self) -> None:
        self.dem.keep_window_start(self.record.windows_done)

    def restore_dem(self) -> None:
        self.dem.back_to_window_start(self.record.windows_done)

    def log_iteration(self, iteration: int, residual: float, measure: float, relaxation, converged: bool,
                      window_size: float, floor: float | None = None, state: str = "") -> None:
        """A row of convergence.csv: `floor` the map's noise floor (m) where this iteration measured it, `state`
        on a window's last row (converged, converged_at_floor, unconverged, halved)."""
        self.results.convergence_row({"window": self.record.windows_done + 1, "iteration": iteration,
                                      "residual_norm": residual, "measure": measure,
                                      "relaxation": "" if relaxation is None else relaxation,
                                      "converged": int(converged), "window_size": window_size,
                                      "floor": "" if floor is None else floor, "state": state})

    def window_iterations(self, iterations: int, converged: bool, floor: float | None = None) -> None:
        """A window's count; `floor` (m) where it was accepted at its noise floor."""
        record = self.record
        record.iterations_total += iterations
        record.max_iterations_in_window = max(record.max_iterations_in_window, iterations)
        if not converged:
            record.unconverged_windows.append(record.windows_done + 1)
        if floor is not None:
            record.windows_at_floor += 1
            record.noise_floor_max = max(record.noise_floor_max, floor)

    def exchange(self, dem_force: np.ndarray) -> np.ndarray:
        """Maps DEM vertex forces (or, footprint mapping, the last step's contacts) to the FE body, solves it,
        returns the displacement of the DEM vertices."""
        dem_force, fe_force, force_error, moment_error = self.mapping.loads(dem_force, self.last_dem_reply)
        # the DEM's forces are in the FE body's own axes; its frame's loads are taken at the window's end
        solved = self.fem.solve(self.record.windows_done, float(self.last_dem_reply.fe_motion_time), fe_force)
        self.last_exchange = Exchange(dem_force, fe_force, force_error, moment_error)
        self.record.exchanges += 1
        return self.mapping.displacements_to_dem(np.array(solved["interface_displacement"]))

    def end_window(self, reply: replies.DemWindow, scheme) -> None:
        """Bookkeeping after the DEM finished a window: history, events, outputs, progress."""
        record, events = self.record, self.record.events
        record.windows_done += 1
        record.time = float(reply.time)
        self.last_window = reply
        facet_force = reply.tool_force if reply.tool_force is not None else [0.0, 0.0, 0.0]
        events["peak_facet_force"] = max(events["peak_facet_force"], float(np.linalg.norm(facet_force)))
        events["max_penetration"] = max(events.get("max_penetration", 0.0), float(reply.max_penetration))
        if reply.stopped:
            self.stopped = True
            events["stop_reason"] = reply.stop_reason
            events["wall_force"] = float(np.linalg.norm(reply.wall_force))
        window, out = record.windows_done, self.scene.output
        last = window == self.scene.n_windows
        if window % out.history_every == 0 or last or self.stopped:
            self.results.history_row(self._history_row(reply))
        if out.every and window % out.every == 0 and not last:
            self.write_outputs()
        if out.checkpoint_every and window % out.checkpoint_every == 0 and not last:
            self.write_checkpoint(scheme)
        self.progress.show(window, record.time, record.iterations_total)

    def _history_row(self, reply: replies.DemWindow) -> dict:
        row = {"time": self.record.time, "window": self.record.windows_done, **reply.history}
        if self.scene.coupling.mode != "one-way":
            # the largest displacement of a facet vertex the DEM ran with (0 while auto runs one-way)
            u = self.facet_displacement
            row["facet_displacement_max"] = 0.0 if u is None else float(np.linalg.norm(u, axis=1).max(initial=0.0))
        if self.scene.coupling.adapt:
            row["window_size"] = self.smallest_window      # the shortest piece this window was run in
        return row

    # ---------------------------------------------------------------- restart
    def write_checkpoint(self, scheme) -> None:
        tmp = checkpoint.begin(self.results.path, self.record.windows_done)
        self.dem.checkpoint(str(tmp / "dem.npz"))
        if self.has_fem:
            self.fem.checkpoint(str(tmp / "fem.npz"))
        arrays = {f"scheme_{k}": np.asarray(v) for k, v in scheme.state().items()}
        ex = self.last_exchange
        if ex is not None:
            arrays.update(exchange_dem_force=ex.dem_force, exchange_fe_force=ex.fe_force)
        state = {"record": self.record.state(), "outputs": self.results.outputs_state(),
                 "exchange_errors": None if ex is None else [ex.force_error, ex.moment_error]}
        checkpoint.commit(self.results.path, tmp, state, arrays)

    def resume_from(self, path: Path, scheme) -> None:
        state, arrays = checkpoint.load(path)
        self.dem.restore(str(path / "dem.npz"))
        if self.has_fem:
            self.fem.restore(str(path / "fem.npz"))
        self.record.restore(state["record"])
        if state["exchange_errors"] is not None:
            self.last_exchange = Exchange(arrays["exchange_dem_force"], arrays["exchange_fe_force"],
                                          *state["exchange_errors"])
        scheme.load_state({k[len("scheme_"):]: v for k, v in arrays.items() if k.startswith("scheme_")})
        self.results.resume(self.record.windows_done, state["outputs"])

    def write_outputs(self) -> None:
        index = self.results.output_count()
        outputs = self.dem.output(str(self.results.path / f"dem_{index:04d}"))
        for file_name in outputs.files:
            self.results.add_output(file_name.split("_")[-1].removesuffix(".vtu"), self.record.time, file_name)
        if self.has_fem and self.record.exchanges:
            # the FE facets' worn depth at their vertices, the FE surface nodes the facets are made of (a facet
            # mesh of its own, dem.facet_mesh, is not drawn on the FE body)
            arrays = ({"wear_depth_nodes": self.interface_nodes[self.fe_facet_nodes],
                       "wear_depth": np.asarray(outputs["fe_vertex_wear_depth"])}
                      if "fe_vertex_wear_depth" in outputs.arrays and self.fe_facet_nodes is not None else {})
            # written where the body is now (its motion's time: a held drive runs late), so it lines up with the
            # particles and facets
            fe_outputs = self.fem.output(str(self.results.path / f"fe_body_{index:04d}"),
                                         float(self.last_dem_reply.fe_motion_time), arrays)
            for file_name in fe_outputs.files:
                self.results.add_output("fe_body", self.record.time, file_name)

    # ---------------------------------------------------------------- summary
    def summary(self, wall_time: float) -> dict:
        setup, record = self.dem_setup, self.record
        last = self.last_window
        summary = {"scene": self.scene.name, "mode": self.scene.coupling.mode, "wall_time_s": wall_time,
                   "dem": {"steps": record.windows_done * setup.steps_per_window, "dt": setup.dt,
                           "critical_dt": setup.critical_dt,
                           # an inflow adds particles as it runs
                           "particles": setup.particles if last is None else last.particles,
                           "facets": setup.facets,
                           "total_mass": setup.total_mass if last is None else last.total_mass,
                           "effects": setup.effects,
                           "threading": {**setup.threading, "chosen_by": self.dem_threads_chosen_by},
                           "compile_time_s": self.compile_time, "wall_time_s": record.solver_seconds["dem"]},
                   "processes": ["dem-solver"] + (["fem-solver"] if self.has_fem else [])}
        if last is not None:
            summary["dem"]["tangential_history_rows"] = last.tangential_history_rows
            # what a large bed costs: the state's arrays, and the DEM process's peak (code and set-up included)
            summary["dem"]["state_mb"] = last.state_mb
            summary["dem"]["memory_peak_mb"] = last.memory_peak_mb
        coupling = {"windows": record.windows_done, "window": self.scene.coupling.window,
                    "exchanges": record.exchanges, "displacement_messages": record.displacement_messages,
                    "iterations_total": record.iterations_total,
                    "max_iterations_in_window": record.max_iterations_in_window,
                    "converged": not record.unconverged_windows}
        if record.unconverged_windows:
            coupling["unconverged_windows"] = record.unconverged_windows
        if self.scene.coupling.mode in ("two-way-implicit", "auto"):
            # windows accepted at their map's noise floor, and the largest such floor (m)
            coupling["windows_at_floor"] = record.windows_at_floor
            coupling["noise_floor_max"] = record.noise_floor_max
        if self.scene.coupling.adapt:
            coupling["window_halvings"] = record.window_halvings
        if record.interface_residual is not None:
            coupling["interface_residual"] = record.interface_residual
        if self.has_fem and record.exchanges:
            fem = self.fem.results()
            fem["wall_time_s"] = record.solver_seconds["fem"]
            fem["solver_threads"] = self.fem_setup.solver_threads
            summary["fem"] = fem
            ex = self.last_exchange
            coupling.update(force_total=ex.dem_force.sum(axis=0).tolist(),
                            force_conservation_error=ex.force_error, moment_conservation_error=ex.moment_error)
        summary["coupling"] = coupling
        summary["events"] = dict(record.events)
        summary.update(last.summaries if last is not None else {})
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
        except GuardTripped as exc:
            # nothing lost: the last good window's outputs and a checkpoint of it (the DEM undid the bad one)
            coupling.fault_context = "while writing the last good window"
            coupling.write_outputs()
            coupling.write_checkpoint(scheme)
            record = coupling.record
            message = (f"{exc}. The last good window ({record.windows_done}, t = {record.time:.6g} s) is written "
                       f"with a checkpoint: after the change, `cosim run SCENE --resume {options.out}` goes on "
                       "from there")
            summary = coupling.summary(time.perf_counter() - started)
            summary["error"] = message
            # what the guard saw in the window it stopped, beside the last good window's results
            summary["guard"] = coupling.last_dem_reply.summaries["guard"]
            results.write_json("summary.json", summary)
            raise GuardTripped(message) from None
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
        last = (f"; last good state: window {coupling.record.windows_done}, t = {coupling.record.time:.6g} s"
                if coupling else "")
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
