"""Every effect and stop for every shape (dem_solver/engine.py, the one window loop): what the scene check once
refused only because of which of two loops a scene landed in, against closed forms.

- spheres alone: the rest stop, a wall that waits for the spheres to rest, the penetration-peak stop (the
  deepest overlap of an undamped linear contact, v0 sqrt(m/k), and the contacts of that step);
- polyhedra and spheres: a load shared by a rock and a bonded pair (each accelerates as its share over its
  mass), bonded grains glued to the plate beside a loaded rock settling to a kinetic-energy stop with the plate
  carrying the weight and the load (tests/test_sphere_energy.py: the same scene's energy balance);
- the scene check accepts every one of them through the real CLI."""
from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dem_solver.preflight import Preflight
from cosim_common.scene import DemSpec, build
from dem_helpers import plate, sphere
from dem_solver.shapes import FacetMesh
from dem_solver.solver import DemSolver

ROOT = Path(__file__).resolve().parents[1]
PLATE = plate(2, 2, (-0.05, -0.05), (0.05, 0.05))
HALF = 0.01
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]
LINEAR = {"law": "linear", "stiffness": 1e4, "restitution": 1.0}


def solver(dem: dict, window: float, facets=PLATE) -> DemSolver:
    spec = build(DemSpec, dem, "dem")
    spec.check("dem")
    Preflight(spec).check()
    return DemSolver(spec, FacetMesh.build(*facets) if facets is not None else FacetMesh.empty(), window)


def run(s: DemSolver, windows: int) -> None:
    for _ in range(windows):
        s.advance(None)
        if s.stop_reason:
            return


def test_spheres_stop_at_rest_with_the_plate_carrying_them():
    s = solver({"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.7, "contact": dict(LINEAR, restitution=0.3),
                "spheres": [sphere(0.005, (0.0, 0.0, 0.0055)), sphere(0.005, (0.02, 0.0, 0.006))],
                "stop": {"at_rest": True, "rest_speed": 1e-6, "min_time": 0.01}}, 0.01)
    run(s, 100)
    assert s.stop_reason == "at_rest"
    assert np.abs(s.state["vel"]).max() < 1e-6
    assert -s.vertex_force_last[:, 2].sum() == pytest.approx(s.total_mass * 9.81, rel=1e-3)


def test_a_wall_waits_for_the_spheres_to_rest_and_starts_its_gap_above_them():
    gap, speed = 1e-3, 0.05
    s = solver({"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.7, "contact": dict(LINEAR, restitution=0.3),
                "spheres": [sphere(0.005, (0.0, 0.0, 0.0052))],
                "walls": [{"point": [0.0, 0.0, 0.05], "normal": [0.0, 0.0, -1.0], "start": "at_rest",
                           "start_gap": gap, "velocity": [0.0, 0.0, -speed]}],
                "stop": {"rest_speed": 1e-3, "min_time": 0.005}}, 0.005)
    before = s.state["wall_point"][0, 2]
    for _ in range(100):
        s.advance(None)
        if s.state["wall_active"][0]:
            break
    assert s.state["wall_active"][0] == 1.0
    top = s.state["pos"][0, 2] + 0.005
    # placed `gap` above the sphere's top at the step it started, then moving down at `speed` since
    wall = s.state["wall_point"][0, 2]
    assert wall < before and top + gap - speed * 0.005 - 1e-9 <= wall <= top + gap + 1e-9


def test_the_penetration_peak_of_a_sphere_is_its_undamped_overlap_and_its_contacts_are_kept():
    radius, density, v0, k = 0.005, 2600.0, 0.2, LINEAR["stiffness"]
    mass = density * 4.0 / 3.0 * math.pi * radius ** 3
    # a step of 1/400 of the contact's period: the leapfrog's overlap is within (omega dt)^2 of the exact one
    s = solver({"contact": LINEAR, "gravity": [0.0, 0.0, 0.0], "dt": 3e-6,
                "spheres": [sphere(radius, (0.0, 0.0, radius + 1e-4), density=density, velocity=(0.0, 0.0, -v0))],
                "stop": {"penetration_peak": True}}, 1e-3)
    run(s, 100)
    assert s.stop_reason == "penetration_peak"
    deepest = s.max_penetration
    assert deepest == pytest.approx(v0 * math.sqrt(mass / k), rel=1e-4)
    contacts = s.facet_contacts()
    # the facet forces reported are the deepest step's: k times its overlap, on a disc of sqrt(R delta)
    assert -contacts["contact_force"][:, 2].sum() == pytest.approx(k * deepest, rel=1e-9)
    assert -s.vertex_force_last[:, 2].sum() == pytest.approx(k * deepest, rel=1e-9)
    assert contacts["contact_radius"].max() == pytest.approx(math.sqrt(radius * deepest), rel=1e-9)


ROCK = {"law": "volumetric", "volumetric_stiffness": 5e10, "tangential_stiffness": 1e10, "friction_angle": 0.5}
SAND = {"law": "linear", "stiffness": 2e5, "restitution": 0.5, "friction": 0.5}
BOND = {"materials": ["sand", "sand"], "gap": 1e-5, "normal_stiffness": 1e10, "shear_stiffness": 1e10,
        "tensile_strength": 1e9, "shear_strength": 1e9}
# the pair's lower grain glued to the plate (the FE body's facets)
GLUE = {**BOND, "materials": ["sand", "steel"], "to": "meshes"}
# a load on the rock and the bonded pair (not on the loose grain: with bonds, a load's spheres are its box's
# bonded body's)
LOAD_BOX = {"lo": [-0.02, -0.02, 0.0], "hi": [0.04, 0.02, 0.025]}


def mixed(force, **extra):
    """A rock, a bonded pair of grains beside it and a loose grain, each just touching the plate z = 0 (so that
    they settle without a bounce; the pair's lower grain glued to it where there is a plate), a load shared by
    the rock and the pair: one compiled variant (polyhedra, spheres, bonds, loads) for the tests below."""
    base = {"contact": dict(ROCK), "dt_safety": 0.4,
            "contact_pairs": [{"materials": ["sand", "sand"], **SAND}, {"materials": ["sand", "steel"], **SAND},
                              {"materials": ["rock", "sand"], "law": "volumetric", "volumetric_stiffness": 1e9,
                               "tangential_stiffness": 1e5, "friction_angle": 0.5}],
            "materials": [{"name": "rock", "density": 2700.0}, {"name": "sand", "density": 2600.0},
                          {"name": "steel"}],
            "facet_material": "steel", "bonds": [BOND, GLUE], "loads": [{**LOAD_BOX, "force": list(force)}],
            "polyhedra": [{"vertices": CUBE, "position": [0.0, 0.0, HALF], "material": "rock"}],
            "spheres": [sphere(0.003, (0.0, 0.03, 0.003), material="sand"),
                        sphere(0.003, (0.03, 0.0, 0.003), material="sand"),
                        sphere(0.003, (0.03, 0.0, 0.009005), material="sand")]}
    base.update(extra)
    return base


def test_a_load_shared_by_a_rock_and_a_bonded_pair_accelerates_each_by_its_share():
    force = np.array([0.3, 0.0, 0.0])
    s = solver(mixed(force, gravity=[0.0, 0.0, 0.0]), 1e-3, facets=None)
    loose = s.state["pos"][0].copy()
    s.advance(None)
    n, dt = s.steps, s.dt
    share = force / 3.0
    # symplectic Euler under a constant force: v = a n dt exactly, x - x0 = a dt^2 n (n + 1) / 2; the pair's
    # equal grains move as one, their bond never strained
    assert s.state["p_vel"][0] == pytest.approx(share / s.p_mass[0] * n * dt, rel=1e-12)
    for i in (1, 2):
        assert s.state["vel"][i] == pytest.approx(share / s.state["mass"][i] * n * dt, rel=1e-12)
    assert s.state["p_pos"][0, 0] == pytest.approx(share[0] / s.p_mass[0] * dt ** 2 * n * (n + 1) / 2, rel=1e-9)
    assert np.array_equal(s.state["pos"][0], loose) and s.bond_summary()["intact"] == 1
    (state,) = s.load_states()
    assert state["force"] == pytest.approx(force.tolist())


def test_bonded_grains_beside_a_loaded_rock_settle_and_a_kinetic_energy_stop_ends_the_run():
    push = 0.05
    s = solver(mixed((0.0, 0.0, -push), gravity=[0.0, 0.0, -9.81], cundall_damping=0.5,
                     stop={"kinetic_energy_below": 1e-12, "min_time": 0.01}), 5e-3)
    run(s, 200)
    assert s.stop_reason == "kinetic_energy"
    assert s.bond_summary()["intact"] == 3   # the pair's, and its lower grain and the loose one glued to the plate
    # the plate carries the particles' weight and the load
    assert -s.vertex_force_last[:, 2].sum() == pytest.approx(s.total_mass * 9.81 + push, rel=1e-3)
    assert s.state["pos"][2, 2] > s.state["pos"][1, 2]


SCENE = """
[run]
end_time = 0.01

[coupling]
mode = "one-way"
window = 2.0e-3

[fem]
fixed = ["bottom"]
interface = "top"
mesh = { type = "block", size = [0.1, 0.1, 0.02], divisions = [2, 2, 1], origin = [-0.05, -0.05, -0.02] }
material = { E = 210.0e9, nu = 0.3, rho = 7850.0 }

[dem]
gravity = [0.0, 0.0, -9.81]
facet_material = "steel"
materials = [{ name = "rock", density = 2700.0 }, { name = "sand", density = 2600.0 }, { name = "steel" }]
contact = { law = "volumetric", volumetric_stiffness = 5e10, tangential_stiffness = 1e10, friction_angle = 0.5 }
contact_pairs = [
  { materials = ["sand", "sand"], law = "linear", stiffness = 2e5, restitution = 0.5 },
  { materials = ["sand", "steel"], law = "linear", stiffness = 2e5, restitution = 0.5 },
]
polyhedra = [{ vertices = [[-0.01, -0.01, 0.03], [0.01, -0.01, 0.03], [-0.01, 0.01, 0.03], [0.01, 0.01, 0.03], [-0.01, -0.01, 0.05], [0.01, -0.01, 0.05], [-0.01, 0.01, 0.05], [0.01, 0.01, 0.05]], material = "rock" }]
spheres = [{ radius = 0.003, position = [0.03, 0.0, 0.03], material = "sand" },
           { radius = 0.003, position = [0.03, 0.0, 0.03601], material = "sand" }]
bonds = [{ materials = ["sand", "sand"], gap = 1e-5, normal_stiffness = 1e12, shear_stiffness = 1e12, tensile_strength = 1e9, shear_strength = 1e9 },
         { materials = ["sand", "steel"], to = "meshes", gap = 1e-5, normal_stiffness = 1e12, shear_stiffness = 1e12, tensile_strength = 1e9, shear_strength = 1e9 }]
loads = [{ lo = [-0.02, -0.02, 0.02], hi = [0.02, 0.02, 0.06], force = [0.0, 0.0, -1.0] }]
walls = [{ point = [0.0, 0.0, 0.08], normal = [0.0, 0.0, -1.0], material = "steel", start = "at_rest", velocity = [0.0, 0.0, -0.01] }]
stop = { kinetic_energy_below = 1e-9, penetration_peak = true }
"""


def test_the_scene_check_takes_every_shape_with_every_effect_and_stop(tmp_path):
    scene = tmp_path / "mixed.toml"
    scene.write_text(SCENE)
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "check", str(scene)], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "bonds" in done.stdout
