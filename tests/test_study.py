"""`cosim study`: the product of the varied settings run as real `cosim run`s, errors against the finest."""
import csv

import pytest

from conftest import CONFIGS, run_cli
from cosim_common.scene import SceneError
from cosim.studies import Variant, evaluate, observed_orders, pareto, plan

SCENE = CONFIGS / "flexible_plate.toml"
SHORT = ["--set", "run.end_time=0.03"]


def read_rows(path):
    return list(csv.DictReader(open(path)))


def test_study_runs_the_product_and_compares_with_the_finest(tmp_path):
    out = tmp_path / "study"
    proc = run_cli("cosim", "study", str(SCENE), *SHORT, "--out", str(out),
                   "--vary", "coupling.window=1e-2,5e-3", "--vary", "coupling.convergence.tolerance=1e-3,1e-6")
    assert proc.returncode == 0, proc.stderr
    assert "2 x 2 = 4 variants" in proc.stderr
    assert "reference [window=5e-3, tolerance=1e-6]" in proc.stderr
    rows = read_rows(out / "study.csv")
    assert len(rows) == 4
    ref = [r for r in rows if r["reference"] == "1"]
    assert len(ref) == 1 and ref[0]["coupling.window"] == "5e-3" and ref[0]["coupling.convergence.tolerance"] == "1e-6"
    assert float(ref[0]["error"]) == 0.0
    for r in rows:
        errs = [float(r[k]) for k in ("err_support_reaction", "err_contact_force")]
        assert float(r["error"]) == pytest.approx(max(errs))
        # under the vertex mapping's point loads the largest displacement and stress are singular: shown, not used
        assert "err_max_displacement" not in r and "err_peak_displacement" not in r
        assert float(r["wall_time_s"]) > 0 and r["peak_von_mises"] and float(r["peak_displacement"]) > 0
        assert (out / r["variant"] / "summary.json").is_file()
        assert not list((out / r["variant"]).glob("*.png"))  # variants run with --no-plots
    coarse = [r for r in rows if r["coupling.window"] == "1e-2"]
    assert all(float(r["error"]) > 0 for r in coarse)
    assert ref[0]["pareto"] == "1"
    fastest = min(rows, key=lambda r: float(r["wall_time_s"]))
    assert fastest["pareto"] == "1"
    assert "mesh-dependent" in proc.stdout and "err_contact_force" in proc.stdout
    assert (out / "study.png").stat().st_size > 10_000


def test_parallel_study_says_its_timings_are_not_honest_and_runs_a_named_reference(tmp_path):
    out = tmp_path / "study"
    proc = run_cli("cosim", "study", str(SCENE), "--set", "run.end_time=0.02", "--out", str(out), "--quiet",
                   "--vary", "coupling.window=1e-2,5e-3", "--reference", "coupling.window=2.5e-3", "--jobs", "2")
    assert proc.returncode == 0, proc.stderr
    assert "not honest" in proc.stderr and "extra variant 'ref'" in proc.stderr
    rows = read_rows(out / "study.csv")
    assert [r["variant"] for r in rows] == ["v01", "v02", "ref"]
    assert [r["reference"] for r in rows] == ["0", "0", "1"]
    assert all(float(r["error"]) > 0 for r in rows[:2])


@pytest.mark.parametrize("vary, expected", [
    ("coupling.widow=1e-3,2e-3", "unknown key 'coupling.widow'"),
    ("coupling.window=5e-3,fast", "coupling.window must be a number, got 'fast'"),
    ("coupling.window", "must be KEY=V1,V2"),
    ("dem.dt=1e-3,4.5e-3", "dem.dt = 0.0045 s is above the critical time step"),
])
def test_bad_vary_is_a_one_line_error_before_anything_runs(tmp_path, vary, expected):
    out = tmp_path / "study"
    proc = run_cli("cosim", "study", str(SCENE), "--out", str(out), "--vary", vary)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert expected in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_reference_is_the_finest_setting_of_each_ordered_key():
    variants, ref, notes = plan(str(SCENE), [], {"fem.order": ["1", "2"], "coupling.window": ["5e-3", "2.5e-3"],
                                                 "coupling.accelerator.type": ["aitken", "iqn-ils"]}, {})
    assert len(variants) == 8
    assert ref.settings == {"fem.order": "2", "coupling.window": "2.5e-3", "coupling.accelerator.type": "aitken"}
    assert any("no finer direction" in n for n in notes)
    _, ref, _ = plan(str(SCENE), [], {"fem.order": ["1", "2"]}, {"fem.order": "1"})
    assert ref.settings == {"fem.order": "1"} and ref.name == "v01"
    with pytest.raises(SceneError, match="fem.order must be one of"):
        plan(str(SCENE), [], {"fem.order": ["1", "3"]}, {})


def test_pareto_front_keeps_only_variants_nothing_beats_in_both_time_and_error():
    def v(name, t, e):
        out = Variant(name, {})
        out.summary, out.errors = {"wall_time_s": t}, {"error": e}
        return out
    front = pareto([v("a", 1.0, 0.1), v("b", 2.0, 0.2), v("c", 3.0, 0.01), v("d", 3.0, 0.05), v("ref", 5.0, 0.0)])
    assert front == {"a", "c", "ref"}


def test_observed_order_of_a_refinement_sequence():
    """Quantities converging as h^2 and h^1 with h = 2^-refine: orders 2 and 1; one moving by rounding only is
    unchanged; the point-load peak is no quantity of the error and has no order."""
    def v(refine, young):
        h = 2.0 ** -refine
        out = Variant(f"v{refine}", {"fem.refine": str(refine), "fem.E": young})
        out.summary = {"wall_time_s": 1.0, "coupling": {"force_total": [0.0, 0.0, -1.0 + 1e-12 * refine]},
                       "fem": {"reaction_total": [0.0, 0.0, 1.0 + 0.3 * h * h],
                                                   "probes": {"centre": {"inside": True, "von_mises": 5.0 - h}},
                                                   "max_displacement": 1.0 / h}}
        return out
    variants = [v(r, "1e9") for r in (0, 1, 2, 3)] + [v(0, "2e9"), v(1, "2e9")]
    converging = evaluate(variants, variants[3], footprint=False)
    assert converging == ["support_reaction", "contact_force", "probe_centre_von_mises"]
    orders = {o["quantity"]: o for o in observed_orders(variants, ["fem.refine", "fem.E"], converging)}
    assert orders["support_reaction"]["observed_order"] == pytest.approx(2.0, rel=1e-9)
    assert orders["probe_centre_von_mises"]["observed_order"] == pytest.approx(1.0, rel=1e-9)
    assert orders["support_reaction"]["halving"] and orders["probe_centre_von_mises"]["halving"]
    assert orders["support_reaction"]["values"] == ["0", "1", "2", "3"]
    assert orders["support_reaction"]["fixed"] == {"fem.E": "1e9"}   # E = 2e9 has two levels only: no order
    # the load of a fixed DEM: the same up to rounding at every level, no order
    assert orders["contact_force"]["settled"] and orders["contact_force"]["observed_order"] is None
    assert len(orders) == 3


def test_variants_go_to_the_workers_resolved_on_the_master(tmp_path, monkeypatch):
    """A worker that starts elsewhere reads neither the scene file nor a relative path: the scene's own and a
    --set value's are made absolute from the scene's folder before a variant leaves."""
    import tomllib
    from pathlib import Path

    from cosim.studies import tasks
    monkeypatch.chdir(tmp_path)   # where no path of the scene resolves
    variants = [Variant("v01", {"run.seed": "2"})]
    (task,) = tasks(str(CONFIGS / "chute.toml"), ["dem.meshes.0.file=meshes/roller.stl"], variants, Path("out"),
                    None, [])
    scene = tomllib.loads(task.scene)
    assert scene["dem"]["facet_mesh"]["file"] == str(CONFIGS / "meshes" / "plate_facets.stl")
    assert scene["dem"]["meshes"][0]["file"] == str(CONFIGS / "meshes" / "roller.stl")
    assert scene["run"]["seed"] == 2 and scene["name"] == "chute"
    assert task.out == str(tmp_path / "out" / "v01") and task.argv[:2] == ["--out", task.out]
