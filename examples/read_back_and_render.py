"""A finished run read back and drawn: its summary, its output windows, the last history row, the FE body's
largest von Mises, and a 3D picture of a window (the extra `render`).

    cosim run configs/sphere_on_plate.toml --set output.every=10
    python examples/read_back_and_render.py results/sphere_on_plate --window -1 --field von_mises
"""
import argparse
from pathlib import Path

import cosim


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path, help="a finished run's results directory")
    parser.add_argument("--window", type=int, default=-1, help="the output window to draw (default the last)")
    parser.add_argument("--field", default=None, help="the FE body's field to colour it by")
    parser.add_argument("--picture", type=Path, help="where to write the picture (default in the results)")
    args = parser.parse_args(argv)
    result = cosim.Result.open(args.results)
    print(result)
    print(f"output windows at t = {', '.join(f'{t:.4g}' for t in result.windows)} s")
    last = result.history[-1]
    print("last history row: " + ", ".join(f"{name} {last[name]:.4g}" for name in result.history.dtype.names[:6]))
    try:
        body = result.fe_body(args.window)
        print(f"FE body: {len(body.points)} nodes, von Mises up to {body.point_data['von_mises'].max():.4g} Pa")
    except cosim.SceneError as exc:   # a one-way run writes the FE body once it is loaded
        print(f"no FE body: {exc}")
    print(f"picture {result.render(window=args.window, field=args.field, path=args.picture)}")


if __name__ == "__main__":
    main()
