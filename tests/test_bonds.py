"""Parallel bonds between spheres (dem_solver/bonds.py, contacts/sphere_bond.py) against closed forms: one bond's
normal, shear, twisting and bending stiffness, its breaking at the tensile and the shear strength, an undamped
bonded pair keeping its energy, a bonded chain bending as an Euler-Bernoulli cantilever; a broken bond never
forms again, a checkpoint carries the bonds, and a scene without bonds has no bond arrays. A sphere glued to a
wall (`to = "walls"`) and loads (`dem.loads`) against the bond's closed forms and the impulse."""
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import CONFIGS
from dem_helpers import plate, solver, sphere
from dem_solver import bonds
from dem_solver.laws import table
from dem_solver.timestep import critical_dt

R = 0.01
KN, KS = 2.0e10, 1.0e10             # Pa/m
TENSILE, SHEAR = 2.0e6, 3.0e6       # Pa
DT = 1e-6
GAP = 1e-6                           # the spheres' surfaces apart at the start: no ordinary contact


def bond_spec(**extra) -> dict:
    return {"materials": ["default", "default"], "gap": 2 * GAP, "normal_stiffness": KN, "shear_stiffness": KS,
            "tensile_strength": TENSILE, "shear_strength": SHEAR, **extra}


def pair_scene(velocity_j=(0.0, 0.0, 0.0), omega_j=(0.0, 0.0, 0.0), kinematic=True, **bond) -> dict:
    contact = {"law": "linear", "stiffness": 1e4, "restitution": 0.5, "friction": 0.3}
    return {"gravity": [0.0, 0.0, 0.0], "dt": DT, "contact": contact, "cundall_damping": 0.0,
            "spheres": [sphere(R, (0.0, 0.0, 0.0), kinematic=kinematic),
                        sphere(R, (2 * R + GAP, 0.0, 0.0), velocity=velocity_j, kinematic=kinematic,
                               angular_velocity=list(omega_j))],
            "bonds": [bond_spec(**bond)]}


def area_inertia(r=R):
    return math.pi * r ** 2, math.pi * r ** 4 / 4.0


def test_one_bond_has_the_stiffness_its_area_and_inertia_give():
    """Sphere j (held) pulled along the bond, slid across it, twisted about it and bent about an axis across it:
    F_n = k_n A du, |F_s| = k_s A du_s, M_t = k_s J theta, |M_b| = k_n I theta, and the force on the other sphere
    is the bond's."""
    A, I = area_inertia()
    steps = 200
    cases = [((1e-3, 0.0, 0.0), (0.0, 0.0, 0.0)), ((0.0, 1e-3, 0.0), (0.0, 0.0, 0.0)),
             ((0.0, 0.0, 0.0), (0.05, 0.0, 0.0)), ((0.0, 0.0, 0.0), (0.0, 0.0, 0.05))]
    for v, w in cases:
        s = solver(pair_scene(v, w), steps * DT)
        s.advance(None)
        state = s.state["bond_state"][0]
        move, turn = np.array(v) * steps * DT, np.array(w) * steps * DT
        assert s.state["bond_intact"][0] == 1
        if v[0]:
            assert state[bonds.NORMAL_FORCE] == pytest.approx(-KN * A * move[0], rel=1e-12)
            np.testing.assert_allclose(s.state["sphere_force_last"][0], [KN * A * move[0], 0.0, 0.0], rtol=1e-12)
        if v[1]:
            # the normal tilts by move/2R: the shear spring turns with it
            shear = np.linalg.norm(state[bonds.SHEAR_FORCE:bonds.SHEAR_FORCE + 3])
            assert shear == pytest.approx(KS * A * move[1], rel=1e-6)
        if w[0]:
            assert state[bonds.TWIST] == pytest.approx(KS * 2 * I * turn[0], rel=1e-12)
        if w[2]:
            bending = state[bonds.BENDING:bonds.BENDING + 3]
            np.testing.assert_allclose(bending, [0.0, 0.0, KN * I * turn[2]], rtol=1e-12, atol=1e-12 * KN * I)


@pytest.mark.parametrize("kind", ["tension", "shear"])
def test_a_bond_breaks_at_its_strength(kind):
    """Stressed one step at a time in steps of 2e-7 of the strength: it breaks in the first step its stress
    reaches the strength (to 1e-6), becomes the pair's ordinary contact and is counted with its time."""
    A, _ = area_inertia()
    if kind == "tension":
        strength, stiffness, axis = TENSILE, KN, 0
    else:
        strength, stiffness, axis = SHEAR, KS, 1
    fine = 2e-7 * strength / (stiffness * DT)            # the speed of a stress step of 2e-7 of the strength
    coarse_steps = int(0.999 * strength / (stiffness * fine * DT * 1000))
    v = np.zeros(3)
    v[axis] = 1000 * fine
    s = solver(pair_scene(tuple(v)), coarse_steps * DT)
    s.advance(None)
    s.state["vel"][1] = v / 1000
    last = None
    for _ in range(20000):
        state = s.state["bond_state"][0].copy()
        s.advance(None, steps=1)
        if not s.state["bond_intact"][0]:
            break
        last = state
    assert not s.state["bond_intact"][0]
    before = s.state["bond_state"][0]
    assert np.all(before == 0.0)
    stress_last = (-last[bonds.NORMAL_FORCE] / A if kind == "tension"
                   else np.linalg.norm(last[bonds.SHEAR_FORCE:bonds.SHEAR_FORCE + 3]) / A)
    assert strength * (1 - 1e-6) < stress_last + 2e-7 * strength and stress_last < strength
    summary = s.bond_summary()
    assert summary["broken"] == 1 and summary["intact"] == 0
    assert summary["first_break_time"] == pytest.approx(s.time, abs=1e-12)


def test_a_broken_bond_never_forms_again():
    """Pulled apart until it breaks, then pushed back into contact: the bond stays broken, and the spheres are
    held apart by their ordinary contact only (repulsion, no pull)."""
    A, _ = area_inertia()
    s = solver(pair_scene((1.0, 0.0, 0.0)), 200 * DT)
    s.advance(None)
    assert s.bond_summary()["broken"] == 1
    s.state["vel"][1] = (-1.0, 0.0, 0.0)
    s.advance(None)
    s.advance(None)                                    # back through the start and into an overlap
    s.state["vel"][1] = (0.0, 0.0, 0.0)
    s.advance(None)                                    # held there: the contact's spring alone
    assert s.state["bond_intact"][0] == 0 and s.bond_summary()["broken"] == 1
    overlap = 2 * R - (s.state["pos"][1, 0] - s.state["pos"][0, 0])
    assert overlap > 0.0
    assert s.state["sphere_force_last"][0, 0] < 0.0     # pushed away from j, as by a contact
    assert abs(s.state["sphere_force_last"][0, 0]) == pytest.approx(1e4 * overlap, rel=1e-9)


def test_an_undamped_bonded_pair_keeps_its_energy():
    """Two free spheres on a bond, flung apart and spun against each other about it: over 20 periods of the
    normal mode the energy stays within 0.5 % of the start's. The energy at a step is the bond's at its positions
    plus the kinetic energy of the half-step velocities either side, m v- . v+ / 2 (leapfrog's time-centred
    measure, which the integrator keeps for a linear spring)."""
    scene = pair_scene((0.02, 0.0, 0.0), (30.0, 0.0, 0.0), kinematic=False)
    A, _ = area_inertia()
    mass = 4.0 / 3.0 * math.pi * R ** 3 * 2600.0
    inertia = 0.4 * mass * R ** 2
    period = 2 * math.pi / math.sqrt(KN * A / (mass / 2))
    dt = 0.05 * period
    scene["dt"] = dt
    steps = 10
    s = solver(scene, steps * dt)
    st = s.state
    start = s.kinetic_energy()
    energies = []
    for _ in range(40):
        s.advance(None, steps=steps - 1)
        v, w = st["vel"].copy(), st["omega"].copy()
        s.advance(None, steps=1)
        kinetic = 0.5 * mass * np.sum(v * st["vel"]) + 0.5 * inertia * np.sum(w * st["omega"])
        energies.append(kinetic + bonds.elastic_energy(st["bond_param"], st["bond_state"], st["bond_intact"]))
    assert s.state["bond_intact"][0] == 1
    assert s.time == pytest.approx(400 * dt) and 400 * dt > 20 * period
    assert max(abs(e - start) for e in energies) < 0.005 * start


def test_a_bonded_chain_bends_as_an_euler_bernoulli_cantilever():
    """21 spheres in a row bonded end to end, the first held, bending under their weight: the tip deflects as an
    Euler-Bernoulli cantilever of EI = k_n I L_s (L_s the spheres' spacing) under the spheres' weights, each a
    point load at its centre (sum of W x^2 (3L - x) / 6EI), within 0.05 % (measured 0.021 %)."""
    n, r = 21, 0.005
    _, I = area_inertia(r)
    kn = ks = 1.0e11
    spheres = [sphere(r, (2 * r * k, 0.0, 0.0), kinematic=(k == 0)) for k in range(n)]
    scene = {"gravity": [0.0, 0.0, -9.81], "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5},
             "cundall_damping": 0.7, "spheres": spheres,
             "bonds": [bond_spec(gap=1e-9, normal_stiffness=kn, shear_stiffness=ks, tensile_strength=1e12,
                                 shear_strength=1e12)]}
    s = solver(scene, 0.01)
    for _ in range(30):
        s.advance(None)
    assert len(s.state["bond_pair"]) == n - 1
    spacing = 2 * r
    length = spacing * (n - 1)
    EI = kn * I * spacing
    weight = 4.0 / 3.0 * math.pi * r ** 3 * 2600.0 * 9.81
    x = spacing * np.arange(1, n)
    expected = float(np.sum(weight * x ** 2 * (3 * length - x) / (6 * EI)))
    deflection = -s.state["pos"][-1, 2]
    assert deflection == pytest.approx(expected, rel=5e-4)
    assert s.kinetic_energy() < 1e-6 * weight * deflection


def glued_scene(load, velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), kinematic=False, wall_velocity=None):
    """A sphere glued by a bond to the wall x = 0 (its surface GAP in front), under a load at its centre."""
    wall = {"point": [0.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0], "material": "mount"}
    if wall_velocity is not None:
        wall["velocity"] = list(wall_velocity)
    scene = {"gravity": [0.0, 0.0, 0.0], "dt": DT, "cundall_damping": 0.7,
             "materials": [{"name": "bead", "density": 2600.0}, {"name": "mount"}],
             "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5, "friction": 0.3},
             "spheres": [sphere(R, (R + GAP, 0.0, 0.0), velocity=velocity, angular_velocity=list(omega),
                                kinematic=kinematic, material="bead")],
             "walls": [wall], "bonds": [bond_spec(materials=["bead", "mount"], to="walls")]}
    if load is not None:
        scene["loads"] = [{"lo": [0.0, -R, -R], "hi": [2 * R, R, R], "force": list(load)}]
    return scene


def test_a_bond_to_a_wall_has_the_stiffness_of_its_area_and_inertia():
    """A sphere moved away from the wall it is glued to, or turned against it, feels the bond of a pair with the
    wall as its j: F_n = k_n A du, |M_b| = k_n I theta; the wall feels the opposite force. Moving the wall instead
    of the sphere gives the same force."""
    A, I = area_inertia()
    steps = 200
    move = 1e-3 * steps * DT
    s = solver(glued_scene(None, velocity=(1e-3, 0.0, 0.0), kinematic=True), steps * DT)
    s.advance(None)
    assert s.state["bond_pair"].tolist() == [[0, -1]]
    np.testing.assert_allclose(s.state["sphere_force_last"][0], [-KN * A * move, 0.0, 0.0], rtol=1e-12)
    np.testing.assert_allclose(s.state["wall_force_last"][0], [KN * A * move, 0.0, 0.0], rtol=1e-12)
    s = solver(glued_scene(None, kinematic=True, wall_velocity=(-1e-3, 0.0, 0.0)), steps * DT)
    s.advance(None)
    np.testing.assert_allclose(s.state["sphere_force_last"][0], [-KN * A * move, 0.0, 0.0], rtol=1e-9)
    s = solver(glued_scene(None, omega=(0.0, 0.0, 0.05), kinematic=True), steps * DT)
    s.advance(None)
    bending = s.state["bond_state"][0, bonds.BENDING:bonds.BENDING + 3]
    np.testing.assert_allclose(bending, [0.0, 0.0, -KN * I * 0.05 * steps * DT], rtol=1e-12)


def test_a_sphere_glued_to_a_wall_under_a_load_comes_to_rest_where_the_bond_says():
    """A free sphere glued to a wall, loaded at its centre: pulled off the wall it stops at F / k_n A; pushed
    along the wall, at F / k_s A + F a^2 / k_n I, the shear spring's and the bending's share (a the bond centre's
    arm from the sphere's centre), and the wall holds the load."""
    A, I = area_inertia()
    arm = R + GAP / 2
    for load, expected in (((5.0, 0.0, 0.0), 5.0 / (KN * A)),
                           ((0.0, 5.0, 0.0), 5.0 / (KS * A) + 5.0 * arm ** 2 / (KN * I))):
        s = solver(glued_scene(load), 4000 * DT)
        for _ in range(5):
            s.advance(None)
        axis = int(np.argmax(load))
        assert s.state["pos"][0, axis] - [R + GAP, 0.0, 0.0][axis] == pytest.approx(expected, rel=1e-4)
        np.testing.assert_allclose(s.state["wall_force_last"][0], load, rtol=1e-4, atol=1e-4)
        assert s.bond_summary()["broken"] == 0


def test_a_ramped_load_moves_a_free_sphere_as_its_impulse_says():
    """A free sphere in empty space under a load ramped over T: x(t) = F t^3 / (6 m T) while it ramps."""
    scene = glued_scene((2.0, 0.0, 0.0))
    del scene["bonds"], scene["walls"]
    scene["cundall_damping"] = 0.0
    ramp = 2000 * DT
    scene["loads"][0]["ramp"] = ramp
    s = solver(scene, 1000 * DT)
    s.advance(None)
    s.advance(None)
    mass = 4.0 / 3.0 * math.pi * R ** 3 * 2600.0
    t = 2000 * DT
    assert s.state["pos"][0, 0] - (R + GAP) == pytest.approx(2.0 * t ** 3 / (6 * mass * ramp), rel=2e-3)
    state = s.load_states()[0]
    assert state["force"][0] == pytest.approx(2.0 * (t - DT) / ramp)
    assert state["displacement"][0] == pytest.approx(s.state["pos"][0, 0] - (R + GAP))


def test_checkpoint_and_resume_carry_the_bonds_bit_for_bit():
    scene = pair_scene((0.02, 0.0, 0.0), (30.0, 0.0, 0.0), kinematic=False)
    scene["dt"] = 2e-6
    s = solver(scene, 1e-4)
    s.advance(None)
    s.checkpoint()
    s.advance(None)
    s.advance(None)
    after = {k: s.state[k].copy() for k in ("pos", "vel", "omega", "bond_state", "bond_intact")}
    s.restore()
    s.advance(None)
    s.advance(None)
    for key, value in after.items():
        assert np.array_equal(s.state[key], value), key


def test_bonds_are_only_where_the_scene_asks():
    """Without dem.bonds there are no bond rows; with them, only pairs of the bonded materials within the gap,
    and the critical step accounts for the bonds' stiffness."""
    plain = pair_scene()
    del plain["bonds"]
    s = solver(plain, 10 * DT)
    assert s.state["bond_pair"].shape == (0, 2) and s.bond_summary() is None
    far = pair_scene(gap=0.5 * GAP)
    assert len(solver(far, 10 * DT).state["bond_pair"]) == 0
    from cosim_common.scene import build
    from cosim_common.scene.dem import DemSpec
    with_bonds, without = build(DemSpec, pair_scene(), "dem"), build(DemSpec, plain, "dem")
    assert critical_dt(with_bonds, table.build(with_bonds)) < critical_dt(without, table.build(without))


@pytest.mark.parametrize("sets, message", [
    (["dem.bonds.0.tensile_strength=0.0"], "dem.bonds[0].tensile_strength"),
    (["dem.bonds.0.shear_stiffness=-1.0"], "dem.bonds[0].shear_stiffness"),
    (["dem.bonds.0.radius_fraction=1.5"], "dem.bonds[0].radius_fraction"),
    (["dem.bonds.0.materials=[\"default\", \"granite\"]"], "dem.bonds[0].materials = 'granite' is not a material"),
    (['dem.bonds.0.to="walls"'], "dem.bonds[0].materials[1] = 'default' is the material of no dem.walls entry"),
    (['dem.bonds.0.to="glue"'], "dem.bonds[0].to"),
    (['dem.loads=[{lo = [0, 0, 0], hi = [1, 1, 0], force = [0, 0, 1]}]'], "dem.loads[0].hi must be above"),
    (['dem.loads=[{lo = [0, 0, 0], hi = [1, 1, 1], force = [0, 0, 1], ramp = -1.0}]'], "dem.loads[0].ramp"),
])
def test_bad_bonds_are_one_line_errors(tmp_path, sets, message):
    scene = tmp_path / "bonded.toml"
    scene.write_text((CONFIGS / "sphere_on_plate.toml").read_text() + """
[[dem.bonds]]
materials = ["default", "default"]
gap = 0.001
normal_stiffness = 1.0e10
shear_stiffness = 1.0e10
tensile_strength = 1.0e6
shear_strength = 1.0e6
""")
    args = [a for s in sets for a in ("--set", s)]
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "check", str(scene), *args],
                          capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and message in lines[0], done.stderr


HANGING = """
[run]
end_time = 0.02

[dem]
gravity = [0.0, 0.0, -9.81]
cundall_damping = 0.5
{spheres}
[[dem.bonds]]
materials = ["default", "default"]
gap = 1.0e-6
normal_stiffness = 1.0e11
shear_stiffness = 1.0e11
tensile_strength = {tensile}
shear_strength = 1.0e9

[dem.contact]
law = "linear"
stiffness = 1.0e4
restitution = 0.5
friction = 0.3

[coupling]
window = 1.0e-3

[output]
every = 10
"""


@pytest.mark.parametrize("tensile", [1.0e9, 2.0e3])
def test_a_bonded_chain_through_the_cli(tmp_path, tensile):
    """Ten spheres bonded in a row, the first held, through the real CLI: strong bonds all hold and are written as
    nine lines; weak ones (2 kPa: the root's bending stress under the chain's weight is well above) break, and
    summary.json says how many and when the first did."""
    from conftest import read_summary, run_cli
    import meshio
    spheres = "".join(f"\n[[dem.spheres]]\nradius = 0.005\ndensity = 2600.0\nposition = [{0.01 * k}, 0.0, 0.1]\n"
                      + ("kinematic = true\n" if k == 0 else "") for k in range(10))
    path = tmp_path / "chain.toml"
    path.write_text(HANGING.format(spheres=spheres, tensile=tensile))
    proc = run_cli("cosim", "run", str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(tmp_path / "out")
    lines = meshio.read(sorted((tmp_path / "out").glob("dem_*_bonds.vtu"))[-1])
    assert summary["bonds"]["count"] == 9 and len(lines.cells[0].data) == 9
    if tensile > 1e6:
        assert summary["bonds"]["broken"] == 0 and summary["bonds"]["first_break_time"] is None
        assert np.all(lines.cell_data["intact"][0] == 1.0)
        assert lines.cell_data["tensile_stress"][0].max() > 0.0
    else:
        broken = summary["bonds"]["broken"]
        assert broken > 0 and broken == 9 - summary["bonds"]["intact"]
        assert 0.0 < summary["bonds"]["first_break_time"] < 0.02
        assert (lines.cell_data["intact"][0] == 0.0).sum() == broken


GLUED = {"materials": ["default", "default"], "to": "meshes", "gap": 1e-5, "normal_stiffness": 1e10,
         "shear_stiffness": 5e9, "tensile_strength": 1e9, "shear_strength": 1e9}


def _glued(pull, **bond):
    r = 0.005
    dem = {"gravity": [0.0, 0.0, 0.0], "cundall_damping": 0.7, "bonds": [{**GLUED, **bond}],
           "contact": {"law": "linear", "stiffness": 1e5, "restitution": 0.5},
           "spheres": [sphere(r, (0.013, 0.007, r + 5e-6))],
           "loads": [{"lo": [-0.1, -0.1, 0.0], "hi": [0.1, 0.1, 0.1], "force": [0.0, 0.0, pull]}]}
    s = solver(dem, 2e-3, facets=plate(4, 4, (-0.05, -0.05), (0.05, 0.05)))
    z0 = s.state["pos"][0, 2]
    for _ in range(20):
        s.advance(None)
    return s, z0, r


def test_a_sphere_glued_to_a_tool_s_facets_hangs_on_its_bond_and_the_tool_carries_the_pull():
    pull = 1.0
    s, z0, r = _glued(pull)
    assert len(s.state["bond_pair"]) == 1 and s.state["bond_pair"][0, 1] < 0
    stiffness = GLUED["normal_stiffness"] * math.pi * r ** 2
    assert s.state["pos"][0, 2] - z0 == pytest.approx(pull / stiffness, rel=1e-3)
    # the bond's reaction reaches the facets' vertices as a contact's would: the tool carries the pull
    assert s.vertex_force_last[:, 2].sum() == pytest.approx(pull, rel=1e-6)
    assert s.bond_summary()["intact"] == 1


def test_a_pull_beyond_the_glue_s_strength_tears_the_sphere_off_the_tool():
    r = 0.005
    strength = 0.5 / (math.pi * r ** 2)   # a pull of 0.5 N breaks it
    s, z0, _ = _glued(1.0, tensile_strength=strength)
    assert s.bond_summary()["broken"] == 1
    assert s.state["pos"][0, 2] - z0 > 1e-3 and abs(s.vertex_force_last[:, 2].sum()) < 1e-12
