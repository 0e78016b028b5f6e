"""`cosim compare`: one scene under each coupling mode, a table (CSV, printed) and a plot."""
import csv
import json

from conftest import CONFIGS, run_cli


def test_compare_writes_table_and_plot_for_each_mode(tmp_path):
    """With coupling.adapt in the scene: the implicit run adapts its windows, the other modes run without."""
    out = tmp_path / "cmp"
    proc = run_cli("cosim", "compare", str(CONFIGS / "flexible_plate.toml"), "--out", str(out), "--quiet",
                   "--set", "run.end_time=0.1", "--set", "coupling.adapt=true")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(open(out / "compare.csv")))
    assert [r["mode"] for r in rows] == ["one-way", "two-way-explicit", "two-way-implicit"]
    force = {r["mode"]: float(r["contact_force"]) for r in rows}
    assert force["one-way"] > 1.3 * force["two-way-implicit"] > 0
    assert (out / "compare.png").stat().st_size > 10_000
    for mode in ("one-way", "two-way-explicit", "two-way-implicit"):
        assert (out / mode / "summary.json").is_file()
        assert mode in proc.stdout
        summary = json.loads((out / mode / "summary.json").read_text())
        assert ("window_halvings" in summary["coupling"]) == (mode == "two-way-implicit")


def test_compare_rejects_an_unknown_mode(tmp_path):
    proc = run_cli("cosim", "compare", str(CONFIGS / "flexible_plate.toml"), "--out", str(tmp_path / "c"),
                   "--modes", "one-way,sideways")
    assert proc.returncode != 0 and "unknown mode 'sideways'" in proc.stderr
