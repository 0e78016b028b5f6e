"""coupling.adapt: a two-way-implicit window that does not converge is restored and run again as two halves, down
to coupling.min_window, and grows back after grow_after converged windows; every piece is whole DEM steps, the
outputs still count coupling windows, and a resumed run is bit-identical.

The window made not to converge: configs/flexible_plate.toml with Aitken and at most 3 iterations per window,
where the first windows need 4."""
import csv
import shutil

import pytest

from conftest import CONFIGS, read_summary, run_cli
from cosim.schemes.two_way_implicit import boundary, piece

SCENE = CONFIGS / "flexible_plate.toml"
HARD = ["--set", "run.end_time=0.06", "--set", "coupling.accelerator.type=aitken",
        "--set", "coupling.convergence.max_iterations=3", "--set", "coupling.convergence.on_max_iterations=stop",
        "--quiet", "--no-plots"]


@pytest.mark.parametrize("n_steps", [1, 5, 7, 44, 64])
def test_pieces_tile_the_window_and_each_cut_keeps_the_coarser_ones(n_steps):
    for level in range(0, 6):
        cuts = [boundary(n_steps, level, i) for i in range(2 ** level + 1)]
        assert cuts[0] == 0 and cuts[-1] == n_steps and cuts == sorted(cuts)
        finer = {boundary(n_steps, level + 1, i) for i in range(2 ** (level + 1) + 1)}
        assert set(cuts) <= finer
        starts = sorted(set(cuts[:-1]))
        for start, end in zip(starts, starts[1:] + [n_steps]):
            assert piece(n_steps, level, start) == end - start
        assert all(piece(n_steps, level, s) is None for s in range(n_steps) if s not in cuts)


def rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_a_window_that_does_not_converge_is_run_again_in_halves(tmp_path):
    fixed = run_cli("cosim", "run", str(SCENE), "--out", str(tmp_path / "fixed"), *HARD)
    assert fixed.returncode == 4
    assert "did not converge" in fixed.stderr and "coupling.adapt = true" in fixed.stderr

    out = tmp_path / "adapt"
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), *HARD, "--set", "coupling.adapt=true",
                   "--set", "coupling.grow_after=2")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    coupling = summary["coupling"]
    assert coupling["converged"] and coupling["window_halvings"] >= 1
    # the log's pieces, each from its iteration 1: a window was halved because a piece ran out of its 3
    # iterations above the tolerance, and every other piece ended below it
    log = rows(out / "convergence.csv")
    pieces = [[]]
    for row in log:
        if row["iteration"] == "1" and pieces[-1]:
            pieces.append([])
        pieces[-1].append(row)
    unconverged = [p for p in pieces if p[-1]["converged"] == "0"]
    assert len(unconverged) == coupling["window_halvings"]
    assert all(len(p) == 3 and float(p[-1]["measure"]) > 1e-5 for p in unconverged)
    assert all(float(p[-1]["measure"]) <= 1e-5 for p in pieces if p[-1]["converged"] == "1")
    assert coupling["iterations_total"] == len(log)
    assert coupling["max_iterations_in_window"] == max(len(p) for p in pieces)
    assert coupling["windows"] == 12                       # coupling windows, however they were cut
    dt = summary["dem"]["dt"]
    sizes = [float(r["window_size"]) for r in rows(out / "convergence.csv")]
    assert min(sizes) < 0.005 and max(sizes) == pytest.approx(0.005)
    assert all(abs(s / dt - round(s / dt)) < 1e-9 for s in sizes)
    history = rows(out / "history.csv")
    assert len(history) == 12 and min(float(r["window_size"]) for r in history) < 0.005
    # grown back: the last windows run whole
    assert float(history[-1]["window_size"]) == pytest.approx(0.005)
    assert summary["dem"]["steps"] == 12 * 5


def test_a_resumed_adaptive_run_is_bit_identical(tmp_path):
    reference = tmp_path / "reference"
    # grow_after beyond the run: the halved windows last, and the resumed run has to know it is in them
    args = [*HARD, "--set", "coupling.adapt=true", "--set", "output.checkpoint_every=3", "--set",
            "coupling.grow_after=50"]
    assert run_cli("cosim", "run", str(SCENE), "--out", str(reference), *args).returncode == 0
    out = tmp_path / "resumed"
    shutil.copytree(reference, out)
    (out / "summary.json").unlink()
    # back to the older of the two checkpoints kept (window 6 of 12)
    (out / "checkpoints" / "LATEST").write_text("window_0000006")
    proc = run_cli("cosim", "run", str(SCENE), "--resume", str(out), *args)
    assert proc.returncode == 0, proc.stderr
    a, b = read_summary(reference), read_summary(out)
    for part, key in (("coupling", "force_total"), ("coupling", "iterations_total"),
                      ("coupling", "window_halvings"), ("fem", "reaction_total"), ("dem", "steps")):
        assert a[part][key] == b[part][key], (part, key)
    assert (reference / "history.csv").read_text() == (out / "history.csv").read_text()


def test_bad_adaptive_settings_are_one_line_errors(tmp_path):
    for extra, message in ((["--set", "coupling.adapt=true", "--set", "coupling.min_window=0.01"],
                            "coupling.min_window = 0.01 s is longer than coupling.window"),
                           (["--set", "coupling.adapt=true", "--set", "coupling.mode=two-way-explicit"],
                            "coupling.adapt = true works with coupling.mode = 'two-way-implicit' only")):
        proc = run_cli("cosim", "check", str(SCENE), *extra)
        assert proc.returncode != 0 and message in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr
