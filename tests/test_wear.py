"""Archard's wear of the facets (dem_solver/wear.py) against the closed form of a body sliding to rest, and only
where the scene asks for it."""
import itertools
import math
import subprocess
import sys

import meshio
import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli
from dem_helpers import plate, solver, sphere

K_WEAR, HARDNESS = 1e-4, 2e9
KN, KS, RHO, HALF = 5e10, 1e10, 2700.0, 0.05
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]
V0 = 1.0


def sliding(body: str, wear=True):
    """A 0.1 m cube (volumetric law, friction angle atan 0.5) or a 20 mm sphere that does not turn (linear law,
    friction 0.5) thrown along x at 1 m/s over a 0.8 m plate of 200 facets."""
    materials = [{"name": "grain", "density": RHO}, {"name": "steel", "hardness": HARDNESS}]
    if body == "cube":
        mass = RHO * (2 * HALF) ** 3
        sink = mass * 9.81 / (KN * (2 * HALF) ** 2)      # resting at its equilibrium depth: no normal ringing
        dem = {"contact": {"law": "volumetric", "volumetric_stiffness": KN, "tangential_stiffness": KS,
                           "friction_angle": math.atan(0.5)},
               "polyhedra": [{"vertices": CUBE, "material": "grain", "position": [-0.25, 0.013, HALF - sink],
                              "velocity": [V0, 0.0, 0.0]}], "dt_safety": 0.4}
    else:
        k = 1e6
        mass = RHO * 4 / 3 * math.pi * 0.02 ** 3
        dem = {"contact": {"law": "linear", "stiffness": k, "friction": 0.5}, "rotation": False,
               "spheres": [sphere(0.02, [-0.25, 0.013, 0.02 - mass * 9.81 / k], RHO, (V0, 0.0, 0.0),
                                  material="grain")]}
    dem.update(materials=materials, facet_material="steel", gravity=[0.0, 0.0, -9.81])
    if wear:
        dem["wear"] = {"coefficient": K_WEAR}
    verts, tri = plate(10, 10, (-0.4, -0.4), (0.4, 0.4))
    return solver(dem, 1e-3, (verts, tri)), mass


def position(s):
    return (s.state["p_pos"] if len(s.state["p_pos"]) else s.state["pos"])[0]


@pytest.mark.parametrize("body", ["cube", "sphere"])
def test_a_body_sliding_to_rest_travels_v0_squared_over_2_g_mu_and_wears_k_m_g_s_over_h(body):
    s, mass = sliding(body)
    start = position(s)[0]
    for _ in range(300):                                  # at rest after v0 / (g mu) = 0.2 s
        s.advance(None)
    distance = position(s)[0] - start
    travel = V0 ** 2 / (2 * 9.81 * 0.5)
    assert distance == pytest.approx(travel, rel=0.01)
    worn = s.wear_summary()
    assert worn["volume"] == pytest.approx(K_WEAR * mass * 9.81 * travel / HARDNESS, rel=0.01)
    assert worn["normal_force_times_slip"] == pytest.approx(mass * 9.81 * travel, rel=0.01)
    assert worn["friction_work"] == pytest.approx(0.5 * mass * V0 ** 2, rel=0.01)   # the kinetic energy
    per_facet = s.state["wear"][:, 0]
    assert np.count_nonzero(per_facet) >= 3              # the path crossed several facets
    assert worn["max_depth"] == pytest.approx((per_facet / s.facet_areas()).max(), rel=1e-12)
    # at rest it sticks: its spring's ringing wears nothing measurable (1e-9 of the slide, where its peak
    # touches the cap)
    for _ in range(20):
        s.advance(None)
    assert s.wear_summary()["volume"] == pytest.approx(worn["volume"], rel=1e-6)


def test_without_wear_there_are_no_wear_arrays_and_no_slip_column():
    s, _ = sliding("cube", wear=False)
    s.advance(None)
    assert s.state["wear"].shape[0] == 0 and s.wear_summary() is None
    assert s.state["hist_pf"].shape[1] == 6
    s, _ = sliding("sphere", wear=False)
    s.advance(None)
    assert s.state["wear"].shape[0] == 0 and s.state["hist_sf"].shape[1] == 3


@pytest.mark.parametrize("hardness, change, message", [
    (None, [], "dem.materials[1].hardness is needed by dem.wear (dem.facet_material = 'steel')"),
    (-1.0, [], "dem.materials[1].hardness must be > 0"),
    (2e9, ["dem.wear.coefficient=0"], "dem.wear.coefficient must be > 0"),
    (2e9, ["dem.contact.friction_angle=0"], "dem.wear counts the contacts' Coulomb slip: it needs friction"),
])
def test_bad_wear_input_is_one_line_naming_the_key(tmp_path, hardness, change, message):
    """The seed's drop with wear on (its plate is of 'steel')."""
    text = (CONFIGS / "drop.toml").read_text() + "\n[dem.wear]\ncoefficient = 1e-4\n"
    if hardness is not None:
        text = text.replace('name = "steel"\n', f'name = "steel"\nhardness = {hardness}\n')
    scene = tmp_path / "wear.toml"
    scene.write_text(text)
    sets = [arg for key in change for arg in ("--set", key)]
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "check", str(scene), *sets],
                          capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and message in lines[0], done.stderr


def test_a_glancing_drop_wears_the_fe_plate_and_every_output_shows_it(tmp_path):
    """The seed's drop (`cosim run`, real processes) landing at 10 m/s down and 4 m/s along x, not turning: the
    rock slides on the plate while it presses into it. Sliding, the friction mu F_n takes the tangential speed
    down as v_t = v0 - mu J/m with the normal impulse J, so it sticks at J = m v0 / mu, before the deepest
    point (J = m 10 m/s, mu = tan 0.5): the slip-weighted normal force is int (v0 - mu J/m) dJ = m v0^2 / (2 mu),
    the friction's work m v0^2 / 2 and Archard's worn volume k m v0^2 / (2 mu H)."""
    scene = tmp_path / "glancing.toml"
    text = (CONFIGS / "drop.toml").read_text().replace('name = "steel"\n', 'name = "steel"\nhardness = 2e9\n')
    scene.write_text(text + "\n[dem.wear]\ncoefficient = 1e-4\n")
    out = tmp_path / "out"
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", "--set",
                   "dem.polyhedra.0.lowest_z=0.02", "--set", "dem.polyhedra.0.velocity=[4.0, 0.0, -10.0]",
                   "--set", "dem.rotation=false", timeout=1200)
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    worn = summary["wear"]
    mass, v0, mu = summary["dem"]["total_mass"], 4.0, math.tan(0.5)
    # measured 1.6 % above each closed form (the friction's work above the tangential kinetic energy by as
    # much); the friction always at mu times the normal force: their ratio mu to rounding
    assert worn["normal_force_times_slip"] == pytest.approx(mass * v0 ** 2 / (2 * mu), rel=0.03)
    assert worn["friction_work"] == pytest.approx(mass * v0 ** 2 / 2, rel=0.03)
    assert worn["friction_work"] == pytest.approx(mu * worn["normal_force_times_slip"], rel=1e-9)
    assert worn["volume"] == pytest.approx(K_WEAR * mass * v0 ** 2 / (2 * mu * HARDNESS), rel=0.03)
    assert worn["max_depth"] > 0.0
    facets = meshio.read(sorted(out.glob("dem_*_facets.vtu"))[-1])
    depth = facets.cell_data["wear_depth"][0]
    assert depth.max() == pytest.approx(worn["max_depth"], rel=1e-9)
    assert facets.cell_data["wear_volume"][0].sum() == pytest.approx(worn["volume"], rel=1e-9)
    fe = meshio.read(sorted(out.glob("fe_body_*.vtu"))[-1])
    on_body = fe.point_data["wear_depth"]
    assert 0.0 < on_body.max() <= worn["max_depth"] * (1 + 1e-9)     # vertex means of the facets' depths
    assert np.all(on_body[fe.points[:, 2] < -1e-9] == 0.0)           # only the coupling surface wears
    assert (out / "wear.png").is_file()
