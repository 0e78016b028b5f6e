"""Large beds on one machine: settled and falling beds of 8k to 1M spheres on a facet plate.

    python benchmarks/dem_scaling.py [--sizes 8k 64k 256k 1m] [--threads 1 2] [--steps 200] [--cache DIR]
                                     [--full-fall SIZE]

Every bed is benchmarks/dem_spheres.py's settled 8k bed (settled once for 20000 steps and kept in --cache)
tiled side by side: 8k 1 x 1, 64k 2 x 4, 256k 4 x 8, 1m 8 x 16 tiles of 0.3 m, on one plate of 20 x 20 x 2
facets a tile, four walls around all. It is written once as a sphere file (`dem.sphere_files`, .npz) that the
scene reads, so the process holds no Python object per sphere. Each figure is a process of its own, so that its
peak memory is its own: it builds the DEM solver from the scene, runs 20 steps untimed (kernels loaded, lists
built), times a list rebuild alone on that state, then runs --steps steps timed.

- settled: the bed as it lies.
- falling: the bed released from rest 0.1 m above the plate, at the end of its fall: every sphere at
  sqrt(2 g h) = 1.40 m/s downwards, the bed a little above the plate so that it stays in the air for the timed
  steps. A bed in free fall moves as one (gravity is uniform, its contact forces relax), so this is its state
  then, and its fastest: its lists are rebuilt most often then. `--full-fall SIZE` simulates that bed's whole
  fall from rest, until its lowest sphere reaches the plate, and reports the rebuild share over the fall and
  window by window.

Per process: wall and CPU time, particle-steps a second in wall-clock and per thread, the rebuilds and their
share of the wall time (rebuilds x a rebuild's time), the sphere-sphere contacts per sphere and the coordination
number (the contacts a sphere touches: pairs at both spheres, facets and walls), the state's bytes per sphere and
the process's peak resident memory per sphere. Within a size the thread counts alternate with the cases. Last
line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

TILES = {"8k": (1, 1), "64k": (2, 4), "256k": (4, 8), "1m": (8, 16)}
TILE = 0.3
DROP = 0.1
UNTIMED_STEPS = 20


def impact_speed(gravity: float = 9.81) -> float:
    return math.sqrt(2.0 * gravity * DROP)


def bed_files(size: str, cache: Path, steps: int) -> dict:
    """The size's settled and falling sphere files (written when absent)."""
    paths = {"settled": cache / f"bed_{size}.npz", "falling": cache / f"bed_{size}_falling_{steps}.npz"}
    if all(p.exists() for p in paths.values()):
        return paths
    import dem_spheres
    import dem_threads
    _, bed = dem_threads.settled_8k(str(cache / "bed_8k_checkpoint.npz"))
    a, b = TILES[size]
    shifts = np.array([[i * TILE, j * TILE, 0.0] for i in range(a) for j in range(b)])
    pos = (bed.state["pos"][None, :, :] + shifts[:, None, :]).reshape(-1, 3)
    radius = np.tile(bed.state["radius"], len(shifts))
    vel = np.tile(bed.state["vel"], (len(shifts), 1))
    np.savez(paths["settled"], position=pos, radius=radius, velocity=vel)
    # high enough that the timed steps end before the lowest sphere reaches the plate
    lift = impact_speed() * (steps + UNTIMED_STEPS) * dem_spheres.DT + 0.002
    falling = np.zeros_like(vel)
    falling[:, 2] = -impact_speed()
    np.savez(paths["falling"], position=pos + [0.0, 0.0, lift], radius=radius, velocity=falling)
    return paths


def scene(file: Path, tiles: tuple[int, int]) -> dict:
    import dem_spheres
    base = dem_spheres.scene(1, 0, TILE)
    lx, ly = tiles[0] * TILE, tiles[1] * TILE
    base["spheres"] = []
    base["sphere_files"] = [{"file": str(file), "material": "glass"}]
    base["walls"] = [{"point": [0.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
                     {"point": [lx, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
                     {"point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0]},
                     {"point": [0.0, ly, 0.0], "normal": [0.0, -1.0, 0.0]}]
    return base


def peak_rss() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmHWM"))


def build_solver(file: Path, tiles: tuple[int, int], window_steps: int):
    import dem_spheres
    from cosim_common.scene import DemSpec, build
    from dem_solver.shapes import FacetMesh
    from dem_solver.solver import DemSolver
    spec = build(DemSpec, scene(file, tiles), "dem")
    facets = FacetMesh.build(*dem_spheres.plate(20 * tiles[0], TILE * tiles[0], 20 * tiles[1], TILE * tiles[1]))
    return DemSolver(spec, facets, window_steps * dem_spheres.DT)


def rebuild_time(solver) -> float:
    """What a rebuild costs a step, timed alone on the solver's state (the better of two; the state is left
    as it was): the lists with their histories, the pairs by sphere, the sphere pass's blocks and the
    contact arrays, as sphere_phases.advance_window does them."""
    import dem_spheres
    from dem_solver import sphere_phases
    st = solver.state
    spheres, run, planes, surface, lists, contacts = dem_spheres.step_records(solver)
    n = len(st["radius"])
    best = math.inf
    for _ in range(2):
        started = time.perf_counter()
        rebuilt = sphere_phases.rebuild_lists(solver.parallel, spheres, run, planes, surface, lists)
        rows = sphere_phases.list_rows(n, rebuilt)
        sphere_phases.sphere_blocks(rows.p_start, rebuilt.wcand_start, rebuilt.cand_start)
        sphere_phases.rebuilt_contacts(solver.parallel, lists, rebuilt, contacts)
        best = min(best, time.perf_counter() - started)
    return best


def contacts_per_sphere(solver) -> tuple[float, float]:
    """Sphere-sphere contacts a sphere (each pair once), and the coordination number: the contacts a sphere
    touches, a pair's at both its spheres, with the facets' and the walls'."""
    st = solver.state
    n = len(st["radius"])
    d = np.linalg.norm(st["pos"][st["pair_j"]] - st["pos"][st["pair_i"]], axis=1)
    pairs = int(np.sum(d < st["radius"][st["pair_i"]] + st["radius"][st["pair_j"]]))
    facets = int(np.sum(st["c_overlap"] > 0.0))
    owner = np.repeat(np.arange(n), np.diff(st["wcand_start"]))
    wall = st["wcand_wall"]
    height = np.einsum("ij,ij->i", st["pos"][owner] - st["wall_point"][wall], solver.walls.normal[wall])
    walls = int(np.sum(height < st["radius"][owner]))
    return pairs / n, (2 * pairs + facets + walls) / n


def worker(args) -> dict:
    import numba
    numba.set_num_threads(args.threads)
    tiles = TILES[args.size]
    solver = build_solver(Path(args.file), tiles, args.steps)
    solver.advance(None, UNTIMED_STEPS)
    st = solver.state
    n = len(st["radius"])
    one_rebuild = rebuild_time(solver)
    rebuilds_before = int(st["counters"][1])
    cpu, started = time.process_time(), time.perf_counter()
    solver.advance(None, args.steps)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    st = solver.state
    rebuilds = int(st["counters"][1]) - rebuilds_before
    contacts = contacts_per_sphere(solver)
    return {"size": args.size, "case": args.worker, "spheres": n, "threads": args.threads,
            "kernels": "serial" if solver.parallel is None else "parallel", "steps": args.steps,
            "wall_s": wall, "cpu_s": cpu, "M_particle_steps_per_s": n * args.steps / wall / 1e6,
            "M_particle_steps_per_s_per_thread": n * args.steps / wall / 1e6 / args.threads,
            "rebuilds": rebuilds, "rebuild_ms": 1e3 * one_rebuild, "rebuild_share": rebuilds * one_rebuild / wall,
            "contacts_per_sphere": contacts[0], "coordination_number": contacts[1],
            "lowest_sphere_gap_m": float(np.min(st["pos"][:, 2] - st["radius"])),
            "state_bytes_per_sphere": sum(v.nbytes for v in st.values() if isinstance(v, np.ndarray)) / n,
            "peak_rss_bytes": peak_rss(), "peak_rss_bytes_per_sphere": peak_rss() / n,
            "load": os.getloadavg()[0]}


def full_fall(args) -> dict:
    """The bed released from rest DROP above the plate, windows of --steps until its lowest sphere reaches
    the plate: each window's rebuilds, time and speed, and the rebuild share over the fall."""
    import numba

    import dem_spheres
    numba.set_num_threads(args.threads)
    tiles = TILES[args.size]
    settled = np.load(args.file)
    lifted = Path(args.file).with_name(f"bed_{args.size}_released.npz")
    np.savez(lifted, position=settled["position"] + [0.0, 0.0, DROP], radius=settled["radius"])
    solver = build_solver(lifted, tiles, args.steps)
    solver.advance(None, 1)
    one_rebuild = rebuild_time(solver)
    windows, total_wall, total_rebuilds = [], 0.0, 0
    while True:
        st = solver.state
        before = int(st["counters"][1])
        started = time.perf_counter()
        solver.advance(None, args.steps)
        wall = time.perf_counter() - started
        st = solver.state
        rebuilds = int(st["counters"][1]) - before
        total_wall += wall
        total_rebuilds += rebuilds
        gap = float(np.min(st["pos"][:, 2] - st["radius"]))
        windows.append({"t_s": solver.time, "speed_m_per_s": float(-np.mean(st["vel"][:, 2])), "rebuilds": rebuilds,
                        "wall_s": wall, "rebuild_share": rebuilds * one_rebuild / wall, "lowest_gap_m": gap})
        if gap <= 0.0 or solver.time > 2.0 * math.sqrt(2.0 * DROP / 9.81):
            break
    n = len(solver.state["radius"])
    return {"size": args.size, "case": "full fall", "spheres": n, "threads": args.threads, "dt": dem_spheres.DT,
            "window_steps": args.steps, "steps": int(solver.state["counters"][0]), "wall_s": total_wall,
            "rebuilds": total_rebuilds, "rebuild_ms": 1e3 * one_rebuild,
            "rebuild_share": total_rebuilds * one_rebuild / total_wall,
            "M_particle_steps_per_s": n * int(solver.state["counters"][0]) / total_wall / 1e6,
            "windows": windows, "load": os.getloadavg()[0]}


def run_worker(size: str, case: str, file: Path, threads: int, steps: int, max_threads: int) -> dict:
    env = {**os.environ, "NUMBA_NUM_THREADS": str(max_threads)}
    out = subprocess.run([sys.executable, __file__, "--worker", case, "--size", size, "--file", str(file),
                          "--threads", str(threads), "--steps", str(steps)], capture_output=True, text=True,
                         env=env)
    if out.returncode != 0:
        raise SystemExit(f"{size} {case} on {threads} threads failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", nargs="+", default=["8k", "64k", "256k", "1m"], choices=list(TILES))
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--cache", default="/tmp/dem_scaling")
    parser.add_argument("--full-fall", choices=list(TILES), help="also simulate this bed's whole fall (windows of "
                        "500 steps, on the most threads given)")
    parser.add_argument("--worker", choices=["settled", "falling", "full-fall"], help=argparse.SUPPRESS)
    parser.add_argument("--size", choices=list(TILES), help=argparse.SUPPRESS)
    parser.add_argument("--file", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        args.threads = args.threads[0]
        import dem_solver  # noqa: F401  (its thread settings precede numba's thread start)
        print(json.dumps(full_fall(args) if args.worker == "full-fall" else worker(args)))
        return 0
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    threads = sorted({t for t in args.threads if t <= (os.cpu_count() or 1)})
    results = {"threads": threads, "cpus": os.cpu_count(), "load_before": os.getloadavg()[0], "runs": []}
    for size in args.sizes:
        files = bed_files(size, cache, args.steps)
        for case in ("settled", "falling"):
            for t in threads:
                run = run_worker(size, case, files[case], t, args.steps, max(threads))
                results["runs"].append(run)
                print(f"{size:>5} {case:8} threads={t} wall M/s={run['M_particle_steps_per_s']:6.2f} "
                      f"rebuilds={run['rebuilds']:3d} ({run['rebuild_ms']:7.1f} ms, share "
                      f"{100 * run['rebuild_share']:4.1f} %) contacts/sphere={run['contacts_per_sphere']:.2f} "
                      f"(coordination {run['coordination_number']:.2f}) "
                      f"state={run['state_bytes_per_sphere']:.0f} B peak={run['peak_rss_bytes_per_sphere']:.0f} B "
                      f"a sphere, load={run['load']:.2f}", file=sys.stderr, flush=True)
    if args.full_fall:
        files = bed_files(args.full_fall, cache, args.steps)
        results["full_fall"] = run_worker(args.full_fall, "full-fall", files["settled"], max(threads), 500,
                                          max(threads))
        fall = results["full_fall"]
        print(f"{args.full_fall} full fall: {fall['steps']} steps, {fall['rebuilds']} rebuilds, share "
              f"{100 * fall['rebuild_share']:.1f} %", file=sys.stderr, flush=True)
    results["load_after"] = os.getloadavg()[0]
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
