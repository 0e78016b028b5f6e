"""The FE body in its moving frame (issue 15, part 2): the DEM turns the coupling's forces into the body's axes at
each step, the FE body's frame loads under fem.dynamics against closed forms (a spinning bar's centrifugal
stress, the rigid-body sums of the four frame loads), and, through the real CLI in each coupling mode, a plate
swung about a held sphere is loaded as the plate at rest under that sphere spinning the other way."""
import json
import math

import meshio
import numpy as np
import pytest

from conftest import run_cli
from cosim_common.scene import FemSpec, build
from cosim_common.scene.motion import MotionSpec, RigidMotion
from dem_helpers import plate, solver, sphere
from fem_solver.body import ElasticBody
from fem_solver.frame import MovingFrame

RADIUS, DELTA, DT = 0.01, 2e-6, 1e-5


def turn_about_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_frame_rates_are_the_derivatives_of_the_pose(tmp_path):
    """The body-frame acceleration, angular velocity and angular acceleration of a table and of an oscillating
    spin, against finite differences of the pose the DEM places the body with."""
    knots = np.linspace(0.0, 1.0, 11)
    path = tmp_path / "wobble.csv"
    rows = np.c_[knots, knots ** 3, np.sin(2 * knots), 0 * knots, 0.4 * np.sin(3 * knots), knots ** 2, 0.1 * knots]
    np.savetxt(path, rows, delimiter=",", header="time,x,y,z,rx,ry,rz", comments="", fmt="%.17g")
    spin = {"angular_velocity": [0.2, -0.5, 1.3], "center": [0.1, 0.0, 0.0],
            "oscillation": {"amplitude": [0.0, 0.003, 0.001], "frequency": 4.0, "phase": 0.3}}
    t, h = np.array([0.31, 0.64]), 1e-5
    for data in ({"table": str(path)}, spin):
        motion = RigidMotion(build(MotionSpec, data, "motion"))
        R, _, _, omega = motion.at(t)
        a, omega_body, alpha = motion.frame_rates(t)
        (_, _, v_plus, w_plus), (_, _, v_minus, w_minus) = motion.at(t + h), motion.at(t - h)
        np.testing.assert_allclose(a, np.einsum("nji,nj->ni", R, (v_plus - v_minus) / (2 * h)), rtol=1e-5,
                                   atol=1e-6)
        np.testing.assert_allclose(omega_body, np.einsum("nji,nj->ni", R, omega), atol=1e-12)
        # the world's omega' is R alpha: a frame's own rate of change of its rate is the same in both
        np.testing.assert_allclose(np.einsum("nij,nj->ni", R, alpha), (w_plus - w_minus) / (2 * h), rtol=1e-5,
                                   atol=1e-6)


def test_the_frame_loads_sum_to_the_rigid_body_s_inertial_force():
    """For u = 0 and a uniform velocity V, the nodal frame loads add up to -m (a + alpha x r_G + omega x (omega x
    r_G) + 2 omega x V): the mass matrix carries each of the four terms exactly."""
    spec = build(FemSpec, {"order": 2, "material": {"E": 2e11, "nu": 0.3, "rho": 7000.0},
                           "mesh": {"type": "block", "size": [0.3, 0.1, 0.05], "divisions": [3, 2, 1],
                                    "origin": [0.2, -0.1, 0.0]}}, "fem")
    body = ElasticBody(spec)
    M = body.assembler.mass(7000.0)
    mass = 7000.0 * 0.3 * 0.1 * 0.05
    centroid = np.array([0.35, -0.05, 0.025])
    data = {"angular_velocity": [0.4, -1.0, 2.0], "center": [0.1, 0.05, 0.0],
            "oscillation": {"amplitude": [0.002, 0.0, 0.001], "frequency": 3.0}}
    frame = MovingFrame(build(MotionSpec, data, "fem.motion"), body.node_coords)
    time, V = 0.137, np.array([0.01, -0.02, 0.03])
    load, depends = frame.inertial_load(M, time)
    total = load(np.zeros(body.n_dofs), np.tile(V, body.n_nodes)).reshape(-1, 3).sum(axis=0)
    a, omega, alpha = (x[0] for x in frame.motion.frame_rates(np.array([time])))
    r = centroid - np.array(data["center"])
    expected = -mass * (a + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r)) + 2 * np.cross(omega, V))
    assert depends
    np.testing.assert_allclose(total, expected, rtol=1e-12, atol=1e-12 * mass)
    resting = MovingFrame(build(MotionSpec, {"velocity": [1.0, 0.0, 0.0]}, "fem.motion"), body.node_coords)
    assert resting.inertial_load(M, time) == (None, False)


def test_a_spinning_bar_carries_its_centrifugal_stress():
    """A steel bar clamped at the axis and spun up at once about z, with dynamics and damping until it settles:
    the axial stress is rho omega^2 (L^2 - x^2) / 2 along it, within 1 %, and the support pulls it in with the
    centripetal force m omega^2 L / 2."""
    L, a, rho, omega = 1.0, 0.05, 7850.0, 30.0
    spec = build(FemSpec, {
        "order": 2, "fixed": ["xmin"], "interface": "xmax",
        "material": {"E": 2.0e11, "nu": 0.0, "rho": rho},
        "mesh": {"type": "block", "size": [L, a, a], "divisions": [20, 2, 2], "origin": [0.0, -a / 2, -a / 2]},
        "dynamics": {"enabled": True, "damping_alpha": 500.0},
        "motion": {"angular_velocity": [0.0, 0.0, omega]},
        "probes": [{"name": f"x{x}", "point": [x, 0.0, 0.0]} for x in (0.25, 0.5, 0.75)]}, "fem")
    spec.check("fem")
    window = 1e-4
    body = ElasticBody(spec, window)
    no_load = np.zeros((len(body.interface.nodes), 3))
    for step in range(1, 601):
        body.solve_interface_load(no_load, step * window)
        if step < 600:
            body.commit()
    for name, probe in body.probes().items():
        x = probe["point"][0]
        assert probe["stress"][0] == pytest.approx(rho * omega ** 2 * (L ** 2 - x ** 2) / 2, rel=0.01), name
    mass = rho * L * a * a
    np.testing.assert_allclose(body.reaction_total(), [-mass * omega ** 2 * L / 2, 0.0, 0.0], rtol=1e-3,
                               atol=1e-6 * mass * omega ** 2 * L)


def tilted_scene(angle: float) -> tuple[dict, dict]:
    """Kinematic spheres pressed into a plate drawn flat at z = 0 and turned by `angle` about the x axis through
    (0.05, 0.05, 0) by a table of that constant rotation: (the DEM scene, the FE motion)."""
    R = turn_about_x(angle)
    centre = np.array([0.05, 0.05, 0.0])
    spots = [(0.03, 0.012), (0.07, 0.08)]
    spheres = [sphere(RADIUS, R @ (np.array([x, y, RADIUS - DELTA]) - centre) + centre, kinematic=True)
               for x, y in spots]
    contact = {"law": "linear", "stiffness": 1e4, "restitution": 0.3, "friction": 0.5}
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": DT, "contact": contact, "spheres": spheres}
    return dem, centre


def test_a_turned_body_gets_its_forces_and_tangent_in_its_own_axes(tmp_path):
    """The same contacts on a plate at rest and on the plate turned 0.7 rad (a table of a constant rotation):
    in the body's axes the coupling's forces and the contact tangent are those of the plate at rest."""
    answers = []
    for angle in (0.0, 0.7):
        dem, centre = tilted_scene(angle)
        table = tmp_path / f"turned{angle}.csv"
        table.write_text(f"time,x,y,z,rx,ry,rz\n0,0,0,0,{angle},0,0\n1,0,0,0,{angle},0,0\n")
        s = solver(dem, 10 * DT, plate(2, 2, hi=(0.1, 0.1)),
                   fe_motion={"table": str(table), "center": centre.tolist()})
        s.advance(None)
        mean = s.advance(np.zeros((s.n_fe_vertices, 3)))
        answers.append((mean, s.coupling_force_last, s.facet_tangent("window-end").toarray(),
                        s.coupling_contacts()["contact_force"], s.vertex_force_last.sum(axis=0)))
    (flat_mean, flat_last, flat_k, flat_c, flat_world), (mean, last, k, contacts, world) = answers
    scale = np.abs(flat_last).max()
    assert scale > 0 and np.abs(flat_k).max() > 0
    for a, b in ((flat_mean, mean), (flat_last, last), (flat_c, contacts)):
        np.testing.assert_allclose(b, a, atol=1e-9 * scale)
    np.testing.assert_allclose(k, flat_k, atol=1e-9 * np.abs(flat_k).max())
    # while in the world's axes the force is turned with the plate
    np.testing.assert_allclose(world, turn_about_x(0.7) @ flat_world, atol=1e-9 * scale)


def test_a_turning_body_s_window_mean_is_turned_step_by_step():
    """A plate turning about z under a kinematic sphere off the axis: the sphere slides at the Coulomb limit, its
    force constant in the world's axes; the window's mean force in the body's axes is the mean of R_s^T F over
    the window's steps, which differs from the world's mean turned at the window's end."""
    omega, steps = 20.0, 50
    contact = {"law": "linear", "stiffness": 1e4, "restitution": 0.3, "friction": 0.5}
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": DT, "contact": contact,
           "spheres": [sphere(RADIUS, (0.03, 0.0, RADIUS - DELTA), kinematic=True)]}
    s = solver(dem, steps * DT, plate(4, 4, (-0.1, -0.1), (0.1, 0.1)),
               fe_motion={"angular_velocity": [0.0, 0.0, omega]})
    s.advance(None)                                      # into sliding
    world = s.vertex_force_last.sum(axis=0)
    start = s.time
    mean = s.advance(None).sum(axis=0)
    np.testing.assert_allclose(s.vertex_force_last.sum(axis=0), world, rtol=1e-9, atol=1e-12)
    assert abs(world[1]) > 0.4 * abs(world[2])           # friction along the plate's surface velocity
    angles = omega * (start + DT * np.arange(steps))
    c, si = np.cos(angles), np.sin(angles)
    expected = np.array([np.mean(c * world[0] + si * world[1]), np.mean(-si * world[0] + c * world[1]), world[2]])
    np.testing.assert_allclose(mean, expected, rtol=1e-9, atol=1e-9 * np.linalg.norm(world))
    assert np.linalg.norm(mean - s.coupling_force_last.sum(axis=0)) > 1e-3 * np.linalg.norm(world)


SWUNG = """
[run]
end_time = 0.05

[dem]
gravity = [0.0, 0.0, 0.0]

[dem.contact]
law = "linear"
stiffness = 1.0e4
restitution = 0.3
friction = 0.5

[[dem.spheres]]
radius = 0.01
density = 2500.0
position = {centre}
angular_velocity = {spin}
kinematic = true

[fem]
order = 1
fixed = ["bottom"]
interface = "top"
{motion}

[fem.mesh]
type = "block"
size = [0.2, 0.2, 0.02]
divisions = [8, 8, 1]
origin = [-0.1, -0.1, -0.02]

[fem.material]
E = 2.0e6
nu = 0.3
rho = 1000.0

[coupling]
mode = "{mode}"
window = 1.0e-3
mapping = "vertex"
"""


@pytest.mark.parametrize("mode", ["one-way", "two-way-explicit", "two-way-implicit"])
def test_a_plate_swung_about_a_held_sphere_is_loaded_as_at_rest_under_the_sphere_spinning(tmp_path, mode):
    """A soft FE plate turning at 10 rad/s about an axis along x through the centre of a held sphere that
    presses into it, with friction: in the plate's frame the sphere stays where it is and spins at -10 rad/s
    about that axis, sliding on the plate. The plate at rest under the held sphere spinning so is the same scene.
    In each coupling mode the two give the same load in the plate's axes, the same stress field and the same
    facet displacement (to 1e-6), while the world's force turns with the plate and the VTU is drawn where the
    plate has turned to."""
    omega, overlap = 10.0, 2e-5
    centre = [0.03, 0.02, 0.01 - overlap]
    runs = {}
    for name, spin, motion in (
            ("swung", [0.0, 0.0, 0.0],
             f"motion = {{ angular_velocity = [{omega}, 0.0, 0.0], center = {centre} }}"),
            ("resting", [-omega, 0.0, 0.0], "")):
        path = tmp_path / f"{name}.toml"
        path.write_text(SWUNG.format(centre=centre, spin=spin, motion=motion, mode=mode))
        proc = run_cli("cosim", "run", str(path), "--out", str(tmp_path / name), "--quiet")
        assert proc.returncode == 0, proc.stderr
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        fe = meshio.read(sorted((tmp_path / name).glob("fe_body_*.vtu"))[-1])
        history = np.genfromtxt(tmp_path / name / "history.csv", delimiter=",", names=True)
        runs[name] = summary, fe, history
    (swung, fe_swung, history), (resting, fe_resting, resting_history) = runs["swung"], runs["resting"]
    load = np.array(resting["coupling"]["force_total"])
    assert -load[2] == pytest.approx(1e4 * overlap, rel=0.05)
    assert abs(load[1]) == pytest.approx(-0.5 * load[2], rel=1e-3)        # sliding along y at the Coulomb limit
    np.testing.assert_allclose(swung["coupling"]["force_total"], load, rtol=1e-6,
                               atol=1e-6 * np.linalg.norm(load))
    for field in ("von_mises", "principal_stress"):
        np.testing.assert_allclose(fe_swung.point_data[field], fe_resting.point_data[field],
                                   rtol=1e-6, atol=1e-6 * np.abs(fe_resting.point_data[field]).max())
    if mode != "one-way":
        assert swung["fem"]["max_displacement"] > 1e-7
        np.testing.assert_allclose(history["facet_displacement_max"], resting_history["facet_displacement_max"],
                                   rtol=1e-6, atol=1e-12)
    # drawn turned by omega t about the axis; the world's force turned with it
    R = turn_about_x(omega * 0.05)
    np.testing.assert_allclose(fe_swung.points, (fe_resting.points - centre) @ R.T + centre, atol=1e-12)
    world = np.array([history[f"facet_force_{k}"][-1] for k in "xyz"])            # the last step's
    np.testing.assert_allclose(world, turn_about_x(omega * (0.05 - swung["dem"]["dt"])) @ load, rtol=1e-6,
                               atol=1e-6 * np.linalg.norm(load))
