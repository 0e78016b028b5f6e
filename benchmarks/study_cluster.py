"""A study on Dask against the same study run one variant after another (issue 17): the flexible plate's 16
variants (four coupling windows times four tolerances), first `--jobs 1`, then through a LocalCluster of 2
worker processes (`--jobs 2`, dask.distributed installed: `pip install 'dem-fem-cosim[cluster]'`).

    python benchmarks/study_cluster.py [--end-time 0.05] [--jobs 2] [--out DIR]

Checks that the two study.csv files hold the same results to the last digit (every column but the times, the
worker and the Pareto front, which follows from the times) and prints JSON: each study's wall time (the whole
`cosim study` command, the cluster's start included) and the sums of its variants' wall and CPU times.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "configs" / "flexible_plate.toml"
VARY = ["--vary", "coupling.window=1e-2,5e-3,2.5e-3,1.25e-3",
        "--vary", "coupling.convergence.tolerance=1e-3,1e-4,1e-5,1e-6"]
# What depends on where and when a variant ran, not on its results.
RUN_COLUMNS = {"wall_time_s", "process_wall_time_s", "cpu_time_s", "worker", "pareto"}


def study(out: Path, end_time: float, jobs: int) -> tuple[float, list[dict]]:
    cmd = [sys.executable, "-m", "cosim.cli", "study", str(SCENE), "--set", f"run.end_time={end_time}", *VARY,
           "--jobs", str(jobs), "--out", str(out), "--quiet"]
    started = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600, stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    with open(out / "study.csv") as f:
        return wall, list(csv.DictReader(f))


def summary(wall: float, rows: list[dict]) -> dict:
    return {"wall_time_s": round(wall, 2), "variants": len(rows),
            "variants_wall_time_s": round(sum(float(r["process_wall_time_s"]) for r in rows), 2),
            "variants_cpu_time_s": round(sum(float(r["cpu_time_s"]) for r in rows), 2),
            "workers": sorted({r["worker"] for r in rows})}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--end-time", type=float, default=0.05, help="simulated time of each variant, s")
    parser.add_argument("--jobs", type=int, default=2, help="the LocalCluster's worker processes")
    parser.add_argument("--out", type=Path, help="keep the two studies here (default: a temporary directory)")
    args = parser.parse_args()
    try:
        import distributed  # noqa: F401
    except ImportError:
        sys.exit("needs dask.distributed: pip install 'dem-fem-cosim[cluster]'")
    with tempfile.TemporaryDirectory() as tmp:
        base = args.out or Path(tmp)
        seq_wall, seq = study(base / "sequential", args.end_time, 1)
        par_wall, par = study(base / f"cluster{args.jobs}", args.end_time, args.jobs)
    same = [{k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in seq] == \
        [{k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in par]
    print(json.dumps({"scene": SCENE.name, "end_time_s": args.end_time, "identical_results": same,
                      "sequential": summary(seq_wall, seq), f"local_cluster_{args.jobs}": summary(par_wall, par),
                      "speed-up": round(seq_wall / par_wall, 2)}, indent=1))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
