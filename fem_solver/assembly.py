"""Stiffness assembly of linear elasticity on P1/P2 tetrahedra."""
from __future__ import annotations

from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, MeshTet, asm
from skfem.models.elasticity import lame_parameters, linear_elasticity


def element(order: int):
    return ElementTetP2() if order == 2 else ElementTetP1()


def vector_basis(mesh: MeshTet, order: int) -> Basis:
    return Basis(mesh, ElementVector(element(order)))


def stiffness(basis: Basis, E: float, nu: float):
    return asm(linear_elasticity(*lame_parameters(E, nu)), basis).tocsr()
