"""`cosim`: run, check, compare and study DEM-FEM co-simulation scenes."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from . import api, studies
from .errors import CouplingDiverged, EndpointError, GuardTripped, MappingError, MissingExtra, RenderError, \
    SceneError, SolverFault
from .scene import load_scene


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scene key")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene")
    _common(run)
    run.add_argument("--out", type=Path, help="results directory (default results/<scene stem>/)")
    run.add_argument("--threads", type=int, help="numba threads per solver")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    run.add_argument("--overwrite", action="store_true", help="replace an existing results directory")
    run.add_argument("--no-plots", action="store_true", help="no PNG plots and no snapshot.png in the results "
                     "directory")
    run.add_argument("--movie", action="store_true", help="movie.mp4 (or movie.gif) over the output windows "
                     "(needs the extra `render`)")
    # a study's or comparison's run: ends with the worker (of this pid) that waits for it (cosim.executors)
    run.add_argument("--die-with-parent", type=int, metavar="PID", help=argparse.SUPPRESS)
    run.add_argument("--bind", default="tcp://127.0.0.1:0", help="endpoint the master binds (default: loopback, "
                     "a free port)")
    run.add_argument("--resume", type=Path, metavar="DIR", help="continue the interrupted run in DIR from its last "
                     "checkpoint")
    run.add_argument("--wait-for-solvers", action="store_true",
                     help="do not start the solvers: wait for dem-solver/fem-solver started by hand")
    run.add_argument("--curve-keys", type=Path, metavar="DIR",
                     help="CURVE: encrypt, and let in only solvers with a key authorized in DIR (see `cosim keys`)")
    keys = sub.add_parser("keys", help="make CURVE keys for solvers on other hosts",
                          description="Writes a master and a solver key pair into DIR and authorizes the solver's "
                          "public key (DIR/authorized/). Give the master `--curve-keys DIR`; copy master.key and "
                          "solver.key_secret to each solver host and give the solvers `--curve-keys DIR`.")
    keys.add_argument("dir", type=Path, help="directory for the keys (created)")
    warmup = sub.add_parser("warmup", help="compile the solvers' kernels into the cache ahead of the runs",
                            description="Compiles the kernels the scenes need (every kind without scenes) into "
                            "numba's cache, in parallel processes, so that no run pays the first-run compile.")
    warmup.add_argument("scenes", nargs="*", help="scene files (TOML); none: every kind of scene")
    warmup.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a key of every scene")
    warmup.add_argument("--jobs", type=int, help="processes at once (default: one per core)")
    check = sub.add_parser("check", help="validate a scene and print its resolved pipeline")
    _common(check)
    cmp = sub.add_parser("compare", help="run a scene under each coupling mode and compare the results")
    _common(cmp)
    cmp.add_argument("--modes", default="one-way,two-way-explicit,two-way-implicit",
                     help="comma-separated coupling modes")
    cmp.add_argument("--out", type=Path, help="results directory (default results/<scene stem>-compare/)")
    cmp.add_argument("--threads", type=int, help="numba threads per solver")
    cmp.add_argument("--quiet", action="store_true", help="no progress output")
    cmp.add_argument("--overwrite", action="store_true", help="replace an existing results directory")
    _where(cmp, "modes")
    study = sub.add_parser("study", help="accuracy against cost: run the variants, compare each with the finest")
    _common(study)
    study.add_argument("--vary", action="append", default=[], required=True, metavar="KEY=V1,V2,...",
                       help="a scene key and its values (repeatable: the study runs the product)")
    study.add_argument("--reference", metavar="KEY=V,...", help="the reference's settings (default: the finest: "
                       "smallest dem.dt, coupling.window and tolerance, highest fem.order and fem.refine)")
    study.add_argument("--out", type=Path, help="results directory (default results/<scene stem>-study/)")
    study.add_argument("--threads", type=int, help="numba threads per solver")
    study.add_argument("--quiet", action="store_true", help="no progress output")
    study.add_argument("--overwrite", action="store_true", help="replace an existing results directory")
    _where(study, "variants")
    return parser


def _where(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--jobs", type=int, help=f"{what} run at once on this machine (default 1: honest timings); "
                   "through a local Dask cluster where dask.distributed is installed, else a local pool")
    p.add_argument("--cluster", metavar="ADDRESS", help=f"run the {what} on the workers of the Dask scheduler at "
                   "ADDRESS (tcp://host:port; needs the extra `cluster`); they decide how many run at once")
    p.add_argument("--timeout", type=float, metavar="SECONDS", help="stop a run still going after SECONDS and "
                   "report it failed (default: no limit)")


# What each error exits with (an error's one-line message is printed as it is).
EXIT_CODES = ((SceneError, 2), (MappingError, 2), (EndpointError, 2), (MissingExtra, 2), (RenderError, 2),
              (SolverFault, 3), (CouplingDiverged, 4), (GuardTripped, 6))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(argv)
    if getattr(args, "die_with_parent", None):
        from cosim_common.transport import die_with_parent
        if not die_with_parent(args.die_with_parent):
            return 3
    try:
        return _command(args, argv)
    except tuple(kind for kind, _ in EXIT_CODES) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return next(code for kind, code in EXIT_CODES if isinstance(exc, kind))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _command(args, argv: list[str]) -> int:
    if args.command == "keys":
        from cosim_common.transport import make_keys
        for path in make_keys(args.dir):
            print(path)
        return 0
    if args.command == "warmup":
        from .warmup import warm
        started = time.perf_counter()
        warm([load_scene(path, args.set) for path in args.scenes], args.jobs)
        print(f"kernels ready in {time.perf_counter() - started:.1f} s", file=sys.stderr)
        return 0
    scene = api.Scene.load(args.scene, args.set)
    if args.command == "check":
        print(scene.check())
        return 0
    if args.command == "run":
        return _run(scene, args, argv)
    where = {"jobs": args.jobs, "cluster": args.cluster, "threads": args.threads, "timeout": args.timeout,
             "progress": not args.quiet, "overwrite": args.overwrite}
    if args.command == "compare":
        table = api.compare(scene, args.modes, _out(args, "-compare"), **where)
        print(table)
        print(f"table {table.path / 'compare.csv'}, plot {table.path / 'compare.png'}", file=sys.stderr)
        return _ended(table)
    table = api.study(scene, studies.parse_vary(args.vary), studies.parse_reference(args.reference),
                      _out(args, "-study"), **where)
    print(table)
    if table.orders:
        print("\n".join(["convergence under refinement (the last three levels give the order):"]
                        + studies.format_orders(table.orders)))
    orders = table.path / "study_orders.json"
    plot = table.path / "study.png"
    print(f"table {table.path / 'study.csv'}" + (f", plot {plot}" if plot.exists() else "")
          + (f", orders {orders}" if table.orders else ""), file=sys.stderr)
    return _ended(table)


def _ended(table) -> int:
    """5 where a variant failed; a scheduler that went away says so last, in a line."""
    if table.lost:
        print(f"error: {table.lost}", file=sys.stderr)
    return 0 if not table.failures else 5


def _out(args, suffix: str = "") -> Path:
    """--out, else results/<scene stem><suffix>/."""
    return args.out if args.out else Path("results") / (Path(args.scene).stem + suffix)


def _run(scene, args, argv) -> int:
    result = api.run(scene, None if args.resume else _out(args), args.threads, not args.quiet,
                     overwrite=args.overwrite, plots=not args.no_plots, movie=args.movie, resume=args.resume,
                     bind=args.bind, wait_for_solvers=args.wait_for_solvers, curve_keys=args.curve_keys,
                     argv=["cosim"] + argv)
    if not args.quiet:
        summary = result.summary
        brief = {k: summary[k] for k in ("scene", "mode", "wall_time_s")}
        for part in ("fem", "coupling"):
            if part in summary:
                brief[part] = {k: v for k, v in summary[part].items()
                               if k in ("max_displacement", "max_von_mises", "reaction_total", "force_total",
                                        "force_conservation_error", "windows")}
        print(json.dumps(brief, indent=1))
        print(f"results in {result.path}/", file=sys.stderr)
    return 0


def entry() -> None:
    """The `cosim` command: main, then out without the interpreter's teardown (main() itself returns, for
    callers in the same process)."""
    from cosim_common.solver_cli import exit_now
    exit_now(main())


if __name__ == "__main__":
    entry()
