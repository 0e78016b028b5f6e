"""The `fem-solver` command: `fem-solver solve SCENE.toml --forces FORCES.csv [--out DIR]` loads a scene's FE body
with a force file (one-way, as in the seed: the master's mapping without a DEM, `force_file.py`); any other
arguments start an FE solver process serving a coupling master (`fem_solver.cli`).

Light on purpose: `--threads` must reach the BLAS before numpy loads it.
"""
from __future__ import annotations

import argparse
import sys

from cosim_common.threads import limit_blas_threads
from fem_solver.cli import THREADS_HELP, serve_main


def solve_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="fem-solver solve", description="Loads the FE body of a scene ([fem] section) with the forces of a "
        "CSV file (header x,y,z,fx,fy,fz; optional radius and nx,ny,nz: each force spread over a disc footprint "
        "of that radius), solves it statically and writes fe_body.vtu and summary.json.")
    parser.add_argument("scene", help="scene TOML with an [fem] section")
    parser.add_argument("--forces", required=True, help="force CSV: per-contact points or facet centroids")
    parser.add_argument("--out", default=None, help="results directory (default results/<scene stem>-fem/)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene key, e.g. --set fem.refine=1")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="largest distance of a loaded point from the FE interface surface, m "
                             "(default 1e-6 x the surface's size)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing results directory")
    parser.add_argument("--quiet", action="store_true", help="print nothing on success")
    parser.add_argument("--threads", type=int, default=None, help=THREADS_HELP)
    args = parser.parse_args(argv)
    if args.threads:
        limit_blas_threads(args.threads)
    from .force_file import OneWayError, run
    try:
        summary = run(args.scene, args.forces, args.out, args.overrides, args.tolerance, args.overwrite)
    except OneWayError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        fem = summary["fem"]
        print(f"{summary['out']}: {fem['dofs']} DOF P{fem['order']}, {summary['coupling']['loaded_points']} loads, "
              f"max displacement {fem['max_displacement']:.4g} m, max von Mises {fem['max_von_mises']:.4g} Pa "
              f"(mesh-dependent under point loads)")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "solve":
        return solve_main(argv[1:])
    return serve_main(argv)


if __name__ == "__main__":
    sys.exit(main())
