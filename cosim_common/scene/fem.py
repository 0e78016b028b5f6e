"""The `[fem]` section: the elastic FE body (mesh, material, boundaries, supports, probes, solver)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

from .core import SceneError, spec
from .motion import MotionSpec, check_drive

BLOCK_FACES = ("bottom", "top", "xmin", "xmax", "ymin", "ymax")


@dataclass(kw_only=True)
class MeshSpec:
    type: Literal["block", "file"] = spec("block", doc="block: a prismatic block of tetrahedra (each grid cube "
                                          "cut into 6); file: a tetrahedral mesh meshio reads (.msh, .vtu, .inp)")
    size: Optional[list[float]] = spec(None, doc="block: edge lengths along x, y, z", unit="m", length=3, gt=0)
    divisions: Optional[list[int]] = spec(None, doc="block: grid cubes along x, y, z", length=3, ge=1)
    origin: list[float] = spec(doc="block: corner with the smallest coordinates", unit="m", length=3,
                               factory=lambda: [0.0, 0.0, 0.0])
    path: Optional[str] = spec(None, doc="file: the mesh file (relative paths: from the scene file's folder)")
    scale: float = spec(1.0, doc="file: factor from the file's length unit to metres (1e-3 for mm)", gt=0)

    def check(self, path: str) -> None:
        if self.type == "block":
            for key in ("size", "divisions"):
                if getattr(self, key) is None:
                    raise SceneError(f"missing key '{path}.{key}' (a block mesh needs size and divisions)")
            if self.path is not None:
                raise SceneError(f"{path}.path is for type = 'file', not a block mesh")
        else:
            if self.path is None:
                raise SceneError(f"missing key '{path}.path' (a file mesh needs the mesh file)")
            if not Path(self.path).is_file():
                raise SceneError(f"{path}.path: mesh file {self.path!r} does not exist")
            if self.size is not None or self.divisions is not None:
                raise SceneError(f"{path}.size and {path}.divisions are for type = 'block', not a file mesh")


BlockMeshSpec = MeshSpec  # the skeleton's name for it


@dataclass(kw_only=True)
class MaterialSpec:
    E: float = spec(doc="Young's modulus", unit="Pa", gt=0)
    nu: float = spec(doc="Poisson's ratio", gt=-1, lt=0.5)
    rho: float = spec(7850.0, doc="density", unit="kg/m^3", gt=0)


@dataclass(kw_only=True)
class PlaneSpec:
    point: list[float] = spec(doc="a point of the plane", unit="m", length=3)
    normal: list[float] = spec(doc="the plane's normal", length=3)

    def check(self, path: str) -> None:
        if math.hypot(*self.normal) == 0.0:
            raise SceneError(f"{path}.normal must not be the zero vector")


@dataclass(kw_only=True)
class BoxSpec:
    min: list[float] = spec(doc="lower corner", unit="m", length=3)
    max: list[float] = spec(doc="upper corner", unit="m", length=3)

    def check(self, path: str) -> None:
        if any(lo > hi for lo, hi in zip(self.min, self.max)):
            raise SceneError(f"{path}.min must not exceed {path}.max in any component")


@dataclass(kw_only=True)
class BoundarySpec:
    """A named part of the body's boundary: the boundary triangles selected by one selector."""
    name: str = spec(doc="the name supports and the interface refer to")
    plane: Optional[PlaneSpec] = spec(None, doc="boundary triangles lying on this plane")
    box: Optional[BoxSpec] = spec(None, doc="boundary triangles whose corners all lie in this box")
    group: Optional[str] = spec(None, doc="a physical group / surface or node set of the mesh file")
    tolerance: float = spec(1e-6, doc="distance tolerance of plane/box, relative to the body's size", gt=0)

    def check(self, path: str) -> None:
        given = [k for k in ("plane", "box", "group") if getattr(self, k) is not None]
        if len(given) != 1:
            raise SceneError(f"{path} needs exactly one of plane, box, group (got {', '.join(given) or 'none'})")
        if self.name in BLOCK_FACES:
            raise SceneError(f"{path}.name '{self.name}' is a built-in face name; choose another")


Component = Literal["x", "y", "z"]


@dataclass(kw_only=True)
class SupportSpec:
    on: str = spec(doc="the boundary held: a face name (bottom, top, xmin, ...), a [[fem.boundaries]] name or a "
                       "physical group of the mesh file")
    components: list[Component] = spec(doc="displacement components held", factory=lambda: ["x", "y", "z"])
    displacement: list[float] = spec(doc="prescribed displacement (only the held components count)", unit="m",
                                     length=3, factory=lambda: [0.0, 0.0, 0.0])

    def check(self, path: str) -> None:
        if not self.components:
            raise SceneError(f"{path}.components must name at least one of x, y, z")


@dataclass(kw_only=True)
class ProbeSpec:
    name: str = spec(doc="name of the probe in the summary")
    point: list[float] = spec(doc="a point inside the body", unit="m", length=3)


@dataclass(kw_only=True)
class DynamicsSpec:
    enabled: bool = spec(False, doc="include the body's inertia (Newmark-beta, average acceleration, one step "
                                    "per coupling window); off: static")
    damping_alpha: float = spec(0.0, doc="Rayleigh mass-proportional damping", unit="1/s", ge=0)
    damping_beta: float = spec(0.0, doc="Rayleigh stiffness-proportional damping", unit="s", ge=0)


@dataclass(kw_only=True)
class FemSpec:
    order: Literal[1, 2] = spec(2, doc="element order: 1 (4-node) or 2 (10-node tetrahedra)")
    refine: int = spec(0, doc="uniform refinements of the mesh", ge=0, le=4)
    mesh: MeshSpec = spec(doc="the FE body's mesh")
    material: MaterialSpec = spec(doc="the FE body's elastic material")
    boundaries: list[BoundarySpec] = spec(doc="named boundary selections (plane, box or mesh group)",
                                          factory=list)
    fixed: list[str] = spec(doc="boundaries with every displacement component held at zero",
                            factory=lambda: ["bottom"])
    supports: list[SupportSpec] = spec(doc="further supports: chosen components, prescribed displacement",
                                       factory=list)
    interface: str = spec("top", doc="boundary whose triangles are the coupling surface (the DEM's facets)")
    probes: list[ProbeSpec] = spec(doc="points where displacement and stress are reported", factory=list)
    solver: str = spec("auto", doc="linear solver, a back-end of the FE solver by name; auto picks the fastest "
                       "installed (see BENCHMARKS.md)")
    dynamics: DynamicsSpec = spec(doc="inertia of the body (off by default)", factory=DynamicsSpec)
    motion: MotionSpec = spec(doc="prescribed rigid motion of the body (at rest by default), the schema of "
                              "dem.meshes' motion: the body is solved in its own frame, where the mesh, supports "
                              "and loads stay put (the contact forces turned into it); the DEM facets follow the "
                              "rigid motion plus the elastic displacement. With fem.dynamics the frame's inertial "
                              "loads act (linear acceleration, centrifugal, Euler, Coriolis); a static body feels "
                              "its contacts only", factory=MotionSpec)

    def check(self, path: str) -> None:
        if self.interface in self.fixed:
            raise SceneError(f"{path}.interface '{self.interface}' is also in {path}.fixed")
        if not self.fixed and not self.supports:
            raise SceneError(f"{path}.fixed must hold at least one face (a static body needs supports)")
        names = [b.name for b in self.boundaries]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise SceneError(f"{path}.boundaries[{i}].name '{name}' is used twice")
        if self.mesh.type == "block":
            known = set(BLOCK_FACES) | set(names)
            used = [(f"{path}.fixed[{i}]", n) for i, n in enumerate(self.fixed)]
            used += [(f"{path}.supports[{i}].on", s.on) for i, s in enumerate(self.supports)]
            used.append((f"{path}.interface", self.interface))
            for key, name in used:
                if name not in known:
                    raise SceneError(f"{key} = '{name}' is no boundary of the block (known: "
                                     f"{', '.join(sorted(known))})")
        probe_names = [p.name for p in self.probes]
        for i, name in enumerate(probe_names):
            if name in probe_names[:i]:
                raise SceneError(f"{path}.probes[{i}].name '{name}' is used twice")
        check_drive(self.motion, f"{path}.motion")
        if self.motion.limited and self.dynamics.enabled:
            raise SceneError(f"{path}.motion's limits hold the body's frame, which stops at once: an impulse the "
                             f"inertial loads of {path}.dynamics cannot take (leave out one of the two)")
