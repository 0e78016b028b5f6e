"""Coupling schemes, chosen by `coupling.mode`: each runs the windows of a scene on a `Coupling`, from whatever
window the coupling is at (0, or the window of the checkpoint a run resumes from). A new one is a module
declaring NAME, DOC and a `Scheme`, and its line in SCHEMES."""
from __future__ import annotations

from typing import Protocol

from cosim_common.registry import Registry

from . import auto, one_way, two_way_explicit, two_way_implicit

SCHEMES = Registry("coupling mode", (one_way, two_way_explicit, two_way_implicit, auto))


class Scheme(Protocol):
    def __init__(self, coupling) -> None: ...
    def run(self) -> None: ...
    def state(self) -> dict: ...
    def load_state(self, state: dict) -> None: ...
