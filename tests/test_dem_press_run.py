"""The spheres press scene end to end with real processes: the run stops when the press carries its limit,
and the FE body is loaded with the facet forces of that moment (the force CSVs are written too)."""
import csv

import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli

SCENE = CONFIGS / "sphere_press.toml"


def test_press_stops_at_its_force_limit_and_loads_the_fe_body(tmp_path):
    out = tmp_path / "press"
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    events = summary["events"]
    assert events["stop_reason"] == "force_limit"
    assert 200.0 <= events["wall_force"] < 202.0
    assert summary["coupling"]["windows"] < 750, "the stop ended the run before its end time"
    weight = summary["dem"]["total_mass"] * 9.81
    force = np.array(summary["coupling"]["force_total"])
    # the plate carries the press and the bed's weight (frictionless side walls carry nothing): the facets' and
    # the wall's forces of the stop's step (history.csv's last row) differ by the weight, within 10 % of it
    # (measured 4.2 % less: the bed still rings)
    last = list(csv.DictReader(open(out / "history.csv")))[-1]
    assert -float(last["facet_force_z"]) == pytest.approx(-force[2], rel=1e-12)
    assert -float(last["facet_force_z"]) - float(last["wall_force_z"]) == pytest.approx(weight, rel=0.1)
    assert np.allclose(np.array(summary["fem"]["reaction_total"]), -force, atol=1e-6 * abs(force[2]))
    rows = np.loadtxt(out / "facet_forces_0000.csv", delimiter=",", skiprows=1)
    contacts = np.loadtxt(out / "forces_0000.csv", delimiter=",", skiprows=1)
    assert np.allclose(rows[:, 3:].sum(axis=0), contacts[:, 3:].sum(axis=0))
    assert np.allclose(rows[:, 3:].sum(axis=0), force, rtol=1e-9)
