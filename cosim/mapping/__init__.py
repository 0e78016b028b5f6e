"""Mappings between the DEM's loads and the FE coupling surface, chosen by `coupling.mapping`.

- `vertex`: one sparse matrix H from the DEM facet vertices to the FE surface nodes (forces H^T, displacements H).
- `footprint`: contact forces spread as uniform tractions over their footprints (stresses under contacts).
- `PointLoads`: point forces anywhere on the surface (force files).
Every mapping reports the relative force and moment conservation errors of an exchange.
"""
from .footprint import FootprintMapping
from .surface import FeSurface, MappingError, conservation, triangle_shape_functions
from .vertex import PointLoads, VertexMapping

MAPPINGS = {"vertex": VertexMapping, "footprint": FootprintMapping}

__all__ = ["FeSurface", "FootprintMapping", "MAPPINGS", "MappingError", "PointLoads", "VertexMapping",
           "conservation", "triangle_shape_functions"]
