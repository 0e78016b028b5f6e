"""Scene files: TOML parsed once, at the edge, into typed dataclasses: the whole scene, its run, output and
coupling sections (the master's), the `[dem]` and `[fem]` sections from the ground floor (`cosim_common.scene`),
then the pre-flight checks that need the solvers' knowledge (each solver's pre-flight face)."""
from __future__ import annotations

import math
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Optional

import tomli_w

from cosim_common.scene import DemSpec, FemSpec, SceneError, build, spec, to_dict
from cosim_common.steps import whole_steps

from ..accelerators import ACCELERATORS
from .coupling import CouplingSpec

# The FE body is solved once a window in its own frame; its frame loads (fem.dynamics) settle by a fixed point
# that contracts by about the angle turned in a window (fem_solver/solve.py).
MAX_TURN_PER_WINDOW = 0.5

__all__ = ["CouplingSpec", "RunSpec", "OutputSpec", "Scene", "load_scene", "read_scene", "scene_from_dict", "dumps",
           "parse_override", "apply_override", "resolve_paths"]


@dataclass(kw_only=True)
class RunSpec:
    end_time: float = spec(doc="simulated time of the run", unit="s", gt=0)
    seed: int = spec(0, doc="random seed of everything random in the run", ge=0)


@dataclass(kw_only=True)
class OutputSpec:
    every: int = spec(0, doc="write result files every k coupling windows (0: at the end only); a window is coupling.window of simulated time, however coupling.adapt cuts it", ge=0)
    history_every: int = spec(1, doc="write a history.csv row every k coupling windows (with coupling.adapt, its window_size: the shortest piece the window was run in)", ge=1)
    checkpoint_every: int = spec(100, doc="write a restart checkpoint every k coupling windows (0: never)", ge=0)
    render_field: Literal["von_mises", "displacement", "applied_force", "reaction_force", "fixed"] = spec(
        "von_mises", doc="the FE body's field that snapshot.png and movie.mp4 colour it by (vectors by their "
        "length); the particles are coloured by their speed")


@dataclass(kw_only=True)
class Scene:
    name: str = spec("", doc="name of the scene; left out: the file's stem")
    run: RunSpec = spec(doc="run control")
    dem: DemSpec = spec(doc="the discrete element model")
    fem: Optional[FemSpec] = spec(None, doc="the elastic FE body; left out: no FE body, no FEM process")
    coupling: CouplingSpec = spec(doc="how the DEM and the FEM are coupled")
    output: OutputSpec = spec(doc="result files", factory=OutputSpec)

    def check(self, path: str) -> None:
        if self.coupling.window > self.run.end_time:
            raise SceneError(f"coupling.window = {self.coupling.window:g} s is longer than run.end_time "
                             f"= {self.run.end_time:g} s")
        if self.dem.dt is not None and self.dem.dt > self.coupling.window:
            raise SceneError(f"dem.dt = {self.dem.dt:g} s is longer than coupling.window "
                             f"= {self.coupling.window:g} s")
        if (self.fem is not None and self.fem.dynamics.enabled and self.coupling.mode == "one-way"
                and self.coupling.exchange_every != 1):
            raise SceneError("fem.dynamics.enabled steps the FE body once per coupling window: set "
                             "coupling.exchange_every = 1 (or use a two-way mode)")
        if self.fem is not None:
            self.dem.wear_hardness_missing([("dem.facet_material", self.dem.facet_material)])
        if self.fem is None and self.dem.facet_mesh is not None:
            raise SceneError("dem.facet_mesh is the FE body's facet mesh: the scene needs an FE body ([fem])")
        if self.fem is None and self.coupling.mode != "one-way":
            raise SceneError(f"coupling.mode = '{self.coupling.mode}' needs an FE body ([fem])")
        if self.coupling.adapt and self.fem is not None and self.fem.dynamics.enabled:
            raise SceneError("coupling.adapt = true needs a static FE body: fem.dynamics steps it with the coupling "
                             "window as its time step, which the halved windows would change")
        if self.fem is not None:
            turn = math.hypot(*self.fem.motion.angular_velocity) * self.coupling.window
            if turn > MAX_TURN_PER_WINDOW:
                raise SceneError(f"fem.motion.angular_velocity turns the FE body {turn:.3g} rad in one coupling "
                                 f"window: the body is solved once a window in its own frame; keep it below "
                                 f"{MAX_TURN_PER_WINDOW} rad (a shorter coupling.window)")
        accelerator = self.coupling.accelerator.type
        if self.fem is None and ACCELERATORS[accelerator].Accelerator.uses_tangent:
            raise SceneError(f"coupling.accelerator.type = '{accelerator}' needs an FE body ([fem]): its Newton "
                             "step uses the FE body's compliance")

    @property
    def n_windows(self) -> int:
        return whole_steps(self.run.end_time, self.coupling.window)


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parses `--set a.b.c=VALUE`; VALUE is read as a TOML value, else taken as a plain string."""
    if "=" not in text:
        raise SceneError(f"--set {text!r} must be KEY=VALUE")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key.split("."), value


def apply_override(data: dict, keys: list[str], value: Any) -> None:
    node: Any = data
    for i, key in enumerate(keys[:-1]):
        nxt = keys[i + 1]
        if isinstance(node, list):
            node = node[int(key)]
            continue
        if key not in node:
            node[key] = [] if nxt.isdigit() else {}
        node = node[key]
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def load_scene(path: str | Path, overrides: list[str] = ()) -> Scene:
    """The scene, its warnings printed (a command's load; the API keeps them: read_scene)."""
    scene, warnings = read_scene(path, overrides)
    for text in warnings:
        print(f"warning: {text}", file=sys.stderr, flush=True)
    return scene


def read_scene(path: str | Path, overrides: list[str] = ()) -> tuple[Scene, list[str]]:
    """The scene file with its `--set` overrides, parsed and checked, and the warnings of its inputs."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"scene file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text file") from None
    for text in overrides:
        keys, value = parse_override(text)
        try:
            apply_override(data, keys, value)
        except (IndexError, ValueError, TypeError, AttributeError):
            raise SceneError(f"--set {text!r}: no such key in the scene") from None
    resolve_paths(data, path.parent)
    scene = build(Scene, data)
    if not scene.name:
        scene.name = path.stem
    return scene, check_inputs(scene)


def check_inputs(scene: Scene) -> list[str]:
    """What the scene points at, checked once at load so that a bad input stops before anything starts: the
    mesh files, the FE body's boundaries, supports and linear solver, the contact laws, particles that overlap
    at the start, a scene's own time step against the critical one. The warnings to print."""
    # not at import: every command imports cosim.scene, only those that load a scene need the solvers
    from dem_solver.preflight import Preflight
    warnings = Preflight(scene.dem).check()
    if scene.fem is not None:
        from fem_solver import preflight as fem_preflight
        warnings += fem_preflight.check(scene.fem)
    return warnings


def resolve_paths(data: dict, base: Path) -> None:
    """Makes the scene's file paths absolute, relative ones taken from the scene file's folder (the solver
    processes run elsewhere)."""
    def absolute(table, key):
        if isinstance(table, dict) and isinstance(table.get(key), str) and table[key] \
                and not Path(table[key]).is_absolute():
            table[key] = str((base / table[key]).resolve())

    fem = data.get("fem")
    if isinstance(fem, dict):
        absolute(fem.get("mesh"), "path")
        absolute(fem.get("motion"), "table")
    dem = data.get("dem")
    if isinstance(dem, dict):
        absolute(dem.get("facet_mesh"), "file")
        for key in ("meshes", "generate", "sphere_files"):
            for table in dem.get(key, []) if isinstance(dem.get(key), list) else []:
                absolute(table, "file")
        for key in ("meshes", "walls"):
            for table in dem.get(key, []) if isinstance(dem.get(key), list) else []:
                absolute(table.get("motion") if isinstance(table, dict) else None, "table")


def scene_from_dict(data: dict) -> Scene:
    return build(Scene, data)


def dumps(scene: Scene) -> str:
    return tomli_w.dumps(to_dict(scene))
