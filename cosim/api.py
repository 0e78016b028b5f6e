"""The Python API (`import cosim`): scenes loaded and changed with the keys of `--set`, runs that return their
Result, comparisons and studies that return their tables. The `cosim` command is this API with a parser in
front (cosim/cli.py); every error is an exception with the one-line message the command prints."""
from __future__ import annotations

import json
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from . import comparison, studies
from .errors import SceneError
from .result import Result
from .scene import read_scene

MODES = ("one-way", "two-way-explicit", "two-way-implicit")


class Scene:
    """A scene file and the `--set` overrides on it, checked at every change; `spec` is the typed scene."""

    def __init__(self, path: str | Path, overrides: list[str] = ()):
        self.path = Path(path)
        self.overrides = list(overrides)
        self.spec, self.warnings = read_scene(self.path, self.overrides)

    @classmethod
    def load(cls, path: str | Path, overrides: list[str] = ()) -> Scene:
        """The scene file with `--set`-style overrides ("KEY=VALUE"); its inputs' warnings printed."""
        scene = cls(path, overrides)
        _warn(scene.warnings)
        return scene

    def __repr__(self) -> str:
        return f"Scene({str(self.path)!r}" + (f", {self.overrides!r})" if self.overrides else ")")

    @property
    def name(self) -> str:
        return self.spec.name

    def set(self, key: str, value) -> Scene:
        """Overrides a key as `--set KEY=VALUE` does, with a Python value (a str is a string, a list an array);
        the scene is checked again, and left as it was on an error. Returns the scene, for chaining."""
        text = f"{key}={_toml_value(value)}"
        spec, warnings = read_scene(self.path, self.overrides + [text])
        _warn([w for w in warnings if w not in self.warnings])
        self.overrides.append(text)
        self.spec, self.warnings = spec, warnings
        return self

    def copy(self) -> Scene:
        twin = object.__new__(Scene)
        twin.path, twin.overrides, twin.spec, twin.warnings = self.path, list(self.overrides), self.spec, \
            list(self.warnings)
        return twin

    def check(self):
        """What `cosim check` prints, as data (cosim.pipeline.Check: str() of it is the printed text)."""
        from .pipeline import check
        return check(self.spec, self.warnings)


def _warn(warnings: list[str]) -> None:
    for text in warnings:
        print(f"warning: {text}", file=sys.stderr, flush=True)


def _toml_value(value) -> str:
    """A Python value as --set's VALUE: TOML on one line (numpy scalars and arrays as their Python values)."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_value(str(k))} = {_toml_value(v)}" for k, v in value.items()) + "}"
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def _scene(scene) -> Scene:
    return scene if isinstance(scene, Scene) else Scene(scene)


def results_dir(out: Path, overwrite: bool, clear: bool = True) -> Path:
    """The results directory, emptied with overwrite (else one with files in it is an error); with clear=False
    only checked, for the caller to empty once nothing else can fail first."""
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise SceneError(f"results directory {str(out)!r} exists and is not empty (use --overwrite)")
        if clear:
            shutil.rmtree(out)
    return out


def _fresh(out: Path | None, overwrite: bool, stem: str) -> Path:
    return Path(tempfile.mkdtemp(prefix=f"cosim-{stem}-")) if out is None else results_dir(out, overwrite)


def run(scene, out: str | Path | None = None, threads: int | None = None, progress: bool = True, *,
        overwrite: bool = False, plots: bool = True, movie: bool = False, resume: str | Path | None = None,
        bind: str = "tcp://127.0.0.1:0", wait_for_solvers: bool = False, curve_keys: str | Path | None = None,
        argv: list[str] | None = None) -> Result:
    """Runs the scene (a Scene or a scene file) into `out` (None: a new temporary directory; resume: the
    interrupted run's directory, from its last checkpoint); returns its Result. plots: the PNG plots and
    snapshot.png; movie: movie.mp4 (or .gif), plots or not."""
    from .master import RunOptions
    from .master import run as run_master
    scene = _scene(scene)
    if movie:
        from .render import require
        require()   # before the run: a movie asked for without the extra is an error, not an hour later
    point = None
    if resume is not None:
        out = Path(resume)
        point = resume_point(scene.spec, out)
    else:
        out = _fresh(out, overwrite, scene.path.stem)
    options = RunOptions(out=out, threads=threads, quiet=not progress, bind=bind, wait_for_solvers=wait_for_solvers,
                         resume=point, plots=plots, curve_keys=None if curve_keys is None else Path(curve_keys),
                         argv=argv if argv is not None else ["cosim.run", str(scene.path), *scene.overrides])
    run_master(scene.spec, options)
    result = Result(out)
    if plots:
        snapshot(result, progress)
    if movie:
        result.movie()
    return result


def snapshot(result: Result, progress: bool) -> None:
    """snapshot.png beside the plots; without the extra `render`, a note in its place (a run's results do not
    depend on it)."""
    from .errors import MissingExtra, RenderError
    try:
        result.render()
    except (MissingExtra, RenderError) as exc:
        if progress:
            print(f"note: no snapshot.png: {exc}", file=sys.stderr)


def resume_point(scene, run_dir: Path) -> Path:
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


@dataclass
class Table:
    """A comparison's or a study's table: its rows (dicts, as in the CSV), the printed text, the results
    directory, the variants that failed (name -> why), for a study the observed orders under refinement and its
    notes, and `lost`: why the runs stopped coming back where the Dask scheduler went away (else '')."""
    rows: list[dict]
    text: str
    path: Path
    failures: dict[str, str]
    orders: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    lost: str = ""

    def __str__(self) -> str:
        return self.text

    def frame(self):
        try:
            import pandas
        except ImportError:
            from .errors import MissingExtra
            raise MissingExtra("Table.frame()", "pandas", "pandas") from None
        return pandas.DataFrame(self.rows)


def open_backend(jobs: int | None, cluster: str | None, timeout: float | None):
    """Where the runs go, before the results directory is touched, or a one-line error."""
    from .executors import open_backend as open_
    if cluster is not None and jobs is not None:
        raise SceneError("--jobs and --cluster: the cluster's workers decide how many run at once; give one")
    if timeout is not None and timeout <= 0:
        raise SceneError(f"--timeout must be > 0, got {timeout:g}")
    return open_(1 if jobs is None else jobs, cluster)


def _say(text: str) -> None:
    """What a comparison or a study is about to do and its notes, progress or not (as warnings are)."""
    print(text, file=sys.stderr, flush=True)


def compare(scene, modes=MODES, out: str | Path | None = None, *, jobs: int | None = None,
            cluster: str | None = None, threads: int | None = None, timeout: float | None = None,
            progress: bool = True, overwrite: bool = False) -> Table:
    """The scene under each coupling mode, each a whole run of its own (compare.csv, compare.png in `out`)."""
    scene = _scene(scene)
    modes = [m.strip() for m in (modes.split(",") if isinstance(modes, str) else modes) if m.strip()]
    for mode in modes:
        if mode not in MODES:
            raise SceneError(f"--modes: unknown mode {mode!r} (known: {', '.join(MODES)})")
    variants = comparison.plan(str(scene.path), scene.overrides, scene.spec, modes)
    out = _planned_dir(out, overwrite, scene.path.stem + "-compare")
    backend = open_backend(jobs, cluster, timeout)
    try:
        _clear(out)
        _say(f"compare {scene.name}: {', '.join(modes)}, {backend.description}")
        lost = studies.run_study(str(scene.path), scene.overrides, variants, out, backend, threads, not progress,
                                 timeout)
    finally:
        backend.close()
    rows = comparison.finish(variants, out, scene.name)
    return Table(rows, comparison.format_table(rows), out, {v.name: v.failure for v in variants if v.failure},
                 lost=lost)


def _planned_dir(out, overwrite: bool, stem: str) -> Path:
    return Path(tempfile.mkdtemp(prefix=f"cosim-{stem}-")) if out is None else results_dir(out, overwrite, False)


def _clear(out: Path) -> None:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)


def study(scene, vary: dict, reference: dict | None = None, out: str | Path | None = None, *,
          jobs: int | None = None, cluster: str | None = None, threads: int | None = None,
          timeout: float | None = None, progress: bool = True, overwrite: bool = False) -> Table:
    """Accuracy against cost: the product of the varied keys' values (vary: key -> values), each variant
    against the reference (default the finest); study.csv, study.png (and study_orders.json) in `out`."""
    scene = _scene(scene)
    varied = studies.parse_vary([f"{k}={_values(v)}" for k, v in vary.items()])
    ref_settings = studies.parse_reference(",".join(f"{k}={_text(v)}" for k, v in (reference or {}).items()))
    variants, ref, notes = studies.plan(str(scene.path), scene.overrides, varied, ref_settings)
    out = _planned_dir(out, overwrite, scene.path.stem + "-study")
    backend = open_backend(jobs, cluster, timeout)
    try:
        _clear(out)
        counts = " x ".join(str(len(v)) for v in varied.values())
        extra = " + 1 reference" if ref.name == "ref" else ""
        _say(f"study of {scene.name}: {counts} = {len(variants) - (ref.name == 'ref')} variants{extra}, "
             f"reference [{ref.label}]; the runs go {backend.description}")
        for note in notes:
            _say(f"note: {note}")
        if backend.local and backend.jobs > 1:
            _say(f"note: {backend.jobs} variants run at once: they share the cores, so the wall times "
                 "are not honest (use --jobs 1 for timings)")
        _say("")
        lost = studies.run_study(str(scene.path), scene.overrides, variants, out, backend, threads, not progress,
                                 timeout)
    finally:
        backend.close()
    # a scheduler gone before the reference ended: the finished variants' results, without errors against it
    compared = not (lost and ref.summary is None)
    converging = studies.evaluate(variants, ref, scene.spec.coupling.mapping == "footprint") if compared else []
    front = studies.pareto(variants)
    table = studies.rows(variants, list(varied), converging, front)
    studies.write_csv(table, out / "study.csv")
    if compared:
        studies.plot(variants, front, out / "study.png", scene.name)
    orders = studies.observed_orders(variants, list(varied), converging)
    if orders:
        (out / "study_orders.json").write_text(json.dumps(orders, indent=1))
    return Table(table, studies.format_table(table, list(varied), converging), out,
                 {v.name: v.failure for v in variants if v.failure}, orders, notes, lost)


def _values(values) -> str:
    return values if isinstance(values, str) else ",".join(_text(v) for v in values)


def _text(value) -> str:
    """A value as typed after --vary KEY= or --set KEY= (numbers as Python prints them, strings bare)."""
    return value if isinstance(value, str) else _toml_value(value)
