"""Archard's wear of the facets, on only when the scene has [dem.wear].

Per facet and step, from each contact row on it that slips: the worn volume k F_n ds / H, and the two
energy measures users compare tools by, sum F_n ds and sum F_t ds. ds is the row's Coulomb slip of the step
(the laws write it into a last history column, which exists only with wear on: `coulomb.SLIP`,
`volumetric.SLIP`): the part of the tangential motion the spring did not store, so a contact that sticks
and vibrates wears nothing. A polyhedron's contact spread over several facets (poly_facet.patch_forces)
wears each by its row's share of the force, with the contact's one slip.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .contacts.poly_facet import NORMAL as ROW_NORMAL
from .contacts.poly_facet import VOLUME as ROW_VOLUME
from .laws.coulomb import SLIP as SPHERE_SLIP
from .laws.volumetric import SLIP as POLYHEDRON_SLIP

VOLUME, NORMAL_WORK, SHEAR_WORK = 0, 1, 2     # the columns of the (n_facets, 3) wear array
COLUMNS = 3


@njit(cache=True, nogil=True, inline="always")
def _add(wear, f, fx, fy, fz, nx, ny, nz, slip, coefficient, hardness):
    fn = abs(fx * nx + fy * ny + fz * nz)
    ft = max(0.0, fx * fx + fy * fy + fz * fz - fn * fn) ** 0.5
    wear[f, VOLUME] += coefficient * fn * slip / hardness[f]
    wear[f, NORMAL_WORK] += fn * slip
    wear[f, SHEAR_WORK] += ft * slip


@njit(cache=True, nogil=True)
def polyhedron_rows(cand_facet, force, contact, hist, coefficient, hardness, wear):
    """The polyhedra's facet rows (poly_facet's contact array: volume, the contact's normal)."""
    if hist.shape[0] == 0:
        return
    for r in range(cand_facet.shape[0]):
        slip = hist[r, POLYHEDRON_SLIP]
        if contact[r, ROW_VOLUME] > 0.0 and slip > 0.0:
            _add(wear, cand_facet[r], force[r, 0], force[r, 1], force[r, 2], contact[r, ROW_NORMAL],
                 contact[r, ROW_NORMAL + 1], contact[r, ROW_NORMAL + 2], slip, coefficient, hardness)


@njit(cache=True, nogil=True)
def sphere_rows(cand_facet, force, normal, overlap, hist, coefficient, hardness, wear):
    """The spheres' facet rows (sphere_facet's per-row force, normal and overlap)."""
    if hist.shape[0] == 0:
        return
    for r in range(cand_facet.shape[0]):
        slip = hist[r, SPHERE_SLIP]
        if overlap[r] > 0.0 and slip > 0.0:
            _add(wear, cand_facet[r], force[r, 0], force[r, 1], force[r, 2], normal[r, 0], normal[r, 1],
                 normal[r, 2], slip, coefficient, hardness)


def summary(wear: np.ndarray, areas: np.ndarray) -> dict:
    """summary.json's `wear`: total worn volume, the deepest facet's depth (volume over area), the energy
    measures."""
    depth = wear[:, VOLUME] / np.where(areas > 0.0, areas, np.inf)
    return {"volume": float(wear[:, VOLUME].sum()), "max_depth": float(depth.max(initial=0.0)),
            "normal_force_times_slip": float(wear[:, NORMAL_WORK].sum()),
            "friction_work": float(wear[:, SHEAR_WORK].sum())}
