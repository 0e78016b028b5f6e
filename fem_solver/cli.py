"""`fem-solver`: an FEM solver process serving a coupling master (`fem-solver --connect ENDPOINT`), or
`fem-solver solve SCENE.toml --forces FORCES.csv [--out DIR]`: a scene's FE body loaded by the forces of a CSV.

The one-way solve is the master's mapping without a DEM (cosim/force_file.py); the FE solver imports nothing
above it, so the master plugs the work in as the entry point `solve` of the group `fem_solver.commands`, and
this command line is the FE solver's own.

Light on purpose: `--threads` must reach the BLAS before numpy loads it.
"""
from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points

from cosim_common.solver_cli import serve
from cosim_common.threads import limit_blas_threads

THREADS_HELP = "threads of the linear solver (its BLAS and OpenMP); default: the libraries' own"
PLUGGED_IN = "fem_solver.commands"


def _limit(threads):
    if threads:
        limit_blas_threads(threads)


def _server(endpoint, threads):
    from .server import FemServer
    return FemServer(threads)


def serve_main(argv: list[str]) -> int:
    return serve("fem", argv, "an FEM solver process serving a coupling master; or `fem-solver solve SCENE.toml "
                 "--forces FORCES.csv` (see `fem-solver solve --help`)", THREADS_HELP, _server, _limit)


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
    _limit(args.threads)
    found = entry_points(group=PLUGGED_IN, name="solve")
    if not found:
        print(f"fem-solver solve: no one-way solve installed (the entry point 'solve' of {PLUGGED_IN}, which the "
              "coupling master's package, cosim, installs)", file=sys.stderr)
        return 2
    return next(iter(found)).load()(args)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "solve":
        return solve_main(argv[1:])
    return serve_main(argv)


if __name__ == "__main__":
    sys.exit(main())
