"""Rigid-body rotation with the full inertia tensor."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dem_solver.polyhedra.rotation import (matrix_from_quaternion, quaternion_from_matrix, random_quaternion,
                                           step_rotation, world_omega)
from poly_helpers import rotation

INERTIA = np.array([1.0, 2.0, 3.0])


def free_body(omega_body, inertia_body, steps, dt, q0=np.array([1.0, 0, 0, 0])):
    """Body-frame omega history and world angular momentum of a torque-free body."""
    quat = q0.reshape(1, 4).copy()
    rot = matrix_from_quaternion(q0)
    ang_mom = (rot @ inertia_body @ omega_body).reshape(1, 3)
    inv = np.linalg.inv(inertia_body).reshape(1, 3, 3)
    torque = np.zeros((1, 3))
    history = []
    out = np.empty((1, 3))
    for _ in range(steps):
        step_rotation(quat, ang_mom, torque, inv, dt)
        world_omega(quat, ang_mom, inv, out)
        history.append(matrix_from_quaternion(quat[0]).T @ out[0])
    return np.array(history), quat[0], ang_mom[0]


def euler_reference(omega0, t_end, times):
    def rhs(_, w):
        i1, i2, i3 = INERTIA
        return [(i2 - i3) / i1 * w[1] * w[2], (i3 - i1) / i2 * w[2] * w[0], (i1 - i2) / i3 * w[0] * w[1]]
    return solve_ivp(rhs, (0, t_end), omega0, t_eval=times, rtol=1e-12, atol=1e-14).y.T


def test_free_asymmetric_body_follows_euler_and_conserves_energy():
    dt, steps = 1e-3, 5000
    omega0 = np.array([0.3, 1.0, 0.2])
    history, _, _ = free_body(omega0, np.diag(INERTIA), steps, dt)
    # The leapfrog omega is known at the half steps: t = (k + 1/2) dt after k + 1 steps.
    reference = euler_reference(omega0, steps * dt, (np.arange(steps) + 0.5) * dt)
    np.testing.assert_allclose(history, reference, atol=2e-4)
    energy = 0.5 * np.einsum("ij,j,ij->i", history, INERTIA, history)
    assert np.ptp(energy) / energy[0] < 1e-5
    momentum = np.linalg.norm(history * INERTIA, axis=1)
    assert np.ptp(momentum) / momentum[0] < 1e-5


def test_intermediate_axis_flips_and_the_others_are_stable():
    dt, steps = 2e-3, 20000
    for axis, flips in ((0, False), (1, True), (2, False)):
        omega0 = np.full(3, 1e-3)
        omega0[axis] = 1.0
        history, _, _ = free_body(omega0, np.diag(INERTIA), steps, dt)
        reversed_ = np.any(history[:, axis] < -0.5)
        assert reversed_ == flips


def test_full_inertia_tensor_in_a_turned_body_frame_gives_the_same_motion():
    rot = rotation([1, -2, 0.5], 0.9)             # body frame turned away from the principal axes
    full = rot @ np.diag(INERTIA) @ rot.T
    omega0 = np.array([0.3, 1.0, 0.2])
    q0 = quaternion_from_matrix(rot.T)             # world = principal frame at t = 0
    history, q_full, _ = free_body(rot @ omega0, full, 2000, 1e-3, q0)
    principal, q_diag, _ = free_body(omega0, np.diag(INERTIA), 2000, 1e-3)
    np.testing.assert_allclose(history @ rot, principal, atol=1e-10)
    np.testing.assert_allclose(matrix_from_quaternion(q_full) @ rot, matrix_from_quaternion(q_diag), atol=1e-10)


def test_constant_torque_spins_up_a_symmetric_body():
    quat = np.array([[1.0, 0, 0, 0]])
    ang_mom = np.zeros((1, 3))
    inv = (np.eye(3) / 2.0).reshape(1, 3, 3)
    torque = np.array([[0.0, 0.0, 4.0]])
    dt, steps = 1e-3, 1000
    for _ in range(steps):
        step_rotation(quat, ang_mom, torque, inv, dt)
    # L(t + dt/2) = T t; the angle is the sum of omega dt = T/I * dt^2 * sum(k) = T/(2I) t^2 exactly for leapfrog.
    t = steps * dt
    assert ang_mom[0, 2] == pytest.approx(4.0 * t, rel=1e-12)
    angle = 2 * np.arctan2(quat[0, 3], quat[0, 0])
    assert angle == pytest.approx(2.0 / 2 * t * t + 2.0 * t * dt / 2, rel=1e-9)


def test_quaternion_matrix_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = random_quaternion(rng)
        r = matrix_from_quaternion(q)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0)
        back = quaternion_from_matrix(r)
        np.testing.assert_allclose(back * np.sign(back @ q), q, atol=1e-14)
