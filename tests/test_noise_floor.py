"""A window map with a noise floor (issue 34): the criterion that accepts a window at its floor, and the divergence
test that no longer calls a thousandfold fall diverged."""
import numpy as np

from cosim.accelerators import make
from cosim.convergence import FLOOR_FACTOR, Convergence
from cosim.scene.coupling import AcceleratorSpec, ConvergenceSpec
from cosim.schemes.two_way_implicit import _diverging, _stagnating


def noisy_iteration(noise: float, tolerance: float, floor: float | None, max_it: int = 40, seed: int = 1):
    """IQN-ILS on x~ = A x + b + noise (a map that jitters by `noise` per DOF whatever x), the criterion told
    the floor `floor` (None: not measured). Returns (iterations, converged, at floor, residual norms)."""
    rng = np.random.default_rng(seed)
    n = 8
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    a = q @ np.diag(-np.linspace(0.1, 2.0, n)) @ q.T
    b = rng.standard_normal(n)
    acc = make(AcceleratorSpec(type="iqn-ils"))
    conv = Convergence(ConvergenceSpec(measure="absolute", tolerance=tolerance, max_iterations=max_it))
    acc.start_window()
    conv.start_window()
    x, norms = np.zeros(n), []
    for k in range(1, max_it + 1):
        xt = a @ x + b + noise * rng.standard_normal(n)
        r_norm, _, ok = conv.assess(k, x, xt)
        norms.append(r_norm)
        at_floor = not ok and floor is not None and conv.at_floor(norms, floor)
        if ok or at_floor:
            return k, ok, at_floor, norms
        x = acc.update(x, xt)
    return max_it, False, False, norms


def test_a_window_below_the_tolerance_converges_as_before_whatever_the_floor():
    k, ok, at_floor, norms = noisy_iteration(0.0, 1e-10, floor=1e-3)
    assert ok and not at_floor and norms[-1] < 1e-10


def test_a_map_jittering_above_the_tolerance_converges_at_its_floor_and_only_there():
    noise = 1e-6
    floor = noise * np.sqrt(8)          # the jitter's norm over the 8 DOFs
    _, ok, _, norms = noisy_iteration(noise, 1e-9, floor=None)
    assert not ok, "the tolerance lies below the jitter: it cannot be met"
    k, ok, at_floor, norms = noisy_iteration(noise, 1e-9, floor=floor)
    assert at_floor and not ok and k < 40
    assert norms[-1] <= FLOOR_FACTOR * floor and norms[0] > 1e3 * floor


def test_a_window_stagnating_far_above_its_floor_is_not_accepted():
    conv = Convergence(ConvergenceSpec(measure="absolute", tolerance=1e-12))
    conv.start_window()
    norms = [1e-3, 1e-4, 1e-4, 1.1e-4]
    assert not conv.at_floor(norms, floor=1e-8)
    assert conv.at_floor([1e-3, 1e-4, 2e-8, 2.5e-8], floor=1e-8)
    assert not conv.at_floor([1e-3, 1e-4, 2e-8, 5e-9], floor=1e-8), "still decreasing: not stopped at the floor"


def test_a_residual_that_fell_a_thousandfold_and_stagnates_is_not_called_diverged():
    fell = [3e-5, 1e-7, 3.5e-9] + [6e-9, 3.4e-8, 1e-8, 2e-8, 2.5e-8, 3e-8, 3.3e-8]
    assert _stagnating(fell) and not _diverging(fell)
    barely = [2.3e-4, 1.9e-4] + [2.0e-4, 2.1e-4, 2.2e-4, 2.3e-4, 2.4e-4, 2.5e-4]
    assert _diverging(barely), "a residual that never fell and stagnates still diverges"
    assert _diverging([1e-6, 1e-4, 2e-3]), "growth by a thousandfold diverges"



def _sphere_landing_on_a_plate(guard=None):
    """A free sphere pressing into an FE facet plate, its guard (`guard`; by default free to rescue and to grow
    the step back after one calm window)."""
    from dem_helpers import plate, solver, sphere
    radius, dt = 0.01, 1e-5
    dem = {"gravity": [0.0, 0.0, -9.81], "dt": dt, "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5},
           "materials": [{"name": "default", "density": 2600.0}],
           "spheres": [sphere(radius, (0.031, 0.029, radius - 1e-6), velocity=(0.0, 0.0, -0.05))],
           "guard": {"enabled": True, **(guard or {"on_trip": "halve_step", "grow_after": 1})}}
    return solver(dem, 10 * dt, plate(2, 2, hi=(0.1, 0.1)))


def test_the_jitter_reruns_leave_the_dem_as_the_window_left_it_step_and_rescue_level_included():
    """The re-runs start from the window's start as an iteration's do (restore: its state, clock, rescue level and
    step); afterwards the DEM is where the answer's window left it, so the next window is bit for bit the one of
    a twin that measured nothing. The window runs at half the step (the rescue's level 1) and, calm, ends with
    the step doubled back: the re-runs run at the half step, and the step after them is the planned one."""
    from dem_solver.solver_setup import RESCUE_LEVEL, STATE
    twins = [_sphere_landing_on_a_plate() for _ in range(2)]
    u = np.zeros((twins[0].n_fe_vertices, 3))
    for s in twins:
        s.advance(None)                     # the contact forms
        s._set_step(1)                      # as a rescue leaves it: half the step
        s.checkpoint()
        s.advance(u)
    plain, measured = twins
    assert int(measured.state["rescue"][RESCUE_LEVEL]) == 0 and measured.dt == measured.planned_dt
    answer = measured.coupling_force_last.copy()
    jitter = measured.jitter(u, None, 1e-9, "window-end", answer)
    assert jitter.shape == answer.shape and np.all(np.isfinite(jitter))
    assert np.abs(answer).max() > 0.0, "no contact on the plate"
    assert measured.dt == plain.dt == plain.planned_dt
    assert measured.last_steps == plain.last_steps and measured.guard_trip is None
    for key in STATE:
        assert np.array_equal(measured.state[key], plain.state[key]), key
    assert np.array_equal(measured.coupling_force_last, answer)
    assert np.array_equal(measured.advance(u), plain.advance(u))
    for key in STATE:
        assert np.array_equal(measured.state[key], plain.state[key]), key


def test_a_rerun_the_guard_undoes_measures_no_jitter_and_leaves_no_trip_behind():
    """At a scale eps far beyond the window's overlap a re-run pushes the plate into the sphere past the guard's
    limit: the guard undoes that run (on_trip = stop), the jitter is not measured (NaN: the master's noise_floor
    is None), and the answer's window stands, its reply without a trip (the master would stop the run on one)."""
    from dem_solver.solver_setup import STATE
    twins = [_sphere_landing_on_a_plate({"max_overlap": 3e-3}) for _ in range(2)]
    u = np.zeros((twins[0].n_fe_vertices, 3))
    for s in twins:
        s.advance(None)
        s.checkpoint()
        s.advance(u)
        assert s.guard_trip is None
    plain, measured = twins
    speed = measured.guard.scene_speed
    jitter = measured.jitter(u, None, 1e-3, "window-end", measured.coupling_force_last.copy())
    assert np.all(np.isnan(jitter))
    assert measured.guard_trip is None and measured.guard_message() == ""
    assert measured.guard.scene_speed == speed and measured.dt == plain.dt
    for key in STATE:
        assert np.array_equal(measured.state[key], plain.state[key]), key
    assert np.array_equal(measured.advance(u), plain.advance(u))
