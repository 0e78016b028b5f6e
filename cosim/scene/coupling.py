"""The `[coupling]` section: mode, window, mapping, and the implicit iteration's accelerator and criterion."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

from cosim_common.scene.core import SceneError, spec


@dataclass(kw_only=True)
class AcceleratorSpec:
    type: Literal["constant", "aitken", "iqn-ils"] = spec(
        "iqn-ils", doc="constant under-relaxation, Aitken dynamic relaxation, or IQN-ILS quasi-Newton")
    omega: float = spec(0.5, doc="constant: the relaxation factor; aitken: the first factor (omega_0); "
                        "iqn-ils: the relaxation of an iteration with no usable history", gt=0, le=1)
    reuse: int = spec(8, doc="iqn-ils: past windows whose iterations are reused", ge=0)
    filter: float = spec(1e-2, doc="iqn-ils: QR filter limit (drop near-dependent columns)", gt=0, lt=1)


@dataclass(kw_only=True)
class ConvergenceSpec:
    measure: Literal["absolute", "relative", "residual-relative"] = spec(
        "relative", doc="absolute |r|, relative |r|/|x~| or residual-relative |r_k|/|r_1| of the interface "
        "displacement residual r = x~ - x")
    tolerance: float = spec(1e-4, doc="the measure's limit (m for absolute)", gt=0)
    min_iterations: int = spec(1, doc="iterations at least, per window", ge=1)
    max_iterations: int = spec(50, doc="iterations at most, per window", ge=1)
    on_max_iterations: Literal["stop", "continue"] = spec(
        "stop", doc="stop: the run ends with a message; continue: the window is accepted and flagged")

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
    mode: Literal["one-way", "two-way-explicit", "two-way-implicit", "auto"] = spec(
        "one-way", doc="one-way: rigid facets, forces sent to the FEM at the exchange instants; two-way-explicit: "
        "one exchange per window, the facets move toward the FE displacement across the next window; "
        "two-way-implicit: each window iterated until the particles and the deformed tool agree; auto: one-way "
        "until the measured feedback of the tool's deformation exceeds coupling.auto.threshold, then two-way")
    window: float = spec(doc="coupling window", unit="s", gt=0)
    mapping: Literal["vertex", "footprint"] = spec(
        "vertex", doc="forces DEM -> FE: vertex (facet-vertex forces through H^T, conservative with the "
        "displacement mapping H) or footprint (each contact's force as a uniform traction over its contact "
        "circle: stresses under contacts converge; one-way only)")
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

    def load_for(self, mode: str) -> str:
        """The facet-force choice of `load` for a two-way mode."""
        if self.load is not None:
            return self.load
        return "window-end" if mode == "two-way-implicit" else "window-mean"

    def check(self, path: str) -> None:
        if self.mapping == "footprint" and self.mode != "one-way":
            raise SceneError(f"{path}.mapping = 'footprint' works with {path}.mode = 'one-way' only (two-way "
                             f"couplings exchange window-mean vertex forces: use 'vertex')")
