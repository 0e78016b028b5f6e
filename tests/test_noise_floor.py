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

