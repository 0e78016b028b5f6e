"""configs/bonded_cantilever.toml at reduced size through the real CLI (issue 18): a bonded plate glued to its
mount and loaded at its tip carries the load to the mount, bends the way the load pushes it, by about what
beam theory gives, and its glue shows in the bonds VTU. The full-size plate beside the FE plate is
benchmarks/bonded_cantilever.py (BENCHMARKS.md)."""
import csv

import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli

LENGTH, WIDTH, THICKNESS = 0.02, 0.01, 0.006
FORCE = 0.5
SMALL = ["--set", f"dem.pack.0.hi=[{LENGTH}, {WIDTH}, {THICKNESS}]", "--set", "dem.pack.0.radius_min=0.0004",
         "--set", "dem.pack.0.radius_max=0.0007",
         "--set", f"dem.loads.0.lo=[{LENGTH - 0.003}, 0, 0]",
         "--set", f"dem.loads.0.hi=[{LENGTH}, {WIDTH}, {THICKNESS}]",
         "--set", f"dem.loads.0.force=[0, 0, {-FORCE}]", "--set", "dem.loads.0.ramp=0.001",
         "--set", "run.end_time=0.002", "--set", "coupling.window=5e-5", "--set", "output.every=40"]


@pytest.fixture(scope="module")
def plate(tmp_path_factory):
    out = tmp_path_factory.mktemp("bonded_cantilever") / "out"
    proc = run_cli("cosim", "run", str(CONFIGS / "bonded_cantilever.toml"), "--out", str(out), "--quiet",
                   "--no-plots", *SMALL)
    assert proc.returncode == 0, proc.stderr
    with open(out / "history.csv") as f:
        rows = list(csv.DictReader(f))
    return out, read_summary(out), rows


def test_the_mount_holds_the_tip_load_and_the_plate_bends_as_a_beam(plate):
    out, summary, rows = plate
    load = summary["loads"][0]
    assert load["force"] == pytest.approx([0.0, 0.0, -FORCE])
    # at rest under the held load: the mount's reaction balances it
    late = [r for r in rows if float(r["time"]) >= 0.0018]
    reaction = np.mean([float(r["wall_force_z"]) for r in late])
    assert reaction == pytest.approx(-FORCE, rel=0.05)
    assert summary["bonds"]["broken"] == 0
    # beam theory for the plate's section with E = 1 GPa, what the bonds give for the scene's larger spheres; the
    # smaller spheres here give less (E goes as k_n r), and a plate a few spheres thick bends more than its
    # modulus says (its outer layer's centres lie a radius inside it: BENCHMARKS.md): never less
    inertia = WIDTH * THICKNESS ** 3 / 12
    arm = LENGTH - 0.0015
    beam = FORCE * arm ** 3 / (3 * 1.0e9 * inertia)
    deflection = -load["displacement"][2]
    assert 1.0 * beam < deflection < 3.0 * beam
    assert abs(load["displacement"][0]) < 0.1 * deflection and abs(load["displacement"][1]) < 0.1 * deflection


def test_the_glue_is_drawn_to_the_mount(plate):
    import meshio
    out, summary, _ = plate
    lines = meshio.read(sorted(out.glob("dem_*_bonds.vtu"))[-1])
    ends = lines.points[lines.cells[0].data]
    on_mount = np.isclose(ends[:, 1, 0], 0.0, atol=1e-12)
    assert on_mount.sum() > 10 and len(lines.cells[0].data) == summary["bonds"]["count"]
    assert np.all(lines.cell_data["intact"][0][on_mount] == 1.0)
    # the glue pulls the plate's top back and pushes its bottom: the root's bending
    normal = lines.cell_data["normal_force"][0][on_mount]
    z = ends[on_mount, 0, 2]
    assert normal[z > 0.7 * THICKNESS].mean() < 0.0 < normal[z < 0.3 * THICKNESS].mean()
