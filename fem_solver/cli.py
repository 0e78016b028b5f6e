"""`fem-solver --connect ENDPOINT`: an FEM solver process serving a coupling master.
`fem-solver solve SCENE.toml --forces FORCES.csv [--out DIR]`: one-way from a force file, as in the seed."""
from __future__ import annotations

import argparse
import sys

from cosim.threads import limit_blas_threads

THREADS_HELP = "threads of the linear solver (its BLAS and OpenMP); default: the libraries' own"


def serve_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="fem-solver", description="an FEM solver process serving a coupling "
                                     "master; or `fem-solver solve SCENE.toml --forces FORCES.csv` (see "
                                     "`fem-solver solve --help`)")
    parser.add_argument("--connect", required=True, help="the master's endpoint, e.g. tcp://127.0.0.1:5555")
    parser.add_argument("--threads", type=int, default=None, help=THREADS_HELP)
    parser.add_argument("--timeout", type=float, default=30.0, help="exit when the master is silent this long, s")
    parser.add_argument("--curve-keys", metavar="DIR", help="CURVE keys (DIR/solver.key_secret and the master's "
                        "DIR/master.key, from `cosim keys DIR`) for a master started with --curve-keys")
    parser.add_argument("--die-with-parent", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.threads:
        limit_blas_threads(args.threads)
    from cosim.transport import EndpointError, SolverEndpoint, die_with_parent
    if args.die_with_parent:
        die_with_parent()
    try:
        endpoint = SolverEndpoint(args.connect, "fem", args.timeout, args.curve_keys)
    except EndpointError as exc:
        print(f"fem-solver: {exc}", file=sys.stderr)
        return 2
    from .server import FemServer
    return endpoint.serve(FemServer(args.threads).handlers())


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
    from .oneway import OneWayError, run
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
