"""Every linear solver back-end installed here against a plain sparse solve of the same system."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from fem_solver.assembly import ElasticityAssembler
from fem_solver.mesh import block_tets
from fem_solver.solve import (AUTO_ORDER, BACKENDS, ElasticSystem, SingularStiffness, available,
                              nested_dissection, resolve)

E, NU = 2.1e11, 0.3


def _p2_block():
    mesh = block_tets([0.3, 0.3, 0.1], [4, 4, 2], [0.0, 0.0, -0.1])
    asm = ElasticityAssembler(mesh.p, mesh.t, 2)
    X = asm.node_coords.T
    bottom = np.flatnonzero(X[:, 2] < -0.1 + 1e-9)
    # one DOF of a node held, the others free: the ordering must keep a node's free rows together all the same
    held = np.concatenate([(3 * bottom[:, None] + np.arange(3)).ravel(), 3 * np.flatnonzero(X[:, 0] < 1e-9) + 1])
    held = np.unique(held)
    rng = np.random.default_rng(0)
    return asm.assemble(E, NU), held, rng.normal(size=3 * len(X)) * 100.0, X


@pytest.mark.parametrize("name", sorted(BACKENDS))
def test_every_installed_back_end_gives_the_displacement_of_a_plain_sparse_solve(name):
    if not available(name):
        pytest.skip(f"{name} is not installed")
    K, held, f, X = _p2_block()
    system = ElasticSystem(K, held, np.zeros(len(held)), solver=name, coords=X)
    u = system.solve(f)
    free = system.free
    A = K.tocsr()[free][:, free]
    reference = spla.spsolve(A.tocsc(), f[free])
    rtol = getattr(BACKENDS[name][0], "rtol", None)
    if rtol is None:                # a direct factorization: the plain solve's answer to rounding
        assert np.abs(u[free] - reference).max() <= 1e-10 * np.abs(reference).max()
    else:                           # an iterative one stops at its residual; the error is the condition's multiple
        assert np.linalg.norm(A @ u[free] - f[free]) <= 1.01 * rtol * np.linalg.norm(f[free])
        assert np.abs(u[free] - reference).max() <= 1e-6 * np.abs(reference).max()
    assert np.all(u[held] == 0.0)


def test_cholmod_refuses_a_body_free_to_move():
    """Held by one node's vertical DOF alone, the block can slide and turn: a singular stiffness, which CHOLMOD
    reports as a warning only and factorizes into garbage unless its stop is read (the scene's pre-flight
    refuses such supports before any back-end sees them)."""
    if not available("cholmod"):
        pytest.skip("cholmod is not installed")
    K, _, _, X = _p2_block()
    with pytest.raises(SingularStiffness, match="cannot be factorized"):
        ElasticSystem(K, np.array([2]), np.zeros(1), solver="cholmod", coords=X)


def test_the_default_install_picks_superlu_in_metis_order_unless_a_faster_one_is_installed():
    assert resolve("auto") == next(n for n in AUTO_ORDER if available(n))
    assert available("superlu")


def test_the_nested_dissection_order_is_a_permutation_that_keeps_each_nodes_rows_together():
    K, held, f, X = _p2_block()
    free = np.setdiff1d(np.arange(K.shape[0]), held)
    order = nested_dissection(K.tocsr()[free][:, free], free // 3)
    assert np.array_equal(np.sort(order), np.arange(len(free)))
    nodes = (free // 3)[order]
    changes = np.count_nonzero(np.diff(nodes))
    assert changes == len(np.unique(nodes)) - 1
