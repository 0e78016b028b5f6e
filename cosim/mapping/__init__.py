"""Mappings between the DEM's loads and the FE coupling surface, chosen by `coupling.mapping`; a coupling mapping
is a module declaring NAME, DOC, NEEDS_CONTACTS (the DEM sends its contacts) and `for_coupling(...)`, which
builds a `Mapping`, and its line in MAPPINGS. The DEM's facets of the FE body are the FE surface's own (`faces`:
3-node faces, or the 4 sub-triangles of each 6-node face) unless the scene brings a facet mesh of its own; on
6-node faces of its own the DEM always sends its contacts, and their forces are consistent loads.

- `vertex`: one sparse matrix H from the DEM facet vertices to the FE surface nodes (forces H^T, displacements H;
  on 6-node faces forces through the faces' shape functions at the contact points).
- `footprint`: contact forces spread over their footprints with the contact's own pressure (stresses under
  contacts).
- `PointLoads`: point forces anywhere on the surface (force files).
Every mapping reports the relative force and moment conservation errors of an exchange.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from cosim_common.registry import Registry

from . import faces, footprint, vertex
from .footprint import FootprintMapping
from .surface import FeSurface, MappingError, conservation, triangle_shape_functions
from .vertex import ConsistentFaceLoads, PointLoads, VertexMapping

MAPPINGS = Registry("mapping", (vertex, footprint))


class Mapping(Protocol):
    """What the master exchanges through: the loads of one exchange (the DEM's forces as mapped, the FE nodal
    forces, the relative force and moment errors), the FE displacements at the DEM's facet vertices, and the
    DEM vertex forces through the transpose of that."""
    def loads(self, vertex_force: np.ndarray, dem_reply) -> tuple[np.ndarray, np.ndarray, float, float]: ...
    def displacements_to_dem(self, fe_displacement: np.ndarray) -> np.ndarray: ...
    def vertex_forces_to_fe(self, vertex_force: np.ndarray) -> np.ndarray:
        """DEM facet-vertex forces as FE nodal forces, the transpose of displacements_to_dem (the interface
        compliance the implicit coupling's Newton step asks for)."""


__all__ = ["ConsistentFaceLoads", "FeSurface", "FootprintMapping", "MAPPINGS", "Mapping", "MappingError", "PointLoads",
           "VertexMapping", "conservation", "faces", "triangle_shape_functions"]
