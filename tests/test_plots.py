"""The PNG plots `cosim run` leaves in the results directory, each only when there is something to plot."""
import csv

from conftest import CONFIGS, run_cli
from cosim import plots

PNG = b"\x89PNG\r\n\x1a\n"


def is_png(path):
    return path.is_file() and path.read_bytes()[:8] == PNG and path.stat().st_size > 5_000


def test_implicit_run_plots_force_history_convergence_and_the_loaded_surface(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("cosim", "run", str(CONFIGS / "flexible_plate.toml"), "--out", str(out), "--quiet",
                   "--set", "run.end_time=0.03")
    assert proc.returncode == 0, proc.stderr
    for name in ("contact_force.png", "convergence.png", "surface_von_mises.png"):
        assert is_png(out / name), name


def test_rigid_run_without_fe_body_plots_only_the_force_history(tmp_path, write_scene):
    text = (CONFIGS / "sphere_on_plate.toml").read_text().split("[fem]")[0]
    scene = write_scene(text + "\n[[dem.walls]]\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n"
                        "\n[coupling]\nmode = 'one-way'\nwindow = 2e-3\n", "rigid.toml")
    out = tmp_path / "run"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", "--set", "run.end_time=0.1")
    assert proc.returncode == 0, proc.stderr
    assert is_png(out / "contact_force.png")
    assert not (out / "convergence.png").exists() and not (out / "surface_von_mises.png").exists()
    quiet = tmp_path / "no-plots"
    proc = run_cli("cosim", "run", str(scene), "--out", str(quiet), "--quiet", "--no-plots",
                   "--set", "run.end_time=0.1")
    assert proc.returncode == 0, proc.stderr
    assert not list(quiet.glob("*.png"))


def test_no_force_history_plot_when_nothing_touched_anything(tmp_path):
    fields = ["time", "window", "kinetic_energy"] + [f"{w}_force_{c}" for w in ("facet", "wall") for c in "xyz"]
    with open(tmp_path / "history.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for k in range(3):
            writer.writerow({**{name: 0.0 for name in fields}, "time": 0.1 * k, "window": k + 1})
    assert plots.force_history(tmp_path, "empty") is None
    assert plots.convergence(tmp_path, "empty", 1e-4) is None  # no convergence.csv
    assert not list(tmp_path.glob("*.png"))
