"""The bonded cantilever beside the FE cantilever (issue 18): the same plate, clamp and tip load as a bonded-DEM
body and as an FE body, with the bonds' stiffness calibrated by the tension test, and the cost of each.

    python benchmarks/bonded_cantilever.py [--radius-scale 1.0] [--calibration-length 0.12] [--out DIR]

1. Calibration: configs/tension_test.toml's test on a box of the plate's section (30 x 10 mm), --calibration-length
   long (default 120 mm, four widths: the grips hold the ends' lateral contraction, which stiffens a short
   specimen, 5 % at 40 mm), packed and bonded as configs/bonded_cantilever.toml's plate (its radii times
   --radius-scale, its bonds), pulled to a strain of 1.25e-4, gives the bonded material's Young's modulus E_b;
   the bonds' stiffness is then scaled by E / E_b (the modulus is linear in the bonds' stiffness:
   tests/test_tension.py) to the FE plate's E.
2. The bonded cantilever, configs/bonded_cantilever.toml with the calibrated stiffness: its tip deflection (the
   loaded spheres' mean displacement at the end, summary.json `loads`) and its root stress, the Love-Weber mean
   stress sigma_xx = sum f_i (x_j - x_i)_x / V of the bonds whose midpoint lies in the root's top layer
   (x 2-7 mm, z 7.5-10 mm, the whole width).
3. The FE cantilever, configs/flexible_plate.toml's plate and material at the bonded plate's length, loaded by
   `fem-solver solve` with the same tip force on three points across the loaded end's top: its deflection at the
   loaded end's centre and its sigma_xx, the mean of probes spread over the same root layer.
4. Euler-Bernoulli beside them: F a^3 / 3EI and M(x) z / I averaged over the layer.

Prints one JSON object per model, then the ratios; wall and CPU time are the whole commands' (processes and
start-up included).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
LAYER = {"x": (0.002, 0.007), "z": (0.0075, 0.01)}


def timed(args: list[str]) -> tuple[float, float]:
    """Runs a command; its wall time and its processes' CPU time."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(args, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed:\n{done.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def write_toml(path: Path, data: dict) -> Path:
    import tomli_w
    path.write_text(tomli_w.dumps(data))
    return path


def plate_scene(scale: float, stiffness: float | None) -> dict:
    data = tomllib.loads((CONFIGS / "bonded_cantilever.toml").read_text())
    pack = data["dem"]["pack"][0]
    pack["radius_min"] *= scale
    pack["radius_max"] *= scale
    if stiffness is not None:
        for bond in data["dem"]["bonds"]:
            ratio = bond["shear_stiffness"] / bond["normal_stiffness"]
            bond["normal_stiffness"], bond["shear_stiffness"] = stiffness, ratio * stiffness
    return data


GRIP = 0.004          # m: each grip holds this much of the specimen's ends
GRIP_SPEED = 0.005    # m/s, each
STRAIN = 1.25e-4      # at the end: elastic, the bonds far from their strength


def calibrate(work: Path, plate: dict, length: float) -> dict:
    """The tension test of a box of the plate's section, packed and bonded as the plate."""
    data = tomllib.loads((CONFIGS / "tension_test.toml").read_text())
    b, h = plate["dem"]["pack"][0]["hi"][1], plate["dem"]["pack"][0]["hi"][2]
    data["run"]["end_time"] = STRAIN * (length - 2 * GRIP) / (2 * GRIP_SPEED)
    pack = {**plate["dem"]["pack"][0], "lo": [0.0, 0.0, 0.0], "hi": [b, h, length]}
    data["dem"]["materials"] = [m for m in plate["dem"]["materials"] if m["name"] == pack["material"]]
    data["dem"]["pack"] = [pack]
    data["dem"]["contact"] = plate["dem"]["contact"]
    data["dem"]["bonds"] = [bond for bond in plate["dem"]["bonds"] if bond.get("to", "spheres") == "spheres"]
    data["dem"]["dt_safety"] = plate["dem"].get("dt_safety", 0.2)
    # grips of the end 4 mm, pulled apart slowly enough that the specimen stays elastic and quasi-static
    wide = max(b, h)
    data["dem"]["grips"] = [
        {"lo": [-wide, -wide, -0.001], "hi": [2 * wide, 2 * wide, GRIP], "velocity": [0.0, 0.0, -GRIP_SPEED]},
        {"lo": [-wide, -wide, length - GRIP], "hi": [2 * wide, 2 * wide, length + 0.001],
         "velocity": [0.0, 0.0, GRIP_SPEED]}]
    scene = write_toml(work / "calibration.toml", data)
    out = work / "calibration"
    wall, cpu = timed(["cosim", "run", str(scene), "--out", str(out), "--quiet", "--overwrite", "--no-plots"])
    summary = json.loads((out / "summary.json").read_text())
    return {"young_modulus": summary["specimen"]["young_modulus"], "spheres": summary["dem"].get("particles"),
            "wall_s": wall, "cpu_s": cpu}


def love_weber_sxx(bonds_vtu: Path, region: dict) -> float:
    import meshio
    mesh = meshio.read(bonds_vtu)
    pair = mesh.cells[0].data
    ends = mesh.points[pair]
    mid = ends.mean(axis=1)
    inside = ((mid[:, 0] >= region["x"][0]) & (mid[:, 0] <= region["x"][1])
              & (mid[:, 2] >= region["z"][0]) & (mid[:, 2] <= region["z"][1]))
    branch = ends[:, 1] - ends[:, 0]
    normal = branch / np.linalg.norm(branch, axis=1)[:, None]
    force_on_i = (-mesh.cell_data["normal_force"][0][:, None] * normal + mesh.cell_data["shear_force"][0])
    volume = (region["x"][1] - region["x"][0]) * region["width"] * (region["z"][1] - region["z"][0])
    return float(np.sum(force_on_i[inside, 0] * branch[inside, 0]) / volume)


def bonded(work: Path, plate: dict) -> dict:
    scene = write_toml(work / "bonded_cantilever.toml", plate)
    out = work / "bonded"
    wall, cpu = timed(["cosim", "run", str(scene), "--out", str(out), "--quiet", "--overwrite", "--no-plots"])
    summary = json.loads((out / "summary.json").read_text())
    load = summary["loads"][0]
    region = {**LAYER, "width": plate["dem"]["pack"][0]["hi"][1]}
    last = sorted(out.glob("dem_*_bonds.vtu"))[-1]
    return {"model": "bonded DEM", "spheres": summary["dem"].get("particles"), "bonds": summary["bonds"]["count"],
            "broken": summary["bonds"]["broken"], "tip_deflection": -load["displacement"][2],
            "root_stress_xx": love_weber_sxx(last, region), "dem_wall_s": summary["dem"]["wall_time_s"],
            "wall_s": wall, "cpu_s": cpu}


def fe(work: Path, plate: dict) -> dict:
    length, b, h = plate["dem"]["pack"][0]["hi"]
    load = plate["dem"]["loads"][0]
    x_load = 0.5 * (load["lo"][0] + length)
    force = load["force"][2]
    with open(work / "tip.csv", "w") as f:
        f.write("x,y,z,fx,fy,fz\n")
        for y in (b / 6, b / 2, 5 * b / 6):
            f.write(f"{x_load},{y},{h},0,0,{force / 3}\n")
    probes = [{"name": "tip", "point": [x_load, b / 2, h / 2]}]
    layer = [(x, y, z) for x in np.linspace(*LAYER["x"], 5) for y in np.linspace(0.1 * b, 0.9 * b, 5)
             for z in np.linspace(LAYER["z"][0], 0.999 * LAYER["z"][1], 5)]
    probes += [{"name": f"root{k}", "point": list(map(float, p))} for k, p in enumerate(layer)]
    probe_text = "[" + ", ".join(f'{{name = "{p["name"]}", point = {p["point"]}}}' for p in probes) + "]"
    out = work / "fe"
    wall, cpu = timed(["fem-solver", "solve", str(CONFIGS / "flexible_plate.toml"), "--forces", str(work / "tip.csv"),
                       "--out", str(out), "--set", f"fem.mesh.size=[{length}, {b}, {h}]",
                       "--set", f"fem.mesh.divisions=[{round(length / 0.005)}, 6, 2]", "--set",
                       f"fem.probes={probe_text}"])
    summary = json.loads((out / "summary.json").read_text())
    found = summary["fem"]["probes"]
    return {"model": "FE (P2)", "dofs": summary["fem"]["dofs"], "tip_deflection": -found["tip"]["displacement"][2],
            "root_stress_xx": float(np.mean([found[f"root{k}"]["stress"][0] for k in range(len(layer))])),
            "wall_s": wall, "cpu_s": cpu}


def beam(plate: dict, modulus: float) -> dict:
    length, b, h = plate["dem"]["pack"][0]["hi"]
    load = plate["dem"]["loads"][0]
    a = 0.5 * (load["lo"][0] + length)
    force = abs(load["force"][2])
    inertia = b * h ** 3 / 12
    x = 0.5 * sum(LAYER["x"])
    z = 0.5 * sum(LAYER["z"]) - h / 2
    return {"model": "Euler-Bernoulli", "tip_deflection": force * a ** 3 / (3 * modulus * inertia),
            "root_stress_xx": force * (a - x) * z / inertia}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--radius-scale", type=float, default=1.0, help="the plate's sphere radii times this")
    parser.add_argument("--calibration-length", type=float, default=0.12, help="the tension specimen's length, m")
    parser.add_argument("--out", type=Path, help="keep the runs here (default: a temporary folder)")
    args = parser.parse_args(argv)
    modulus = tomllib.loads((CONFIGS / "flexible_plate.toml").read_text())["fem"]["material"]["E"]
    with tempfile.TemporaryDirectory() as tmp:
        work = args.out or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        plate = plate_scene(args.radius_scale, None)
        given = plate["dem"]["bonds"][0]["normal_stiffness"]
        (work / "given").mkdir(exist_ok=True)
        first = calibrate(work / "given", plate, args.calibration_length)
        stiffness = given * modulus / first["young_modulus"]
        print(json.dumps({"calibration": "tension test of the plate's section", "length": args.calibration_length,
                          "normal_stiffness": given,
                          **first, "calibrated_normal_stiffness": stiffness, "load": os.getloadavg()[0]}),
              flush=True)
        plate = plate_scene(args.radius_scale, stiffness)
        rows = [bonded(work, plate), fe(work, plate), beam(plate, modulus)]
        for row in rows:
            print(json.dumps({**row, "load": os.getloadavg()[0]}), flush=True)
        print(json.dumps({"bonded_over_fe_deflection": rows[0]["tip_deflection"] / rows[1]["tip_deflection"],
                          "bonded_over_fe_root_stress": rows[0]["root_stress_xx"] / rows[1]["root_stress_xx"],
                          "bonded_over_fe_wall_time": rows[0]["wall_s"] / rows[1]["wall_s"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
