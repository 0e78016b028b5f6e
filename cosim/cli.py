"""`cosim`: run, check, compare and study DEM-FEM co-simulation scenes."""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from .failures import GuardTripped
from .mapping import MappingError
from cosim_common.scene import SceneError
from .scene import load_scene
from .schemes.two_way_implicit import CouplingDiverged
from cosim_common.transport import EndpointError, SolverFault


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
    run.add_argument("--no-plots", action="store_true", help="no PNG plots in the results directory")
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


def _backend(args):
    """Before the results directory is touched: where the runs go, or a one-line error."""
    from .executors import open_backend
    if args.cluster is not None and args.jobs is not None:
        raise SceneError("--jobs and --cluster: the cluster's workers decide how many run at once; give one")
    if args.timeout is not None and args.timeout <= 0:
        raise SceneError(f"--timeout must be > 0, got {args.timeout:g}")
    return open_backend(1 if args.jobs is None else args.jobs, args.cluster)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(argv)
    if getattr(args, "die_with_parent", None):
        from cosim_common.transport import die_with_parent
        if not die_with_parent(args.die_with_parent):
            return 3
    try:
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
        scene = load_scene(args.scene, args.set)
        if args.command == "check":
            from .pipeline import describe
            print("\n".join(describe(scene)))
            return 0
        if args.command == "compare":
            return _compare(scene, args)
        if args.command == "study":
            return _study(scene, args)
        return _run(scene, args, argv)
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (MappingError, EndpointError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SolverFault as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except CouplingDiverged as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 4
    except GuardTripped as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 6
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _results_dir(args, suffix: str = "", clear: bool = True) -> Path:
    """The results directory, emptied under --overwrite (else one with files in it is an error); with
    clear=False only checked, for the caller to empty once nothing else can fail first."""
    out = args.out if args.out else Path("results") / (Path(args.scene).stem + suffix)
    if out.exists() and any(out.iterdir()):
        if not args.overwrite:
            raise SceneError(f"results directory {str(out)!r} exists and is not empty (use --overwrite)")
        if clear:
            shutil.rmtree(out)
    return out


def _clear(out: Path) -> None:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)


def _compare(scene, args) -> int:
    from . import compare, study
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    known = ("one-way", "two-way-explicit", "two-way-implicit")
    for mode in modes:
        if mode not in known:
            raise SceneError(f"--modes: unknown mode {mode!r} (known: {', '.join(known)})")
    variants = compare.plan(args.scene, args.set, scene, modes)
    out = _results_dir(args, "-compare", clear=False)
    backend = _backend(args)
    try:
        _clear(out)
        print(f"compare {scene.name}: {', '.join(modes)}, {backend.description}", file=sys.stderr, flush=True)
        study.run_study(args.scene, args.set, variants, out, backend, args.threads, args.quiet, args.timeout)
    finally:
        backend.close()
    rows = compare.finish(variants, out, scene.name)
    print(compare.format_table(rows))
    print(f"table {out / 'compare.csv'}, plot {out / 'compare.png'}", file=sys.stderr)
    return 0 if not any(v.failure for v in variants) else 5


def _study(scene, args) -> int:
    from . import study
    varied = study.parse_vary(args.vary)
    variants, ref, notes = study.plan(args.scene, args.set, varied, study.parse_reference(args.reference))
    out = _results_dir(args, "-study", clear=False)
    backend = _backend(args)
    try:
        _clear(out)
        counts = " x ".join(str(len(v)) for v in varied.values())
        extra = " + 1 reference" if ref.name == "ref" else ""
        print(f"study of {scene.name}: {counts} = {len(variants) - (ref.name == 'ref')} variants{extra}, "
              f"reference [{ref.label}]; the runs go {backend.description}", file=sys.stderr)
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        if backend.local and backend.jobs > 1:
            print(f"note: {backend.jobs} variants run at once: they share the cores, so the wall times are not "
                  "honest (use --jobs 1 for timings)", file=sys.stderr)
        print("", file=sys.stderr, flush=True)
        study.run_study(args.scene, args.set, variants, out, backend, args.threads, args.quiet, args.timeout)
    finally:
        backend.close()
    converging = study.evaluate(variants, ref, scene.coupling.mapping == "footprint")
    front = study.pareto(variants)
    table = study.rows(variants, list(varied), converging, front)
    study.write_csv(table, out / "study.csv")
    study.plot(variants, front, out / "study.png", scene.name)
    print(study.format_table(table, list(varied), converging))
    orders = study.observed_orders(variants, list(varied), converging)
    if orders:
        (out / "study_orders.json").write_text(json.dumps(orders, indent=1))
        print("\n".join(["convergence under refinement (the last three levels give the order):"]
                        + study.format_orders(orders)))
    print(f"table {out / 'study.csv'}, plot {out / 'study.png'}"
          + (f", orders {out / 'study_orders.json'}" if orders else ""), file=sys.stderr)
    return 0 if not any(v.failure for v in variants) else 5


def _resume_point(scene, run_dir: Path) -> Path:
    import tomllib

    from cosim_common import checkpoint
    from cosim_common.scene import to_dict
    from .scene import scene_from_dict
    resolved = run_dir / "scene.resolved.toml"
    if not resolved.is_file():
        raise SceneError(f"--resume {str(run_dir)!r}: not a results directory (no scene.resolved.toml)")
    before = _without_step(to_dict(scene_from_dict(tomllib.loads(resolved.read_text()))))
    now = _without_step(to_dict(scene))
    if before != now:
        key = _first_difference(before, now)
        raise SceneError(f"--resume {str(run_dir)!r}: the scene differs from the interrupted run's at '{key}'")
    point = checkpoint.latest(run_dir)
    if point is None:
        raise SceneError(f"--resume {str(run_dir)!r}: no checkpoint in it (see output.checkpoint_every)")
    return point


# What a resumed run may change: the DEM's step (the remedy the stability guard names) and the guard itself;
# the DEM goes on from the checkpoint's time at the new step.
RESUMABLE_CHANGES = ("dt", "dt_safety", "allow_unstable_dt", "guard")


def _without_step(scene: dict) -> dict:
    return {**scene, "dem": {k: v for k, v in scene["dem"].items() if k not in RESUMABLE_CHANGES}}


def _first_difference(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                return _first_difference(a.get(key), b.get(key), f"{path}.{key}" if path else key)
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            if x != y:
                return _first_difference(x, y, f"{path}[{i}]")
    return path


def _run(scene, args, argv) -> int:
    from .master import RunOptions, run
    resume = None
    if args.resume is not None:
        resume = _resume_point(scene, args.resume)
        out = args.resume
    else:
        out = _results_dir(args)
    options = RunOptions(out=out, threads=args.threads, quiet=args.quiet, bind=args.bind,
                         wait_for_solvers=args.wait_for_solvers, resume=resume, plots=not args.no_plots,
                         curve_keys=args.curve_keys,
                         argv=["cosim"] + argv)
    summary = run(scene, options)
    if not args.quiet:
        brief = {k: summary[k] for k in ("scene", "mode", "wall_time_s")}
        for part in ("fem", "coupling"):
            if part in summary:
                brief[part] = {k: v for k, v in summary[part].items()
                               if k in ("max_displacement", "max_von_mises", "reaction_total", "force_total",
                                        "force_conservation_error", "windows")}
        print(json.dumps(brief, indent=1))
        print(f"results in {out}/", file=sys.stderr)
    return 0


def entry() -> None:
    """The `cosim` command: main, then out without the interpreter's teardown (main() itself returns, for
    callers in the same process)."""
    from cosim_common.solver_cli import exit_now
    exit_now(main())


if __name__ == "__main__":
    entry()
