"""The wire format: round trips, and rejection of everything malformed (never a crash, never pickle)."""
import json

import numpy as np
import pytest

from cosim_common.protocol import PROTOCOL_VERSION, Message, ProtocolError, decode, encode


def frames_of(msg):
    return [bytes(f) for f in encode(msg)]


def test_round_trip_keeps_arrays_bit_exact():
    arrays = {"f": np.random.default_rng(1).standard_normal((7, 3)), "i": np.arange(5, dtype=np.int64),
              "empty": np.zeros((0, 3)), "flag": np.array([True, False])}
    out = decode(frames_of(Message("advance", {"window": 3, "name": "x"}, arrays, seq=9)))
    assert out.type == "advance" and out.seq == 9 and out.fields == {"window": 3, "name": "x"}
    for name, arr in arrays.items():
        assert out[name].dtype == arr.dtype and out[name].shape == arr.shape
        assert np.array_equal(out[name], arr)


def test_non_contiguous_arrays_are_sent_correctly():
    a = np.arange(24.0).reshape(4, 6)[:, ::2]
    assert np.array_equal(decode(frames_of(Message("x", arrays={"a": a})))["a"], a)


def header(**kw):
    base = {"protocol": PROTOCOL_VERSION, "type": "solve", "seq": 1, "arrays": []}
    base.update(kw)
    return json.dumps(base).encode()


@pytest.mark.parametrize("frames, text", [
    ([], "empty message"),
    ([b"\xff\xfe not json"], "not JSON"),
    ([b"[1, 2]"], "not a JSON object"),
    ([header(protocol=PROTOCOL_VERSION + 1)], "protocol version"),
    ([header(type=5)], "lacks a string 'type'"),
    ([header(arrays=[{"name": "a", "dtype": "float64", "shape": [2]}])], "announces 1 arrays"),
    ([header(arrays=[{"name": "a", "dtype": "object", "shape": [1]}]), b"x" * 8], "dtype 'object' not allowed"),
    ([header(arrays=[{"name": "a", "dtype": "float64", "shape": [3]}]), b"x" * 8], "expected 24"),
    ([header(arrays=[{"name": "a", "dtype": "float64", "shape": [-1]}]), b""], "bad shape"),
    ([header(arrays=[{"name": "a", "dtype": "float64", "shape": [1 << 30, 1 << 10]}]), b""], "exceeds the limit"),
    ([header(arrays=["nonsense"]), b""], "bad array description"),
    ([b" " * (2 << 20)], "exceeds"),
])
def test_malformed_messages_are_rejected_with_a_reason(frames, text):
    with pytest.raises(ProtocolError, match=text):
        decode(frames)


def test_object_arrays_cannot_be_sent():
    with pytest.raises(ProtocolError, match="dtype object"):
        encode(Message("x", arrays={"a": np.array([{"a": 1}], dtype=object)}))


def test_no_pickle_anywhere_in_the_code():
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    for pkg in ("cosim", "dem_solver", "fem_solver"):
        for path in (root / pkg).rglob("*.py"):
            text = path.read_text()
            for word in ("import pickle", "recv_pyobj", "send_pyobj", "allow_pickle=True"):
                assert word not in text, f"{path}: {word}"
