"""Scene schema machinery: typed dataclass fields with documentation and ranges, and the TOML-to-dataclass
conversion. Every user error is a `SceneError` whose message is one line naming the key path, e.g.
``fem.material.E must be > 0, got -2e11``. Inside the code the dataclasses are trusted.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from dataclasses import field
from typing import Any, Literal


class SceneError(ValueError):
    """A user error in a scene; the message is one line that names the key path."""


def spec(default: Any = dataclasses.MISSING, *, doc: str = "", unit: str = "", gt=None, ge=None,
         lt=None, le=None, length: int | None = None, factory=None, rest: bool = False):
    """A dataclass field carrying its documentation and its admissible range.

    rest: this (dict) field takes the table's keys no other field names, for the layer above to build into the
    dataclass it owns (a contact law's own parameters, declared by the law); to_dict writes them back in line.
    """
    metadata = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le, "length": length, "rest": rest}
    if factory is not None:
        return field(default_factory=factory, metadata=metadata)
    return field(default=default, metadata=metadata)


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
    if tp is dict:
        return dict(value)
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
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("rest")}
    rest = [f.name for f in dataclasses.fields(cls) if f.metadata.get("rest")]
    if rest:
        data = dict(data)
        data[rest[0]] = {key: data.pop(key) for key in list(data) if key not in fields}
        fields[rest[0]] = next(f for f in dataclasses.fields(cls) if f.name == rest[0])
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


def to_dict(obj: Any) -> Any:
    """Plain TOML-able data, every default filled in, absent options left out."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.metadata.get("rest"):
                out.update(to_dict(value))
            elif value is not None:
                out[f.name] = to_dict(value)
        return out
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [to_dict(v) for v in obj]
    return obj


def build_choice(chosen: type, choices: list[type], data: dict, path: str):
    """The chosen variant's own keys of a table shared by the variants of one kind (a contact law's, an
    accelerator's) as its dataclass: keys of another variant are left to it, so that one scene can try each in
    turn; a key no variant knows is an error naming it."""
    known = {f.name: cls for cls in choices for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise SceneError(f"unknown key '{_join(path, key)}'{hint}")
    mine = {f.name for f in dataclasses.fields(chosen)}
    return build(chosen, {k: v for k, v in data.items() if k in mine}, path)

