"""Large implicit windows against the strongly coupled reference: a window of one DEM step, every step converged.

    python benchmarks/coupling_reference.py [--spheres 60] [--end-time 0.3] [--window 2e-3] [--set KEY=V ...]

The reduced pile (configs/pile_on_flexible_plate.toml with fewer spheres) runs two-way implicit once with
coupling.window = the DEM step (the reference: within a step the DEM's explicit stepping sees the facets where
the last step left them, as any explicit DEM does, so this is as strongly coupled as the DEM allows) and then
with large windows: the scene as shipped, and variants. For the histories of the heap's force on the plate
(facet_force_z, the last step of each window) and of the plate's largest displacement (facet_displacement_max),
at the large windows' ends, it prints the RMS difference from the reference over the run in % of the
reference's peak, raw and averaged over 10 ms (the pour is chaotic grain by grain: single impacts land at other
instants; the load they add up to is what a tool designer reads).
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

SCENE = Path(__file__).resolve().parents[1] / "configs" / "pile_on_flexible_plate.toml"
SMOOTHING_S = 0.01


def run(out: Path, settings: list[str]) -> dict:
    cmd = ["cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--no-plots"]
    for item in settings:
        cmd += ["--set", item]
    proc = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if proc.returncode != 0 or not (out / "summary.json").exists():
        raise SystemExit(f"{' '.join(cmd)} failed: {proc.stderr[-500:]}")
    return json.loads((out / "summary.json").read_text())


def history(out: Path) -> dict[str, np.ndarray]:
    with open(out / "history.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {key: np.array([float(r.get(key) or 0.0) for r in rows]) for key in ("time", "facet_force_z",
                                                                      "facet_displacement_max")}


def smoothed(t: np.ndarray, y: np.ndarray, width: float) -> np.ndarray:
    return np.array([y[(t > ti - width) & (t <= ti)].mean() for ti in t])


def compare(reference: dict, run_history: dict) -> dict:
    t = run_history["time"]
    out = {}
    for key in ("facet_force_z", "facet_displacement_max"):
        ref = np.interp(t, reference["time"], reference[key])
        peak = float(np.abs(reference[key]).max())
        mine = run_history[key]
        ref_smooth = np.interp(t, reference["time"], smoothed(reference["time"], reference[key], SMOOTHING_S))
        out[key] = {"peak": peak, "rms_percent_of_peak": 100 * float(np.sqrt(np.mean((mine - ref) ** 2))) / peak,
                    "rms_percent_of_peak_10ms": 100 * float(np.sqrt(np.mean(
                        (smoothed(t, mine, SMOOTHING_S) - ref_smooth) ** 2))) / peak}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spheres", type=int, default=60)
    parser.add_argument("--end-time", type=float, default=0.3)
    parser.add_argument("--window", type=float, default=2e-3)
    parser.add_argument("--set", action="append", default=[], help="extra scene overrides, KEY=VALUE")
    args = parser.parse_args()
    base = [f"dem.generate.0.count={args.spheres}", f"run.end_time={args.end_time}"] + args.set
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        dt = run(tmp / "probe", base + ["coupling.mode=one-way", "coupling.adapt=false", "run.end_time=0.002"])["dem"]["dt"]
        reference = run(tmp / "reference", base + [f"coupling.window={dt!r}", "coupling.adapt=false",
                                                   "output.checkpoint_every=0"])
        ref_history = history(tmp / "reference")
        print(json.dumps({"run": "reference", "window": dt, "wall_time_s": reference["wall_time_s"],
                          "iterations_total": reference["coupling"]["iterations_total"],
                          "windows": reference["coupling"]["windows"],
                          "unconverged_windows": len(reference["coupling"].get("unconverged_windows", []))}),
              flush=True)
        variants = {"as shipped": [], "window-end load": ["coupling.load=window-end"],
                    "iqn-ils": ["coupling.accelerator.type=iqn-ils"],
                    "one-way": ["coupling.mode=one-way", "coupling.adapt=false"]}
        for name, extra in variants.items():
            out = tmp / name.replace(" ", "_")
            summary = run(out, base + [f"coupling.window={args.window}"] + extra)
            row = {"run": name, "window": args.window, "wall_time_s": summary["wall_time_s"],
                   "iterations_total": summary["coupling"]["iterations_total"],
                   "unconverged_windows": len(summary["coupling"].get("unconverged_windows", []))}
            if name != "one-way":
                row.update(compare(ref_history, history(out)))
            else:
                h = history(out)
                h["facet_displacement_max"] = np.zeros_like(h["time"])     # a rigid plate
                row.update(compare(ref_history, h))
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
