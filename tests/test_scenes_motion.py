"""Smoke runs, at reduced size, of the scenes whose tools turn: configs/paddle_mixer.toml (an FE paddle turning in
a bed of beads, one-way against two-way) and configs/roller.toml (a rigid roller rolling over polyhedral rocks on
an FE plate)."""
import csv
import math

import meshio
import numpy as np
from scipy.spatial import cKDTree

from conftest import CONFIGS, read_summary, run_cli

PADDLE_OMEGA = 2.0 * math.pi
PADDLE_BLOCK = (np.array([-0.1, -0.004, 0.003]), np.array([0.1, 0.004, 0.035]))


def _history(out):
    with open(out / "history.csv") as f:
        return list(csv.DictReader(f))


def _turned_back(points, angle):
    """Points turned by -angle about z."""
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_paddle_mixer_smoke_one_way_and_two_way(tmp_path):
    """configs/paddle_mixer.toml with 600 beads for 0.25 s, one-way and two-way explicit. The beads resist the
    paddle's turn (a negative torque about z) and the two give the same mean torque over the run's second half
    within its noise (the steel paddle gives way by microns: nothing to feed back; the full scene's figures are
    in BENCHMARKS.md). The paddle's VTU is the block turned by
    omega t, its facets on it within the deflection; the shaft holds what the beads put on the paddle (in its
    axes); the beads wear it."""
    runs = {}
    for mode in ("one-way", "two-way-explicit"):
        out = tmp_path / mode
        proc = run_cli("cosim", "run", str(CONFIGS / "paddle_mixer.toml"), "--out", str(out), "--quiet",
                       "--set", "dem.generate.0.count=300", "--set", "dem.generate.1.count=300",
                       "--set", "run.end_time=0.25", "--set", f"coupling.mode={mode}")
        assert proc.returncode == 0, proc.stderr
        runs[mode] = out, read_summary(out), _history(out)
    torque, error = {}, {}
    for mode, (out, s, rows) in runs.items():
        assert s["dem"]["particles"] == 600
        late = np.array([float(r["tool_torque_z"]) for r in rows if float(r["time"]) > 0.125])
        torque[mode] = float(late.mean())
        # the mean's standard error from the means of 5 batches (the history's rows are correlated in time)
        error[mode] = float(np.std([b.mean() for b in np.array_split(late, 5)], ddof=1) / math.sqrt(5))
        assert torque[mode] < 0.0, mode                         # the beads resist the turn
        assert np.allclose(np.array(s["fem"]["reaction_total"]), -np.array(s["coupling"]["force_total"]),
                           atol=1e-6 * np.abs(s["coupling"]["force_total"]).max())
        fe = meshio.read(sorted(out.glob("fe_body_*.vtu"))[-1])
        local = _turned_back(fe.points, PADDLE_OMEGA * 0.25)
        lo, hi = PADDLE_BLOCK
        assert np.all(local >= lo - 1e-12) and np.all(local <= hi + 1e-12)
        assert np.allclose(local.min(axis=0), lo, atol=1e-12) and np.allclose(local.max(axis=0), hi, atol=1e-12)
        facets = meshio.read(sorted(out.glob("dem_*_facets.vtu"))[-1])
        gap, _ = cKDTree(fe.points).query(facets.points)
        assert gap.max() <= float(rows[-1].get("facet_displacement_max") or 0.0) + s["fem"]["max_displacement"] \
            + 1e-12
        assert s["wear"]["volume"] > 0.0 and (out / "wear.png").is_file()
        assert 0.0 < fe.point_data["wear_depth"].max() <= s["wear"]["max_depth"]
        assert s["fem"]["probes"]["root"]["von_mises"] > 0.0
    # the beads' paths part (a granular bed is chaotic: microns of deflection are enough), so the two means differ
    # by their noise, not by a feedback: within three standard errors of their difference
    difference = abs(torque["two-way-explicit"] - torque["one-way"])
    assert difference < 3.0 * math.hypot(error["one-way"], error["two-way-explicit"]), (torque, error)
    assert runs["two-way-explicit"][1]["fem"]["max_displacement"] < 1e-4


def test_roller_smoke(tmp_path):
    """configs/roller.toml onto its first rock: the roller rolls (its facets at the end are the mesh turned by
    omega t about its axis and carried by v t), presses the rock into the plate (the plate's load many times the
    rocks' weight while it passes) and the run stays stable: no rock gains more energy than a slow roll gives it,
    none goes through the plate."""
    out = tmp_path / "roller"
    end, start = 0.06, 0.03               # from just behind the first rock, onto it; a P1 plate: fewer facets
    proc = run_cli("cosim", "run", str(CONFIGS / "roller.toml"), "--out", str(out), "--quiet",
                   "--set", f"run.end_time={end}", "--set", "fem.order=1",
                   "--set", f"dem.meshes.0.offset=[{start}, 0.08, 0.082]",
                   "--set", f"dem.meshes.0.motion.center=[{start}, 0.08, 0.082]")
    assert proc.returncode == 0, proc.stderr
    s = read_summary(out)
    rows = _history(out)
    weight = 9.81 * s["dem"]["total_mass"]
    pressed = max(-float(r["facet_force_z"]) for r in rows)
    assert pressed > 3 * weight
    assert max(float(r["kinetic_energy"]) for r in rows) < 0.05         # no rock shot out by the squeeze
    rocks = meshio.read(sorted(out.glob("dem_*_polyhedra.vtu"))[-1])
    assert rocks.points[:, 2].min() > -0.002                            # none pushed through the plate
    facets = meshio.read(sorted(out.glob("dem_*_facets.vtu"))[-1])
    roller = meshio.read(CONFIGS / "meshes" / "roller.stl").points
    # the last facets are the roller's, after the plate's
    placed = facets.points[-len(roller):]
    angle, travel = 5.0 * end, 0.3 * end
    c, si = math.cos(angle), math.sin(angle)
    turn = np.array([[c, 0.0, si], [0.0, 1.0, 0.0], [-si, 0.0, c]])           # about +y
    np.testing.assert_allclose(placed, roller @ turn.T + [start + travel, 0.08, 0.082], atol=1e-12)
    assert s["fem"]["max_von_mises"] > 0.0 and s["wear"]["volume"] > 0.0
