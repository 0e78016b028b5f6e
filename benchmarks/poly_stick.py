"""A 0.1 m cube resting on its face under a lateral load below the friction limit (gravity tilted by 0.3 rad,
friction angle 0.5, volumetric law k_n = 5e10 N/m^3, k_s = 1e10 N/m, Cundall damping 0.3), on a wall and on
0.3 m plates of 200 and 2048 facets: the automatic step, the stick displacement of the face against the closed
form F/k_s of one shear spring, and the wall time of 40 ms of it (the solver in this process, kernels cached).

    python benchmarks/poly_stick.py

Last line: one JSON object.
"""
from __future__ import annotations

import itertools
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from dem_helpers import plate, solver  # noqa: E402
from dem_solver.polyhedra.rotation import matrix_from_quaternion  # noqa: E402

HALF, KN, KS, PHI, TILT, RHO = 0.05, 5e10, 1e10, 0.5, 0.3, 2700.0
MASS = RHO * (2 * HALF) ** 3


def case(name: str, windows: int = 40, window: float = 1e-3) -> dict:
    g = 9.81 * np.array([math.sin(TILT), 0.0, -math.cos(TILT)])
    sink = MASS * 9.81 * math.cos(TILT) / (KN * (2 * HALF) ** 2)
    dem = {"gravity": list(g), "cundall_damping": 0.3, "dt_safety": 0.4,
           "contact": {"law": "volumetric", "volumetric_stiffness": KN, "tangential_stiffness": KS,
                       "friction_angle": PHI},
           "materials": [{"name": "default", "density": RHO}],
           "polyhedra": [{"vertices": [list(p) for p in itertools.product((-HALF, HALF), repeat=3)],
                          "position": [0.003, -0.002, HALF - sink]}]}
    facets = None
    if name == "wall":
        dem["walls"] = [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]
    else:
        n = {"200 facets": 10, "2048 facets": 32}[name]
        facets = plate(n, n, (-0.15, -0.15), (0.15, 0.15))
    s = solver(dem, window, facets)

    def face_centre():
        st = s.state
        return st["p_pos"][0] + matrix_from_quaternion(st["p_quat"][0]) @ np.array([0.0, 0.0, -HALF])

    start = face_centre()[0]
    s.advance(None)                 # the kernels compile (or load) here, outside the timing
    started = time.perf_counter()
    for _ in range(windows - 1):
        s.advance(None)
    wall = time.perf_counter() - started
    stick = MASS * 9.81 * math.sin(TILT) / KS
    return {"dt_s": s.dt, "steps": s.steps, "stick_displacement_m": face_centre()[0] - start,
            "stick_over_F_over_ks": (face_centre()[0] - start) / stick, "wall_s_39_windows": round(wall, 3)}


def main() -> None:
    out = {name: case(name) for name in ("wall", "200 facets", "2048 facets")}
    for name, r in out.items():
        print(f"{name:12s} dt {r['dt_s']:.4g} s, stick {r['stick_over_F_over_ks']:.4f} x F/k_s, "
              f"{r['wall_s_39_windows']:.2f} s", file=sys.stderr)
    print(json.dumps({"benchmark": "poly_stick", "cases": out, "load": os.getloadavg()[0]}))


if __name__ == "__main__":
    main()
