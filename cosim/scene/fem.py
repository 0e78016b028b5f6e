"""The `[fem]` section: the elastic FE body."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .core import SceneError, spec


@dataclass(kw_only=True)
class BlockMeshSpec:
    type: Literal["block"] = spec("block", doc="a prismatic block of tetrahedra (each grid cube cut into 6)")
    size: list[float] = spec(doc="edge lengths along x, y, z", unit="m", length=3, gt=0)
    divisions: list[int] = spec(doc="grid cubes along x, y, z", length=3, ge=1)
    origin: list[float] = spec(doc="corner with the smallest coordinates", unit="m", length=3,
                               factory=lambda: [0.0, 0.0, 0.0])


@dataclass(kw_only=True)
class MaterialSpec:
    E: float = spec(doc="Young's modulus", unit="Pa", gt=0)
    nu: float = spec(doc="Poisson's ratio", gt=-1, lt=0.5)
    rho: float = spec(7850.0, doc="density", unit="kg/m^3", gt=0)


BlockFace = Literal["bottom", "top", "xmin", "xmax", "ymin", "ymax"]


@dataclass(kw_only=True)
class FemSpec:
    order: Literal[1, 2] = spec(2, doc="element order: 1 (4-node) or 2 (10-node tetrahedra)")
    refine: int = spec(0, doc="uniform refinements of the mesh", ge=0, le=4)
    mesh: BlockMeshSpec = spec(doc="the FE body's mesh")
    material: MaterialSpec = spec(doc="the FE body's elastic material")
    fixed: list[BlockFace] = spec(doc="faces with every displacement component held", factory=lambda: ["bottom"])
    interface: BlockFace = spec("top", doc="face whose triangles are the DEM's facets")

    def check(self, path: str) -> None:
        if self.interface in self.fixed:
            raise SceneError(f"{path}.interface '{self.interface}' is also in {path}.fixed")
        if not self.fixed:
            raise SceneError(f"{path}.fixed must hold at least one face (a static body needs supports)")
