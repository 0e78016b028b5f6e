"""configs/tension_test.toml at reduced size through the real CLI (issue 18): a packed, bonded cylinder pulled by
two grips has a linear elastic part, a peak and a failure with its broken bonds in a band; its modulus follows
the bonds' stiffness and its strength the bonds' strength; and dem.pack packs a region to its solid fraction
without overlaps, the same from the same seed."""
import csv
import math

import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli
from cosim_common.scene import build
from cosim_common.scene.dem import PackSpec
from dem_solver import packing

SMALL = ["--set", "dem.pack.0.cylinder_radius=0.006", "--set", "dem.pack.0.hi=[0, 0, 0.024]",
         "--set", "dem.grips.1.lo=[-0.01, -0.01, 0.02]", "--set", "dem.grips.1.hi=[0.01, 0.01, 0.025]",
         "--set", "run.end_time=3.0e-4"]


def _run(tmp_path, name, *sets):
    out = tmp_path / name
    proc = run_cli("cosim", "run", str(CONFIGS / "tension_test.toml"), "--out", str(out), "--quiet", *SMALL,
                   *[a for s in sets for a in ("--set", s)])
    assert proc.returncode == 0, proc.stderr
    with open(out / "stress_strain.csv") as f:
        curve = [(float(r["strain"]), float(r["stress"])) for r in csv.DictReader(f)]
    return out, read_summary(out), np.array(curve)


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("tension"), "base")


def test_the_tension_test_rises_linearly_peaks_and_fails_in_a_band(base):
    import meshio
    out, s, curve = base
    spec = s["specimen"]
    strain, stress = curve[:, 0], curve[:, 1]
    peak = int(np.argmax(stress))
    assert 0 < peak < len(stress) - 5
    # linear up to half the peak: the secant through the fitted modulus within 3 %
    rising = (stress[:peak] > 0.2 * stress[peak]) & (stress[:peak] < 0.5 * stress[peak])
    np.testing.assert_allclose(stress[:peak][rising], spec["young_modulus"] * strain[:peak][rising], rtol=0.03)
    assert stress[-1] < 0.1 * stress[peak]                  # failed: the specimen carries nothing at the end
    bonds = s["bonds"]
    assert bonds["broken"] > 0 and bonds["first_break_time"] < curve.shape[0] * 4e-6
    lines = meshio.read(sorted(out.glob("dem_*_bonds.vtu"))[-1])
    z = lines.points[lines.cells[0].data].mean(axis=1)[lines.cell_data["intact"][0] == 0, 2]
    assert len(z) == bonds["broken"]
    # the broken bonds in a band: half of them within a quarter of the length
    q1, q3 = np.percentile(z, [25, 75])
    assert q3 - q1 < 0.25 * spec["gauge_length"]
    assert (out / "stress_strain.png").is_file()


def test_the_modulus_follows_the_bonds_stiffness_and_the_strength_their_strength(base, tmp_path):
    _, s, _ = base
    _, stiff, _ = _run(tmp_path, "stiff", "dem.bonds.0.normal_stiffness=4.0e13", "dem.bonds.0.shear_stiffness=1.6e13")
    assert stiff["specimen"]["young_modulus"] == pytest.approx(2 * s["specimen"]["young_modulus"], rel=0.02)
    _, strong, _ = _run(tmp_path, "strong", "dem.bonds.0.tensile_strength=4.0e7", "dem.bonds.0.shear_strength=8.0e7",
                        "run.end_time=5.0e-4")
    assert strong["specimen"]["tensile_strength"] == pytest.approx(2 * s["specimen"]["tensile_strength"], rel=0.05)


def test_a_packing_fills_its_region_to_its_solid_fraction_without_overlaps():
    """A cylinder and a box: the spheres' volume is the solid fraction of the region's (less at most 0.3 %),
    every sphere inside it, no two overlapping, the same packing from the same seed and another from another."""
    from scipy.spatial import cKDTree
    for data in ({"region": "cylinder", "lo": [0.0, 0.0, 0.0], "hi": [0.01, 0.0, 0.02], "cylinder_radius": 0.006,
                  "radius_min": 0.0006, "radius_max": 0.001, "solid_fraction": 0.55, "seed": 3},
                 {"region": "box", "lo": [0.0, 0.0, 0.0], "hi": [0.012, 0.01, 0.008], "radius_min": 0.0008,
                  "radius_max": 0.0008, "solid_fraction": 0.5, "seed": 3}):
        spec = build(PackSpec, data, "pack")
        centres, radii = packing.pack(spec)
        volume = packing.region_volume(spec)
        fraction = np.sum(4.0 / 3.0 * math.pi * radii ** 3) / volume
        assert spec.solid_fraction * (1 - 3 * packing.FINAL_OVERLAP) <= fraction <= spec.solid_fraction
        pairs = cKDTree(centres).query_pairs(2 * radii.max(), output_type="ndarray")
        overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - np.linalg.norm(centres[pairs[:, 1]]
                                                                             - centres[pairs[:, 0]], axis=1)
        assert overlap.max() <= 0.0
        lo, hi = np.array(spec.lo), np.array(spec.hi)
        if spec.region == "box":
            assert np.all(centres - radii[:, None] >= lo - 1e-12) and np.all(centres + radii[:, None] <= hi + 1e-12)
        else:
            axis = (hi - lo) / np.linalg.norm(hi - lo)
            t = (centres - lo) @ axis
            radial = np.linalg.norm(centres - lo - np.outer(t, axis), axis=1)
            assert np.all(radial + radii <= spec.cylinder_radius * (1 + 1e-9))
            assert np.all((t - radii >= -1e-12) & (t + radii <= np.linalg.norm(hi - lo) + 1e-12))
        again, _ = packing.pack(spec)
        assert np.array_equal(again, centres)
        other, _ = packing.pack(build(PackSpec, {**data, "seed": 4}, "pack"))
        assert not np.array_equal(other[:len(centres)], centres[:len(other)])


def test_too_dense_a_packing_is_a_one_line_error():
    spec = build(PackSpec, {"region": "box", "lo": [0.0, 0.0, 0.0], "hi": [0.01, 0.01, 0.01], "radius_min": 0.001,
                            "radius_max": 0.001, "solid_fraction": 0.64}, "dem.pack[0]")
    with pytest.raises(packing.PackingError, match=r"^dem.pack\[0\]: \d+ spheres do not fit"):
        packing.pack(spec, "dem.pack[0]")


def test_a_pack_without_its_solid_fraction_is_a_one_line_error_before_any_work(tmp_path):
    """No fraction packs every region (a box a few radii wide stalls where a specimen packs), so the scene must
    say it: leaving it out names the key, and nothing is packed, started or written."""
    scene = tmp_path / "no-fraction.toml"
    scene.write_text((CONFIGS / "tension_test.toml").read_text().replace("solid_fraction = 0.55", ""))
    proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "out"), "--quiet", timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0 and len(lines) == 1 and "missing key 'dem.pack[0].solid_fraction'" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command, sets, message", [
    ("check", ["dem.grips.0.hi=[-0.03, 0.02, 0.004]"], "dem.grips[0].hi must be above dem.grips[0].lo"),
    ("check", ["dem.pack.0.cylinder_radius=0.0015"], "dem.pack[0]: the cylinder must be at least 4 largest radii"),
    ("run", ["dem.grips.0.lo=[1.0, 1.0, 1.0]", "dem.grips.0.hi=[1.1, 1.1, 1.1]", "run.end_time=1e-5"],
     "dem.grips[0] holds no sphere"),
])
def test_bad_grips_and_packs_are_errors_naming_the_key(tmp_path, command, sets, message):
    args = [a for s in sets for a in ("--set", s)] + (["--out", str(tmp_path / "out"), "--quiet"] if command == "run"
                                                      else [])
    proc = run_cli("cosim", command, str(CONFIGS / "tension_test.toml"), *args)
    assert proc.returncode != 0 and message in proc.stderr.splitlines()[0], proc.stderr
