"""The scripts in examples/ run as a user runs them (`python examples/X.py`), each on a small variant of its scene,
and their runs hold what they printed."""
import sys
import tomllib

import numpy as np
import pytest

import cosim
from conftest import CONFIGS, ROOT, run_cli

EXAMPLES = ROOT / "examples"
# the press reduced: the rock dropped from 0.1 mm, "at rest" below 1 cm/s, the plate started 0.2 mm above it,
# a 2 kN limit
SMALL_PRESS = ["dem.polyhedra.0.lowest_z=1e-4", "dem.stop.rest_speed=0.01", "dem.stop.min_time=0.005",
               "dem.walls.0.start_gap=2e-4", "dem.stop.force_limit=2000.0"]


def example(name, *args):
    return run_cli(sys.executable, str(EXAMPLES / name), *args, cwd=ROOT)


def sets(overrides):
    return [arg for s in overrides for arg in ("--set", s)]


def test_press_friction_sweep(tmp_path):
    proc = example("press_friction_sweep.py", "--angles", "0.3,0.6", "--out", str(tmp_path), *sets(SMALL_PRESS))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "press_friction.png").stat().st_size > 10_000
    centre = []
    for angle, line in zip(("0.3", "0.6"), proc.stdout.splitlines()):
        result = cosim.Result.open(tmp_path / f"angle_{angle}")
        scene = tomllib.loads((result.path / "scene.resolved.toml").read_text())
        assert scene["dem"]["contact"]["friction_angle"] == float(angle)
        assert result.summary["events"]["stop_reason"] == "force_limit"
        # the press wall where it stopped: above the plate's top face (z = 0), carrying the stop's force
        wall = result.walls()
        assert wall.points[0][2] > 0.0 and list(wall.point_data["normal"][0]) == [0.0, 0.0, -1.0]
        assert np.linalg.norm(wall.point_data["force"][0]) == pytest.approx(result.summary["events"]["wall_force"])
        probe = result.summary["fem"]["probes"]["centre_mid_depth"]["von_mises"]
        assert line.startswith(f"friction angle {angle} rad: centre_mid_depth {probe:.4g} Pa")
        centre.append(probe)
    # the rock's friction on the plate changes how the load spreads into it
    assert centre[0] > 0 and centre[1] > 0 and centre[0] != pytest.approx(centre[1], rel=1e-3)


def test_one_way_against_two_way_on_the_flexible_plate(tmp_path):
    proc = example("one_way_vs_two_way.py", "--out", str(tmp_path), "--set", "run.end_time=0.1")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "one_way_vs_two_way.png").stat().st_size > 10_000
    one, two = (cosim.Result.open(tmp_path / mode).history["facet_force_z"][-1]
                for mode in ("one-way", "two-way-implicit"))
    # the rigid plate of one-way overestimates the series-spring force by 1 + k_c c, about 3.2
    # (configs/flexible_plate.toml; test_flexible_plate checks the law itself)
    assert 2.8 < one / two < 3.6
    assert f"one-way / two-way: {one / two:.3g}" in proc.stdout


def test_read_back_and_render(tmp_path):
    pytest.importorskip("pyvista")
    out = tmp_path / "run"
    proc = run_cli("cosim", "run", str(CONFIGS / "flexible_plate.toml"), "--set", "run.end_time=0.02",
                   "--set", "output.every=1", "--out", str(out), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    picture = tmp_path / "first.png"
    proc = example("read_back_and_render.py", str(out), "--window", "0", "--field", "displacement",
                   "--picture", str(picture))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[1] == "output windows at t = 0.005, 0.01, 0.015, 0.02 s"
    body = cosim.Result.open(out).fe_body(0)
    assert f"von Mises up to {body.point_data['von_mises'].max():.4g} Pa" in proc.stdout
    assert lines[-1] == f"picture {picture}" and picture.stat().st_size > 10_000
