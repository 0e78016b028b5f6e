"""Wire format: one JSON header frame, then one raw frame per numpy array. No pickle anywhere.

The header carries ``protocol``, ``type``, ``seq`` and ``arrays`` (name, dtype, shape of each following
frame) plus any small JSON fields of the message. Every frame is validated before it is used: a malformed,
oversized or wrong-dtype message raises `ProtocolError`, it never crashes the receiver.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

PROTOCOL_VERSION = 1
MAX_HEADER_BYTES = 1 << 20
MAX_ARRAY_BYTES = 1 << 31
ALLOWED_DTYPES = {"float64", "float32", "int64", "int32", "uint8", "bool"}
# Looked up by dtype object: `dtype.name` is built by a Python-level property, ~20x a dict lookup.
_DTYPE_NAMES = {np.dtype(name): name for name in ALLOWED_DTYPES}
_DTYPES = {name: np.dtype(name) for name in ALLOWED_DTYPES}
_HEADER_ENCODER = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


class ProtocolError(RuntimeError):
    """A message that does not follow the protocol."""


@dataclass
class Message:
    type: str
    fields: dict[str, Any] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    seq: int = 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]


def encode(msg: Message) -> list:
    """Frames for `msg`: the header, then each array's buffer (contiguous, not copied when it already is)."""
    specs, frames = [], []
    for name, arr in msg.arrays.items():
        arr = np.ascontiguousarray(arr)
        dtype = _DTYPE_NAMES.get(arr.dtype)
        if dtype is None:
            raise ProtocolError(f"array {name!r} has dtype {arr.dtype.name}, not one of {sorted(ALLOWED_DTYPES)}")
        specs.append({"name": name, "dtype": dtype, "shape": list(arr.shape)})
        frames.append(memoryview(arr).cast("B") if arr.size else b"")
    header = {"protocol": PROTOCOL_VERSION, "type": msg.type, "seq": msg.seq, "arrays": specs, **msg.fields}
    try:
        text = _HEADER_ENCODER.encode(header)
    except ValueError:
        bad = [k for k, v in msg.fields.items() if not _json_finite(v)]
        raise ProtocolError(f"{msg.type}: field {', '.join(map(repr, bad)) or '?'} is NaN or infinite") from None
    return [text.encode()] + frames


def _json_finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_json_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_json_finite(v) for v in value)
    return True


def decode(frames: list) -> Message:
    if not frames:
        raise ProtocolError("empty message")
    raw = bytes(frames[0].buffer if hasattr(frames[0], "buffer") else frames[0])
    if len(raw) > MAX_HEADER_BYTES:
        raise ProtocolError(f"header of {len(raw)} bytes exceeds {MAX_HEADER_BYTES}")
    try:
        header = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ProtocolError(f"header is not JSON: {exc}") from None
    if not isinstance(header, dict):
        raise ProtocolError("header is not a JSON object")
    if header.get("protocol") != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version {header.get('protocol')!r} does not match {PROTOCOL_VERSION}")
    mtype, seq, specs = header.pop("type", None), header.pop("seq", None), header.pop("arrays", None)
    header.pop("protocol")
    if not isinstance(mtype, str) or not isinstance(seq, int) or not isinstance(specs, list):
        raise ProtocolError("header lacks a string 'type', an integer 'seq' or an 'arrays' list")
    if len(specs) != len(frames) - 1:
        raise ProtocolError(f"header announces {len(specs)} arrays, message has {len(frames) - 1} frames")
    arrays = {}
    for spec, frame in zip(specs, frames[1:]):
        arrays.update([_array(spec, frame)])
    return Message(mtype, header, arrays, seq)


def _array(spec: Any, frame: Any) -> tuple[str, np.ndarray]:
    if not isinstance(spec, dict) or not {"name", "dtype", "shape"} <= spec.keys():
        raise ProtocolError(f"bad array description {spec!r}")
    name, dtype, shape = spec["name"], spec["dtype"], spec["shape"]
    if dtype not in ALLOWED_DTYPES:
        raise ProtocolError(f"array {name!r}: dtype {dtype!r} not allowed")
    if not isinstance(shape, list) or not all(isinstance(s, int) and s >= 0 for s in shape):
        raise ProtocolError(f"array {name!r}: bad shape {shape!r}")
    buf = frame.buffer if hasattr(frame, "buffer") else memoryview(frame)
    expected = math.prod(shape) * _DTYPES[dtype].itemsize
    if expected > MAX_ARRAY_BYTES:
        raise ProtocolError(f"array {name!r}: {expected} bytes exceeds the limit")
    if buf.nbytes != expected:
        raise ProtocolError(f"array {name!r}: {buf.nbytes} bytes, expected {expected} for {dtype}{shape}")
    return name, np.frombuffer(buf, dtype=_DTYPES[dtype]).reshape(shape)
