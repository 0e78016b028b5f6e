"""The `[coupling]` section: mode, window, mapping."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .core import spec


@dataclass(kw_only=True)
class CouplingSpec:
    mode: Literal["one-way", "two-way-explicit"] = spec(
        "one-way", doc="one-way: rigid facets, forces sent to the FEM at the exchange instants; two-way-explicit: "
        "one exchange per window, the facets move toward the FE displacement across the next window")
    window: float = spec(doc="coupling window", unit="s", gt=0)
    mapping: Literal["vertex"] = spec("vertex", doc="force/displacement mapping between facets and FE surface")
    exchange_every: int = spec(0, doc="one-way: send the forces to the FEM every k windows (0: at the end only)",
                               ge=0)
