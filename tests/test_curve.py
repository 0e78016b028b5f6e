"""Optional CURVE authentication, on loopback with the real processes: only solvers with an authorized key
join a run; the others are refused at the handshake and say so."""
import json
import subprocess
import sys

from conftest import CONFIGS, run_cli

SMALL = (CONFIGS / "sphere_on_plate.toml").read_text().replace("divisions = [10, 10, 2]", "divisions = [3, 3, 1]") \
    .replace("end_time = 0.4 ", "end_time = 0.02 ")


def make_keys(path):
    proc = run_cli("cosim", "keys", str(path))
    assert proc.returncode == 0, proc.stderr
    return path


def mixed_keys(path, master_from, solver_from):
    """What a solver host would hold: the master's public key and a solver secret key."""
    path.mkdir()
    (path / "master.key").write_bytes((master_from / "master.key").read_bytes())
    (path / "solver.key_secret").write_bytes((solver_from / "solver.key_secret").read_bytes())
    return path


def solver(role, endpoint, *extra):
    return subprocess.Popen([sys.executable, "-m", f"{role}_solver", "--connect", endpoint, "--timeout", "20",
                             *extra], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_only_solvers_with_an_authorized_key_can_join(tmp_path):
    keys = make_keys(tmp_path / "keys")
    other = make_keys(tmp_path / "other")
    assert sorted(p.name for p in keys.iterdir()) == ["authorized", "master.key", "master.key_secret", "solver.key",
                                                      "solver.key_secret"]
    again = run_cli("cosim", "keys", str(keys))
    assert again.returncode != 0 and "keys are never overwritten" in again.stderr
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    out = tmp_path / "out"
    master = subprocess.Popen(["cosim", "run", str(scene), "--out", str(out), "--quiet", "--wait-for-solvers",
                               "--bind", "tcp://127.0.0.1:0", "--curve-keys", str(keys)],
                              stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    procs = []
    try:
        endpoint = master.stderr.readline().strip().split(" at ")[-1]
        assert endpoint.startswith("tcp://127.0.0.1:"), endpoint
        intruders = {
            "no keys (plain text)": ([], "handshake failed"),
            "keys of another run": (["--curve-keys", str(other)], "handshake failed"),
            "an unauthorized solver key": (["--curve-keys", str(mixed_keys(tmp_path / "k3", keys, other))],
                                           "our key is not authorized"),
        }
        for what, (extra, reason) in intruders.items():
            intruder = solver("dem", endpoint, *extra)
            procs.append(intruder)
            _, err = intruder.communicate(timeout=60)
            assert intruder.returncode != 0, what
            assert "the master refused the connection" in err and reason in err, (what, err)
        assert master.poll() is None, "the master must still wait for its real solvers"
        host_keys = mixed_keys(tmp_path / "host", keys, keys)
        procs += [solver("dem", endpoint, "--curve-keys", str(host_keys)),
                  solver("fem", endpoint, "--curve-keys", str(host_keys))]
        _, err = master.communicate(timeout=300)
        assert master.returncode == 0, err
        for p in procs[-2:]:
            assert p.wait(timeout=30) == 0
        summary = json.loads((out / "summary.json").read_text())
        assert summary["coupling"]["windows"] == 10
    finally:
        for p in procs + [master]:
            if p.poll() is None:
                p.kill()


def test_master_started_solvers_use_the_keys_and_missing_keys_are_one_line(tmp_path):
    keys = make_keys(tmp_path / "keys")
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "out"), "--quiet", "--curve-keys", str(keys))
    assert proc.returncode == 0, proc.stderr
    assert "--curve-keys" in (tmp_path / "out" / "manifest.json").read_text()
    bad = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "out2"), "--quiet",
                  "--curve-keys", str(tmp_path / "nowhere"))
    err = bad.stderr.strip()
    assert bad.returncode != 0 and len(err.splitlines()) == 1, err
    assert "CURVE key file" in err and "master.key_secret" in err and "does not exist" in err
    assert not (tmp_path / "out2").exists()
