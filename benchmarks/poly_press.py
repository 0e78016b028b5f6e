"""The seed's polyhedron press end to end: `cosim run configs/press.toml` (settle, press to 50 kN, FE block
one-way), first with an empty numba cache (cold: every kernel compiles), then again with that cache (warm).

    python benchmarks/poly_press.py [--scene configs/press.toml] [--set KEY=VALUE ...]

Wall-clock of the whole command (start-up, both solver processes, results), and the summary's DEM and FEM
times. Last line: one JSON object.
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

ROOT = Path(__file__).resolve().parents[1]


def run(scene: str, out: Path, cache: str, sets: list[str]) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT)}
    args = ["cosim", "run", scene, "--out", str(out), "--quiet"] + [a for s in sets for a in ("--set", s)]
    load = os.getloadavg()[0]
    t = time.perf_counter()
    proc = subprocess.run(args, env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=3600)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        sys.exit(proc.stderr)
    summary = json.loads((out / "summary.json").read_text())
    return {"wall_s": round(wall, 2), "dem_s": round(summary["dem"]["wall_time_s"], 2),
            "fem_s": round(summary["fem"]["wall_time_s"], 2), "dem_steps": summary["dem"]["steps"],
            "wall_force_N": round(summary["events"]["wall_force"], 1),
            "stop_reason": summary["events"]["stop_reason"], "load_before": load, "load_after": os.getloadavg()[0]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=str(ROOT / "configs" / "press.toml"))
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cache = str(Path(tmp) / "numba_cache")
        cold = run(args.scene, Path(tmp) / "cold", cache, args.set)
        warm = run(args.scene, Path(tmp) / "warm", cache, args.set)
    print(json.dumps({"benchmark": "poly_press_end_to_end", "scene": Path(args.scene).name, "cold": cold,
                      "warm": warm, "target_warm_s": 10.0}))


if __name__ == "__main__":
    main()
