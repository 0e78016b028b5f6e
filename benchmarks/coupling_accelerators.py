"""Coupling iterations and wall time of each accelerator on configs/flexible_plate.toml.

    python benchmarks/coupling_accelerators.py [--omegas 0.2,0.3,0.4,0.5,0.6] [--predictor constant]

Runs the real CLI once per accelerator (constant relaxation over a sweep of omega, Aitken, IQN-ILS) and prints
one JSON line per run, then a last line with all of them and the ratio IQN-ILS / best constant.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

SCENE = Path(__file__).resolve().parents[1] / "configs" / "flexible_plate.toml"


def run(out: Path, accelerator: str, omega: float, predictor: str, extra: list[str]) -> dict:
    cmd = ["cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--set", f"coupling.predictor={predictor}",
           "--set", f"coupling.accelerator.type={accelerator}", "--set", f"coupling.accelerator.omega={omega}"]
    for item in extra:
        cmd += ["--set", item]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    summary = json.loads((out / "summary.json").read_text())
    c = summary["coupling"]
    return {"accelerator": accelerator, "omega": omega, "predictor": predictor, "exit": proc.returncode,
            "converged": c["converged"], "iterations_total": c["iterations_total"], "windows": c["windows"],
            "max_iterations_in_window": c["max_iterations_in_window"], "wall_time_s": summary["wall_time_s"],
            "force_z": c.get("force_total", [None] * 3)[2]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--omegas", default="0.2,0.3,0.4,0.5,0.6")
    parser.add_argument("--predictor", default="constant", choices=["constant", "linear"])
    parser.add_argument("--set", action="append", default=[], help="extra scene overrides")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        runs = [("constant", float(w)) for w in args.omegas.split(",")] + [("aitken", 0.5), ("iqn-ils", 0.5)]
        for i, (acc, omega) in enumerate(runs):
            row = run(Path(tmp) / str(i), acc, omega, args.predictor, args.set)
            print(json.dumps(row), flush=True)
            rows.append(row)
    constant = [r for r in rows if r["accelerator"] == "constant" and r["converged"]]
    best = min(constant, key=lambda r: r["iterations_total"]) if constant else None
    iqn = next(r for r in rows if r["accelerator"] == "iqn-ils")
    print(json.dumps({"runs": rows, "best_constant_omega": best and best["omega"],
                      "iqn_over_best_constant": best and iqn["iterations_total"] / best["iterations_total"]}))


if __name__ == "__main__":
    main()
