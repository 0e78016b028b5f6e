"""Thread scaling of the DEM: settled beds of 8k, 250k (and 1M) spheres and the press, at 1, 2, 4, 8, 16
threads where the machine has them.

    python benchmarks/dem_threads.py [--beds 8k 250k 1m] [--threads 1 2 4 8 16] [--steps 1000] [--rounds 5]
                                     [--bed8k FILE] [--bed250k FILE] [--bed1m FILE] [--press] [--rocks N ...]

The 8k bed is benchmarks/dem_spheres.py's (settled for 20000 steps, or read from --bed8k, which is written
when absent); the 250k bed is 32 copies of it side by side (4 x 8 tiles, 1.2 x 2.4 m, one facet plate and
four walls around all), a constructed packing at rest but for its seams; the 1M bed is 128 copies (8 x 16
tiles), and the large beds report their state's bytes per sphere and the process's peak memory per sphere
(the scene's Python objects included). Every thread count runs the same
window from the same state, in turn, --rounds times in one process (so a slow minute of a shared machine
hits every count alike); the figures are the medians. One thread runs the serial kernels, as the solver
does; more run the parallel ones. Per bed: the step's wall time, the neighbour-list rebuild (timed alone on
the bed's state) and the force pass (a step without a rebuild), with the speed-up and parallel efficiency
against one thread.

The ceiling: a loop of sines with no memory traffic and no serial part, at each count (what the cores give
at best at that time). --press runs `cosim run configs/press.toml --threads T` (one polyhedron, ~25
contacts) for each count, in turn, and reads the DEM's time from summary.json. --rocks N ... times piles of N
polyhedra (benchmarks/poly_box.py's, one window of --rock-steps after one untimed), the polyhedron rows
shared among the threads from poly_phases.PARALLEL_FROM_BODIES bodies on. Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def tiled_scene(pos: np.ndarray, radius: np.ndarray, box: float, tiles: tuple[int, int]) -> dict:
    import dem_spheres
    base = dem_spheres.scene(1, 0, box)
    spheres = []
    for a in range(tiles[0]):
        for b in range(tiles[1]):
            shift = np.array([a * box, b * box, 0.0])
            spheres += [{"radius": float(r), "material": "glass", "position": (p + shift).tolist()}
                        for p, r in zip(pos, radius)]
    lx, ly = tiles[0] * box, tiles[1] * box
    base["spheres"] = spheres
    base["walls"] = [{"point": [0.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
                     {"point": [lx, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
                     {"point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0]},
                     {"point": [0.0, ly, 0.0], "normal": [0.0, -1.0, 0.0]}]
    return base


def settled_8k(path: str | None):
    """The 8k bed's solver, settled (read from `path` when it exists, else settled and written there)."""
    import dem_spheres
    from cosim_common.scene import DemSpec, build
    from dem_solver.shapes import FacetMesh
    from dem_solver.solver import DemSolver
    spec = build(DemSpec, dem_spheres.scene(8000, 0, 0.3), "dem")
    solver = DemSolver(spec, FacetMesh.build(*dem_spheres.plate(20, 0.3)), 500 * dem_spheres.DT)
    if path and os.path.exists(path):
        solver.restore(path)
    else:
        for _ in range(40):
            solver.advance(None)
        if path:
            solver.checkpoint(path)
    return spec, solver


def time_bed(name: str, spec, facets, state, threads: list[int], steps: int, rounds: int) -> dict:
    import numba

    import dem_spheres
    from dem_solver import sphere_phases
    from dem_solver.solver import DemSolver
    n = len(state["radius"])
    solver = DemSolver(spec, facets, steps * dem_spheres.DT)
    solver.state = state
    solver.state["counters"][3] = 0  # the first step rebuilds the lists, as after a restart
    solver.checkpoint()
    short = DemSolver(spec, facets, 10 * dem_spheres.DT)
    kernels = {t: sphere_phases.SERIAL if t == 1 else sphere_phases.PARALLEL for t in threads}
    for t in threads:  # compiles (or loads) both kernel sets before any timing
        numba.set_num_threads(t)
        solver.restore()
        short.state, short.parallel = solver.state, kernels[t]
        short.advance(None)
    walls = {t: [] for t in threads}
    rebuild = {t: [] for t in threads}
    rebuilds = {}
    for _ in range(rounds):
        for t in threads:
            numba.set_num_threads(t)
            solver.parallel = kernels[t]
            solver.restore()
            st = solver.state
            spheres, run, planes, surface, lists, _ = dem_spheres.step_records(solver)
            started = time.perf_counter()
            sphere_phases.rebuild_lists(solver.parallel, spheres, run, planes, surface, lists)
            rebuild[t].append(time.perf_counter() - started)
            before = int(st["counters"][1])
            started = time.perf_counter()
            solver.advance(None)
            walls[t].append(time.perf_counter() - started)
            rebuilds[t] = int(solver.state["counters"][1]) - before
    base = float(np.median(walls[threads[0]]))
    rows = []
    for t in threads:
        wall = float(np.median(walls[t]))
        rb = float(np.median(rebuild[t]))
        force_pass = (wall - rebuilds[t] * rb) / steps
        rows.append({"threads": t, "kernels": "serial" if kernels[t] is None else "parallel",
                     "wall_s": wall, "wall_s_all": walls[t], "M_particle_steps_per_s": n * steps / wall / 1e6,
                     "speedup": base / wall, "efficiency": base / wall / (t / threads[0]),
                     "rebuild_ms": 1e3 * rb, "rebuilds": rebuilds[t], "force_pass_us_per_step": 1e6 * force_pass})
    st = solver.state
    d = np.linalg.norm(st["pos"][st["pair_j"]] - st["pos"][st["pair_i"]], axis=1)
    contacts = int(np.sum(d < st["radius"][st["pair_i"]] + st["radius"][st["pair_j"]]))
    return {"bed": name, "spheres": n, "steps": steps, "rounds": rounds, "sphere_contacts_per_sphere": contacts / n,
            "rows": rows}


def time_rocks(count: int, threads: list[int], steps: int, rounds: int) -> dict:
    """benchmarks/poly_box.py's rocks (Voronoi grains, 20 mm, nearly packed in a box of five walls): the
    window from the same state at each thread count in turn, one thread on the serial kernels."""
    import numba

    import poly_box
    from cosim_common.scene import DemSpec, build
    from dem_solver import sphere_phases
    from dem_solver.shapes import FacetMesh
    from dem_solver.solver import DemSolver
    spec = build(DemSpec, poly_box.scene(count, 0.0198), "dem")
    dt = DemSolver(spec, FacetMesh.empty(), 1.0).critical_dt * spec.dt_safety
    solver = DemSolver(spec, FacetMesh.empty(), steps * dt)
    solver.advance(None)  # compiles the kernels the scene chooses; the pile finds its contacts
    solver.checkpoint()
    kernels = {t: sphere_phases.SERIAL if t == 1 else sphere_phases.PARALLEL for t in threads}
    for t in threads:
        numba.set_num_threads(t)
        solver.restore()
        solver.parallel = kernels[t]
        solver.advance(None)
    walls = {t: [] for t in threads}
    for _ in range(rounds):
        for t in threads:
            numba.set_num_threads(t)
            solver.parallel = kernels[t]
            solver.restore()
            started = time.perf_counter()
            solver.advance(None)
            walls[t].append(time.perf_counter() - started)
    st = solver.state
    base = float(np.median(walls[threads[0]]))
    return {"bed": f"{count} rocks", "polyhedra": count, "steps": steps, "rounds": rounds,
            "pair_candidates": int(len(st["pp_i"])),
            "touching_pairs": int((np.abs(st["hist_pp"]).sum(axis=1) > 0).sum()),
            "rows": [{"threads": t, "kernels": "serial" if kernels[t] is None else "parallel",
                      "wall_s": float(np.median(walls[t])), "wall_s_all": walls[t],
                      "us_per_body_step": 1e6 * float(np.median(walls[t])) / steps / count,
                      "speedup": base / float(np.median(walls[t])),
                      "efficiency": base / float(np.median(walls[t])) / (t / threads[0])} for t in threads]}


def peak_rss() -> int:
    """The process's peak resident memory (bytes): the scene's Python objects included."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmHWM"))


def machine_ceiling(threads: list[int], rounds: int) -> dict:
    """The speed-up of a loop with no memory traffic and no serial part (sines summed), timed in turn with
    the beds: what the machine's cores give at best at that time (a virtual machine's cores are shared)."""
    import numba

    @numba.njit(parallel=True)
    def sines(out):
        for b in numba.prange(out.shape[0]):
            x = 0.0
            for r in range(20000):
                x += np.sin(b * 1e-3 + r * 1e-4)
            out[b] = x
    out = np.zeros(256)
    sines(out)
    times = {t: [] for t in threads}
    for _ in range(rounds):
        for t in threads:
            numba.set_num_threads(t)
            started = time.perf_counter()
            sines(out)
            times[t].append(time.perf_counter() - started)
    base = float(np.median(times[threads[0]]))
    return {t: base / float(np.median(times[t])) for t in threads}


def time_press(threads: list[int], rounds: int) -> dict:
    times = {t: [] for t in threads}
    for _ in range(rounds + 1):  # the first round compiles and is not counted
        for t in threads:
            with tempfile.TemporaryDirectory() as out:
                subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(ROOT / "configs" / "press.toml"),
                                "--threads", str(t), "--out", out, "--overwrite", "--no-plots", "--quiet"],
                               check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
                summary = json.loads((Path(out) / "summary.json").read_text())
                times[t].append(summary["dem"]["wall_time_s"])
    base = float(np.median(times[threads[0]][1:]))
    return {"bed": "press", "rows": [{"threads": t, "dem_s": float(np.median(times[t][1:])), "dem_s_all": times[t][1:],
                                      "speedup": base / float(np.median(times[t][1:]))} for t in threads]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--beds", nargs="*", default=["8k", "250k"], choices=["8k", "250k", "1m"])
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2, 4, 8, 16])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--bed8k", help="checkpoint of the settled 8k bed: reused if present, else written")
    parser.add_argument("--bed250k", help="checkpoint of the 250k bed after its 500 steps: reused if present, "
                        "else written")
    parser.add_argument("--bed1m", help="the same for the 1M bed (8k tiled 8 x 16)")
    parser.add_argument("--press", action="store_true", help="also time the press (whole cosim runs)")
    parser.add_argument("--rocks", nargs="*", type=int, default=[], metavar="N",
                        help="also time piles of N polyhedra (benchmarks/poly_box.py's rocks), --rock-steps steps")
    parser.add_argument("--rock-steps", type=int, default=200)
    args = parser.parse_args(argv)
    threads = sorted({t for t in args.threads if t <= (os.cpu_count() or 1)})
    os.environ.setdefault("NUMBA_NUM_THREADS", str(max(threads)))
    import dem_solver  # noqa: F401  (its thread settings precede numba's thread start)
    import dem_spheres
    from cosim_common.scene import DemSpec, build
    from dem_solver.shapes import FacetMesh
    from dem_solver.solver import DemSolver
    results = {"threads": threads, "cpus": os.cpu_count(), "load_before": os.getloadavg()[0], "beds": []}
    if set(args.beds) & {"8k", "250k", "1m"}:
        spec8, bed = settled_8k(args.bed8k)
    if "8k" in args.beds:
        results["beds"].append(time_bed("8k settled", spec8, bed.facets, bed.state, threads, args.steps,
                                        args.rounds))
        print(json.dumps(results["beds"][-1]), file=sys.stderr)
    for name, tiles, path in (("250k", (4, 8), args.bed250k), ("1m", (8, 16), args.bed1m)):
        if name not in args.beds:
            continue
        spec = build(DemSpec, tiled_scene(bed.state["pos"], bed.state["radius"], 0.3, tiles), "dem")
        facets = FacetMesh.build(*dem_spheres.plate(20 * tiles[0], 0.3 * tiles[0], 20 * tiles[1], 0.3 * tiles[1]))
        big = DemSolver(spec, facets, 500 * dem_spheres.DT)
        if path and os.path.exists(path):
            big.restore(path)
        else:
            big.advance(None)  # the tiles' seams and their lost tangential history settle for 500 steps
            if path:
                big.checkpoint(path)
        n = len(big.state["radius"])
        results["beds"].append(time_bed(f"{n // 1000}k settled (8k tiled {tiles[0]} x {tiles[1]})", spec, facets,
                                        big.state, threads, args.steps, args.rounds))
        results["beds"][-1]["state_bytes_per_sphere"] = sum(
            v.nbytes for v in big.state.values() if isinstance(v, np.ndarray)) / n
        results["beds"][-1]["peak_rss_bytes_per_sphere"] = peak_rss() / n
        del big
        print(json.dumps(results["beds"][-1]), file=sys.stderr)
    for count in args.rocks:
        results["beds"].append(time_rocks(count, threads, args.rock_steps, args.rounds))
        print(json.dumps(results["beds"][-1]), file=sys.stderr)
    results["ceiling_speedup"] = machine_ceiling(threads, 3 * args.rounds)
    if args.press:
        results["beds"].append(time_press(threads, args.rounds))
    results["load_after"] = os.getloadavg()[0]
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
