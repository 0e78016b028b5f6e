"""The press's friction angle swept from Python: a run per angle, then the FE plate's probe stresses against
the angle (press_friction.png) and a line per run.

    python examples/press_friction_sweep.py --angles 0.2,0.35,0.5,0.65
    python examples/press_friction_sweep.py --set fem.order=1   # any scene key, as `cosim run --set`
"""
import argparse
from pathlib import Path

import matplotlib

import cosim

matplotlib.use("Agg")
import matplotlib.pyplot as plt

SCENE = Path(__file__).resolve().parents[1] / "configs" / "press.toml"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--angles", default="0.2,0.35,0.5,0.65", help="friction angles [rad], comma-separated")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scene key")
    parser.add_argument("--out", type=Path, default=Path("results/press-friction"), help="results directory")
    args = parser.parse_args(argv)
    base = cosim.Scene.load(SCENE, args.set)
    angles = [float(a) for a in args.angles.split(",")]
    stress: dict[str, list[float]] = {}
    for angle in angles:
        scene = base.copy().set("dem.contact.friction_angle", angle)
        result = cosim.run(scene, out=args.out / f"angle_{angle:g}", overwrite=True, progress=False, plots=False)
        probes = result.summary["fem"]["probes"]
        for name, probe in probes.items():
            stress.setdefault(name, []).append(probe["von_mises"])
        print(f"friction angle {angle:g} rad: " + ", ".join(f"{name} {p['von_mises']:.4g} Pa"
                                                           for name, p in probes.items())
              + f"; wall force {result.summary['events']['wall_force']:.4g} N")
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, values in stress.items():
        ax.plot(angles, values, "o-", label=name)
    ax.set_xlabel("friction angle [rad]")
    ax.set_ylabel("von Mises at the probe [Pa]")
    ax.set_title(f"{base.name}: the plate's probe stress against friction", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    fig.savefig(args.out / "press_friction.png", dpi=110)
    print(f"plot {args.out / 'press_friction.png'}")


if __name__ == "__main__":
    main()
