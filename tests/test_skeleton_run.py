"""The walking skeleton end to end: `cosim run` with three real processes, as a user runs it (a solver killed in
the middle of a run: tests/test_faults.py)."""
import json

import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli, sphere_weight

SCENE = CONFIGS / "sphere_on_plate.toml"


@pytest.mark.parametrize("mode", ["one-way", "two-way-explicit"])
def test_spheres_come_to_rest_and_the_supports_carry_their_weight(tmp_path, mode):
    out = tmp_path / mode
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--set", f"coupling.mode={mode}")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    weight = sphere_weight(SCENE)
    reaction = np.array(summary["fem"]["reaction_total"])
    force = np.array(summary["coupling"]["force_total"])
    assert summary["mode"] == mode
    assert abs(reaction[2] - weight) / weight < 0.005
    assert np.linalg.norm(reaction[:2]) < 1e-6 * weight
    assert np.linalg.norm(reaction + force) < 1e-9 * weight
    assert summary["coupling"]["force_conservation_error"] <= 1e-10
    assert summary["coupling"]["moment_conservation_error"] <= 1e-10
    # the block's top: 10 x 10 squares, two 6-node faces each, the DEM's facets their 4 sub-triangles
    assert summary["dem"]["particles"] == 5 and summary["dem"]["facets"] == 10 * 10 * 2 * 4
    assert summary["fem"]["dofs"] == 3 * 21 * 21 * 5
    expected_exchanges = 1 if mode == "one-way" else summary["coupling"]["windows"]
    assert summary["coupling"]["exchanges"] == expected_exchanges
    for name in ("scene.resolved.toml", "manifest.json", "history.csv", "fe_body.pvd", "fe_body_0000.vtu"):
        assert (out / name).is_file(), name
    import meshio
    mesh = meshio.read(out / "fe_body_0000.vtu")
    assert mesh.cells[0].type == "tetra10"
    for field in ("displacement", "von_mises", "applied_force", "fixed"):
        assert field in mesh.point_data
    assert np.allclose(mesh.point_data["applied_force"].sum(axis=0), force, atol=1e-9 * weight)
    assert mesh.point_data["fixed"].sum() == 21 * 21
    assert np.all(np.isfinite(mesh.point_data["von_mises"])) and mesh.point_data["von_mises"].max() > 0


def test_resolved_scene_reproduces_the_run_settings(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--set", "run.end_time=0.01")
    assert proc.returncode == 0, proc.stderr
    import tomllib
    resolved = tomllib.loads((out / "scene.resolved.toml").read_text())
    assert resolved["run"]["end_time"] == 0.01
    assert resolved["dem"]["dt_safety"] == 0.2
    assert resolved["coupling"]["mode"] == "one-way"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["command"][:2] == ["cosim", "run"]
    assert set(manifest["processes"]) == {"dem", "fem"}


def test_existing_results_are_not_overwritten_silently(tmp_path):
    out = tmp_path / "run"
    args = ["cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--set", "run.end_time=0.004"]
    assert run_cli(*args).returncode == 0
    again = run_cli(*args)
    assert again.returncode != 0 and "--overwrite" in again.stderr
    assert run_cli(*args, "--overwrite").returncode == 0
