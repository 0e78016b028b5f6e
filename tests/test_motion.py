"""Prescribed rigid motion of meshes and walls (cosim_common/scene/motion.py, the steppers' placement): closed
forms of a rotation, an oscillation and a motion table, a body carried by a turntable, and bad input."""
import itertools
import math
import subprocess
import sys

import meshio
import numpy as np
import pytest

from conftest import CONFIGS
from cosim_common.scene import SceneError, build
from cosim_common.scene.dem import MeshSpec
from cosim_common.scene.motion import MotionSpec, RigidMotion
from dem_helpers import solver, sphere

OMEGA = np.array([0.3, -0.2, 1.1])


def table_file(path, times, positions, rotvecs=None, quaternions=None):
    names = ["time", "x", "y", "z"] + (["rx", "ry", "rz"] if rotvecs is not None else ["qw", "qx", "qy", "qz"])
    rows = np.c_[times, positions, rotvecs if rotvecs is not None else quaternions]
    np.savetxt(path, rows, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return str(path)


def test_a_table_of_a_constant_rotation_is_that_rotation_to_round_off(tmp_path):
    knots = np.linspace(0.0, 2.0, 9)
    path = table_file(tmp_path / "spin.csv", knots, np.outer(knots, [0.1, 0.0, -0.05]), np.outer(knots, OMEGA))
    table = RigidMotion(build(MotionSpec, {"table": path, "center": [0.2, 0.0, 0.1]}, "motion"))
    spin = RigidMotion(build(MotionSpec, {"angular_velocity": OMEGA.tolist(), "velocity": [0.1, 0.0, -0.05],
                                          "center": [0.2, 0.0, 0.1]}, "motion"))
    times = np.linspace(0.0, 2.0, 101)
    for a, b in zip(table.at(times), spin.at(times)):
        np.testing.assert_allclose(a, b, atol=1e-13)


def test_a_table_s_velocities_are_the_derivatives_of_its_pose(tmp_path):
    knots = np.linspace(0.0, 1.0, 11)
    angle = 0.8 * np.sin(3.0 * knots)
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    half = 0.5 * angle
    quaternions = np.c_[np.cos(half), np.outer(np.sin(half), axis)]
    path = table_file(tmp_path / "wobble.csv", knots, np.c_[knots ** 2, np.sin(knots), 0 * knots],
                      quaternions=quaternions)
    motion = RigidMotion(build(MotionSpec, {"table": path}, "motion"))
    t, h = np.array([0.37, 0.61]), 1e-6
    (r0, d0, v0, w0), (r1, d1, _, _) = motion.at(t), motion.at(t + h)
    np.testing.assert_allclose((d1 - d0) / h, v0, rtol=1e-5, atol=1e-6)
    spin = np.einsum("nij,nkj->nik", r1, r0)                  # R(t + h) R(t)^T = I + h [omega]x
    np.testing.assert_allclose(np.c_[spin[:, 2, 1], spin[:, 0, 2], spin[:, 1, 0]] / h, w0, rtol=1e-4, atol=1e-5)
    # at the knots the rotation is the table's
    r, _, _, _ = motion.at(knots[[3, 7]])
    np.testing.assert_allclose(np.arccos((np.trace(r, axis1=1, axis2=2) - 1) / 2), np.abs(angle[[3, 7]]),
                               atol=1e-12)


def test_an_oscillating_wall_moves_with_its_amplitude_and_phase():
    amplitude, frequency, phase = np.array([0.0, 0.002, 0.005]), 5.0, 0.7
    dem = {"gravity": [0.0, 0.0, 0.0], "contact": {"law": "linear", "stiffness": 1e5},
           "materials": [{"name": "default", "density": 2600.0}],
           "spheres": [sphere(0.01, [0.0, 0.0, 0.5])],
           "walls": [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0],
                      "motion": {"oscillation": {"amplitude": amplitude.tolist(), "frequency": frequency,
                                                 "phase": phase}}}]}
    s = solver(dem, 1e-3)
    for _ in range(137):
        s.advance(None)
    t = s.time
    expected = amplitude * (math.sin(2 * math.pi * frequency * t + phase) - math.sin(phase))
    np.testing.assert_allclose(s.state["wall_point"][0], expected, atol=1e-15)


def turntable(tmp_path, n=24, radius=0.4):
    """A disc of facets about the z axis, z = 0, normals up."""
    angles = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    points = np.r_[[[0.0, 0.0, 0.0]], np.c_[radius * np.cos(angles), radius * np.sin(angles), np.zeros(n)]]
    cells = [[0, 1 + i, 1 + (i + 1) % n] for i in range(n)]
    path = tmp_path / "turntable.obj"
    meshio.write(path, meshio.Mesh(points, [("triangle", np.array(cells))]))
    return str(path)


def test_a_polyhedron_on_a_turntable_is_carried_at_omega_cross_r(tmp_path):
    half, kn, rho, omega = 0.03, 5e10, 2700.0, 1.5
    cube = [list(p) for p in itertools.product((-half, half), repeat=3)]
    mass = rho * (2 * half) ** 3
    sink = mass * 9.81 / (kn * (2 * half) ** 2)
    r0 = np.array([0.2, 0.05, half - sink])
    dem = {"gravity": [0.0, 0.0, -9.81], "dt_safety": 0.4, "cundall_damping": 0.0,
           "contact": {"law": "volumetric", "volumetric_stiffness": kn, "tangential_stiffness": 1e9,
                       "friction_angle": 0.5},
           "materials": [{"name": "default", "density": rho}],
           "polyhedra": [{"vertices": cube, "position": r0.tolist()}],
           "meshes": [{"file": turntable(tmp_path), "motion": {"angular_velocity": [0.0, 0.0, omega]}}]}
    s = solver(dem, 2e-3)
    # omega^2 r = 0.46 m/s^2 against g tan 0.5 = 5.4: it sticks, once it has caught up with the table
    for _ in range(500):
        s.advance(None)
    t, pos, vel = s.time, s.state["p_pos"][0], s.state["p_vel"][0]
    carried = np.cross([0.0, 0.0, omega], pos)
    np.testing.assert_allclose(vel[:2], carried[:2], rtol=0, atol=0.01 * np.linalg.norm(carried))
    assert np.hypot(*pos[:2]) == pytest.approx(np.hypot(*r0[:2]), rel=0.01)
    turned = math.atan2(pos[1], pos[0]) - math.atan2(r0[1], r0[0])
    lag = omega * t - turned                                   # what it slid while it caught up
    assert 0.0 < lag < 0.1
    # and it turns with the table: its orientation at the table's rate (the yaw of its x axis)
    def yaw():
        q = s.state["p_quat"][0]
        return math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
    before, start = yaw(), s.time
    for _ in range(50):
        s.advance(None)
    assert math.remainder(yaw() - before, 2 * math.pi) == pytest.approx(omega * (s.time - start), rel=0.02)


def test_a_sphere_stuck_on_a_turntable_keeps_its_radius(tmp_path):
    """A sphere that cannot turn (rotation off) carried by a turntable of facets at omega = 1.5 rad/s, 0.2 m out,
    on the radial edge two facets share: friction holds it on its circle. Its mean radius over a turn stays put
    to 1e-7 m a turn at the default step (measured 1.2e-11 m, 6.4e-12 m at half the step); a contact that compared the sphere's leapfrog
    velocity with the table's at the step (not at the half step) let it creep inwards at omega^2 r dt / 2,
    8.6e-5 m a turn here, and one that lost the shear spring when the lists were rebuilt as the contact passed
    the edge let it creep outwards, 5e-6 m a turn."""
    radius, rho, k, omega, r0 = 0.02, 2600.0, 1e6, 1.5, 0.2
    mass = rho * 4 / 3 * math.pi * radius ** 3
    dem = {"gravity": [0.0, 0.0, -9.81], "rotation": False, "cundall_damping": 0.0,
           "contact": {"law": "linear", "stiffness": k, "friction": 0.5},
           "materials": [{"name": "default", "density": rho}],
           "spheres": [sphere(radius, [r0, 0.0, radius - mass * 9.81 / k], rho, (0.0, omega * r0, 0.0))],
           "meshes": [{"file": turntable(tmp_path), "motion": {"angular_velocity": [0.0, 0.0, omega]}}]}
    default_dt, period, per_window = solver(dem, 0.01).dt, 2 * math.pi / omega, 16
    steps = round(period / default_dt / per_window) * per_window        # whole windows a turn, at the default step
    dem["dt"] = period / steps
    s = solver(dem, per_window * dem["dt"])
    means = []
    for _ in range(2):
        # the mean over a turn: the tangential spring rings (1.4e-7 m) from the start, unstretched
        radii = []
        for _ in range(steps // per_window):
            s.advance(None)
            radii.append(math.hypot(*s.state["pos"][0, :2]))
        means.append(np.mean(radii))
    assert abs(means[1] - means[0]) < 1e-7
    # it sits out by the stretch of the spring that holds it, m omega^2 r / k_t with k_t = 2/7 k
    assert means[1] - r0 == pytest.approx(mass * omega ** 2 * r0 / (2 / 7 * k), rel=0.05)


@pytest.mark.parametrize("motion, message", [
    ({"center": [0.0, 0.0, 0.1]}, "motion.center is the centre of a rotation: give"),
    ({"table": "missing.csv"}, "motion.table: motion table"),
    ({"table": "NOT_INCREASING", "velocity": [1.0, 0.0, 0.0]}, "motion.table is the whole motion: leave out"),
    ({"table": "NOT_INCREASING"}, "time must increase from row to row"),
    ({"table": "NO_Z"}, "has no column 'z'"),
])
def test_bad_motion_is_a_scene_error_naming_its_key(tmp_path, motion, message):
    tables = {"NOT_INCREASING": "time,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n1,0,0,0,0,0,0\n",
              "NO_Z": "time,x,y,rx,ry,rz\n0,0,0,0,0,0\n1,0,0,0,0,0\n"}
    if motion.get("table") in tables:
        path = tmp_path / "table.csv"
        path.write_text(tables[motion["table"]])
        motion = {**motion, "table": str(path)}
    with pytest.raises(SceneError, match="^dem.meshes\\[0\\].motion"):
        try:
            build(MeshSpec, {"file": "tool.stl", "motion": motion}, "dem.meshes[0]")
        except SceneError as exc:
            assert message in str(exc), str(exc)
            raise


@pytest.mark.parametrize("sets, message", [
    (["dem.walls.0.velocity=[0.0, 0.0, 0.0]", "dem.walls.0.motion.angular_velocity=[0.0, 0.0, 1.0]"],
     "dem.walls[0].motion turns the wall"),
    (["dem.walls.0.motion.velocity=[0.0, 0.0, -0.1]"], "dem.walls[0].velocity and dem.walls[0].motion both"),
    (["fem.motion.angular_velocity=[0.0, 0.0, 200.0]"], "fem.motion.angular_velocity turns the FE body 2 rad"),
])
def test_motions_a_body_cannot_take_are_one_line_errors(sets, message):
    args = [a for s in sets for a in ("--set", s)]
    done = subprocess.run([sys.executable, "-m", "cosim.cli", "check", str(CONFIGS / "press.toml"), *args],
                          capture_output=True, text=True, timeout=120)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and message in lines[0], done.stderr


def test_facets_far_apart_do_not_overflow_the_facet_grid():
    """A tool of small facets beside one far away (`cosim warmup`'s stand-in for an FE body far off): the
    grid's cell count, 1e24 at the tool's cell size, is counted without overflowing."""
    from dem_helpers import plate
    from dem_solver import collider
    verts, tri = plate(10, 10, (-0.15, -0.15), (0.15, 0.15))
    far = np.array([[1e6, 1e6, 1e6], [3e6, 1e6, 1e6], [1e6, 3e6, 1e6]])
    verts, tri = np.r_[verts, far], np.r_[tri, [[len(verts), len(verts) + 1, len(verts) + 2]]]
    start, facets = collider.build_facet_candidates(None, np.array([[0.01, 0.02, 0.004]]), np.array([0.005]), verts,
                                                    tri, 0.01, 0.001, 0)
    near = facets[start[0]:start[1]]
    assert len(near) > 0 and np.all(near < len(tri) - 1)
