"""Two-way implicit on granular scenes nobody tuned it on (issue 34): each scene at the two-way-implicit
defaults against its one-way run.

    python benchmarks/two_way_granular.py [--scene NAME ...] [--out DIR] [--set KEY=V ...]

The scenes are benchmarks/two_way_granular/*.toml, six granular loads that are hard in different ways (their
headers say how): beads poured on a rubber block, rocks dropped on a thin plate, a bed under a slowly pressed
soft plate, a nylon tine through a bed, rocks on a membrane-like plate, a heap at rest on a foam support. Their
[coupling] sets only the mode and the window: everything else is the defaults a new user gets. The one setting
the benchmark adds is coupling.convergence.on_max_iterations = "continue", so that a run goes on past its first
unconverged window and its count means something (at the default, "stop", the run would end at the first one,
reported as `first_unconverged`).

One JSON line per run, then one per scene: windows converged (within the tolerance, or at the map's noise floor
where the criterion says so) and unconverged, iterations per window (mean, max), the noise floor the runs
measured, the FE support's vertical reaction over the particles' weight at the end (the heap's is statics: 1
within 1 %; the others are dynamic), and the wall time against the one-way run's.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

SCENES = Path(__file__).resolve().parent / "two_way_granular"
DEFAULTS_BUT = ["coupling.convergence.on_max_iterations=continue"]


def run(scene: Path, out: Path, settings: list[str]) -> dict:
    cmd = [sys.executable, "-m", "cosim.cli", "run", str(scene), "--out", str(out), "--quiet", "--no-plots",
           "--threads", "1"]
    for item in settings:
        cmd += ["--set", item]
    proc = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    path = out / "summary.json"
    if not path.exists():
        return {"exit": proc.returncode, "error": [line for line in proc.stderr.splitlines()
                                                   if line.startswith("Error")][:1]}
    summary = json.loads(path.read_text())
    c = summary["coupling"]
    wall, dem = summary["wall_time_s"], summary["dem"]["wall_time_s"]
    fem = summary.get("fem", {})
    gravity = tomllib.loads(scene.read_text())["dem"].get("gravity", [0.0, 0.0, -9.81])
    weight = summary["dem"]["total_mass"] * abs(gravity[2])
    row = {"exit": proc.returncode, "mode": summary["mode"], "windows": c["windows"],
           "iterations_total": c["iterations_total"], "max_iterations_in_window": c["max_iterations_in_window"],
           "unconverged": len(c.get("unconverged_windows", [])),
           "first_unconverged": (c.get("unconverged_windows") or [None])[0],
           "at_floor": c.get("windows_at_floor", 0), "floor_max": c.get("noise_floor_max"),
           "reaction_over_weight": abs(fem["reaction_total"][2]) / weight if "reaction_total" in fem else None,
           "wall_time_s": wall, "dem_time_s": dem, "fem_time_s": fem.get("wall_time_s", 0.0),
           "error": summary.get("error")}
    if c["windows"]:
        row["iterations_per_window"] = c["iterations_total"] / c["windows"]
    convergence = out / "convergence.csv"
    if convergence.exists():
        with convergence.open() as f:
            rows = list(csv.DictReader(f))
        floors = [float(r["floor"]) for r in rows if r.get("floor")]
        if floors:
            row["floor_median"] = float(np.median(floors))
    return row


def scene_table(scene: Path, extra: list[str], out: Path) -> dict:
    rows = {}
    for label, settings in (("one-way", ["coupling.mode=one-way"]), ("two-way-implicit", DEFAULTS_BUT)):
        row = {"scene": scene.stem, "run": label, **run(scene, out / f"{scene.stem}-{label}", settings + extra)}
        print(json.dumps(row), flush=True)
        rows[label] = row
    two = rows["two-way-implicit"]
    one_way = rows["one-way"].get("wall_time_s", float("nan"))
    return {"scene": scene.stem, "windows": two.get("windows"),
            "converged": None if "windows" not in two else two["windows"] - two["unconverged"],
            "of_which_at_floor": two.get("at_floor"), "unconverged": two.get("unconverged"),
            "first_unconverged": two.get("first_unconverged"),
            "iterations_per_window": two.get("iterations_per_window"),
            "max_iterations_in_window": two.get("max_iterations_in_window"),
            "floor_median": two.get("floor_median"), "floor_max": two.get("floor_max"),
            "reaction_over_weight": two.get("reaction_over_weight"),
            "wall_time_s": two.get("wall_time_s"), "one_way_wall_time_s": one_way,
            "wall_over_one_way": two.get("wall_time_s", float("nan")) / one_way, "error": two.get("error")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    names = sorted(p.stem for p in SCENES.glob("*.toml"))
    parser.add_argument("--scene", action="append", choices=names, help="a scene (repeatable; left out: all)")
    parser.add_argument("--out", type=Path, default=None, help="keep the runs' results here (left out: a "
                        "temporary folder)")
    parser.add_argument("--set", action="append", default=[], help="extra scene overrides, KEY=VALUE")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        for name in args.scene or names:
            print(json.dumps(scene_table(SCENES / f"{name}.toml", args.set, out)), flush=True)


if __name__ == "__main__":
    main()
