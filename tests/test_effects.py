"""Only the effects a scene calls for: for each effect, switching it off removes its work (the kernel is not
called, the arrays are not allocated, the process does not start, no messages are sent) and changes nothing
else in the results where the effect was inactive anyway. `cosim check` prints the same effects the solvers
report having built."""
import csv

import numpy as np
import pytest

from conftest import read_summary, run_cli
from cosim.pipeline import LABELS, resolved_effects
from cosim.scene import load_scene
from dem_solver.preflight import Preflight
from dem_helpers import plate, solver, sphere

# ---------------------------------------------------------------- DEM effects, in memory

WINDOW = 1e-3


def stacked_drop(**dem):
    """Two spheres stacked on one vertical line, dropped onto a facet plate lying on a floor wall: every
    contact (sphere-sphere, sphere-facet, sphere-wall) is purely normal, so friction, rolling resistance and
    rotation have nothing to act on."""
    spec = {"gravity": [0.0, 0.0, -9.81],
            "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5, "friction": 0.5,
                        "rolling_friction": 0.1},
            "spheres": [sphere(0.01, (0.5, 0.5, 0.012)), sphere(0.01, (0.5, 0.5, 0.033))],
            "walls": [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]}
    for key, value in dem.items():
        if key == "contact":
            spec["contact"] = {**spec["contact"], **value}
        else:
            spec[key] = value
    return solver(spec, WINDOW, facets=plate(4, 4))


def indenter(**dem):
    """A kinematic sphere driven into a floor wall: gravity and damping do not move it."""
    spec = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3,
            "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5},
            "spheres": [sphere(0.01, (0.5, 0.5, 0.0105), velocity=(0.0, 0.0, -0.01), kinematic=True)],
            "walls": [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]}
    spec.update(dem)
    return solver(spec, WINDOW)


def history(s, windows=60):
    rows = []
    for _ in range(windows):
        facet = s.advance(None)
        st = s.state
        rows.append(np.concatenate([st["pos"].ravel(), st["vel"].ravel(), st["wall_force_last"].ravel(),
                                    facet.sum(axis=0)]))
    return np.array(rows)


def test_the_drop_touches_everything():
    s = stacked_drop()
    h = history(s)
    assert np.abs(h[:, -3:]).max() > 0 and np.abs(h[:, 12:15]).max() > 0  # facets and wall loaded
    assert len(s.state["pair_i"]) > 0 and len(s.state["cand_facet"]) > 0 and len(s.state["wcand_wall"]) > 0


def test_friction_off_allocates_no_tangential_history_and_changes_nothing_else():
    on, off = stacked_drop(), stacked_drop(contact={"friction": 0.0})
    h_on, h_off = history(on), history(off)
    assert on.effects()["friction"] and not off.effects()["friction"]
    assert on.tangential_history_rows() > 0
    assert off.tangential_history_rows() == 0
    assert all(off.state[k].shape == (0, 3) for k in ("hist_ss", "hist_sf", "hist_sw"))
    np.testing.assert_array_equal(h_on, h_off)


def test_rolling_resistance_off_skips_its_kernel_and_changes_nothing_else():
    on, off = stacked_drop(), stacked_drop(contact={"rolling_friction": 0.0})
    h_on, h_off = history(on), history(off)
    # the compiled contact kernels call the rolling-torque kernel only under this flag
    assert on.rolling and not off.rolling
    assert not off.effects()["rolling_resistance"]
    np.testing.assert_array_equal(h_on, h_off)


def test_rotation_off_keeps_the_particles_from_turning_and_changes_nothing_else():
    on, off = stacked_drop(), stacked_drop(rotation=False)
    h_on, h_off = history(on), history(off)
    assert not off.effects()["rotation"]
    np.testing.assert_array_equal(h_on, h_off)
    assert not off.state["omega"].any()


def test_rotation_off_is_felt_where_torques_act():
    """A sphere sliding with friction starts to roll, unless rotation is off."""
    spheres = [sphere(0.01, (0.5, 0.5, 0.0099), velocity=(0.5, 0.0, 0.0))]
    on, off = stacked_drop(spheres=spheres), stacked_drop(spheres=spheres, rotation=False)
    history(on, 20), history(off, 20)
    assert np.abs(on.state["omega"]).max() > 1.0
    assert not off.state["omega"].any()


def test_gravity_and_damping_off_change_nothing_where_nothing_is_free():
    base = history(indenter())
    for off in ({"gravity": [0.0, 0.0, 0.0]}, {"cundall_damping": 0.0}):
        s = indenter(**off)
        np.testing.assert_array_equal(history(s), base)
        key = "gravity" if "gravity" in off else "damping"
        assert not s.effects()[key] and indenter().effects()[key]
    assert np.abs(base[:, 6:9]).max() > 0  # the wall is loaded


# ---------------------------------------------------------------- FE body, FE dynamics, two-way: processes

def test_a_static_tool_assembles_no_mass_matrix(monkeypatch):
    from fem_helpers import fem_spec
    from fem_solver import assembly
    from fem_solver.body import ElasticBody
    calls = []
    original = assembly.ElasticityAssembler.mass
    monkeypatch.setattr(assembly.ElasticityAssembler, "mass", lambda self, rho: calls.append(rho) or
                        original(self, rho))
    mesh = {"type": "block", "size": [0.1, 0.1, 0.02], "divisions": [2, 2, 1]}
    static = ElasticBody(fem_spec(order=1, mesh=mesh))
    assert not calls and not static.system.dynamic
    dynamic = ElasticBody(fem_spec(order=1, mesh=mesh, dynamics={"enabled": True}), window=1e-3)
    assert calls == [7850.0] and dynamic.system.dynamic


SCENE = """
[run]
end_time = 0.03

[dem]
gravity = [0.0, 0.0, -9.81]

[dem.contact]
law = "linear"
stiffness = 1.0e4
restitution = 0.5

[[dem.spheres]]
radius = 0.01
density = 2600.0
position = [0.05, 0.05, 0.013]

[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"""

# An FE block below the floor wall: it is never touched, so the tool changes nothing in the particles' motion.
FE_BODY = """
[fem]
order = 1

[fem.mesh]
type = "block"
size = [0.1, 0.1, 0.02]
divisions = [2, 2, 1]
origin = [0.0, 0.0, -0.05]

[fem.material]
E = 2.0e11
nu = 0.3
"""

COUPLING = """
[coupling]
mode = "one-way"
window = 2.0e-3
exchange_every = 1
"""


def history_csv(out):
    with open(out / "history.csv") as f:
        return [{k: v for k, v in row.items()} for row in csv.DictReader(f)]


def effects_printed(scene_path):
    proc = run_cli("cosim", "check", str(scene_path))
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)
    on = [e.strip() for e in lines["effects on"].split(",")] if lines["effects on"] != "none" else []
    return {key: LABELS[key] in on for key in LABELS}, lines["processes"], lines.get("fem solver", "")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("effects")
    scenes = {"rigid, no FE body": SCENE + COUPLING,
              "one-way": SCENE + FE_BODY + COUPLING,
              "two-way": SCENE + FE_BODY + COUPLING.replace("one-way", "two-way-explicit"),
              "one-way, tool inertia": SCENE + FE_BODY.replace("[fem.mesh]", "[fem.dynamics]\nenabled = true\n\n"
                                                              "[fem.mesh]") + COUPLING}
    out = {}
    for name, text in scenes.items():
        path = base / (name.replace(" ", "_").replace(",", "") + ".toml")
        path.write_text(text)
        proc = run_cli("cosim", "run", str(path), "--out", str(base / path.stem), "--quiet", "--no-plots")
        assert proc.returncode == 0, proc.stderr
        out[name] = {"path": path, "dir": base / path.stem, "summary": read_summary(base / path.stem),
                     "history": history_csv(base / path.stem), "check": effects_printed(path)}
    return out


def test_no_fe_body_starts_no_fem_process_and_changes_nothing_else(runs):
    rigid, one_way = runs["rigid, no FE body"], runs["one-way"]
    assert rigid["summary"]["processes"] == ["dem-solver"]
    import json
    assert list(json.loads((rigid["dir"] / "manifest.json").read_text())["processes"]) == ["dem"]
    assert not (rigid["dir"] / "logs" / "fem.log").exists() and not list(rigid["dir"].glob("fe_body*"))
    assert "fem" not in rigid["summary"]
    assert one_way["summary"]["processes"] == ["dem-solver", "fem-solver"]
    # the same physics; only a tool has a torque to report (it sees none here: nothing touches it)
    tool_only = ("tool_torque_x", "tool_torque_y", "tool_torque_z")
    assert all(float(row[k]) == 0.0 for row in one_way["history"] for k in tool_only)
    assert rigid["history"] == [{k: v for k, v in row.items() if k not in tool_only} for row in one_way["history"]]


def test_one_way_sends_no_displacements_and_two_way_changes_nothing_where_the_tool_is_not_loaded(runs):
    one_way, two_way = runs["one-way"], runs["two-way"]
    assert one_way["summary"]["coupling"]["displacement_messages"] == 0
    windows = two_way["summary"]["coupling"]["windows"]
    assert two_way["summary"]["coupling"]["displacement_messages"] == windows - 1
    # two-way adds the facets' largest displacement to the history: nothing, the tool not loaded
    assert all(float(r.pop("facet_displacement_max")) == 0.0 for r in two_way["history"])
    assert one_way["history"] == two_way["history"]


def test_tool_inertia_off_is_a_static_analysis_and_changes_nothing_else(runs):
    static, dynamic = runs["one-way"], runs["one-way, tool inertia"]
    assert static["summary"]["fem"]["analysis"] == "static"
    assert dynamic["summary"]["fem"]["analysis"] == "dynamic"
    assert static["history"] == dynamic["history"]
    assert static["summary"]["fem"]["max_displacement"] == dynamic["summary"]["fem"]["max_displacement"] == 0.0


def test_check_prints_the_effects_the_solvers_built(runs):
    for name, r in runs.items():
        printed, processes, fem_solver = r["check"]
        s = r["summary"]
        assert processes == ", ".join(s["processes"]), name
        built = dict(s["dem"]["effects"])
        built["deformable_tool"] = "fem" in s
        built["tool_inertia"] = s.get("fem", {}).get("analysis") == "dynamic"
        built["two_way_feedback"] = s["coupling"]["displacement_messages"] > 0
        assert printed == built, name
        scene = load_scene(r["path"])
        assert printed == resolved_effects(scene, Preflight(scene.dem)), name
        assert s["dem"]["tangential_history_rows"] == 0  # frictionless scene
        if "fem" in s:
            assert ("the mass matrix is assembled" in fem_solver) == built["tool_inertia"], name
