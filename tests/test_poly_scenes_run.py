"""The seed's polyhedron press and drop scenes end to end with real processes (`cosim run`), at reduced size:
the press settles, a wall presses the rock until it carries its force limit and the FE block takes the facet
forces of that step; the drop hits the plate and the FE block takes the forces of the deepest penetration."""
import csv
import math

import meshio
import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli


def run_scene(name, out, *sets):
    args = [a for s in sets for a in ("--set", s)]
    proc = run_cli("cosim", "run", str(CONFIGS / name), "--out", str(out), "--quiet", *args, timeout=1200)
    assert proc.returncode == 0, proc.stderr
    return read_summary(out)


def carried_beside_the_press(out):
    """The plate's load less the press wall's, both of the step the run stopped at (history.csv's last row;
    events.wall_force is the press group's sum the stop took, another total): the weight, where the press is
    quasi-static."""
    last = list(csv.DictReader(open(out / "history.csv")))[-1]
    return -float(last["facet_force_z"]) - float(last["wall_force_z"]), -float(last["facet_force_z"])


def check_fe_loaded(out, summary, rock_on_facets=True):
    force = np.array(summary["coupling"]["force_total"])
    assert np.linalg.norm(force) > 0
    # the FE block's support reaction balances exactly the DEM's facet forces
    np.testing.assert_allclose(summary["fem"]["reaction_total"], -force, atol=1e-6 * np.linalg.norm(force))
    assert summary["coupling"]["force_conservation_error"] < 1e-9
    assert summary["coupling"]["moment_conservation_error"] < 1e-6
    rows = np.loadtxt(out / "facet_forces_0000.csv", delimiter=",", skiprows=1, ndmin=2)
    contacts = np.loadtxt(out / "forces_0000.csv", delimiter=",", skiprows=1, ndmin=2)
    np.testing.assert_allclose(rows[:, 3:].sum(axis=0), force, rtol=1e-9, atol=1e-9 * np.linalg.norm(force))
    np.testing.assert_allclose(contacts[:, 3:].sum(axis=0), force, rtol=1e-9, atol=1e-9 * np.linalg.norm(force))
    fe = meshio.read(sorted(out.glob("fe_body_*.vtu"))[-1])
    mises = fe.point_data["von_mises"]
    assert np.all(np.isfinite(mises)) and mises.max() > 0 and np.all(np.isfinite(fe.point_data["displacement"]))
    assert summary["fem"]["max_von_mises"] == pytest.approx(mises.max())
    rock = meshio.read(sorted(out.glob("dem_*_polyhedra.vtu"))[-1])
    assert len(rock.cells_dict["triangle"]) >= 8 and np.all(np.isfinite(rock.points))
    assert sorted(out.glob("dem_*_facets.vtu"))
    if not rock_on_facets:
        return
    footprints = meshio.read(sorted(out.glob("dem_*_footprints.vtu"))[-1])
    np.testing.assert_allclose(np.concatenate(footprints.cell_data["force"]).sum(axis=0), force,
                               rtol=1e-9, atol=1e-9 * np.linalg.norm(force))


def test_press_stops_at_the_wall_force_and_loads_the_fe_block(tmp_path):
    out = tmp_path / "press"
    # reduced: the rock dropped from 0.1 mm, "at rest" below 1 cm/s, a 5 kN limit
    summary = run_scene("press.toml", out, "dem.polyhedra.0.lowest_z=1e-4", "dem.stop.rest_speed=0.01",
                        "dem.stop.min_time=0.005", "dem.stop.force_limit=5000.0")
    events = summary["events"]
    assert events["stop_reason"] == "force_limit"
    assert 5000.0 <= events["wall_force"] < 5500.0
    assert 0.0 < events["max_penetration"] < 0.01
    check_fe_loaded(out, summary)
    weight = summary["dem"]["total_mass"] * 9.81
    fz = -summary["coupling"]["force_total"][2]
    # the plate carries the press and the weight, to 1 % of the weight (measured 0.33 % at 0.05 m/s)
    beside, plate = carried_beside_the_press(out)
    assert plate == pytest.approx(fz, rel=1e-12)
    assert beside == pytest.approx(weight, rel=0.01)
    assert events["peak_facet_force"] >= 0.99 * fz


@pytest.mark.parametrize("mapping", ["vertex", "footprint"])
def test_drop_loads_the_fe_block_at_the_deepest_penetration(tmp_path, mapping):
    out = tmp_path / "drop"
    # reduced: released 20 mm above the plate (at 10 m/s: the same impact); footprint: each contact's force
    # spread over its footprint polygon
    summary = run_scene("drop.toml", out, "dem.polyhedra.0.lowest_z=0.02", f"coupling.mapping={mapping}")
    events = summary["events"]
    assert events["stop_reason"] == "penetration_peak"
    depth = events["max_penetration"]
    assert 0.0 < depth < 0.05                                   # stopped by the plate: no tunnelling
    check_fe_loaded(out, summary)
    fz = -summary["coupling"]["force_total"][2]
    assert fz > 10 * summary["dem"]["total_mass"] * 9.81        # an impact, far above the weight
    # energy not created: the kinetic energy never exceeds the initial kinetic plus the potential energy released
    mass = summary["dem"]["total_mass"]
    budget = 0.5 * mass * 10.0 ** 2 + mass * 9.81 * (0.02 + depth)
    with open(out / "history.csv") as f:
        energies = [float(r["kinetic_energy"]) for r in csv.DictReader(f)]
    assert max(energies) <= budget * (1 + 1e-3)


def test_drop_rebounds_without_gaining_energy(tmp_path):
    out = tmp_path / "rebound"
    summary = run_scene("drop.toml", out, "dem.polyhedra.0.lowest_z=0.02", "dem.stop.penetration_peak=false",
                        "run.end_time=0.012")
    mass = summary["dem"]["total_mass"]
    with open(out / "history.csv") as f:
        rows = list(csv.DictReader(f))
    budget = 0.5 * mass * 10.0 ** 2 + mass * 9.81 * 0.03
    final = float(rows[-1]["kinetic_energy"])
    assert all(float(r["facet_force_z"]) == 0.0 for r in rows[-2:]), "it has left the plate"
    assert 0.0 < final <= budget
    assert math.isfinite(summary["events"]["peak_facet_force"])


def test_press_on_a_rock_bedded_in_gravel_loads_the_fe_block_through_the_grains(tmp_path):
    out = tmp_path / "gravel"
    # reduced: 30 grains, a 2 kN limit (far above the impact of the wall on the resting rock)
    summary = run_scene("rock_on_gravel.toml", out, "dem.generate.0.count=30", "dem.stop.force_limit=2000.0")
    events = summary["events"]
    assert events["stop_reason"] == "force_limit"
    assert 2000.0 <= events["wall_force"] < 2200.0
    check_fe_loaded(out, summary, rock_on_facets=False)
    grains = meshio.read(sorted(out.glob("dem_*_particles.vtu"))[-1])
    assert len(grains.points) == summary["dem"]["particles"] - 1
    # the press reaches the plate through the grains, not through the rock (it never touches the plate)
    rock = meshio.read(sorted(out.glob("dem_*_polyhedra.vtu"))[-1])
    assert rock.points[:, 2].min() > 0.0
    assert 0.0 < events["max_penetration"] < 1e-3              # the grains' overlap with the plate
    weight = summary["dem"]["total_mass"] * 9.81
    # not the weight to 1 % of itself here: the grains load the plate 490 N sideways as well, and at the stop
    # the wall's push exceeds the plate's vertical load by 0.8 N, against 6.9 N of weight
    assert np.linalg.norm(summary["coupling"]["force_total"]) == pytest.approx(events["wall_force"] + weight,
                                                                               rel=0.2)


def test_rocks_on_the_soft_plate_converge_in_every_window(tmp_path):
    """configs/rocks_on_soft_plate.toml with its first three rocks and 0.1 s (they land at about 0.04-0.065 s and
    bounce): two-way implicit on polyhedra converges in every window, and the plate carries them and bends."""
    text = (CONFIGS / "rocks_on_soft_plate.toml").read_text()
    head, *rocks = text.split("[[dem.polyhedra]]")
    tail = rocks[-1][rocks[-1].index("[fem]"):]
    rocks[-1] = rocks[-1][:rocks[-1].index("[fem]")]
    scene = tmp_path / "rocks.toml"
    scene.write_text(head + "".join("[[dem.polyhedra]]" + r for r in rocks[:3]) + "\n" + tail)
    summary = run_scene(scene, tmp_path / "out", "run.end_time=0.1", "output.every=0")
    coupling = summary["coupling"]
    assert coupling["converged"] and coupling["windows"] == 50
    # at most 20 iterations a window in the scene; interface-newton needs 7 at most (measured)
    assert coupling["max_iterations_in_window"] <= 10 and not coupling.get("unconverged_windows")
    history = list(csv.DictReader(open(tmp_path / "out" / "history.csv")))
    loaded = [r for r in history if float(r["facet_force_z"]) < 0.0]
    assert len(loaded) >= 3 and max(float(r["facet_displacement_max"]) for r in loaded) > 0.0
