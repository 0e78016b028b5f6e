"""Restart: a run interrupted at a random window and resumed gives the uninterrupted run's results."""
import random
import signal
import subprocess
import time

import meshio
import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli

SCENE = CONFIGS / "sphere_on_plate.toml"
SETTINGS = ["--set", "run.end_time=0.2", "--set", "output.checkpoint_every=7"]


def _latest_window(out):
    pointer = out / "checkpoints" / "LATEST"
    return int(pointer.read_text().split("_")[1]) if pointer.exists() else 0


@pytest.mark.parametrize("mode", ["two-way-explicit", "two-way-implicit"])
def test_interrupted_and_resumed_run_is_bit_identical(tmp_path, mode):
    args = SETTINGS + ["--set", f"coupling.mode={mode}", "--quiet"]
    reference = tmp_path / "reference"
    assert run_cli("cosim", "run", str(SCENE), "--out", str(reference), *args).returncode == 0

    out = tmp_path / "interrupted"
    # a different window for each mode, the same every run: a failure can be repeated
    stop_after = random.Random(f"resume {mode}").randint(15, 80)
    master = subprocess.Popen(["cosim", "run", str(SCENE), "--out", str(out), *args],
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while _latest_window(out) < stop_after and master.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    master.send_signal(signal.SIGKILL)
    master.wait()
    assert not (out / "summary.json").exists(), "the run finished before it could be interrupted"
    # A kill in the middle of writing leaves a half-written checkpoint and pointer behind: lay a newer one down
    # (a truncated state file, the pointer's temporary aimed at it); the resumed run must not use it.
    newer = f"window_{_latest_window(out) + 1:07d}"
    half = out / "checkpoints" / f"{newer}.partial"
    half.mkdir(exist_ok=True)
    (half / "dem.npz").write_bytes(b"PK\x03\x04 half-written")
    (out / "checkpoints" / "LATEST.tmp").write_text(newer + ".partial")

    resumed = run_cli("cosim", "run", str(SCENE), "--resume", str(out), *args)
    assert resumed.returncode == 0, resumed.stderr
    a, b = read_summary(reference), read_summary(out)
    for part, key in (("fem", "reaction_total"), ("fem", "max_von_mises"), ("fem", "max_displacement"),
                      ("coupling", "force_total"), ("coupling", "iterations_total"), ("coupling", "windows"),
                      ("dem", "steps")):
        assert a[part][key] == b[part][key], (part, key)
    ref_fe = meshio.read(reference / "fe_body_0000.vtu")
    res_fe = meshio.read(out / "fe_body_0000.vtu")
    assert np.array_equal(ref_fe.point_data["displacement"], res_fe.point_data["displacement"])
    ref_p = meshio.read(reference / "dem_0000_particles.vtu")
    res_p = meshio.read(out / "dem_0000_particles.vtu")
    assert np.array_equal(ref_p.points, res_p.points)
    ref_hist = (reference / "history.csv").read_text()
    assert (out / "history.csv").read_text() == ref_hist


def test_resume_refuses_a_changed_scene(tmp_path):
    out = tmp_path / "run"
    assert run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet", *SETTINGS).returncode == 0
    proc = run_cli("cosim", "run", str(SCENE), "--resume", str(out), *SETTINGS, "--set", "run.end_time=0.3")
    assert proc.returncode != 0 and "differs from the interrupted run's at 'run.end_time'" in proc.stderr


def test_resume_without_a_checkpoint_is_an_error(tmp_path):
    out = tmp_path / "run"
    args = ["--set", "run.end_time=0.01", "--set", "output.checkpoint_every=0", "--quiet"]
    assert run_cli("cosim", "run", str(SCENE), "--out", str(out), *args).returncode == 0
    proc = run_cli("cosim", "run", str(SCENE), "--resume", str(out), *args)
    assert proc.returncode != 0 and "no checkpoint" in proc.stderr
