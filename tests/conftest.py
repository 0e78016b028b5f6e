import fcntl
import hashlib
import json
import math
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def run_cli(*args, timeout=600, cwd=None):
    """Runs a console script as a user would and returns the completed process."""
    return subprocess.run(list(args), capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          stdin=subprocess.DEVNULL, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def read_summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="session")
def shared_run(tmp_path_factory):
    """`cosim run SCENE ARGS --quiet --no-plots` once for the whole session, for tests in several files that read
    the same run (the flexible plate's implicit run: its force law, the auto mode's match, interface-newton's
    reference). With xdist each worker has a session of its own, so the run is kept in the directory the
    workers share (their base directories' parent), under a lock: the first worker to ask runs it, another
    waits for it and reads it. Returns the completed process and the results directory."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared-runs"
    root.mkdir(exist_ok=True)

    def run(scene: Path, *args: str):
        key = hashlib.sha256(json.dumps([str(scene), *args]).encode()).hexdigest()[:16]
        out, record = root / key, root / f"{key}.json"
        with open(root / f"{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not record.exists():
                proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", "--no-plots", *args)
                record.write_text(json.dumps({"returncode": proc.returncode, "stderr": proc.stderr}))
        done = json.loads(record.read_text())
        return subprocess.CompletedProcess([], done["returncode"], "", done["stderr"]), out
    return run


@pytest.fixture
def write_scene(tmp_path):
    def write(text: str, name: str = "scene.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path
    return write


def sphere_weight(scene_path: Path) -> float:
    import tomllib
    data = tomllib.loads(scene_path.read_text())
    g = math.hypot(*data["dem"].get("gravity", [0, 0, -9.81]))
    return sum(4 / 3 * math.pi * s["radius"] ** 3 * s["density"] for s in data["dem"]["spheres"]) * g
