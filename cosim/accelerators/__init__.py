"""Accelerators of the implicit coupling's fixed-point iteration x -> x~ = S(x), chosen by name
(`coupling.accelerator.type`); a new one is a module declaring NAME, DOC, its own keys (`Parameters`) and an
`Accelerator`, and its line in ACCELERATORS.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from cosim_common.registry import Registry
from cosim_common.scene.core import build_choice

from . import aitken, constant, interface_newton, iqn_ils

ACCELERATORS = Registry("accelerator", (constant, aitken, iqn_ils, interface_newton))


class Accelerator(Protocol):
    """Takes the current guess x (the interface displacement the DEM was driven with) and the operator's answer
    x~ (the displacement the FEM returned), and proposes the next guess. One with `uses_tangent` is also given
    the DEM's contact tangent and the FE compliance (`interface_newton.InterfaceModel`); the others get None.
    `start_window`/`end_window` bracket each coupling window (end_window with the converged iteration's x and
    x~); `state`/`load_state` carry everything across a restart."""
    uses_tangent: bool
    def start_window(self) -> None: ...
    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray: ...
    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None: ...
    @property
    def relaxation(self) -> float | None: ...
    def state(self) -> dict: ...
    def load_state(self, state: dict) -> None: ...


def own_parameters(spec, path: str = "coupling.accelerator"):
    """The chosen accelerator's own keys (those of the others are left to them: one scene tries each)."""
    return build_choice(ACCELERATORS[spec.type].Parameters, [m.Parameters for m in ACCELERATORS.modules],
                        spec.parameters, path)


def make(spec) -> Accelerator:
    return ACCELERATORS[spec.type].Accelerator(own_parameters(spec))
