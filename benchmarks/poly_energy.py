"""The energy balance of polyhedra and the volumetric law's dashpot (issue 13).

A 0.1 m cube (2700 kg/m^3, k_n = 5e10 N/m^3, no friction) dropped 20 mm, tilted so it lands on an edge and
tumbles, bounces five times, undamped, on a wall and on a 0.6 m plate of 200 facets: the balance's largest
error and the contacts' largest dissipation over the windows (of the largest kinetic energy), and the run's
wall time. Then the cube thrown flat at 0.6 m/s without gravity at 8 arrival phases over a step, for each
restitution: the rebound's ratio (mean, min, max) and the dissipated energy against the kinetic energy lost.

    PYTHONPATH=. python benchmarks/poly_energy.py
"""
from __future__ import annotations

import itertools
import json
import math
import os
import time

import numpy as np

from cosim_common.scene import DemSpec, build
from dem_solver.shapes import FacetMesh
from dem_solver.solver import DemSolver

KN, RHO, HALF = 5e10, 2700.0, 0.05
CUBE = np.array(list(itertools.product((-HALF, HALF), repeat=3)))
MASS = RHO * (2 * HALF) ** 3


def plate(n, half):
    xs = np.linspace(-half, half, n + 1)
    verts = np.array([[x, y, 0.0] for y in xs for x in xs])
    tri = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            tri += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    return verts, np.array(tri, dtype=np.int64)


def cube(support, restitution=None, tilted=True, window=2e-4, height=0.02, speed=0.0):
    contact = {"law": "volumetric", "volumetric_stiffness": KN}
    if restitution is not None:
        contact["restitution"] = restitution
    c, s = math.cos(0.5), math.sin(0.5)
    axis = np.array([1.0, 0.4, 0.0]) / math.hypot(1.0, 0.4)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + s * k + (1 - c) * k @ k if tilted else np.eye(3)
    dem = {"gravity": [0.0, 0.0, 0.0 if speed else -9.81], "dt_safety": 0.5, "contact": contact,
           "materials": [{"name": "default", "density": RHO}],
           "polyhedra": [{"vertices": (CUBE @ rot.T).tolist(), "lowest_z": height, "velocity": [0, 0, -speed]}]}
    mesh = FacetMesh.empty()
    if support == "wall":
        dem["walls"] = [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]
    else:
        mesh = FacetMesh.build(*plate(10, 0.3))
    return DemSolver(build(DemSpec, dem, "dem"), mesh, window)


def five_bounces(support):
    s = cube(support)
    s.advance(None, 1)                      # compiled before the clock starts
    started = time.perf_counter()
    bounces, falling, worst, dissipated = 0, True, 0.0, 0.0
    while bounces < 5:
        s.advance(None)
        b = s.energy_balance()
        worst = max(worst, abs(b["relative_error"]))
        dissipated = max(dissipated, abs(b["dissipated_in_contacts"]) / b["largest_kinetic"])
        vz = s.state["p_vel"][0, 2]
        bounces += falling and vz > 0.0
        falling = vz < 0.0
    return {"support": support, "steps": s.steps, "time_s": s.time, "wall_s": time.perf_counter() - started,
            "largest_relative_error": worst, "largest_dissipated_relative": dissipated,
            "kinetic_left_relative": b["kinetic"] / b["largest_kinetic"]}


def rebounds(restitution, speed=0.6, phases=8):
    ratios, mismatch = [], []
    for phase in range(phases):
        dt = cube("wall", restitution, tilted=False, speed=speed).dt
        s = cube("wall", restitution, tilted=False, window=1e-4, height=1e-3 + phase / phases * speed * dt,
                 speed=speed)
        touched = False
        while not touched or s.energy_balance()["elastic"] > 0.0:
            s.advance(None)
            touched = touched or s.energy_balance()["elastic"] > 0.0
        v = s.state["p_vel"][0, 2]
        ratios.append(v / speed)
        lost = 0.5 * MASS * (speed ** 2 - v ** 2)
        mismatch.append(abs(s.energy_balance()["dissipated_in_contacts"] / lost - 1.0))
    return {"restitution": restitution, "mean": float(np.mean(ratios)), "min": float(min(ratios)),
            "max": float(max(ratios)), "dissipated_vs_lost_worst": float(max(mismatch)), "dt": dt}


def main():
    result = {"load_average": os.getloadavg()[0],
              "bounces": [five_bounces(support) for support in ("wall", "200 facets")],
              "restitution": [rebounds(e) for e in (0.1, 0.3, 0.5, 0.7, 0.9, 0.95)]}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
