"""NaN or infinity in a solver stops the run, naming the quantity, the body or node and the window; no NaN
ever reaches a results file as if it were a value. Real processes throughout."""
import json
import subprocess
import sys

import numpy as np
import zmq

from conftest import CONFIGS, run_cli
from cosim_common.protocol import Message, decode, encode

# One sphere between two facing walls with a step 80x the critical one (allowed by the scene): each step
# throws it through a wall, whose push back is larger than the last; velocities overflow within a few windows.
# The stability guard would stop it in its first window (test_guard.py): off, what is tested is the check of
# the numbers behind it.
BLOW_UP = """
[run]
end_time = 50.0
[dem]
dt = 0.05
allow_unstable_dt = true
[dem.guard]
enabled = false
[dem.contact]
law = "linear"
stiffness = 1.0e5
restitution = 0.9
[[dem.spheres]]
radius = 0.01
density = 2600.0
position = [0.0, 0.0, 0.02]
velocity = [0.0, 0.0, -1.0]
[[dem.walls]]
point = [0, 0, 0]
normal = [0, 0, 1]
[[dem.walls]]
point = [0, 0, 0.04]
normal = [0, 0, -1]
[coupling]
mode = "one-way"
window = 0.5
"""

SMALL = (CONFIGS / "sphere_on_plate.toml").read_text().replace("divisions = [10, 10, 2]", "divisions = [3, 3, 1]")


def no_nan_in_json(folder):
    for path in folder.rglob("*.json"):
        text = path.read_text()
        assert "NaN" not in text and "Infinity" not in text, path


def test_dem_blow_up_stops_the_run_naming_particle_quantity_and_window(tmp_path):
    scene = tmp_path / "blow.toml"
    scene.write_text(BLOW_UP)
    out = tmp_path / "out"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet")
    assert proc.returncode != 0
    assert "warning: dem.dt = 0.05 s is above the critical time step" in proc.stderr
    error = next(line for line in proc.stderr.splitlines() if line.startswith("error: "))
    assert "dem solver: non-finite" in error and "of particle 0" in error and "in window" in error, error
    assert "Traceback" not in proc.stderr
    window = int(error.split("in window ")[1].split()[0])
    assert window > 1
    assert not (out / "summary.json").exists()
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == window  # the header and the windows before the one that blew up
    assert "nan" not in "".join(rows).lower() and "inf" not in "".join(rows).lower()
    no_nan_in_json(out)


def test_fe_overflow_names_the_node_and_writes_nothing(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    forces = tmp_path / "f.csv"
    forces.write_text("x,y,z,fx,fy,fz\n0.15,0.15,0.0,0,0,-1e300\n")
    proc = run_cli("fem-solver", "solve", str(scene), "--forces", str(forces), "--out", str(tmp_path / "out"),
                   "--set", "fem.material.E=1e-10")
    err = proc.stderr.strip()
    assert proc.returncode != 0 and len(err.splitlines()) == 1, err
    assert "f.csv: non-finite displacement at FE node" in err, err
    assert not (tmp_path / "out").exists()


def test_singular_stiffness_is_one_line_not_a_traceback(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    forces = tmp_path / "f.csv"
    forces.write_text("x,y,z,fx,fy,fz\n0.15,0.15,0.0,0,0,-1\n")
    proc = run_cli("fem-solver", "solve", str(scene), "--forces", str(forces), "--out", str(tmp_path / "out"),
                   "--set", "fem.material.E=1e-310")
    err = proc.stderr.strip()
    assert proc.returncode != 0 and len(err.splitlines()) == 1, err
    assert "the stiffness matrix cannot be factorized" in err and "fem.material.E" in err, err


def _request(sock, identity, msg, timeout_s=120):
    sock.send_multipart([identity] + [bytes(f) for f in encode(msg)])
    while True:
        assert sock.poll(timeout_s * 1000), f"no reply to {msg.type}"
        _, *frames = sock.recv_multipart()
        reply = decode(frames)
        if reply.type != "heartbeat":
            return reply


def test_fe_solver_process_refuses_a_non_finite_load_naming_the_node(tmp_path):
    """The FE process checks what it is given, too: a NaN load at one interface node is an error reply that
    names the node, and the process keeps serving."""
    import tomllib

    from cosim_common.scene import FemSpec, build, to_dict
    fem = to_dict(build(FemSpec, tomllib.loads(SMALL)["fem"], "fem"))
    ctx = zmq.Context()
    sock = ctx.socket(zmq.ROUTER)
    sock.setsockopt(zmq.LINGER, 0)
    port = sock.bind_to_random_port("tcp://127.0.0.1")
    solver = subprocess.Popen([sys.executable, "-m", "fem_solver", "--connect", f"tcp://127.0.0.1:{port}",
                               "--timeout", "20"], stderr=subprocess.PIPE, text=True)
    try:
        assert sock.poll(60_000), "the solver never said hello"
        identity, *frames = sock.recv_multipart()
        hello = decode(frames)
        sock.send_multipart([identity] + [bytes(f) for f in encode(Message("welcome", seq=hello.seq))])
        init = _request(sock, identity, Message("init", {"fem": fem, "window": 2e-3}, seq=1))
        assert init.type == "ok", init.fields
        n = len(init["interface_nodes"])
        force = np.zeros((n, 3))
        force[7, 2] = np.nan
        reply = _request(sock, identity, Message("solve", {"window": 0}, {"interface_force": force}, seq=2))
        assert reply.type == "error" and reply.seq == 2
        assert reply.fields["message"].startswith("non-finite interface force at interface node 7 (FE node")
        ok = _request(sock, identity, Message("solve", {"window": 0}, {"interface_force": np.zeros((n, 3))}, seq=3))
        assert ok.type == "ok" and np.all(np.isfinite(ok["interface_displacement"]))
        assert _request(sock, identity, Message("shutdown", seq=4)).type == "ok"
        assert solver.wait(timeout=20) == 0
    finally:
        if solver.poll() is None:
            solver.kill()
        sock.close()
        ctx.term()


def test_a_reply_with_a_nan_field_is_an_error_not_a_crash():
    from cosim_common.protocol import ProtocolError
    try:
        encode(Message("ok", {"kinetic_energy": float("inf")}))
    except ProtocolError as exc:
        assert "'kinetic_energy' is NaN or infinite" in str(exc)
    else:
        raise AssertionError("a NaN field was encoded")
    assert json.loads(bytes(encode(Message("ok", {"e": 1.0}))[0]))["e"] == 1.0
