"""The fast assembly against scikit-fem's generic one (same numbering, same matrices), on distorted meshes."""
import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementVector, MeshTet, asm
from skfem.models.elasticity import lame_parameters, linear_elasticity

from fem_solver.assembly import ElasticityAssembler
from fem_solver.mesh import block_tets, positive_mesh


def distorted_mesh(seed=0):
    m = block_tets([0.3, 0.2, 0.1], [3, 2, 2], [0, 0, 0])
    rng = np.random.default_rng(seed)
    p = m.p + rng.uniform(-0.15, 0.15, m.p.shape) * 0.05
    return positive_mesh(p, m.t)


@pytest.mark.parametrize("order", [1, 2])
def test_stiffness_and_mass_equal_scikit_fem(order):
    mesh = distorted_mesh()
    element = ElementTetP2() if order == 2 else ElementTetP1()
    basis = Basis(MeshTet(mesh.p, mesh.t), ElementVector(element), intorder=4)
    K_ref = asm(linear_elasticity(*lame_parameters(2e11, 0.3)), basis)

    @BilinearForm
    def mass(u, v, w):
        return 7850.0 * (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])
    M_ref = asm(mass, basis)
    a = ElasticityAssembler(mesh.p, mesh.t, order)
    assert abs(a.assemble(2e11, 0.3) - K_ref).max() <= 1e-12 * abs(K_ref).max()
    assert abs(a.mass(7850.0) - M_ref).max() <= 1e-12 * abs(M_ref).max()
    assert np.array_equal(a.element_dofs, basis.element_dofs)
    assert np.allclose(a.node_coords, basis.doflocs[:, ::3], rtol=0, atol=1e-15)   # DOF c of node n: 3n + c
    assert np.isclose(a.mass(1.0).sum(), 3 * a.vol.sum(), rtol=1e-13)
