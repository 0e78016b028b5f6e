"""Accelerators of the implicit coupling's fixed-point iteration x -> x~ = S(x), chosen by name.

Each takes the current guess x (the interface displacement the DEM was driven with) and the operator's answer
x~ (the displacement the FEM returned), and proposes the next guess. `start_window`/`end_window` bracket
each coupling window; `state`/`load_state` carry everything across a restart.
"""
from .aitken import Aitken
from .constant import ConstantRelaxation
from .iqn_ils import IQNILS

ACCELERATORS = {"constant": ConstantRelaxation, "aitken": Aitken, "iqn-ils": IQNILS}


def make(spec):
    return ACCELERATORS[spec.type](spec)
