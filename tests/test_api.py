"""The Python API (issue 40): the CLI's keys, errors and check as Python values, a run in-process that returns
what its files hold, and the 3D pictures (snapshot.png, --movie) with and without the extra `render`."""
import csv
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import cosim
from conftest import CONFIGS, ROOT, run_cli

PLATE = CONFIGS / "flexible_plate.toml"
SHORT = ["run.end_time=0.02"]


def test_set_takes_the_cli_keys_and_fails_with_its_message():
    scene = cosim.Scene.load(PLATE)
    for key, value, typed in (("coupling.window", -1.0, "-1.0"), ("coupling.mod", "one-way", "one-way")):
        with pytest.raises(cosim.SceneError) as raised:
            scene.set(key, value)
        proc = run_cli("cosim", "check", str(PLATE), "--set", f"{key}={typed}")
        assert proc.returncode == 2
        assert proc.stderr.strip() == f"error: {raised.value}"
    assert scene.overrides == []   # left as it was
    scene.set("coupling.mode", "one-way").set("dem.spheres.0.radius", 0.012)
    assert scene.spec.coupling.mode == "one-way" and scene.spec.dem.spheres[0].radius == 0.012


def test_check_is_what_cosim_check_prints():
    scene = cosim.Scene.load(PLATE).set("coupling.mode", "two-way-explicit")
    proc = run_cli("cosim", "check", str(PLATE), "--set", "coupling.mode=two-way-explicit")
    assert proc.returncode == 0, proc.stderr
    check = scene.check()
    assert str(check) == proc.stdout.strip()
    assert check.effects["two_way_feedback"] and check.processes == ["dem-solver", "fem-solver"]
    assert check.coupling["mode"] == "two-way-explicit"


def test_a_run_in_a_thread_returns_what_its_files_hold(tmp_path):
    """Not the main thread (a notebook's worker, a GUI's): nothing of the run needs signals or __main__."""
    scene = cosim.Scene.load(PLATE, SHORT + ["output.every=1"])
    out = tmp_path / "run"
    with ThreadPoolExecutor(1) as pool:
        result = pool.submit(cosim.run, scene, out, None, False, plots=False).result()
    assert threading.current_thread() is threading.main_thread()
    assert result.path == out and result.summary["scene"] == "flexible_plate"
    rows = list(csv.DictReader(open(out / "history.csv")))
    assert len(result.history) == len(rows) == 4
    np.testing.assert_array_equal(result.history["facet_force_z"], [float(r["facet_force_z"]) for r in rows])
    assert len(result.convergence) > 0 and "residual_norm" in result.convergence.dtype.names
    np.testing.assert_allclose(result.windows, [0.005, 0.01, 0.015, 0.02])
    body = result.fe_body()
    assert body.point_data["von_mises"].max() == pytest.approx(result.summary["fem"]["max_von_mises"])
    assert len(result.particles(0).points) == 1 and len(result.facets(-1).cells_dict["triangle"]) > 0
    again = cosim.Result.open(out)
    assert again.summary == result.summary
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(cosim.MissingExtra, match=r"pip install 'dem-fem-cosim\[pandas\]'"):
            result.history_frame()
    else:
        assert list(result.history_frame()["facet_force_z"]) == list(result.history["facet_force_z"])
    with pytest.raises(cosim.SceneError, match="exists and is not empty"):
        cosim.run(scene, out, progress=False)
    with pytest.raises(cosim.SceneError, match="output windows"):
        result.fe_body(5)


def test_a_run_without_out_goes_to_a_directory_of_its_own():
    import shutil
    result = cosim.run(cosim.Scene.load(PLATE, SHORT), progress=False, plots=False)
    try:
        assert result.path.is_dir() and result.path.name.startswith("cosim-flexible_plate-")
        assert (result.path / "summary.json").is_file()
    finally:
        shutil.rmtree(result.path)


def without_pyvista(*args):
    code = ("import sys; sys.modules['pyvista'] = None; from cosim.cli import main; "
            f"sys.exit(main({list(args)!r}))")
    return run_cli(sys.executable, "-c", code, cwd=ROOT)


def test_without_the_extra_render_a_run_notes_it_and_a_movie_is_an_error(tmp_path):
    proc = without_pyvista("run", str(PLATE), "--set", SHORT[0], "--out", str(tmp_path / "a"))
    assert proc.returncode == 0, proc.stderr
    note = ("note: no snapshot.png: 3D pictures (snapshot.png, movie, Result.render) needs pyvista, which is not "
            "installed: pip install 'dem-fem-cosim[render]'")
    assert note in proc.stderr.splitlines()
    assert (tmp_path / "a" / "contact_force.png").is_file() and not (tmp_path / "a" / "snapshot.png").exists()
    proc = without_pyvista("run", str(PLATE), "--set", SHORT[0], "--out", str(tmp_path / "b"), "--movie")
    assert proc.returncode == 2
    assert proc.stderr.strip() == note.replace("note: no snapshot.png:", "error:")
    assert not (tmp_path / "b").exists()


def test_a_run_draws_its_snapshot_and_its_movie(tmp_path, monkeypatch):
    pytest.importorskip("pyvista")
    from PIL import Image
    out = tmp_path / "run"
    proc = run_cli("cosim", "run", str(PLATE), "--set", SHORT[0], "--set", "output.every=1", "--out", str(out),
                   "--movie")
    assert proc.returncode == 0, proc.stderr
    picture = np.asarray(Image.open(out / "snapshot.png").convert("RGB"))
    assert picture.shape == (720, 1280, 3)
    drawn = (picture < 250).any(axis=2)
    # the plate, the sphere and the colour bars: not an empty frame, and in colour
    assert drawn.mean() > 0.05 and len(np.unique(picture[drawn].reshape(-1, 3), axis=0)) > 100
    movie = next(p for p in (out / "movie.mp4", out / "movie.gif") if p.exists())
    if movie.suffix == ".mp4":
        import imageio_ffmpeg
        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(movie))
    else:
        frames = Image.open(movie).n_frames
    assert frames == len(cosim.Result.open(out).windows) == 4
    result = cosim.Result.open(out)
    other = result.render(window=0, field="displacement", path=tmp_path / "first.png")
    assert other.is_file() and other.stat().st_size > 10_000
    with pytest.raises(cosim.SceneError, match="output.render_field"):
        cosim.Scene.load(PLATE).set("output.render_field", "temperature")
    # without an MP4 encoder: an animated GIF (the drawing process's own code, here in this one)
    from cosim import render
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    assert render.main(["movie", str(out), "--field", "von_mises", "--size", "320x180"]) == 0
    assert Image.open(out / "movie.gif").n_frames == 4


def test_compare_and_study_return_their_tables(tmp_path):
    scene = cosim.Scene.load(PLATE, SHORT)
    table = cosim.compare(scene, modes=["one-way", "two-way-implicit"], out=tmp_path / "cmp", progress=False)
    assert [r["mode"] for r in table.rows] == ["one-way", "two-way-implicit"] and not table.failures
    with open(tmp_path / "cmp" / "compare.csv") as f:
        assert [float(r["contact_force"]) for r in csv.DictReader(f)] == [r["contact_force"] for r in table.rows]
    table = cosim.study(scene, vary={"coupling.window": [1e-2, 5e-3]}, out=tmp_path / "study", progress=False)
    assert [r["variant"] for r in table.rows] == ["v01", "v02"] and [r["reference"] for r in table.rows] == [0, 1]
    assert table.rows[1]["error"] == 0.0 and table.rows[0]["error"] > 0.0
    assert str(table).split()[:2] == ["variant", "coupling.window"] and table.path == tmp_path / "study"


def test_a_vtk_that_cannot_draw_does_not_take_the_run_with_it(tmp_path):
    """VTK told to draw through OSMesa: where libOSMesa is missing (as here) its drawing process dies of a
    segmentation fault; the run ends well all the same and says why there is no snapshot."""
    pytest.importorskip("pyvista")
    import os
    out = tmp_path / "run"
    proc = subprocess.run(["cosim", "run", str(PLATE), "--set", SHORT[0], "--out", str(out)], capture_output=True,
                          text=True, stdin=subprocess.DEVNULL,
                          env={**os.environ, "VTK_DEFAULT_OPENGL_WINDOW": "vtkOSOpenGLRenderWindow"})
    assert proc.returncode == 0, proc.stderr
    assert (out / "summary.json").is_file() and (out / "contact_force.png").is_file()
    note = [line for line in proc.stderr.splitlines() if line.startswith("note: no snapshot.png: ")]
    if (out / "snapshot.png").exists():   # a machine with OSMesa draws through it
        assert not note
    else:
        assert note == ["note: no snapshot.png: VTK could not draw off-screen here (its process died of SIGSEGV): "
                        "without a display it needs EGL (Debian's libegl1 and libegl-mesa0) or OSMesa (libosmesa6)"]
