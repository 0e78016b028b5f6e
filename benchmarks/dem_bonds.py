"""Bonded spheres' throughput: a packed box specimen in tension, with its bonds and without them.

    python benchmarks/dem_bonds.py [--n 20000] [--steps 2000] [--threads 1]

The box (square section, 1.3 times as long) is packed by dem.pack with radii 0.6-1.0 mm at solid fraction 0.55,
sized for about --n spheres; the spheres closer than 50 um are bonded as in configs/tension_test.toml
(k_n 2e13 Pa/m); grips of the end 4 mm pull it apart at 0.05 m/s each. Both runs take the same packing and the
same step (the bonded one's automatic step), so their ratio is the bonds' cost. Timed: --steps steps after 200
untimed ones (compile). Prints one JSON object per run, then the ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

R_MIN, R_MAX, FRACTION = 0.0006, 0.001, 0.55
MEAN_VOLUME = 3.14159265 / 3.0 * (R_MAX ** 4 - R_MIN ** 4) / (R_MAX - R_MIN)


def scene(n: int, bonded: bool) -> dict:
    side = (n * MEAN_VOLUME / FRACTION / 1.3) ** (1.0 / 3.0)
    length = 1.3 * side
    out = {"gravity": [0.0, 0.0, 0.0], "cundall_damping": 0.5,
           "materials": [{"name": "rock", "density": 2600.0}],
           "contact": {"law": "linear", "stiffness": 4.0e6, "restitution": 0.3, "friction": 0.5},
           "pack": [{"region": "box", "lo": [0.0, 0.0, 0.0], "hi": [side, side, length], "solid_fraction": FRACTION,
                     "radius_min": R_MIN, "radius_max": R_MAX, "material": "rock", "seed": 1}],
           "grips": [{"lo": [-1.0, -1.0, -1.0], "hi": [1.0, 1.0, 0.004], "velocity": [0.0, 0.0, -0.05]},
                     {"lo": [-1.0, -1.0, length - 0.004], "hi": [1.0, 1.0, 1.0], "velocity": [0.0, 0.0, 0.05]}]}
    if bonded:
        out["bonds"] = [{"materials": ["rock", "rock"], "gap": 5.0e-5, "normal_stiffness": 2.0e13,
                         "shear_stiffness": 8.0e12, "tensile_strength": 2.0e7, "shear_strength": 4.0e7}]
    return out


def run(n: int, steps: int, bonded: bool, dt: float | None) -> dict:
    from cosim_common.scene import DemSpec, build
    from dem_solver.shapes import FacetMesh
    from dem_solver.solver import DemSolver
    data = scene(n, bonded)
    if dt is not None:
        data["dt"] = dt
    started = time.perf_counter()
    # the window only sets the default steps of an advance; every advance here says its steps
    solver = DemSolver(build(DemSpec, data, "dem"), FacetMesh.empty(), 1e-3)
    made = time.perf_counter() - started
    solver.advance(None, steps=200)
    wall, cpu = time.perf_counter(), time.process_time()
    solver.advance(None, steps=steps)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    n_spheres = len(solver.state["radius"])
    n_bonds = len(solver.state["bond_pair"])
    return {"bonded": bonded, "spheres": n_spheres, "bonds": n_bonds, "steps": steps, "dt": solver.dt,
            "seconds": wall, "cpu_seconds": cpu, "particle_steps_per_s": n_spheres * steps / wall,
            "bond_steps_per_s": n_bonds * steps / wall if n_bonds else None,
            "set_up_s": made, "broken": int(solver.state["bond_log"][0]), "load": os.getloadavg()[0]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=20000)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    import dem_solver  # noqa: F401  (its thread settings must precede numba's thread start)
    import numba
    numba.set_num_threads(args.threads)
    bonded = run(args.n, args.steps, True, None)
    print(json.dumps(bonded), flush=True)
    plain = run(args.n, args.steps, False, bonded["dt"])
    print(json.dumps(plain), flush=True)
    print(json.dumps({"bonded_over_unbonded_time": bonded["seconds"] / plain["seconds"]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
