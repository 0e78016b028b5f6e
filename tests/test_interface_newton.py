"""The interface-newton accelerator: the Newton step with the DEM's contact tangent and the FE compliance.

Without processes, on a linear interface (a spring bed f = f0 - K x on a compliance S, x = S f): one Newton
step solves it, whether the compliance's columns are kept or applied one vector at a time; without a tangent it
falls back to IQN-ILS's relaxed step and says so once. Then through the CLI: kinematic spheres pressed into the
soft cantilever converge in one Newton step, where IQN-ILS needs several; the indenter of
configs/flexible_plate.toml keeps its series-spring force with at most two iterations per window.
"""
import numpy as np
import pytest
import scipy.sparse as sp

from conftest import CONFIGS, read_summary, run_cli
from cosim.accelerators import make
from cosim.accelerators.interface_newton import InterfaceModel
from cosim.compliance import InterfaceCompliance
from cosim.scene.coupling import AcceleratorSpec


class FeStandIn:
    """The `respond` command of an FE body whose interface compliance is the matrix S, identity mapping."""
    def __init__(self, S):
        self.S, self.messages = S, 0
        self.record = type("Record", (), {"windows_done": 0})()
        self.fem = self
        self.mapping = type("Identity", (), {"vertex_forces_to_fe": staticmethod(lambda f: f),
                                             "displacements_to_dem": staticmethod(lambda u: u)})()

    def respond(self, window_index, loads):
        self.messages += 1
        return np.array([(self.S @ f.ravel()).reshape(-1, 3) for f in loads])


def spring_bed(n_vertices=6, seed=3):
    """S symmetric positive definite (a soft body), K on the first four vertices' DOFs (stiff contacts)."""
    rng = np.random.default_rng(seed)
    n = 3 * n_vertices
    A = rng.normal(size=(n, n))
    S = 1e-4 * (A @ A.T + n * np.eye(n))
    B = np.zeros((n, 5))
    B[:12] = rng.normal(size=(12, 5))
    K = sp.csr_matrix(3e4 * B @ B.T)
    f0 = rng.normal(size=n)
    return S, K, f0


def newton_iterations(S, K, f0, budget, tol=1e-8):
    fe = FeStandIn(S)
    compliance = InterfaceCompliance(fe, len(f0) // 3, budget_bytes=budget)
    acc = make(AcceleratorSpec(type="interface-newton", parameters={"linear_tolerance": 1e-12}))
    acc.start_window()
    x = np.zeros((len(f0) // 3, 3))
    for iteration in range(1, 20):
        x_tilde = (S @ (f0 - K @ x.ravel())).reshape(x.shape)
        if np.linalg.norm(x_tilde - x) < tol * np.linalg.norm(x_tilde):
            return iteration, x, fe.messages
        x = acc.update(x, x_tilde, InterfaceModel(K, compliance))
    raise AssertionError("interface-newton did not converge")


def test_one_newton_step_solves_a_linear_spring_bed():
    S, K, f0 = spring_bed()
    amplification = max(abs(np.linalg.eigvals(S @ K.toarray())))
    assert amplification > 10                     # plain iteration diverges, constant relaxation crawls
    iterations, x, messages = newton_iterations(S, K, f0, budget=2 ** 20)
    exact = np.linalg.solve(np.eye(len(f0)) + S @ K.toarray(), S @ f0)
    assert iterations == 2
    assert np.allclose(x.ravel(), exact, rtol=1e-9, atol=1e-12 * np.abs(exact).max())
    assert messages == 1                          # the touched columns, fetched once as one batch


def test_the_compliance_applied_one_vector_at_a_time_gives_the_same_step():
    S, K, f0 = spring_bed()
    kept = newton_iterations(S, K, f0, budget=2 ** 20)
    one_by_one = newton_iterations(S, K, f0, budget=0)
    assert one_by_one[0] == kept[0]
    assert np.allclose(one_by_one[1], kept[1], rtol=1e-8)
    assert one_by_one[2] > kept[2]                # one FE solve per GMRES product


def test_without_a_tangent_it_takes_the_relaxed_step_and_says_so_once(capsys):
    acc = make(AcceleratorSpec(type="interface-newton", parameters={"omega": 0.25}))
    acc.start_window()
    x, x_tilde = np.zeros((2, 3)), np.ones((2, 3))
    empty = InterfaceModel(sp.csr_matrix((6, 6)), None)
    assert np.allclose(acc.update(x, x_tilde, empty), 0.25)
    acc.update(x + 0.25, x_tilde, empty)
    assert capsys.readouterr().err.count("no contact on the FE body") == 1


BED = CONFIGS.parent / "tests" / "scenes" / "spring_bed_on_cantilever.toml"


def run_bed(tmp_path, accelerator):
    out = tmp_path / accelerator
    proc = run_cli("cosim", "run", str(BED), "--out", str(out), "--quiet", "--no-plots",
                   "--set", f"coupling.accelerator.type={accelerator}")
    assert proc.returncode == 0, proc.stderr
    return read_summary(out)["coupling"]


def test_kinematic_spheres_on_the_cantilever_converge_in_one_newton_step(tmp_path):
    newton = run_bed(tmp_path, "interface-newton")
    assert newton["converged"] and newton["max_iterations_in_window"] == 2
    quasi_newton = run_bed(tmp_path, "iqn-ils")
    assert quasi_newton["converged"] and quasi_newton["max_iterations_in_window"] >= 4


def test_the_indenter_keeps_its_series_spring_force_in_at_most_two_iterations(tmp_path, shared_run):
    scene = CONFIGS / "flexible_plate.toml"
    proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "newton"), "--quiet", "--no-plots",
                   "--set", "coupling.accelerator.type=interface-newton")
    assert proc.returncode == 0, proc.stderr
    iqn, iqn_out = shared_run(scene)                    # the scene as it is: IQN-ILS
    assert iqn.returncode == 0, iqn.stderr
    newton, reference = read_summary(tmp_path / "newton"), read_summary(iqn_out)
    assert newton["coupling"]["converged"] and newton["coupling"]["max_iterations_in_window"] <= 2
    # the same force as IQN-ILS's, which test_flexible_plate holds to the series-spring law within 1 %
    force, expected = (np.linalg.norm(s["coupling"]["force_total"]) for s in (newton, reference))
    assert force == pytest.approx(expected, rel=1e-4)
