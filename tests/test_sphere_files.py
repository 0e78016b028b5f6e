"""Spheres read from files (`[[dem.sphere_files]]`): the three formats give the table that was written, a bad
file is a one-line error naming its key, and a run whose spheres come from a file is the run whose spheres
are listed in the scene, number for number."""
import re

import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli
from cosim_common import spherefiles
from cosim_common.spherefiles import SphereFileError

BASE = (CONFIGS / "sphere_on_plate.toml").read_text()
SPHERES = re.findall(r"\[\[dem\.spheres\]\]\nradius = (\S+)\ndensity = 2600\.0\nposition = \[(.*?)\]", BASE)


def table(n=7, seed=3):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1.0, 1.0, (n, 3)), rng.uniform(0.001, 0.01, n), rng.normal(size=(n, 3)),
            rng.normal(size=(n, 3)))


def write_csv(path, pos, radius, vel=None, omega=None, header=None):
    columns = [pos, radius[:, None]] + ([vel] if vel is not None else []) + ([omega] if omega is not None else [])
    names = header or ("x,y,z,radius" + (",vx,vy,vz" if vel is not None else "")
                       + (",wx,wy,wz" if omega is not None else ""))
    np.savetxt(path, np.hstack(columns), delimiter=",", header=names, comments="", fmt="%.17g")


def test_npz_csv_and_vtu_give_the_table_written(tmp_path):
    from dem_solver.output import write_particles
    pos, radius, vel, omega = table()
    np.savez(tmp_path / "bed.npz", position=pos, radius=radius, velocity=vel, angular_velocity=omega)
    np.savez(tmp_path / "checkpoint.npz", pos=pos, radius=radius, vel=vel, omega=omega, counters=np.zeros(4))
    write_csv(tmp_path / "bed.csv", pos, radius, vel, omega)
    write_particles(tmp_path / "bed.vtu", {"pos": pos, "radius": radius, "vel": vel, "omega": omega,
                                           "mass": np.ones_like(radius), "sphere_force_last": np.zeros_like(pos)})
    for name in ("bed.npz", "checkpoint.npz", "bed.csv", "bed.vtu"):
        got = spherefiles.read(str(tmp_path / name), offset=(1.0, 0.0, -2.0))
        np.testing.assert_array_equal(got.position, pos + [1.0, 0.0, -2.0], err_msg=name)
        np.testing.assert_array_equal(got.radius, radius, err_msg=name)
        np.testing.assert_array_equal(got.velocity, vel, err_msg=name)
        np.testing.assert_array_equal(got.angular_velocity, omega, err_msg=name)


def test_columns_in_any_order_and_velocities_left_out(tmp_path):
    pos, radius, _, _ = table()
    np.savetxt(tmp_path / "bed.csv", np.column_stack([radius, pos[:, 2], np.arange(7), pos[:, 0], pos[:, 1]]),
               delimiter=",", header="Radius, z, id, x, y", comments="", fmt="%.17g")
    got = spherefiles.read(str(tmp_path / "bed.csv"))
    np.testing.assert_array_equal(got.position, pos)
    np.testing.assert_array_equal(got.radius, radius)
    assert not got.velocity.any() and not got.angular_velocity.any()


@pytest.mark.parametrize("case, expected", [
    ("no-radius-column", "no column radius"),
    ("half-a-velocity", "has vx, vy but not vz"),
    ("text-in-rows", "not a table of numbers"),
    ("short-row", "the header names 4 columns, the rows have 3"),
    ("zero-radius", "sphere 2: radius must be > 0, got 0"),
    ("nan-position", "sphere 1: position is not a finite number"),
    ("npz-without-position", "no array 'position' (it has: radius)"),
    ("npz-wrong-shape", "position has shape (7, 2), expected (7, 3)"),
    ("npz-not-an-archive", "not an .npz archive"),
    ("vtu-without-radius", "no point data 'radius'"),
    ("empty", "holds no sphere"),
    ("unknown-suffix", "unknown format '.txt'"),
])
def test_bad_files_are_one_line_errors(tmp_path, case, expected):
    pos, radius, vel, _ = table()
    path = tmp_path / ("bed.npz" if case.startswith("npz") else "bed.vtu" if case.startswith("vtu")
                       else "bed.txt" if case == "unknown-suffix" else "bed.csv")
    if case == "no-radius-column":
        write_csv(path, pos, radius, header="x,y,z,r")
    elif case == "half-a-velocity":
        write_csv(path, pos, radius, vel, header="x,y,z,radius,vx,vy,speed")
    elif case == "text-in-rows":
        path.write_text("x,y,z,radius\n0,0,0,a\n")
    elif case == "short-row":
        path.write_text("x,y,z,radius\n0,0,0\n")
    elif case == "zero-radius":
        radius[2] = 0.0
        write_csv(path, pos, radius)
    elif case == "nan-position":
        pos[1, 0] = np.nan
        write_csv(path, pos, radius)
    elif case == "npz-without-position":
        np.savez(path, radius=radius)
    elif case == "npz-wrong-shape":
        np.savez(path, position=pos[:, :2], radius=radius)
    elif case == "npz-not-an-archive":
        path.write_bytes(b"not a zip")
    elif case == "vtu-without-radius":
        import meshio
        meshio.write(path, meshio.Mesh(pos, [("vertex", np.arange(7).reshape(-1, 1))]))
    elif case == "empty":
        path.write_text("x,y,z,radius\n")
    else:
        path.write_text("")
    with pytest.raises(SphereFileError) as info:
        spherefiles.read(str(path))
    message = str(info.value)
    assert expected in message and "\n" not in message and str(path) not in message, message


def scene_with_files(text, tmp_path, kept=2):
    """The quick start's scene with its first `kept` spheres listed and the rest read from a CSV file."""
    listed = re.findall(r"\[\[dem\.spheres\]\]\n.*?\n\n", text, flags=re.S)
    rest = SPHERES[kept:]
    pos = np.array([[float(v) for v in p.split(",")] for _, p in rest])
    write_csv(tmp_path / "bed.csv", pos, np.array([float(r) for r, _ in rest]))
    for block in listed[kept:]:
        text = text.replace(block, "", 1)
    return text.replace("[fem]", "[[dem.sphere_files]]\nfile = 'bed.csv'\ndensity = 2600.0\n\n[fem]", 1)


def physics(summary):
    """summary.json without the figures of time and memory."""
    if isinstance(summary, dict):
        return {k: physics(v) for k, v in summary.items()
                if not (k.endswith("_s") or k.startswith("memory") or k == "threading")}
    return summary


def test_a_run_from_a_file_is_the_run_from_the_scene(tmp_path):
    listed, read = tmp_path / "listed", tmp_path / "read"
    listed.mkdir()
    read.mkdir()
    (listed / "scene.toml").write_text(BASE)
    (read / "scene.toml").write_text(scene_with_files(BASE, read))
    check = run_cli("cosim", "check", "scene.toml", cwd=read)
    assert check.returncode == 0, check.stderr
    assert "dem: 2 spheres + 3 from files" in check.stdout, check.stdout
    for folder in (listed, read):
        proc = run_cli("cosim", "run", "scene.toml", "--out", "out", "--no-plots", "--quiet", cwd=folder)
        assert proc.returncode == 0, proc.stderr
    assert len(SPHERES) == 5
    assert read_summary(read / "out")["dem"]["particles"] == 5
    assert physics(read_summary(read / "out")) == physics(read_summary(listed / "out"))
    assert (read / "out" / "history.csv").read_bytes() == (listed / "out" / "history.csv").read_bytes()
