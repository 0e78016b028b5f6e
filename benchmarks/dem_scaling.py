"""Time per step against N for the DEM benchmark scene (box widened with N so the bed keeps its height).

    python benchmarks/dem_scaling.py [--sizes 1000,2000,...] [--threads 1,2] [--steps 2000]

Runs benchmarks/dem_spheres.py once per size and thread count (settled beds cached in --cache); prints a
table and, last, one JSON object with every run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", default="1000,2000,4000,8000,16000,32000,64000")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--cache", default="/tmp/dem_scaling")
    args = parser.parse_args()
    os.makedirs(args.cache, exist_ok=True)
    runs = []
    for n in (int(v) for v in args.sizes.split(",")):
        box = 0.3 * math.sqrt(n / 8000)
        for t in (int(v) for v in args.threads.split(",")):
            out = subprocess.run([sys.executable, os.path.join(HERE, "dem_spheres.py"), "--n", str(n), "--steps",
                                  str(args.steps), "--threads", str(t), "--box", f"{box:.6f}", "--settled",
                                  os.path.join(args.cache, f"bed_{n}.npz")], capture_output=True, text=True,
                                 check=True).stdout.strip().splitlines()[-1]
            run = json.loads(out)
            runs.append(run)
            print(f"n={n:6d} threads={t} us/step={run['us_per_step']:9.1f} "
                  f"wall M/s={run['particle_steps_per_s'] / 1e6:6.2f} "
                  f"cpu us/step (all threads)={1e6 * run['cpu_seconds'] / run['steps']:9.1f} load={run['load']:.2f}",
                  flush=True)
    print(json.dumps({"runs": runs}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
