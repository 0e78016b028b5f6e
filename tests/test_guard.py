"""The stability guard (dem_solver/guard.py) through the real CLI: a sphere pinched between two walls at a step
that is stable for one contact and not for two (leapfrog's limit 2/omega with omega^2 = 2k/m against the scene's
k/m) blows up with the guard off, and with it on stops with rc 6, one line naming the check, the sphere and the
remedy, the last good window written with a checkpoint; resumed at a smaller step it goes on and stays stable."""
import json
import types

import numpy as np
import pytest

from conftest import read_summary, run_cli
from dem_solver.guard import _pair_depth

K, MASS, RADIUS = 1.0e6, 0.01, 0.01
DT_SAFETY = 0.9   # of 2 sqrt(m/k): above 1/sqrt(2) of it, unstable between two walls

PINCH = f"""
[run]
end_time = 0.04

[dem]
gravity = [0.0, 0.0, 0.0]
dt_safety = {DT_SAFETY}

[[dem.materials]]
name = "steel"
density = {MASS / (4.0 / 3.0 * 3.141592653589793 * RADIUS ** 3)!r}

[dem.contact]
law = "linear"
stiffness = {K}
restitution = 0.95

[[dem.spheres]]
position = [0.0, 0.0, {RADIUS}]
radius = {RADIUS}
material = "steel"

[[dem.walls]]               # the floor, the sphere resting on it
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "steel"

[[dem.walls]]               # the lid, closing on it: touches at t = 0.01 s, 1.5 mm into it at the end
point = [0.0, 0.0, {2.0 * RADIUS + 0.0005}]
normal = [0.0, 0.0, -1.0]
material = "steel"
motion = {{ velocity = [0.0, 0.0, -0.05] }}

[dem.guard]
enabled = true

[coupling]
window = 2.0e-3

[output]
every = 0
checkpoint_every = 5
"""


def test_a_pinched_sphere_blows_up_without_the_guard(tmp_path, write_scene):
    scene = write_scene(PINCH)
    out = tmp_path / "off"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", "--no-plots",
                   "--set", "dem.guard.enabled=false")
    assert proc.returncode == 0, proc.stderr
    energy = read_summary(out)["energy"]
    # the contacts made energy: the sphere got more from the integrator than the lid put in
    assert energy["dissipated_in_contacts"] < -abs(energy["work_of_walls_and_facets"])
    assert energy["largest_kinetic"] > abs(energy["work_of_walls_and_facets"])
    assert "guard" not in read_summary(out)


def test_the_guard_stops_it_with_one_line_and_the_last_good_window_to_resume_from(tmp_path, write_scene):
    scene = write_scene(PINCH)
    out = tmp_path / "on"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", "--no-plots")
    assert proc.returncode == 6, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, proc.stderr
    line = errors[0]
    assert "stability guard" in line and "sphere 0 (steel)" in line and "dem.dt_safety" in line, line
    summary = read_summary(out)
    assert summary["error"] == line.removeprefix("error: ")
    # the step against the contacts at a window's end: the scene's one-contact limit 2 sqrt(m/k) (the sphere on
    # one wall), or sqrt(2) less with both (the bounces of the blow-up leave it on one or on both)
    dem = summary["dem"]
    one = dem["dt"] / dem["critical_dt"]
    assert 2 ** 0.5 * one > 1.0
    assert min(abs(summary["guard"]["step"] - one), abs(summary["guard"]["step"] - 2 ** 0.5 * one)) < 1e-6, \
        summary["guard"]
    # the contacts made energy in the window it stopped; that window is not in the results, the last good
    # one is: the lid touches at t = 0.01 s, the end of window 5
    assert summary["guard"]["dissipation"] > 1.0
    stopped_at = summary["coupling"]["windows"]
    assert stopped_at == 5
    assert summary["energy"]["largest_kinetic"] == 0.0
    latest = (out / "checkpoints" / "LATEST").read_text().strip()
    assert int(latest.split("_")[1]) == stopped_at

    resumed = run_cli("cosim", "run", str(scene), "--resume", str(out), "--quiet", "--no-plots",
                      "--set", "dem.dt_safety=0.5")
    assert resumed.returncode == 0, resumed.stderr
    after = read_summary(out)
    assert after["coupling"]["windows"] == 20
    # stable at the smaller step: what the sphere holds and how it moves came from the lid's work
    energy = after["energy"]
    assert energy["largest_kinetic"] < abs(energy["work_of_walls_and_facets"]) + 1e-9
    assert abs(energy["relative_error"]) < 1e-2, json.dumps(energy)


def test_the_rescue_halves_the_step_and_the_run_goes_on_stable(tmp_path, write_scene):
    scene = write_scene(PINCH)
    out = tmp_path / "rescued"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", "--no-plots",
                   "--set", "dem.guard.on_trip=halve_step", "--set", "dem.guard.grow_after=4")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    guard, dem = summary["guard"], summary["dem"]
    assert summary["coupling"]["windows"] == 20
    # the pinch trips at the planned step each time the step has grown back to it (every grow_after windows
    # from the first pinch on); at half of it both contacts allow it (sqrt(2)/2 of the one-contact limit)
    assert guard["step_halvings"] >= 2
    assert guard["dt_now"] == dem["dt"] / 2.0 and guard["dt_planned"] == dem["dt"]
    rows = (out / "history.csv").read_text().splitlines()
    column = rows[0].split(",").index("dem_dt")
    steps = {float(row.split(",")[column]) for row in rows[1:]}
    assert steps == {dem["dt"], dem["dt"] / 2.0}
    # the windows it undid left nothing behind: the lid's work went into the springs, none came from nowhere
    energy = summary["energy"]
    assert energy["dissipated_in_contacts"] > -0.01 * energy["work_of_walls_and_facets"]
    assert energy["largest_kinetic"] < energy["work_of_walls_and_facets"]


def _cubes(offset, half=0.5):
    """Two axis-aligned cubes of half-size `half`, the second moved by `offset`, as a PolyhedronSet lays them out."""
    corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    normals = np.vstack([np.eye(3), -np.eye(3)])
    return types.SimpleNamespace(world_vertices=np.vstack([corners, corners + offset]),
                                 world_normals=np.vstack([normals, normals]), vbeg=np.array([0, 8, 16]),
                                 fbeg=np.array([0, 6, 12]))


def test_a_pair_s_depth_is_the_least_overlap_along_their_faces_normals():
    assert _pair_depth(_cubes([0.9, 0.2, 0.1]), 0, 1) == pytest.approx(0.1, abs=1e-12)
    assert _pair_depth(_cubes([0.3, 0.0, 0.95]), 0, 1) == pytest.approx(0.05, abs=1e-12)
    assert _pair_depth(_cubes([1.2, 0.0, 0.0]), 0, 1) == 0.0
