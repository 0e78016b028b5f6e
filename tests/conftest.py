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
