"""Accelerators and convergence criteria on fixed-point problems with known solutions."""
import numpy as np
import pytest

from cosim.accelerators import make
from cosim.convergence import Convergence
from cosim.scene.coupling import AcceleratorSpec, ConvergenceSpec


def linear_problem(n=12, amplification=2.5, seed=0):
    """S(x) = A x + b, A symmetric with eigenvalues in [-amplification, -0.1]: plain iteration diverges."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    eig = -np.linspace(0.1, amplification, n)
    A = Q @ np.diag(eig) @ Q.T
    b = rng.standard_normal(n)
    x_star = np.linalg.solve(np.eye(n) - A, b)
    return (lambda x: A @ x + b), x_star


def iterate(kind, S, n, windows=1, max_it=200, tol=1e-10, omega=0.5, shift=None):
    acc = make(AcceleratorSpec(type=kind, parameters={"omega": omega}))
    conv = Convergence(ConvergenceSpec(measure="absolute", tolerance=tol, max_iterations=max_it))
    counts = []
    x = np.zeros(n)
    for w in range(windows):
        op = S if shift is None else (lambda x, w=w: S(x) + shift * w)
        acc.start_window()
        conv.start_window()
        for k in range(1, max_it + 1):
            xt = op(x)
            r_norm, _, ok = conv.assess(k, x, xt)
            if ok or not np.isfinite(r_norm) or r_norm > 1e12:
                break
            x = acc.update(x, xt)
        counts.append(k if ok else None)
        acc.end_window()
    return x, counts


def test_constant_relaxation_one_diverges_on_strong_feedback():
    S, _ = linear_problem()
    _, counts = iterate("constant", S, 12, omega=1.0)
    assert counts == [None]


@pytest.mark.parametrize("kind", ["aitken", "iqn-ils"])
def test_aitken_and_iqn_ils_converge_where_plain_iteration_diverges(kind):
    S, x_star = linear_problem()
    x, counts = iterate(kind, S, 12)
    assert counts[0] is not None
    assert np.linalg.norm(x - x_star) < 1e-8 * np.linalg.norm(x_star)


def test_iqn_ils_solves_a_linear_problem_in_about_n_iterations():
    S, x_star = linear_problem(n=8)
    x, counts = iterate("iqn-ils", S, 8)
    assert counts[0] <= 8 + 2
    assert np.allclose(x, x_star, atol=1e-8)


def test_iqn_ils_reuses_past_windows():
    S, _ = linear_problem(n=8)
    shift = np.linspace(0.0, 1.0, 8)
    _, counts = iterate("iqn-ils", S, 8, windows=4, shift=shift)
    assert all(c is not None for c in counts)
    assert counts[-1] < counts[0] / 2


def test_iqn_ils_survives_zero_and_repeated_residuals():
    acc = make(AcceleratorSpec(type="iqn-ils"))
    acc.start_window()
    x = np.zeros((4, 3))
    for _ in range(5):
        nxt = acc.update(x, x.copy())      # zero residual every time: columns are all zero
        assert np.all(np.isfinite(nxt))
        x = nxt
    assert np.all(x == 0.0)


def test_aitken_first_factor_of_a_window_is_bounded_by_omega0():
    acc = make(AcceleratorSpec(type="aitken", parameters={"omega": 0.3}))
    acc.omega = -2.0
    acc.start_window()
    assert acc.relaxation == pytest.approx(-0.3)


@pytest.mark.parametrize("measure, x, xt, expected", [
    ("absolute", [0.0, 0.0], [3.0, 4.0], 5.0),
    ("relative", [0.0, 0.0], [3.0, 4.0], 1.0),
    ("relative", [0.0, 0.0], [0.0, 0.0], 0.0),
])
def test_measures(measure, x, xt, expected):
    conv = Convergence(ConvergenceSpec(measure=measure, tolerance=1e-3))
    _, value, _ = conv.assess(1, np.array(x), np.array(xt))
    assert value == pytest.approx(expected)


def test_residual_relative_measure_and_min_iterations():
    conv = Convergence(ConvergenceSpec(measure="residual-relative", tolerance=0.1, min_iterations=3))
    assert conv.assess(1, np.zeros(2), np.array([1.0, 0.0]))[1:] == (1.0, False)
    assert conv.assess(2, np.zeros(2), np.array([0.01, 0.0]))[1:] == (pytest.approx(0.01), False)
    assert conv.assess(3, np.zeros(2), np.array([0.01, 0.0]))[2] is True


def test_iqn_ils_keeps_the_converged_iterations_difference_for_the_next_windows():
    """preCICE stores the last iteration's difference before a window ends: at a loose tolerance that column is
    as informative as any, and the next window converges sooner with it (end_window(x, x~)) than without
    (end_window() alone, the converged iteration dropped)."""
    def second_window(keep: bool, seed: int) -> int:
        S, _ = linear_problem(n=8, seed=seed)
        shift = np.linspace(0.0, 1.0, 8)
        acc = make(AcceleratorSpec(type="iqn-ils", parameters={"omega": 0.5}))
        conv = Convergence(ConvergenceSpec(measure="relative", tolerance=1e-3, max_iterations=100))
        x = np.zeros(8)
        for w in range(2):
            acc.start_window()
            conv.start_window()
            for k in range(1, 101):
                xt = S(x) + shift * w
                if conv.assess(k, x, xt)[2]:
                    break
                x = acc.update(x, xt)
            if w == 0:
                acc.end_window(x, xt) if keep else acc.end_window()
                assert sum(len(v) for v, _ in acc.secants.past) == k - 2 + keep
        return k
    with_it = [second_window(True, seed) for seed in range(3)]
    without = [second_window(False, seed) for seed in range(3)]
    assert sum(with_it) < sum(without)


def test_aitken_factor_stays_bounded_on_noisy_residuals():
    """Residuals whose differences nearly cancel (contact noise) would make Irons-Tuck's factor explode."""
    acc = make(AcceleratorSpec(type="aitken", parameters={"omega": 0.5}))
    acc.start_window()
    x = np.zeros(3)
    rng = np.random.default_rng(4)
    base = np.array([1.0, 0.5, -0.2])
    for _ in range(30):
        xt = x + base + 1e-9 * rng.normal(size=3)
        x = acc.update(x, xt)
        assert abs(acc.relaxation) <= 2.0


@pytest.mark.parametrize("kind, adapt, expected", [
    ("constant", False, "coupling.adapt = true (halves the windows that do not converge), a smaller coupling.window, "
     "coupling.accelerator.type = 'interface-newton' (the DEM's contact tangent in a Newton step), "
     "coupling.accelerator.type = 'iqn-ils' or a smaller coupling.accelerator.omega (now 0.3)"),
    ("aitken", True, "a smaller coupling.min_window, coupling.accelerator.type = 'interface-newton' (the DEM's "
     "contact tangent in a Newton step), coupling.accelerator.type = 'iqn-ils' or a smaller "
     "coupling.accelerator.omega (now 0.05)"),
    ("iqn-ils", True, "a smaller coupling.min_window, coupling.accelerator.type = 'interface-newton' (the DEM's "
     "contact tangent in a Newton step) or a smaller coupling.accelerator.omega (now 0.05)"),
    ("interface-newton", False, "coupling.adapt = true (halves the windows that do not converge) or a smaller "
     "coupling.window"),
])
def test_the_advice_names_the_stronger_accelerators_and_the_own_keys(kind, adapt, expected):
    """What a window that will not converge advises: each accelerator says what it offers (accelerators.advice)."""
    from cosim.schemes.two_way_implicit import advice
    from cosim.scene.coupling import CouplingSpec
    parameters = {} if kind == "constant" else {"omega": 0.05}
    spec = CouplingSpec(window=1e-3, mode="two-way-implicit", adapt=adapt,
                        accelerator=AcceleratorSpec(type=kind, parameters=parameters))
    assert advice(spec) == expected
