"""The scene reference (every key, its type, unit, default and meaning), generated from the dataclasses so
that it cannot drift from the code: `python -m cosim.scene.reference > docs/scene_reference.md`."""
from __future__ import annotations

import dataclasses
import typing

from cosim_common.scene import ContactSpec, FemSpec
from cosim_common.scene.core import _type_name
from dem_solver.preflight import LAWS
from fem_solver import preflight as fem_preflight

from . import Scene

# Ground-floor keys whose choices the solvers own (the ground floor cannot import them): their registries.
CHOSEN_BY_NAME = {(ContactSpec, "law"): LAWS.names, (FemSpec, "solver"): fem_preflight.solver_names}


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        return "-" if f.default is None else f"`{_toml(f.default)}`"
    if f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
        return "" if dataclasses.is_dataclass(value) else f"`{_toml(value)}`"
    return "required"


def _range(meta: dict) -> str:
    parts = [f"{word} {meta[key]:g}" for key, word in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))
             if meta.get(key) is not None]
    return ", ".join(parts)


def _inner(tp):
    origin = typing.get_origin(tp)
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if origin is list and dataclasses.is_dataclass(args[0]):
        return args[0], "[[array of tables]]"
    if origin in (typing.Union, getattr(__import__("types"), "UnionType")) and dataclasses.is_dataclass(args[0]):
        return args[0], "optional table"
    if dataclasses.is_dataclass(tp):
        return tp, "table"
    return None, None


def sections(cls=Scene, prefix: str = "") -> list[str]:
    hints = typing.get_type_hints(cls)
    rows, nested = [], []
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        key = f"{prefix}{f.name}"
        sub, kind = _inner(tp)
        meta = dict(f.metadata)
        if meta.get("rest"):
            continue
        if (cls, f.name) in CHOSEN_BY_NAME:
            names = CHOSEN_BY_NAME[cls, f.name]()
            rows.append(f"| `{key}` | one of {', '.join(repr(n) for n in names)} | | {_default(f)} | "
                        f"{meta.get('doc', '')} |")
            continue
        if sub is not None:
            rows.append(f"| `{key}` | {kind} | | {_default(f)} | {meta.get('doc', '')} |")
            nested.append((sub, f"{key}."))
            continue
        type_name = _type_name(typing.get_args(tp)[0] if typing.get_origin(tp) is typing.Union else tp)
        if typing.get_origin(tp) is list:
            (item,) = typing.get_args(tp)
            type_name = f"array of {_type_name(item)}" + (f" ({meta['length']})" if meta.get("length") else "")
        limits = _range(meta)
        unit = meta.get("unit", "")
        rows.append(f"| `{key}` | {type_name}{'; ' + limits if limits else ''} | {unit} | {_default(f)} | "
                    f"{meta.get('doc', '')} |")
    title = prefix.rstrip(".") or "top level"
    lines = [f"## `{title}`" if prefix else "## top level", "", "| key | type | unit | default | meaning |", "|---|---|---|---|---|", *rows, ""]
    if cls is ContactSpec:
        lines += _law_sections(prefix)
    for sub, sub_prefix in nested:
        lines += sections(sub, sub_prefix)
    return lines


def _law_sections(prefix: str) -> list[str]:
    """Each registered law's own keys, given in line with the shared ones when `law` names it."""
    lines = []
    for law in LAWS:
        own = sections(law.Parameters, prefix)[4:]
        lines += [f"### `{prefix}law = \"{law.NAME}\"`", "", f"{law.DOC[0].upper()}{law.DOC[1:]} (acts on "
                  f"{law.PARTICLES}); its own keys:" if own[:-1] else f"{law.DOC[0].upper()}{law.DOC[1:]} (acts "
                  f"on {law.PARTICLES}); no keys of its own.", ""]
        if own[:-1]:
            lines += ["| key | type | unit | default | meaning |", "|---|---|---|---|---|", *own]
    return lines


def render() -> str:
    return "\n".join(["# Scene reference", "",
                      "Generated from the scene dataclasses (`python -m cosim.scene.reference`); SI units. "
                      "A key left out takes its default; `required` keys must be given.", "", *sections()])


if __name__ == "__main__":
    print(render(), end="")
