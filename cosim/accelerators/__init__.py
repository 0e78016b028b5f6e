"""Accelerators of the implicit coupling's fixed-point iteration x -> x~ = S(x), chosen by name
(`coupling.accelerator.type`); a new one is a module declaring NAME, DOC, its own keys (`Parameters`), an
`Accelerator` (base.Accelerator) and what the advice says of it (RANK, OFFERS, SMALLER: `advice`), and its line
in ACCELERATORS.
"""
from __future__ import annotations

from cosim_common.registry import Registry
from cosim_common.scene.core import build_choice

from . import aitken, constant, interface_newton, iqn_ils
from .base import Accelerator

ACCELERATORS = Registry("accelerator", (constant, aitken, iqn_ils, interface_newton))


def own_parameters(spec, path: str = "coupling.accelerator"):
    """The chosen accelerator's own keys (those of the others are left to them: one scene tries each)."""
    return build_choice(ACCELERATORS[spec.type].Parameters, [m.Parameters for m in ACCELERATORS.modules],
                        spec.parameters, path)


def make(spec) -> Accelerator:
    return ACCELERATORS[spec.type].Accelerator(own_parameters(spec))


def advice(spec) -> list[str]:
    """What to try of the accelerators when a window will not converge: each that takes on harder couplings than
    the chosen one (a higher RANK), the highest first, with what it OFFERS; then a smaller value of each of the
    chosen one's keys that a smaller value may help (SMALLER)."""
    chosen = ACCELERATORS[spec.type]
    stronger = sorted((m for m in ACCELERATORS if m.RANK > chosen.RANK), key=lambda m: -m.RANK)
    own = own_parameters(spec)
    return ([f"coupling.accelerator.type = '{m.NAME}'" + (f" ({m.OFFERS})" if m.OFFERS else "") for m in stronger]
            + [f"a smaller coupling.accelerator.{key} (now {getattr(own, key):g})" for key in chosen.SMALLER])
