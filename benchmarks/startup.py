"""Start-up cost of a run: the first run with an empty kernel cache (cold), then warm runs, under each of numba's
threading layers that work here (numba's default choice, and each forced with NUMBA_THREADING_LAYER).

    python benchmarks/startup.py [--scenes configs/sphere_on_plate.toml configs/press.toml] [--warm 3]
                                 [--root CHECKOUT] [--layers default omp tbb workqueue]

Wall-clock of the whole `cosim run` command (start-up, both solver processes, results, no plots), and the
summary's DEM and compile times. `--root` runs another checkout's code the same way (an A/B against an older
commit in the same hour). The cold run uses the default layer unless --cold-layer. Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["default", "omp", "tbb", "workqueue"]


def layer_works(layer: str) -> bool:
    probe = "import numba; numba.get_num_threads(); print(numba.threading_layer())"
    env = {**os.environ, "NUMBA_THREADING_LAYER": layer}
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    return done.returncode == 0 and done.stdout.strip() == layer


def run(root: Path, scene: str, out: Path, cache: str, layer: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    env.update(NUMBA_CACHE_DIR=cache, PYTHONPATH=str(root))
    if layer != "default":
        env["NUMBA_THREADING_LAYER"] = layer
    args = [sys.executable, "-m", "cosim.cli", "run", scene, "--out", str(out), "--quiet", "--no-plots",
            "--overwrite"]
    load = os.getloadavg()[0]
    started = time.perf_counter()
    proc = subprocess.run(args, env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=3600,
                          cwd=root)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        sys.exit(proc.stderr)
    summary = json.loads((out / "summary.json").read_text())
    dem = summary["dem"]
    return {"wall_s": round(wall, 2), "dem_s": round(dem["wall_time_s"], 2),
            "compile_s": round(dem.get("compile_time_s", float("nan")), 2),
            "layer": dem.get("threading", {}).get("layer", "?"), "load_before": round(load, 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["configs/sphere_on_plate.toml", "configs/press.toml"])
    ap.add_argument("--warm", type=int, default=3, help="warm runs per layer")
    ap.add_argument("--root", type=Path, default=ROOT, help="the checkout whose code runs")
    ap.add_argument("--layers", nargs="+", default=LAYERS, choices=LAYERS)
    ap.add_argument("--no-cold", action="store_true", help="warm runs only (the cache filled by a first run)")
    ap.add_argument("--cold-layer", default="default", choices=LAYERS, help="the layer of the cold run")
    args = ap.parse_args()
    layers = [layer for layer in args.layers if layer == "default" or layer_works(layer)]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        cache = str(Path(tmp) / "numba_cache")
        for scene in args.scenes:
            entry = {"scene": Path(scene).name}
            first = run(args.root, scene, Path(tmp) / "out", cache, args.cold_layer)
            if not args.no_cold:
                entry["cold"] = first
            for layer in layers:
                runs = [run(args.root, scene, Path(tmp) / "out", cache, layer) for _ in range(args.warm)]
                entry[f"warm_{layer}"] = {"median_wall_s": statistics.median(r["wall_s"] for r in runs),
                                          "median_dem_s": statistics.median(r["dem_s"] for r in runs),
                                          "layer_used": runs[0]["layer"],
                                          "walls_s": [r["wall_s"] for r in runs]}
            print(json.dumps(entry), flush=True)
            results.append(entry)
    print(json.dumps({"benchmark": "startup", "root": str(args.root), "results": results,
                      "targets": {"quick_start_cold_s": 20, "quick_start_warm_s": 2.5, "press_cold_s": 40,
                                  "layers_within": 1.5}}))


if __name__ == "__main__":
    main()
