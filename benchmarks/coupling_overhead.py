"""Coupling overhead per exchange for 1k, 10k and 100k interface nodes.

    python benchmarks/coupling_overhead.py [--repeats 50]

- transport: a round trip of the interface force array through our protocol (encode, send, the peer decodes and
  answers with the same arrays, decode) between two processes over tcp loopback, against a bare pyzmq round
  trip of the same raw bytes (target: protocol <= 1.2x bare), both the floor (the peer re-sends the frames it
  received) and a peer that sends the bytes back as a new buffer, as a program sending its own array does;
- mapping: H^T f and H u for a matching P2 plate with that many interface nodes, and the conservation check;
- accelerator: one IQN-ILS update with 10 columns of history.
Prints one JSON line per size; the last line holds them all.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np
import zmq

from cosim.accelerators import make
from cosim.mapping import VertexMapping
from cosim_common.protocol import Message, decode, encode
from cosim.scene.coupling import AcceleratorSpec


MODES = ("bare", "bare-buffer", "protocol")


def echo_peer(endpoint: str, count: int) -> None:
    """Answers each request in the way its first frame names: `bare` re-sends the received frames (the
    floor: no buffer handed to zmq at all), `bare-buffer` sends the received bytes back as a new buffer (what
    any program sending its own array pays), `protocol` decodes and encodes a Message."""
    from cosim_common.transport import ZERO_COPY_ABOVE
    ctx = zmq.Context()
    sock = ctx.socket(zmq.DEALER)
    sock.copy_threshold = ZERO_COPY_ABOVE
    sock.connect(endpoint)
    sock.send(b"hello")
    for _ in range(count):
        frames = sock.recv_multipart(copy=False)
        mode = bytes(frames[0].buffer).decode()
        frames = frames[1:]
        if mode == "protocol":
            msg = decode(frames)
            reply = encode(Message("ok", arrays=dict(msg.arrays), seq=msg.seq))
        elif mode == "bare-buffer":
            reply = [b"{}", np.frombuffer(frames[1].buffer, dtype=float)]
        else:
            reply = frames
        sock.send_multipart(reply, copy=False)
    sock.close()
    ctx.term()


def round_trips(n_nodes: int, repeats: int) -> dict[str, float]:
    """Median round trip of each mode, the modes interleaved so that a change of load hits all alike."""
    from cosim_common.transport import ZERO_COPY_ABOVE
    ctx = zmq.Context()
    sock = ctx.socket(zmq.ROUTER)
    sock.copy_threshold = ZERO_COPY_ABOVE
    port = sock.bind_to_random_port("tcp://127.0.0.1")
    warm = 5
    rounds = repeats + warm
    peer = mp.get_context("spawn").Process(target=echo_peer,
                                           args=(f"tcp://127.0.0.1:{port}", rounds * len(MODES)))
    peer.start()
    identity, _ = sock.recv_multipart()
    force = np.random.default_rng(0).standard_normal((n_nodes, 3))
    times = {mode: [] for mode in MODES}
    for i in range(rounds):
        for mode in MODES:
            started = time.perf_counter()
            if mode == "protocol":
                frames = encode(Message("solve", {"window": i}, {"interface_force": force}, seq=i))
            else:
                frames = [b"{}", memoryview(force).cast("B")]
            sock.send_multipart([identity, mode.encode()] + frames, copy=False)
            reply = sock.recv_multipart(copy=False)[1:]
            if mode == "protocol":
                out = decode(reply)["interface_force"]
            else:
                out = np.frombuffer(reply[1].buffer, dtype=float)
            assert out.size == force.size
            if i >= warm:
                times[mode].append(time.perf_counter() - started)
    peer.join()
    sock.close(linger=0)
    ctx.term()
    return {mode: float(np.median(t)) for mode, t in times.items()}


def plate(n_nodes: int):
    """A P2 surface mesh of a square plate with about n_nodes nodes: corner grid m x m, mid-nodes between."""
    m = max(2, int(round((np.sqrt(n_nodes) - 1) / 2)) + 1)
    k = 2 * (m - 1) + 1
    xs = np.linspace(0.0, 1.0, k)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    coords = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    node = lambda i, j: i * k + j  # noqa: E731
    tris = []
    for i in range(0, k - 1, 2):
        for j in range(0, k - 1, 2):
            a, b, c, d = node(i, j), node(i + 2, j), node(i + 2, j + 2), node(i, j + 2)
            tris.append([a, b, c, node(i + 1, j), node(i + 2, j + 1), node(i + 1, j + 1)])
            tris.append([a, c, d, node(i + 1, j + 1), node(i + 1, j + 2), node(i, j + 1)])
    tris = np.array(tris)
    corners = np.unique(tris[:, :3])
    return coords, tris, coords[corners]


def timed(fn, repeats: int) -> float:
    fn()
    started = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - started) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--sizes", default="1000,10000,100000")
    args = parser.parse_args()
    rows = []
    for n in (int(s) for s in args.sizes.split(",")):
        coords, tris, dem_vertices = plate(n)
        started = time.perf_counter()
        mapping = VertexMapping.build(dem_vertices, coords, tris, 1e-9)
        build = time.perf_counter() - started
        f_dem = np.random.default_rng(1).standard_normal(dem_vertices.shape)
        u_fe = np.random.default_rng(2).standard_normal(coords.shape)
        forces = timed(lambda: mapping.forces_to_fe(f_dem), args.repeats)
        disps = timed(lambda: mapping.displacements_to_dem(u_fe), args.repeats)
        check = timed(lambda: mapping.conservation(f_dem, mapping.forces_to_fe(f_dem)), args.repeats)
        acc = make(AcceleratorSpec(type="iqn-ils", parameters={"reuse": 0}))
        acc.start_window()
        rng = np.random.default_rng(3)
        x = rng.standard_normal(dem_vertices.shape)
        for _ in range(10):
            x = acc.update(x, x + 0.1 * rng.standard_normal(x.shape))
        accel = timed(lambda: acc.update(x, x + 0.01), max(3, args.repeats // 10))
        trips = round_trips(len(coords), args.repeats)
        row = {"interface_nodes": len(coords), "dem_vertices": len(dem_vertices),
               "payload_bytes": coords.size * 8, "bare_round_trip_s": trips["bare"],
               "bare_buffer_round_trip_s": trips["bare-buffer"], "protocol_round_trip_s": trips["protocol"],
               "protocol_over_bare": trips["protocol"] / trips["bare"],
               "protocol_over_bare_buffer": trips["protocol"] / trips["bare-buffer"], "mapping_build_s": build, "map_forces_s": forces,
               "map_displacements_s": disps, "conservation_check_s": check, "iqn_ils_update_s": accel}
        print(json.dumps(row), flush=True)
        rows.append(row)
    print(json.dumps({"sizes": rows}))


if __name__ == "__main__":
    main()
