"""DEM throughput with polyhedra: 1,000 Voronoi rocks settling in a box (issue 4).

    python benchmarks/poly_box.py [--n 1000] [--steps 2000] [--spacing 0.0198]

Rocks: 20 mm bounding cube, Voronoi grains of 50 seeds (shared shapes, each body its own state), 2700 kg/m^3,
at rest, their bounding boxes centred on a lattice of spacing 19.8 mm (the boxes overlap a little, so the pile
starts with contacts: with k_s = 1e10 N/m the step is 1e-7 s, and a pile falling into contact would take ~1e5
steps; --spacing 0.0201: no contact at the start), the bottom layer 0.1 mm above the floor of a box of five walls
(0.21 m wide); volumetric law k_n = 5e10 N/m^3, k_s = 1e10 N/m, friction
angle 0.5 rad, Cundall damping 0.3, gravity -9.81 m/s^2, dt = 0.4 x the estimate. After one window (compilation,
not timed) and --settle untimed steps, --steps steps are timed. Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cosim_common.scene import DemSpec, build  # noqa: E402
from dem_solver.polyhedra.bodies import _voronoi  # noqa: E402
from dem_solver.shapes import FacetMesh  # noqa: E402
from dem_solver.solver import DemSolver  # noqa: E402

SIZE, SEEDS = 0.02, 50


def scene(n: int, spacing: float) -> dict:
    side = int(np.ceil(np.sqrt(n / 10)))
    width = side * spacing + 0.02
    rocks = []
    for k in range(n):
        i, j, layer = k % side, (k // side) % side, k // (side * side)
        # the lattice point is the bounding box's centre; the centroid sits off it
        offset = _voronoi((SIZE,) * 3, 1.0, k % SEEDS).centroid
        rocks.append({"voronoi": {"size": [SIZE] * 3, "seed": k % SEEDS},
                      "position": (np.array([0.01 + (i + 0.5) * spacing, 0.01 + (j + 0.5) * spacing,
                                             0.5 * SIZE + 1e-4 + layer * spacing]) + offset).tolist()})
    walls = [{"point": [0, 0, 0], "normal": [0, 0, 1]}, {"point": [0, 0, 0], "normal": [1, 0, 0]},
             {"point": [width, 0, 0], "normal": [-1, 0, 0]}, {"point": [0, 0, 0], "normal": [0, 1, 0]},
             {"point": [0, width, 0], "normal": [0, -1, 0]}]
    return {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3, "dt_safety": 0.4,
            "materials": [{"name": "default", "density": 2700.0}],
            "contact": {"law": "volumetric", "volumetric_stiffness": 5e10, "tangential_stiffness": 1e10,
                        "friction_angle": 0.5},
            "polyhedra": rocks, "walls": walls}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--settle", type=int, default=1000)
    ap.add_argument("--spacing", type=float, default=0.0198, help="lattice spacing (m); >= 0.02: no contacts "
                    "at the start")
    args = ap.parse_args()
    spec = build(DemSpec, scene(args.n, args.spacing), "dem")
    spec.check("dem")
    probe = DemSolver(spec, FacetMesh.empty(), 1.0)
    dt = probe.critical_dt * spec.dt_safety
    window = 200 * dt
    s = DemSolver(spec, FacetMesh.empty(), window)
    t = time.perf_counter()
    s.advance(None)
    first = time.perf_counter() - t
    for _ in range(max(0, args.settle // s.steps_per_window)):
        s.advance(None)
    windows = max(1, args.steps // s.steps_per_window)
    t, c = time.perf_counter(), time.process_time()
    for _ in range(windows):
        s.advance(None)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    steps = windows * s.steps_per_window
    st = s.state
    touching = int((np.linalg.norm(st["p_force_last"], axis=1) > 0).sum())
    speed = float(np.linalg.norm(st["p_vel"], axis=1).max())
    print(json.dumps({
        "benchmark": "poly_box_settling", "bodies": args.n, "spacing_m": args.spacing, "dt_s": s.dt, "steps": steps,
        "steps_per_s_wall": round(steps / wall, 1), "steps_per_s_cpu": round(steps / cpu, 1),
        "us_per_body_step_cpu": round(cpu / steps / args.n * 1e6, 3), "pair_candidates": int(len(st["pp_i"])),
        "pairs_with_shear_history": int((np.abs(st["hist_pp"]).sum(axis=1) > 0).sum()),
        "bodies_with_contact_force": touching, "max_speed_m_s": round(speed, 4), "first_window_s": round(first, 2),
        "simulated_s": round(s.time, 6), "threads": 1, "load": os.getloadavg()[0],
    }))


if __name__ == "__main__":
    main()
