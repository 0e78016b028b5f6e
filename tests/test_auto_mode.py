"""`coupling.mode = "auto"`: one-way while the tool's deformation does not matter, two-way once it does."""
import numpy as np

from conftest import CONFIGS, read_summary, run_cli


def test_auto_switches_on_the_flexible_plate_and_matches_implicit(tmp_path, shared_run):
    scene = CONFIGS / "flexible_plate.toml"
    auto = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "auto"), "--set", "coupling.mode=auto")
    assert auto.returncode == 0, auto.stderr
    assert "auto: switching to two-way-implicit" in auto.stderr
    implicit, implicit_out = shared_run(scene)          # the scene as it is: two-way implicit
    assert implicit.returncode == 0, implicit.stderr
    a, b = read_summary(tmp_path / "auto"), read_summary(implicit_out)
    switch = a["events"]["auto_switch"]
    assert switch["feedback"] > switch["threshold"] and switch["to"] == "two-way-implicit"
    assert "changes the facet forces" in switch["reason"]
    fa, fb = np.linalg.norm(a["coupling"]["force_total"]), np.linalg.norm(b["coupling"]["force_total"])
    assert abs(fa - fb) / fb < 0.005


def test_auto_stays_one_way_on_a_stiff_tool(tmp_path):
    scene = CONFIGS / "sphere_on_plate.toml"
    proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "run"), "--quiet",
                   "--set", "coupling.mode=auto", "--set", "coupling.auto.check_every=20")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(tmp_path / "run")
    assert "auto_switch" not in summary["events"]
    assert 0 < summary["events"]["auto_feedback_max"] < 0.01
    assert summary["coupling"]["iterations_total"] == 0
