"""Process faults with the real processes: a hung solver, and a solver that loses its master."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import zmq

from conftest import CONFIGS
from cosim_common.protocol import Message, decode, encode

SCENE = CONFIGS / "sphere_on_plate.toml"


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _start_long_run(out):
    master = subprocess.Popen(["cosim", "run", str(SCENE), "--out", str(out), "--quiet",
                               "--set", "run.end_time=60", "--set", "coupling.mode=two-way-explicit"],
                              stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "history.csv").exists() and time.monotonic() < deadline and master.poll() is None:
        time.sleep(0.1)
    assert (out / "history.csv").exists(), master.communicate()[1]
    return master, json.loads((out / "manifest.json").read_text())["processes"]


def _signal_and_wait(master, pids, victim, sig):
    """Sends `sig` to one solver; the master's stderr and the seconds it took to end. No solver survives."""
    os.kill(pids[victim], sig)
    sent_at = time.monotonic()
    try:
        _, stderr = master.communicate(timeout=30)
    finally:
        for pid in pids.values():
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    return stderr, time.monotonic() - sent_at


@pytest.mark.parametrize("victim", ["dem", "fem"])
def test_a_hung_solver_is_named_and_the_run_ends_within_10_s(tmp_path, victim):
    master, pids = _start_long_run(tmp_path / "run")
    stderr, elapsed = _signal_and_wait(master, pids, victim, signal.SIGSTOP)
    assert master.returncode != 0
    # a hang is 6 s without a reply or heartbeat (the master's hang timeout): not taken sooner (measured 6.2 s
    # to the run's end)
    assert 6.0 <= elapsed < 10.0
    assert "no reply or heartbeat for 6 s)" in stderr
    assert f"{victim} solver" in stderr and "stopped answering" in stderr
    time.sleep(0.2)
    assert not any(_alive(pid) for pid in pids.values())


def test_a_solver_whose_master_goes_silent_exits_by_itself(tmp_path):
    ctx = zmq.Context()
    sock = ctx.socket(zmq.ROUTER)
    sock.setsockopt(zmq.LINGER, 0)
    port = sock.bind_to_random_port("tcp://127.0.0.1")
    solver = subprocess.Popen([sys.executable, "-m", "dem_solver", "--connect", f"tcp://127.0.0.1:{port}",
                               "--timeout", "2"], stderr=subprocess.PIPE, text=True)
    try:
        assert sock.poll(30_000), "the solver never said hello"
        identity, *frames = sock.recv_multipart()
        hello = decode(frames)
        assert hello.type == "hello" and hello.fields["role"] == "dem"
        sock.send_multipart([identity] + [bytes(f) for f in encode(Message("welcome", seq=hello.seq))])
        started = time.monotonic()
        _, stderr = solver.communicate(timeout=20)
        assert solver.returncode != 0
        assert 1.5 < time.monotonic() - started < 10.0
        assert "lost the master" in stderr
    finally:
        if solver.poll() is None:
            solver.kill()
        sock.close()
        ctx.term()


def test_a_solver_with_another_protocol_version_is_refused(tmp_path):
    ctx = zmq.Context()
    sock = ctx.socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    master = subprocess.Popen(["cosim", "run", str(SCENE), "--out", str(tmp_path / "run"), "--quiet",
                               "--wait-for-solvers", "--bind", "tcp://127.0.0.1:0"],
                              stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = master.stderr.readline()
        endpoint = line.strip().split(" at ")[-1]
        assert endpoint.startswith("tcp://127.0.0.1:"), line
        sock.connect(endpoint)
        frames = [bytes(f) for f in encode(Message("hello", {"role": "dem"}))]
        header = json.loads(frames[0])
        header["protocol"] = 99
        sock.send_multipart([json.dumps(header).encode()])
        assert sock.poll(10_000)
        reply = json.loads(sock.recv_multipart()[0])
        assert reply["type"] == "error" and "protocol version 99" in reply["message"]
        _, stderr = master.communicate(timeout=20)
        assert master.returncode != 0 and "protocol version 99" in stderr
    finally:
        if master.poll() is None:
            master.kill()
        sock.close()
        ctx.term()


@pytest.mark.parametrize("victim", ["dem", "fem"])
def test_a_killed_solver_is_named_and_the_other_one_is_stopped(tmp_path, victim):
    master, pids = _start_long_run(tmp_path / "run")
    stderr, elapsed = _signal_and_wait(master, pids, victim, signal.SIGKILL)
    assert master.returncode != 0
    assert elapsed < 10.0
    assert f"{victim} solver: process {pids[victim]} was killed by signal 9" in stderr
    assert "in window" in stderr and "last good state: window" in stderr
    time.sleep(0.2)
    assert not any(_alive(pid) for pid in pids.values())
    assert not (tmp_path / "run" / "summary.json").exists()
