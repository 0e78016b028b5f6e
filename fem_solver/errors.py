"""The FE solver's errors a user meets, in a module of their own: the master catches them (fem_solver.preflight)
without loading the FE modules that raise them."""
from __future__ import annotations


class MeshError(ValueError):
    """A mesh file or a boundary selection the solver cannot use; the message is one line for the user."""


class SolverUnavailable(RuntimeError):
    """The scene asked for a back-end whose package is not installed."""


class NonFiniteSolution(ValueError):
    """A solve gave NaN or infinity; the message names the first such node."""
