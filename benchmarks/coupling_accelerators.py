"""Two-way implicit coupling: iterations, unconverged windows and wall time of each accelerator, side by side in
one run, against the one-way run of the same scene.

    python benchmarks/coupling_accelerators.py [--scene pile|plate|both] [--end-time T] [--set KEY=V ...]

pile: configs/pile_on_flexible_plate.toml (300 spheres poured on a soft plate: the hard granular case); plate:
configs/flexible_plate.toml (one indenter, a linear contact). Each accelerator runs with its own defaults
(constant, aitken, iqn-ils, interface-newton), interface-newton also with coupling.adapt toggled against the
scene's setting; the scene's other settings as shipped. One JSON line per run, then a summary line per scene:
the wall time of each run over the one-way run's, and for each run the share of its wall time spent outside the
DEM's windows and the FE's requests (`outside_share`: start-up, mapping, the accelerator, writing results).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SCENES = {"pile": CONFIGS / "pile_on_flexible_plate.toml", "plate": CONFIGS / "flexible_plate.toml"}
ACCELERATORS = ("constant", "aitken", "iqn-ils", "interface-newton")


def run(scene: Path, out: Path, settings: list[str]) -> dict:
    cmd = ["cosim", "run", str(scene), "--out", str(out), "--quiet", "--no-plots"]
    for item in settings:
        cmd += ["--set", item]
    proc = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    path = out / "summary.json"
    if not path.exists():
        return {"settings": settings, "exit": proc.returncode, "error": proc.stderr.strip().splitlines()[-1:]}
    summary = json.loads(path.read_text())
    c = summary["coupling"]
    wall, dem = summary["wall_time_s"], summary["dem"]["wall_time_s"]
    fem = summary.get("fem", {}).get("wall_time_s", 0.0)
    row = {"settings": settings, "exit": proc.returncode, "mode": summary["mode"], "windows": c["windows"],
           "iterations_total": c["iterations_total"], "max_iterations_in_window": c["max_iterations_in_window"],
           "unconverged_windows": len(c.get("unconverged_windows", [])), "window_halvings": c.get("window_halvings"),
           "wall_time_s": wall, "dem_time_s": dem, "fem_time_s": fem,
           "outside_share": (wall - dem - fem) / wall, "error": summary.get("error")}
    if c["windows"]:
        row["iterations_per_window"] = c["iterations_total"] / c["windows"]
    return row


def scene_table(name: str, end_time: float | None, extra: list[str], tmp: Path) -> dict:
    scene = SCENES[name]
    base = list(extra) + ([f"run.end_time={end_time}"] if end_time else [])
    adapt_as_shipped = "adapt = true" in scene.read_text()
    variants = [("one-way", ["coupling.mode=one-way", "coupling.adapt=false"])]
    variants += [(acc, [f"coupling.accelerator.type={acc}"]) for acc in ACCELERATORS]
    variants.append((f"interface-newton, adapt={str(not adapt_as_shipped).lower()}",
                     ["coupling.accelerator.type=interface-newton",
                      f"coupling.adapt={str(not adapt_as_shipped).lower()}"]))
    rows = {}
    for i, (label, settings) in enumerate(variants):
        row = run(scene, tmp / f"{name}-{i}", ["coupling.mode=two-way-implicit"] * (label != "one-way")
                  + settings + base)
        row = {"scene": name, "run": label, **row}
        print(json.dumps(row), flush=True)
        rows[label] = row
    one_way = rows["one-way"]["wall_time_s"]
    return {"scene": name, "end_time": end_time, "one_way_wall_time_s": one_way,
            "wall_over_one_way": {k: r.get("wall_time_s", float("nan")) / one_way
                                  for k, r in rows.items() if k != "one-way"}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default="both", choices=["pile", "plate", "both"])
    parser.add_argument("--end-time", type=float, default=None, help="run.end_time (left out: as shipped)")
    parser.add_argument("--set", action="append", default=[], help="extra scene overrides, KEY=VALUE")
    args = parser.parse_args()
    names = ["plate", "pile"] if args.scene == "both" else [args.scene]
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            print(json.dumps(scene_table(name, args.end_time, args.set, Path(tmp))), flush=True)


if __name__ == "__main__":
    main()
