"""Hard cases for the DEM's stability guard (dem_solver/guard.py), each hard for a reason of its own, run through
the CLI with the guard on and off: stable (the guard's figures well below 1), stopped by the guard with its line,
or, with the guard off, what it would have let through.

    python benchmarks/hard_cases.py [--cases NAME ...] [--out DIR] [--guard on|off|both]

Prints a table (markdown) of each case: rc, the check that tripped and its ratio, the worst of each check
(ratio to its limit), the energy balance's error over the energy given, the largest kinetic energy, wall time.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"

PINCHED_SPHERE = """
[run]
end_time = 0.04
[dem]
gravity = [0.0, 0.0, 0.0]
dt_safety = 0.9
[[dem.materials]]
name = "steel"
density = 2387.3
[dem.contact]
law = "linear"
stiffness = 1.0e6
restitution = 0.95
[[dem.spheres]]
position = [0.0, 0.0, 0.01]
radius = 0.01
material = "steel"
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "steel"
[[dem.walls]]
point = [0.0, 0.0, 0.0205]
normal = [0.0, 0.0, -1.0]
material = "steel"
motion = { velocity = [0.0, 0.0, -0.05] }
[coupling]
window = 2.0e-3
"""

PINCHED_ROCK = """
[run]
end_time = 0.1
[dem]
gravity = [0.0, 0.0, -9.81]
dt_safety = 0.82
[[dem.materials]]
name = "rock"
density = 2700.0
[dem.contact]
law = "volumetric"
volumetric_stiffness = 5.0e10
tangential_stiffness = 1.0e9
friction_angle = 0.5
[[dem.polyhedra]]
voronoi = { size = [0.03, 0.03, 0.03], seed = 2 }
position = [0.0, 0.0, 0.0]
lowest_z = 0.0
material = "rock"
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "rock"
[[dem.walls]]
point = [0.0, 0.0, 0.04]
normal = [0.0, 0.0, -1.0]
material = "rock"
motion = { velocity = [0.0, 0.0, -0.3] }
[coupling]
window = 1.0e-3
"""

SIZE_RATIO = """
[run]
end_time = 0.03
[dem]
gravity = [0.0, 0.0, -9.81]
[[dem.materials]]
name = "rock"
density = 2600.0
[dem.contact]
law = "linear"
stiffness = 1.0e4
restitution = 0.5
[[dem.spheres]]
position = [0.0, 0.0, 0.0005]
radius = 0.0005
material = "rock"
[[dem.spheres]]
position = [0.003, 0.0, 0.0005]
radius = 0.0005
material = "rock"
[[dem.spheres]]                 # a boulder 100 times their size, 1 mm over them at 1 m/s
position = [0.0015, 0.0, 0.052]
radius = 0.05
velocity = [0.0, 0.0, -1.0]
material = "rock"
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "rock"
[coupling]
window = 1.0e-3
"""

WEDGED_ROCK = """
[run]
end_time = 0.3
[dem]
gravity = [0.0, 0.0, -9.81]
[[dem.materials]]
name = "rock"
density = 2700.0
[dem.contact]
law = "volumetric"
volumetric_stiffness = 5.0e10
tangential_stiffness = 1.0e9
friction_angle = 0.5
[[dem.polyhedra]]
voronoi = { size = [0.03, 0.03, 0.03], seed = 2 }
position = [0.0, 0.0, 0.03]
material = "rock"
[[dem.meshes]]
file = "groove.stl"
material = "rock"
[coupling]
window = 1.0e-3
"""

SETTLED_BED = """
[run]
end_time = 10.0
[dem]
gravity = [0.0, 0.0, -9.81]
dt = 1.0e-5
[[dem.materials]]
name = "sand"
density = 2600.0
[dem.contact]
law = "linear"
stiffness = 2.0e4
restitution = 0.5
friction_angle = 0.5
[[dem.pack]]
region = "box"
lo = [0.0, 0.0, 0.0]
hi = [0.03, 0.03, 0.02]
solid_fraction = 0.5
radius_min = 0.0015
radius_max = 0.002
material = "sand"
seed = 1
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "sand"
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
material = "sand"
[[dem.walls]]
point = [0.03, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
material = "sand"
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "sand"
[[dem.walls]]
point = [0.0, 0.03, 0.0]
normal = [0.0, -1.0, 0.0]
material = "sand"
[coupling]
window = 1.0e-2
[output]
every = 0
"""


def groove(folder: Path) -> None:
    """A V-groove of two 30-degree faces meeting along the y axis, 0.2 m long: where a rock wedges on the edge
    two facets share."""
    import meshio
    import numpy as np
    half, rise = 0.1, 0.1 * np.tan(np.radians(30.0))
    points = np.array([[-half, -half, rise], [0.0, -half, 0.0], [0.0, half, 0.0], [-half, half, rise],
                       [half, -half, rise], [half, half, rise]])
    triangles = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    meshio.write(folder / "groove.stl", meshio.Mesh(points, [("triangle", triangles)]))


# name: (scene file or text, --set overrides, what makes it hard)
CASES = {
    "bare_roller": (CONFIGS / "roller.toml", ["dem.meshes.0.material=steel"],
                    "a kinematic steel roller driven 8 mm into rigid rocks on a steel plate"),
    "pinched_sphere": (PINCHED_SPHERE, [], "a sphere between two walls at 0.9 of the one-contact step"),
    "pinched_rock": (PINCHED_ROCK, [], "a rock squeezed between the floor and a closing lid at 0.3 m/s"),
    "fast_hertz": (CONFIGS / "sphere_on_plate.toml",
                   [f"dem.spheres.{i}.velocity=[0.0, 0.0, -20.0]" for i in range(5)],
                   "spheres at 20 m/s onto the FE plate's facets at the default step"),
    "low_restitution": (CONFIGS / "sphere_on_plate.toml", ["dem.contact.restitution=0.05"],
                        "e = 0.05: a dashpot near its critical damping"),
    "bonded_beam_to_failure": (CONFIGS / "tension_test.toml", [], "a bonded specimen pulled until it breaks"),
    "heavy_pile_on_soft_block": (CONFIGS / "pile_on_flexible_plate.toml", ["fem.material.E=1.0e6"],
                                 "a pile landing on a 1 MPa FE block, two-way"),
    "fast_tool": (CONFIGS / "tine_in_soil.toml", ["fem.motion.velocity=[10.0, 0.0, 0.0]", "run.end_time=0.03"],
                  "the tine at 10 m/s through the bed"),
    "roller_on_springs": (CONFIGS / "roller.toml", ["dem.meshes.0.material=steel",
                                                    "dem.meshes.0.motion.force_limit=3000.0"],
                          "the bare steel roller, its drive limited to 3 kN (motion.force_limit)"),
    "size_ratio_100": (SIZE_RATIO, [], "a boulder landing on two fines 100 times smaller"),
    "wedged_rock": (WEDGED_ROCK, [], "a rock dropped into a V-groove, wedged on the edge its two facets share"),
    "settled_bed_1e6_steps": (SETTLED_BED, [], "a bed of spheres settling and resting over 10^6 steps"),
}


def run_case(name: str, out: Path, guard: bool) -> dict:
    scene, overrides, _ = CASES[name]
    if isinstance(scene, str):
        path = out / f"{name}.toml"
        path.write_text(scene)
        scene = path
        groove(out)
    run_dir = out / f"{name}-guard-{'on' if guard else 'off'}"
    args = [sys.executable, "-m", "cosim.cli", "run", str(scene), "--out", str(run_dir), "--overwrite", "--quiet",
            "--no-plots"]
    for item in overrides + [f"dem.guard.enabled={'true' if guard else 'false'}"]:
        args += ["--set", item]
    started = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, stdin=subprocess.DEVNULL, cwd=ROOT)
    wall = time.perf_counter() - started
    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    energy = summary.get("energy") or {}
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    return {"case": name, "guard": guard, "rc": proc.returncode, "wall_s": wall,
            "error": errors[0] if errors else "", "worst": summary.get("guard") or {},
            "energy_error": energy.get("relative_error"), "largest_kinetic": energy.get("largest_kinetic"),
            "dissipated_in_contacts": energy.get("dissipated_in_contacts")}


def table(rows: list[dict]) -> str:
    checks = ("energy_error", "dissipation", "overlap", "depth", "speed", "step")
    head = ["case", "guard", "rc", *checks, "largest K (J)", "contacts dissipated (J)", "wall (s)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        worst = r["worst"]
        lines.append("| " + " | ".join([r["case"], "on" if r["guard"] else "off", str(r["rc"])]
                                       + [f"{worst[c]:.3g}" if c in worst else "" for c in checks]
                                       + [f"{r['largest_kinetic']:.3g}" if r["largest_kinetic"] is not None else "",
                                          f"{r['dissipated_in_contacts']:.3g}"
                                          if r["dissipated_in_contacts"] is not None else "",
                                          f"{r['wall_s']:.0f}"]) + " |")
    trips = [f"- {r['case']}: {r['error']}" for r in rows if r["error"]]
    return "\n".join(lines + ([""] + trips if trips else []))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--out", type=Path, default=Path("results/hard_cases"))
    parser.add_argument("--guard", choices=("on", "off", "both"), default="both")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    modes = {"on": [True], "off": [False], "both": [True, False]}[args.guard]
    rows = []
    for name in args.cases:
        for guard in modes:
            rows.append(run_case(name, args.out, guard))
            print(f"{name} guard {'on' if guard else 'off'}: rc {rows[-1]['rc']}", file=sys.stderr, flush=True)
    (args.out / "hard_cases.json").write_text(json.dumps(rows, indent=1))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
