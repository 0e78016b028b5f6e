"""Scene files: TOML parsed once, at the edge, into typed dataclasses.

Every user error is a `SceneError` whose message is one line naming the key path, e.g.
``fem.material.E must be > 0, got -2e11``. Inside the code the dataclasses are trusted.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional

import tomli_w


class SceneError(ValueError):
    """A user error in a scene; the message is one line that names the key path."""


def spec(default: Any = dataclasses.MISSING, *, doc: str = "", unit: str = "", gt=None, ge=None,
         lt=None, le=None, length: int | None = None, factory=None):
    """A dataclass field carrying its documentation and its admissible range."""
    metadata = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le, "length": length}
    if factory is not None:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


# ----------------------------------------------------------------------------------------- schema

@dataclass(kw_only=True)
class RunSpec:
    end_time: float = spec(doc="simulated time of the run", unit="s", gt=0)
    seed: int = spec(0, doc="random seed of everything random in the run", ge=0)


@dataclass(kw_only=True)
class ContactSpec:
    law: Literal["linear"] = spec("linear", doc="normal contact law: linear spring-dashpot")
    stiffness: float = spec(doc="normal spring stiffness", unit="N/m", gt=0)
    restitution: float = spec(0.5, doc="coefficient of normal restitution", gt=0, le=1)


@dataclass(kw_only=True)
class SphereSpec:
    radius: float = spec(doc="sphere radius", unit="m", gt=0)
    density: float = spec(doc="sphere density", unit="kg/m^3", gt=0)
    position: list[float] = spec(doc="centre", unit="m", length=3)
    velocity: list[float] = spec(doc="initial velocity", unit="m/s", length=3, factory=lambda: [0.0, 0.0, 0.0])


@dataclass(kw_only=True)
class WallSpec:
    point: list[float] = spec(doc="a point of the plane", unit="m", length=3)
    normal: list[float] = spec(doc="outward normal (towards the particles)", length=3)

    def check(self, path: str) -> None:
        if math.hypot(*self.normal) == 0.0:
            raise SceneError(f"{path}.normal must not be the zero vector")


@dataclass(kw_only=True)
class DemSpec:
    dt: Optional[float] = spec(None, doc="time step; left out: automatic from the critical step", unit="s", gt=0)
    dt_safety: float = spec(0.2, doc="automatic time step = dt_safety x critical step", gt=0, le=1)
    allow_unstable_dt: bool = spec(False, doc="accept a dt above the critical step (with a warning)")
    gravity: list[float] = spec(doc="gravitational acceleration", unit="m/s^2", length=3,
                                factory=lambda: [0.0, 0.0, -9.81])
    facet_depth: Optional[float] = spec(None, doc="depth behind each facet in which a particle is still "
                                        "pushed out; left out: the largest particle diameter", unit="m", gt=0)
    contact: ContactSpec = spec(doc="contact law of every pair")
    spheres: list[SphereSpec] = spec(doc="explicitly placed spheres", factory=list)
    walls: list[WallSpec] = spec(doc="infinite rigid planes", factory=list)

    def check(self, path: str) -> None:
        if not self.spheres:
            raise SceneError(f"{path}.spheres must name at least one particle")
        from dem_solver.timestep import critical_dt_linear
        dt_crit = critical_dt_linear(self)
        if self.dt is not None and self.dt > dt_crit and not self.allow_unstable_dt:
            raise SceneError(f"{path}.dt = {self.dt:g} s is above the critical time step {dt_crit:.3g} s "
                             f"(set {path}.allow_unstable_dt = true to run anyway)")


@dataclass(kw_only=True)
class BlockMeshSpec:
    type: Literal["block"] = spec("block", doc="a prismatic block of tetrahedra (each grid cube cut into 6)")
    size: list[float] = spec(doc="edge lengths along x, y, z", unit="m", length=3, gt=0)
    divisions: list[int] = spec(doc="grid cubes along x, y, z", length=3, ge=1)
    origin: list[float] = spec(doc="corner with the smallest coordinates", unit="m", length=3,
                               factory=lambda: [0.0, 0.0, 0.0])


@dataclass(kw_only=True)
class MaterialSpec:
    E: float = spec(doc="Young's modulus", unit="Pa", gt=0)
    nu: float = spec(doc="Poisson's ratio", gt=-1, lt=0.5)
    rho: float = spec(7850.0, doc="density", unit="kg/m^3", gt=0)


BlockFace = Literal["bottom", "top", "xmin", "xmax", "ymin", "ymax"]


@dataclass(kw_only=True)
class FemSpec:
    order: Literal[1, 2] = spec(2, doc="element order: 1 (4-node) or 2 (10-node tetrahedra)")
    refine: int = spec(0, doc="uniform refinements of the mesh", ge=0, le=4)
    mesh: BlockMeshSpec = spec(doc="the FE body's mesh")
    material: MaterialSpec = spec(doc="the FE body's elastic material")
    fixed: list[BlockFace] = spec(doc="faces with every displacement component held", factory=lambda: ["bottom"])
    interface: BlockFace = spec("top", doc="face whose triangles are the DEM's facets")

    def check(self, path: str) -> None:
        if self.interface in self.fixed:
            raise SceneError(f"{path}.interface '{self.interface}' is also in {path}.fixed")
        if not self.fixed:
            raise SceneError(f"{path}.fixed must hold at least one face (a static body needs supports)")


@dataclass(kw_only=True)
class CouplingSpec:
    mode: Literal["one-way", "two-way-explicit"] = spec(
        "one-way", doc="one-way: rigid facets, forces sent to the FEM at the exchange instants; two-way-explicit: "
        "one exchange per window, the facets move toward the FE displacement across the next window")
    window: float = spec(doc="coupling window", unit="s", gt=0)
    mapping: Literal["vertex"] = spec("vertex", doc="force/displacement mapping between facets and FE surface")
    exchange_every: int = spec(0, doc="one-way: send the forces to the FEM every k windows (0: at the end only)",
                               ge=0)


@dataclass(kw_only=True)
class OutputSpec:
    every: int = spec(0, doc="write result files every k windows (0: at the end only)", ge=0)
    history_every: int = spec(1, doc="write a history.csv row every k windows", ge=1)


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
        if self.fem is None and self.coupling.mode != "one-way":
            raise SceneError(f"coupling.mode = '{self.coupling.mode}' needs an FE body ([fem])")

    @property
    def n_windows(self) -> int:
        return max(1, math.ceil(self.run.end_time / self.coupling.window - 1e-9))


# ------------------------------------------------------------------------------------ conversion

def _describe(value: Any) -> str:
    if isinstance(value, str):
        return f"'{value}'"
    return f"{value!r}" if not isinstance(value, float) else f"{value:g}"


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(_describe(a) for a in typing.get_args(tp))
    if origin is list:
        return "an array"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(tp, str(tp))


def _check_range(value: float, meta: dict, path: str) -> None:
    for key, ok, word in (("gt", lambda a, b: a > b, ">"), ("ge", lambda a, b: a >= b, ">="),
                          ("lt", lambda a, b: a < b, "<"), ("le", lambda a, b: a <= b, "<=")):
        bound = meta.get(key)
        if bound is not None and not ok(value, bound):
            raise SceneError(f"{path} must be {word} {bound:g}, got {_describe(value)}")


def _convert(tp: Any, value: Any, path: str, meta: dict) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(inner[0], value, path, meta)
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices or isinstance(value, bool):
            raise SceneError(f"{path} must be {_type_name(tp)}, got {_describe(value)}")
        return value
    if origin is list:
        if not isinstance(value, list):
            raise SceneError(f"{path} must be {_type_name(tp)}, got {_describe(value)}")
        length = meta.get("length")
        if length is not None and len(value) != length:
            raise SceneError(f"{path} must have {length} entries, got {len(value)}")
        (item_type,) = typing.get_args(tp)
        return [_convert(item_type, v, f"{path}[{i}]", meta) for i, v in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise SceneError(f"{path} must be a table, got {_describe(value)}")
        return build(tp, value, path)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{path} must be a number, got {_describe(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise SceneError(f"{path} must be a finite number, got {_describe(value)}")
        _check_range(value, meta, path)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{path} must be an integer, got {_describe(value)}")
        _check_range(value, meta, path)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise SceneError(f"{path} must be true or false, got {_describe(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SceneError(f"{path} must be a string, got {_describe(value)}")
        return value
    raise TypeError(f"unsupported scene type {tp!r} at {path}")


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def build(cls: type, data: dict, path: str = ""):
    """Builds dataclass `cls` from a TOML table, raising SceneError on the first bad key."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(key, fields, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (known: {', '.join(fields)})"
            raise SceneError(f"unknown key '{_join(path, key)}'{hint}")
    kwargs = {}
    for name, f in fields.items():
        key_path = _join(path, name)
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], key_path, dict(f.metadata))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            tp = hints[name]
            if dataclasses.is_dataclass(tp) and all(
                    g.default is not dataclasses.MISSING or g.default_factory is not dataclasses.MISSING
                    for g in dataclasses.fields(tp)):
                kwargs[name] = build(tp, {}, key_path)
            else:
                raise SceneError(f"missing key '{key_path}' ({f.metadata.get('doc', '')})")
    obj = cls(**kwargs)
    for name, f in fields.items():
        item = getattr(obj, name)
        items = item if isinstance(item, list) else [item]
        for i, sub in enumerate(items):
            if dataclasses.is_dataclass(sub) and hasattr(sub, "check"):
                sub.check(_join(path, name) + (f"[{i}]" if isinstance(item, list) else ""))
    if not path and hasattr(obj, "check"):
        obj.check(path)
    return obj


# ------------------------------------------------------------------------------------ loading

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
    scene = build(Scene, data)
    if not scene.name:
        scene.name = path.stem
    return scene


def scene_from_dict(data: dict) -> Scene:
    return build(Scene, data)


def to_dict(obj: Any) -> Any:
    """The scene as plain TOML-able data, every default filled in, absent options left out."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if getattr(obj, f.name) is not None}
    if isinstance(obj, list):
        return [to_dict(v) for v in obj]
    return obj


def dumps(scene: Scene) -> str:
    return tomli_w.dumps(to_dict(scene))
