"""A drive's limit (motion.force_limit, dem_solver/drives.py) through the real CLI: a lid closing on a sphere that
rests on the floor, its drive limited to F, stops where the linear law's two equal contact forces reach F and holds
there for the rest of the run (the time it held: the run's end less the time to close the gap and the two
overlaps at its speed); the lid's work is the energy the contacts store plus what they dissipated. Without the
limit the lid drives on to where the run ends. The same lid as a rigid mesh, its drive limited in torque about
its centre (the origin, carried with it) with the sphere a lever arm L away, holds where the force reaches T/L."""
import csv
import math
import signal
import subprocess
import time

import meshio
import numpy as np
import pytest

from conftest import read_summary, run_cli

K, MASS, RADIUS, SPEED = 1.0e5, 0.01, 0.01, 0.01
GAP = 0.0005
END = 0.2
LIMIT = 40.0
DT = 2.0e-5

SCENE = f"""
[run]
end_time = {END}

[dem]
gravity = [0.0, 0.0, 0.0]
dt = {DT}

[[dem.materials]]
name = "steel"
density = {MASS / (4.0 / 3.0 * math.pi * RADIUS ** 3)!r}

[dem.contact]
law = "linear"
stiffness = {K}
restitution = 0.3

[[dem.spheres]]
position = [0.0, 0.0, {RADIUS}]
radius = {RADIUS}
material = "steel"

[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "steel"

[[dem.walls]]
point = [0.0, 0.0, {2.0 * RADIUS + GAP}]
normal = [0.0, 0.0, -1.0]
material = "steel"
motion = {{ velocity = [0.0, 0.0, {-SPEED}], force_limit = {LIMIT} }}

[coupling]
window = 1.0e-3

[output]
every = 0
"""


def _history(out):
    with open(out / "history.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_a_lid_on_a_load_cell_holds_at_its_force(tmp_path, write_scene):
    out = tmp_path / "limited"
    proc = run_cli("cosim", "run", str(write_scene(SCENE)), "--out", str(out), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    (drive,) = summary["drives"]
    assert drive["motion"] == "dem.walls[1].motion" and drive["force_limit"] == LIMIT and drive["held_now"]
    # at rest between floor and lid, the sphere's two equal contacts store f^2/k
    energy = summary["energy"]
    force = math.sqrt(energy["elastic"] * K)
    # at least the limit (a lid below it moves on), and at most what the sphere, moving at half the lid's speed
    # when the lid first holds, adds by running on into the floor: its momentum over the pinch's period
    assert LIMIT <= force <= LIMIT + 0.5 * SPEED * math.sqrt(2.0 * K * MASS)
    # the load cell reads the lid's last contact, which a wall's step (moved after its forces) leaves half a step
    # of closing from the energy's
    assert drive["force"] == pytest.approx(force, abs=K * SPEED * DT) and drive["torque"] == 0.0
    # the lid closed the gap and the two overlaps at its speed, and held for the rest of the run
    assert drive["held_time"] == pytest.approx(END - (GAP + 2.0 * force / K) / SPEED, abs=2.0 * DT)
    assert float(_history(out)[-1]["drive0_held_time"]) == drive["held_time"]
    # a held lid does no work: what it did is what the contacts store and took
    assert energy["work_of_walls_and_facets"] == pytest.approx(
        energy["elastic"] + energy["dissipated_in_contacts"] + energy["kinetic"], rel=1e-9)


def test_without_the_limit_the_lid_drives_on(tmp_path, write_scene):
    out = tmp_path / "free"
    scene = SCENE.replace(f", force_limit = {LIMIT}", "")
    proc = run_cli("cosim", "run", str(write_scene(scene)), "--out", str(out), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    assert "drives" not in summary
    # each contact's overlap is half the lid's travel past the touch
    overlap = (SPEED * END - GAP) / 2.0
    assert summary["energy"]["elastic"] == pytest.approx(K * overlap ** 2, rel=0.01)


ARM = 0.1


def _lid_mesh(path):
    """A square of two triangles facing down over the sphere at x = ARM, its diagonal clear of the contact."""
    a, y0, z = 0.05, 0.02, 2.0 * RADIUS + GAP
    corners = np.array([[ARM - a, y0 - a, z], [ARM + a, y0 - a, z], [ARM + a, y0 + a, z], [ARM - a, y0 + a, z]])
    meshio.write(path, meshio.Mesh(corners, [("triangle", np.array([[0, 2, 1], [0, 3, 2]]))]))
    return path


def test_a_mesh_on_a_torque_limit_holds_at_its_lever_s_force(tmp_path, write_scene):
    _lid_mesh(tmp_path / "lid.stl")
    torque_limit = LIMIT * ARM
    scene = SCENE.replace(f"position = [0.0, 0.0, {RADIUS}]", f"position = [{ARM}, 0.0, {RADIUS}]")
    lid_wall = scene[scene.index("[[dem.walls]]", scene.index("[[dem.walls]]") + 1):scene.index("[coupling]")]
    scene = scene.replace(lid_wall, f"""[[dem.meshes]]
file = "lid.stl"
material = "steel"
motion = {{ velocity = [0.0, 0.0, {-SPEED}], torque_limit = {torque_limit} }}

""")
    out = tmp_path / "mesh"
    proc = run_cli("cosim", "run", str(write_scene(scene)), "--out", str(out), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    (drive,) = summary["drives"]
    assert drive["motion"] == "dem.meshes[0].motion" and drive["torque_limit"] == torque_limit
    force = math.sqrt(summary["energy"]["elastic"] * K)
    # the lid's force is the contact's, its torque that force times the arm
    assert drive["force"] == pytest.approx(force, rel=1e-6)
    assert drive["torque"] == pytest.approx(force * ARM, rel=1e-6)
    assert torque_limit <= drive["torque"] <= torque_limit + 0.5 * SPEED * math.sqrt(2.0 * K * MASS) * ARM
    assert drive["held_time"] == pytest.approx(END - (GAP + 2.0 * force / K) / SPEED, abs=2.0 * DT)


def test_an_fe_tool_on_a_load_cell_holds_and_is_drawn_where_it_held(tmp_path, write_scene):
    """The FE body as the lid: the DEM holds its facets, and the FE solver draws the body where its motion has
    got to (the run's end less the time held), not where the clock alone would put it."""
    bottom = 2.0 * RADIUS + GAP
    lid_wall = SCENE[SCENE.index("[[dem.walls]]", SCENE.index("[[dem.walls]]") + 1):SCENE.index("[coupling]")]
    scene = SCENE.replace(lid_wall, f"""[fem]
order = 1
fixed = ["top"]
interface = "bottom"

[fem.mesh]
type = "block"
size = [0.06, 0.06, 0.02]
divisions = [2, 2, 1]
origin = [-0.025, -0.035, {bottom}]

[fem.material]
E = 210.0e9
nu = 0.3
rho = 7850.0

[fem.motion]
velocity = [0.0, 0.0, {-SPEED}]
force_limit = {LIMIT}

""").replace("[coupling]\n", '[coupling]\nmode = "one-way"\n').replace("every = 0", "every = 100")
    out = tmp_path / "fe"
    proc = run_cli("cosim", "run", str(write_scene(scene)), "--out", str(out), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    (drive,) = read_summary(out)["drives"]
    assert drive["motion"] == "fem.motion" and drive["held_now"]
    assert LIMIT <= drive["force"] <= LIMIT + 0.5 * SPEED * math.sqrt(2.0 * K * MASS)
    last = sorted(out.glob("fe_body_*.vtu"))[-1]
    lowest = meshio.read(last).points[:, 2].min()
    # a steel block under 40 N moves by nanometres of its own: where it is drawn is its motion's
    assert lowest == pytest.approx(bottom - SPEED * (END - drive["held_time"]), abs=1e-7)


def test_a_run_killed_while_its_drive_holds_resumes_bit_for_bit(tmp_path, write_scene):
    """Interrupted while the lid holds (its motion late by the time held) and resumed: the history as the run
    that went through gives it."""
    scene = write_scene(SCENE.replace("every = 0", "every = 0\ncheckpoint_every = 10"))
    reference = tmp_path / "reference"
    assert run_cli("cosim", "run", str(scene), "--out", str(reference), "--quiet", "--no-plots").returncode == 0
    out = tmp_path / "interrupted"
    pointer = out / "checkpoints" / "LATEST"
    master = subprocess.Popen(["cosim", "run", str(scene), "--out", str(out), "--quiet", "--no-plots"],
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    # the lid holds from about window 130 of 200
    deadline = time.monotonic() + 300
    while (not pointer.exists() or int(pointer.read_text().split("_")[1]) < 150) and master.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.02)
    master.send_signal(signal.SIGKILL)
    master.wait()
    assert not (out / "summary.json").exists(), "the run finished before it could be interrupted"
    resumed = run_cli("cosim", "run", str(scene), "--resume", str(out), "--quiet", "--no-plots")
    assert resumed.returncode == 0, resumed.stderr
    assert (out / "history.csv").read_text() == (reference / "history.csv").read_text()
    assert read_summary(out)["drives"] == read_summary(reference)["drives"]
