"""The `[coupling]` section: mode, window, mapping, and the implicit iteration's accelerator and criterion."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

from cosim_common.scene.core import SceneError, spec

from ..accelerators import ACCELERATORS, own_parameters
from ..convergence import CRITERIA
from ..mapping import MAPPINGS
from ..schemes import SCHEMES

AcceleratorName = ACCELERATORS.choice()
CriterionName = CRITERIA.choice()
SchemeName = SCHEMES.choice()
MappingName = MAPPINGS.choice()


@dataclass(kw_only=True)
class AcceleratorSpec:
    type: AcceleratorName = spec("iqn-ils", doc=ACCELERATORS.doc())
    parameters: dict = spec(doc="the accelerator's own keys, in line with type", factory=dict, rest=True)

    def check(self, path: str) -> None:
        own_parameters(self, path)


@dataclass(kw_only=True)
class ConvergenceSpec:
    measure: CriterionName = spec("relative", doc="of the interface displacement residual r = x~ - x: "
                                  + CRITERIA.doc())
    tolerance: float = spec(1e-4, doc="the measure's limit (m for absolute)", gt=0)
    min_iterations: int = spec(1, doc="iterations at least, per window", ge=1)
    max_iterations: int = spec(50, doc="iterations at most, per window", ge=1)
    on_max_iterations: Literal["stop", "continue"] = spec(
        "stop", doc="stop: the run ends with a message; continue: the window is accepted and flagged")
    floor: Literal["when-stalled", "every-iteration", "off"] = spec(
        "when-stalled", doc="the window map's noise floor, measured by the DEM re-running the window at x +- eps "
        "(eps = the residual the tolerance allows) and the FE's answer to its force jitter: when-stalled, once in "
        "a window whose residual stopped halving, which then converges at the floor (state converged_at_floor in "
        "convergence.csv) when its residual is within 3 floors and stopped decreasing; every-iteration, at "
        "every iteration (a measurement: the DEM runs each window 3 times); off: never (the tolerance alone)")

    def check(self, path: str) -> None:
        if self.min_iterations > self.max_iterations:
            raise SceneError(f"{path}.min_iterations = {self.min_iterations} exceeds {path}.max_iterations "
                             f"= {self.max_iterations}")


@dataclass(kw_only=True)
class AutoSpec:
    threshold: float = spec(0.01, doc="switch to two-way when feeding the FE displacement back would change the "
                            "facet forces by more than this fraction", gt=0)
    check_every: int = spec(10, doc="measure the feedback every k windows (each measurement costs an FE solve "
                            "and a trial DEM window)", ge=1)
    switch_to: Literal["two-way-implicit", "two-way-explicit"] = spec(
        "two-way-implicit", doc="the two-way mode the run switches to")


@dataclass(kw_only=True)
class CouplingSpec:
    mode: SchemeName = spec("one-way", doc=SCHEMES.doc())
    window: float = spec(doc="coupling window", unit="s", gt=0)
    mapping: MappingName = spec("vertex", doc="forces DEM -> FE: " + MAPPINGS.doc())
    exchange_every: int = spec(0, doc="one-way: send the forces to the FEM every k windows (0: at the end only)",
                               ge=0)
    load: Optional[Literal["window-end", "window-mean"]] = spec(
        None, doc="two-way: the facet forces that load the FE body, those of the window's last step or their mean "
        "over the window; left out: window-end for two-way-implicit (a converged window is in equilibrium at its "
        "end), window-mean for two-way-explicit (a smoother load for a tool that lags a window behind)")
    predictor: Literal["constant", "linear"] = spec(
        "linear", doc="two-way-implicit: first guess of a window, the last window's displacement (constant) or "
        "extrapolated from the last two (linear)")
    accelerator: AcceleratorSpec = spec(doc="two-way-implicit: how the next guess is formed",
                                        factory=AcceleratorSpec)
    convergence: ConvergenceSpec = spec(doc="two-way-implicit: when a window has converged",
                                        factory=ConvergenceSpec)
    auto: AutoSpec = spec(doc="auto: when to switch from one-way to two-way", factory=AutoSpec)
    adapt: bool = spec(False, doc="two-way-implicit: a window that does not converge (or diverges) is run again "
                       "as two halves, down to min_window; after grow_after converged windows in a row the window "
                       "doubles again, never beyond window")
    min_window: Optional[float] = spec(None, doc="adapt: the shortest window (left out: window / 16; at least one "
                                       "DEM step)", unit="s", gt=0)
    grow_after: int = spec(4, doc="adapt: converged windows in a row before the window doubles", ge=1)

    def load_for(self, mode: str) -> str:
        """The facet-force choice of `load` for a two-way mode."""
        if self.load is not None:
            return self.load
        return "window-end" if mode == "two-way-implicit" else "window-mean"

    def shortest_window(self) -> float:
        return self.min_window if self.min_window is not None else self.window / 16.0

    def check(self, path: str) -> None:
        if self.min_window is not None and self.min_window > self.window:
            raise SceneError(f"{path}.min_window = {self.min_window:g} s is longer than {path}.window "
                             f"= {self.window:g} s")
        if self.adapt and self.mode != "two-way-implicit":
            raise SceneError(f"{path}.adapt = true works with {path}.mode = 'two-way-implicit' only (got "
                             f"'{self.mode}')")
        if self.mapping == "footprint" and self.mode != "one-way":
            raise SceneError(f"{path}.mapping = 'footprint' works with {path}.mode = 'one-way' only (two-way "
                             f"couplings exchange window-mean vertex forces: use 'vertex')")
