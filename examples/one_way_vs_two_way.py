"""One-way against two-way coupling on the flexible plate, from Python: the same scene run both ways, their
contact force histories drawn together (one_way_vs_two_way.png). The plate gives way under the sphere, so the
two-way force follows the series-spring law F = d / (1/k_c + c) and the one-way (rigid plate) one overestimates
it by 1 + k_c c (configs/flexible_plate.toml).

    python examples/one_way_vs_two_way.py
    python examples/one_way_vs_two_way.py --set run.end_time=0.2
"""
import argparse
from pathlib import Path

import matplotlib
import numpy as np

import cosim

matplotlib.use("Agg")
import matplotlib.pyplot as plt

SCENE = Path(__file__).resolve().parents[1] / "configs" / "flexible_plate.toml"
MODES = ("one-way", "two-way-implicit")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scene key")
    parser.add_argument("--out", type=Path, default=Path("results/one-way-vs-two-way"), help="results directory")
    args = parser.parse_args(argv)
    base = cosim.Scene.load(SCENE, args.set)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    final = {}
    for mode in MODES:
        result = cosim.run(base.copy().set("coupling.mode", mode), out=args.out / mode, overwrite=True,
                           progress=False, plots=False)
        h = result.history
        force = np.linalg.norm(np.column_stack([h["facet_force_x"], h["facet_force_y"], h["facet_force_z"]]),
                               axis=1)
        ax.plot(h["time"], force, label=mode)
        final[mode] = force[-1]
        print(f"{mode}: contact force at the end {force[-1]:.4g} N, plate deflection "
              f"{result.summary['fem']['max_displacement']:.4g} m")
    print(f"one-way / two-way: {final['one-way'] / final['two-way-implicit']:.3g}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("contact force |F| [N]")
    ax.set_title(f"{base.name}: one-way against two-way", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    fig.savefig(args.out / "one_way_vs_two_way.png", dpi=110)
    print(f"plot {args.out / 'one_way_vs_two_way.png'}")


if __name__ == "__main__":
    main()
