"""The seed's rest test with the standalone driver: a 100 mm Voronoi rock released 1 mm above the 200-facet
plate (k_n 5e10 N/m^3, k_s 1e10 N/m, friction angle 0.5, Cundall damping 0.3, density 2700 kg/m^3) until
every point moves slower than 1e-4 m/s, then 5000 steps more. Prints one JSON object on its last line.
"""
import json
import os
import time

import numpy as np

from dem_solver.poly_drop import Drop, square_plate
from dem_solver.polyhedra.voronoi import voronoi_polyhedron


def main():
    rock = voronoi_polyhedron(np.random.default_rng(1))
    drop = Drop(rock, plate=square_plate(), damping=0.3)
    drop.pos[0, 2] += 0.001 - drop.lowest_point()
    t = time.perf_counter()
    drop.run(1)
    compile_s = time.perf_counter() - t
    t, c = time.perf_counter(), time.process_time()
    steps = drop.settle(speed=1e-4) + 1
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    weight = drop.mass * 9.81
    at_rest = float(drop.contact_forces[:, 2].sum() / weight)
    drop.run(5000)
    print(json.dumps({
        "benchmark": "poly_drop_rest",
        "dt_s": drop.dt, "steps_to_rest": steps, "simulated_s": steps * drop.dt,
        "wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "us_per_step_cpu": round(cpu / steps * 1e6, 3),
        "first_call_s": round(compile_s, 3),
        "speed_m_s_5000_steps_later": float(np.linalg.norm(drop.vel[0])),
        "facet_force_over_weight_at_rest": at_rest,
        "facet_force_over_weight_5000_steps_later": float(drop.contact_forces[:, 2].sum() / weight),
        "facets_in_contact": int(np.count_nonzero(drop.contact_forces[:, 2])),
        "load": os.getloadavg()[0],
    }))


if __name__ == "__main__":
    main()
