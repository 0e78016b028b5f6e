"""`fem-solver solve SCENE.toml --forces FORCES.csv`: one-way from a force file, run as a user runs it."""
import json

import meshio
import numpy as np

from conftest import CONFIGS, run_cli

SCENE = CONFIGS / "sphere_on_plate.toml"


def write_csv(path, rows, header="x,y,z,fx,fy,fz"):
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows) + "\n")
    return path


def test_solve_from_a_force_file_writes_vtu_and_summary(tmp_path):
    rng = np.random.default_rng(0)
    rows = np.column_stack([rng.uniform(0, 0.3, (25, 2)), np.zeros(25), rng.normal(size=(25, 2)),
                            -rng.uniform(1, 50, 25)])
    out = tmp_path / "out"
    proc = run_cli("fem-solver", "solve", str(SCENE), "--forces", str(write_csv(tmp_path / "f.csv", rows)),
                   "--out", str(out), "--set", "fem.probes=[{name='mid', point=[0.15, 0.15, -0.05]}]")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    fem, cpl = summary["fem"], summary["coupling"]
    for key in ("order", "nodes", "dofs", "E", "nu", "max_displacement", "max_von_mises", "reaction_total",
                "wall_time_s"):
        assert key in fem
    total = rows[:, 3:].sum(axis=0)
    assert np.allclose(cpl["force_total"], total, rtol=1e-12)
    assert np.linalg.norm(np.array(fem["reaction_total"]) + total) < 1e-9 * np.linalg.norm(total)
    assert cpl["force_conservation_error"] <= 1e-10 and cpl["moment_conservation_error"] <= 1e-10
    assert fem["probes"]["mid"]["inside"] and fem["probes"]["mid"]["von_mises"] > 0
    vtu = meshio.read(out / "fe_body.vtu")
    assert vtu.cells[0].type == "tetra10"
    for field in ("displacement", "von_mises", "applied_force", "fixed", "principal_stress"):
        assert field in vtu.point_data
    assert np.allclose(vtu.point_data["applied_force"].sum(axis=0), total, rtol=1e-12)


def test_footprint_columns_and_errors(tmp_path):
    rows = [[0.15, 0.15, 0.0, 0.0, 0.0, -100.0, 0.01]]
    out = tmp_path / "fp"
    ok = run_cli("fem-solver", "solve", str(SCENE), "--forces",
                 str(write_csv(tmp_path / "fp.csv", rows, "x,y,z,fx,fy,fz,radius")), "--out", str(out), "--quiet")
    assert ok.returncode == 0, ok.stderr
    assert json.loads((out / "summary.json").read_text())["coupling"]["mapping"] == "footprint"
    far = write_csv(tmp_path / "far.csv", [[0.1, 0.1, 0.0, 0, 0, -1], [0.1, 0.1, 0.02, 0, 0, -1]])
    bad = run_cli("fem-solver", "solve", str(SCENE), "--forces", str(far), "--out", str(tmp_path / "x"))
    err = bad.stderr.strip()
    assert bad.returncode != 0 and len(err.splitlines()) == 1 and "point 1" in err and "0.02 m" in err
    header = write_csv(tmp_path / "h.csv", [[0, 0, 0]], "x,y,z")
    bad = run_cli("fem-solver", "solve", str(SCENE), "--forces", str(header), "--out", str(tmp_path / "y"))
    assert bad.returncode != 0 and "missing fx,fy,fz" in bad.stderr


def test_one_way_run_with_the_footprint_mapping_carries_the_weight(tmp_path):
    from conftest import read_summary, sphere_weight
    out = tmp_path / "fp-run"
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--set", "coupling.mapping=footprint",
                   "--set", "fem.probes=[{name='under', point=[0.05, 0.05, -0.005]}]")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    weight = sphere_weight(SCENE)
    assert abs(summary["fem"]["reaction_total"][2] - weight) / weight < 0.005
    assert summary["coupling"]["force_conservation_error"] <= 1e-10
    assert summary["coupling"]["moment_conservation_error"] <= 1e-10
    assert summary["fem"]["probes"]["under"]["von_mises"] > 0
    bad = run_cli("cosim", "check", str(SCENE), "--set", "coupling.mapping=footprint",
                  "--set", "coupling.mode=two-way-explicit")
    assert bad.returncode != 0 and "'one-way' only" in bad.stderr
