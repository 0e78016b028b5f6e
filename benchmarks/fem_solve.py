"""FEM set-up and solve times and memory for P2 blocks, per linear solver.

    python benchmarks/fem_solve.py [--sizes 10k 50k 200k] [--solvers cholmod pardiso superlu pyamg]

Each (size, solver) runs in its own process so that its peak memory is its own. The block is the seed's
(0.3 x 0.3 x 0.1 m, bottom fixed, the top face loaded by random nodal forces); set-up = mesh, assembly,
supports and factorization (or AMG hierarchy); a re-solve is a 1 % perturbed load (warm-started for CG).
The last line of output is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

SIZES = {"10k": [10, 10, 4], "50k": [18, 18, 6], "200k": [30, 30, 9]}
SOLVERS = ["cholmod", "cholmod-refblas", "pardiso", "superlu", "pyamg"]
SKIP = {("superlu", "200k"): "SuperLU needs > 10 min and several GB at 200k DOF (19-42 s, 1.7-2 GB at 50k)",
        ("cholmod-refblas", "200k"): "reference BLAS: ~180 s set-up at 200k DOF (solver study), 6x OpenBLAS"}


def worker(size: str, solver: str) -> dict:
    import numpy as np
    from cosim_common.scene import FemSpec, build
    from fem_solver.body import ElasticBody, peak_memory_mb
    base_mb = peak_memory_mb()
    spec = build(FemSpec, {"order": 2, "mesh": {"size": [0.3, 0.3, 0.1], "divisions": SIZES[size],
                                                  "origin": [0, 0, -0.1]},
                           "material": {"E": 2.1e11, "nu": 0.3}, "solver": solver.split("-")[0]}, "fem")
    started = time.perf_counter()
    body = ElasticBody(spec)
    setup = time.perf_counter() - started
    rng = np.random.default_rng(0)
    load = rng.normal(size=(len(body.interface.nodes), 3)) * 100.0
    times = []
    for k in range(4):
        t = time.perf_counter()
        body.solve_interface_load(load * (1 + 0.01 * k))
        times.append(time.perf_counter() - t)
    f = body.f
    u = body.u
    free = body.system.free
    residual = np.linalg.norm((body.system.K @ u - f)[free]) / np.linalg.norm(f[free])
    t = time.perf_counter()
    body.nodal_stress()
    stress = time.perf_counter() - t
    backend = body.system.backend
    return {"size": size, "solver": solver, "dofs": body.n_dofs, "free_dofs": int(len(free)),
            "setup_s": round(setup, 3), "first_solve_s": round(times[0], 4),
            "resolve_s": round(sorted(times[1:])[1], 4), "stress_recovery_s": round(stress, 3),
            "relative_residual": float(residual), "peak_memory_mb": round(peak_memory_mb(), 1),
            "memory_over_start_mb": round(peak_memory_mb() - base_mb, 1),
            "cg_iterations": getattr(backend, "iterations", None), "blas": getattr(backend, "blas", None)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=list(SIZES), choices=list(SIZES))
    parser.add_argument("--solvers", nargs="+", default=SOLVERS, choices=SOLVERS)
    parser.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        if args.worker[1] == "cholmod-refblas":
            os.environ["FEM_SOLVER_NO_OPENBLAS"] = "1"
        print(json.dumps(worker(*args.worker)))
        return 0
    from fem_solver.solve import available
    results = []
    for size in args.sizes:
        for solver in args.solvers:
            if not available(solver.split("-")[0]):
                results.append({"size": size, "solver": solver, "skipped": "not installed"})
                continue
            if (solver, size) in SKIP:
                results.append({"size": size, "solver": solver, "skipped": SKIP[(solver, size)]})
                continue
            load = os.getloadavg()[0]
            env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
            proc = subprocess.run([sys.executable, __file__, "--worker", size, solver], capture_output=True,
                                  text=True, env=env, timeout=3600)
            if proc.returncode != 0:
                lines = proc.stderr.strip().splitlines()
                results.append({"size": size, "solver": solver,
                                "error": lines[-1] if lines else f"exit status {proc.returncode}"})
            else:
                row = json.loads(proc.stdout.strip().splitlines()[-1])
                row["load_before"] = round(load, 2)
                results.append(row)
            print(json.dumps(results[-1]), file=sys.stderr, flush=True)
    machine = {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
               "python": platform.python_version()}
    try:
        machine["cpu"] = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                              if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(json.dumps({"benchmark": "fem_solve", "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                      "machine": machine, "results": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
