"""`cosim check`: validation with one-line errors naming the key, and the resolved pipeline."""
import pytest

from conftest import CONFIGS, read_summary, run_cli

BASE = (CONFIGS / "sphere_on_plate.toml").read_text()


def check(write_scene, text):
    proc = run_cli("cosim", "check", str(write_scene(text)))
    return proc.returncode, proc.stdout, proc.stderr.strip()


def test_valid_scene_prints_the_pipeline(write_scene):
    code, out, err = check(write_scene, BASE)
    assert code == 0, err
    assert "processes: dem-solver, fem-solver" in out
    assert "one-way" in out and "P2" in out


def test_scene_without_fe_body_starts_no_fem_process(write_scene):
    text = BASE.split("[fem]")[0] + "\n[[dem.walls]]\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n" \
        "\n[coupling]\nmode = 'one-way'\nwindow = 2e-3\n"
    code, out, err = check(write_scene, text)
    assert code == 0, err
    assert "processes: dem-solver\n" in out and "FEM process is not started" in out


@pytest.mark.parametrize("old, new, expected", [
    ("[fem.material]\n", "[fem.material]\nyoung = 1.0\n", "unknown key 'fem.material.young'"),
    ("E = 210.0e9", "E = -2e11", "fem.material.E must be > 0, got -2e+11"),
    ("nu = 0.3", "nu = 0.5", "fem.material.nu must be < 0.5, got 0.5"),
    ("stiffness = 1.0e5", "stiffness = 'stiff'", "dem.contact.stiffness must be a number, got 'stiff'"),
    ("order = 2", "order = 3", "fem.order must be one of 1, 2, got 3"),
    ("order = 2", "order = 2\nsolver = 'mumps'", "fem.solver must be one of 'auto', 'superlu'"),
    ("law = \"linear\"", "law = \"linaer\"", "dem.contact.law must be one of 'linear', 'hertz_mindlin'"),
    ("stiffness = 1.0e5", "stiffness = 1.0e5\nstifness = 2.0", "unknown key 'dem.contact.stifness' (did you mean"),
    ("mode = \"one-way\"", "mode = \"sideways\"", "coupling.mode must be one of"),
    ("divisions = [10, 10, 2]", "divisions = [10, 10]", "fem.mesh.divisions must have 3 entries, got 2"),
    ("end_time = 0.4 ", "end_time = 0.0 ", "run.end_time must be > 0, got 0"),
    ("[dem]\n", "[dem]\ndt = 1.0e-3\n", "dem.dt = 0.001 s is above the critical time step"),
    ("radius = 0.01\n", "radius = -0.01\n", "dem.spheres[0].radius must be > 0, got -0.01"),
])
def test_bad_values_give_one_line_errors_naming_the_key(write_scene, old, new, expected):
    assert old in BASE
    code, out, err = check(write_scene, BASE.replace(old, new, 1))
    assert code != 0
    assert expected in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_unstable_dt_is_allowed_when_asked(write_scene):
    code, out, err = check(write_scene, BASE.replace("[dem]\n", "[dem]\ndt = 1.0e-3\nallow_unstable_dt = true\n"))
    assert code == 0, err


def test_set_overrides_and_rejects_unknown_keys(write_scene):
    path = write_scene(BASE)
    ok = run_cli("cosim", "check", str(path), "--set", "coupling.mode=two-way-explicit")
    assert ok.returncode == 0 and "two-way-explicit" in ok.stdout
    bad = run_cli("cosim", "check", str(path), "--set", "coupling.mdoe=one-way")
    assert bad.returncode != 0 and "unknown key 'coupling.mdoe'" in bad.stderr


def test_missing_scene_file(tmp_path):
    proc = run_cli("cosim", "check", str(tmp_path / "nope.toml"))
    assert proc.returncode != 0 and "does not exist" in proc.stderr


def test_cosim_check_reports_the_critical_step_of_polyhedra_the_dem_solver_takes():
    """The facets no longer enter it (one contact per patch of joined facets), so the check knows it before the
    FE body is built."""
    from cosim.pipeline import check
    from cosim.scene import load_scene
    from dem_solver.laws import table
    from dem_solver.timestep import critical_dt
    scene = load_scene(str(CONFIGS / "press.toml"))
    line = next(line for line in check(scene).lines() if line.startswith("dem time step"))
    assert f"critical {critical_dt(scene.dem, table.build(scene.dem)):.4g} s" in line


def test_check_reports_the_steps_per_window_the_solver_runs(write_scene, tmp_path):
    """0.05 s at dt = 1e-3 s: the floating-point ratio is 50.00000000000001, and 50 steps are what both the
    check and the run take (they once rounded differently, 51 against 50)."""
    text = BASE.replace("[dem]\n", "[dem]\ndt = 1.0e-3\nallow_unstable_dt = true\n", 1)
    text = text.replace("end_time = ", "end_time = 0.05 #", 1)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("window")) \
        .replace("[coupling]\n", "[coupling]\nwindow = 0.05\n", 1)
    scene = write_scene(text)
    proc = run_cli("cosim", "check", str(scene))
    assert proc.returncode == 0, proc.stderr
    assert "50 steps per window" in proc.stdout
    out = tmp_path / "out"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert read_summary(out)["dem"]["steps"] == 50


@pytest.mark.parametrize("config", sorted(p.name for p in CONFIGS.glob("*.toml")))
def test_every_shipped_scene_passes_the_check(config):
    """`cosim check` (main() in this process, as the console script calls it) takes every scene we ship."""
    from contextlib import redirect_stdout
    from io import StringIO

    from cosim.cli import main
    printed = StringIO()
    with redirect_stdout(printed):
        assert main(["check", str(CONFIGS / config)]) == 0
    assert "processes: dem-solver" in printed.getvalue()
