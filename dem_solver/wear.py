"""Archard's wear of the facets, on only when the scene has [dem.wear].

Per facet and step, from each contact row on it that slips: the worn volume k F_n ds / H, and the two
energy measures users compare tools by, sum F_n ds and sum F_t ds. ds is the row's Coulomb slip of the step,
the part of the tangential motion the spring did not store, so a contact that sticks and vibrates wears
nothing: a polyhedron's from its law (a last history column that exists only with wear on, volumetric.SLIP,
written in a step that slides, taken and cleared here), a sphere's from its contact at the cap (sphere_rows).
A polyhedron's contact spread over several facets (poly_facet.patch_forces) wears each by its row's share of
the force, with the contact's one slip.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .contacts.poly_facet import NORMAL as ROW_NORMAL
from .contacts.poly_facet import VOLUME as ROW_VOLUME
from .laws.table import MU
from .laws.volumetric import SLIP as POLYHEDRON_SLIP

VOLUME, NORMAL_WORK, SHEAR_WORK = 0, 1, 2     # the columns of the (n_facets, 3) wear array
COLUMNS = 3


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _add(wear, f, fx, fy, fz, nx, ny, nz, slip, coefficient, hardness):
    fn = abs(fx * nx + fy * ny + fz * nz)
    ft = max(0.0, fx * fx + fy * fy + fz * fz - fn * fn) ** 0.5
    wear[f, VOLUME] += coefficient * fn * slip / hardness[f]
    wear[f, NORMAL_WORK] += fn * slip
    wear[f, SHEAR_WORK] += ft * slip


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def polyhedron_rows(wear, cand_facet, force, contact, hist):
    """The polyhedra's facet rows (poly_facet's contact array: volume, the contact's normal) into `wear`
    (records.Wear; None: wear off, and nothing of this is compiled)."""
    if wear is None:
        return
    if hist.shape[0] == 0:  # friction off: no slip
        return
    facet_wear, coefficient, hardness = wear.wear, wear.wear_coefficient, wear.facet_hardness
    for r in range(cand_facet.shape[0]):
        slip = hist[r, POLYHEDRON_SLIP]
        hist[r, POLYHEDRON_SLIP] = 0.0
        if contact[r, ROW_VOLUME] > 0.0 and slip > 0.0:
            _add(facet_wear, cand_facet[r], force[r, 0], force[r, 1], force[r, 2], contact[r, ROW_NORMAL],
                 contact[r, ROW_NORMAL + 1], contact[r, ROW_NORMAL + 2], slip, coefficient, hardness)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def sphere_rows(spheres, run, surface, lists, contacts, wear):
    """The spheres' facet rows (sphere_facet's per-row force, point, normal, weights and overlap). A sphere's
    contact slides when its tangential force is at the Coulomb cap, mu F_n; it then slips |v_t| dt, v_t the
    tangential velocity of the sphere's point against the facet's. Counted here rather than in the law, whose
    kernel every pair of spheres runs: any write there cost a settled bed of 8k spheres 10-30 % of its speed
    with wear off. Into `wear` (the records: records.py; None: wear off, and nothing of this is compiled)."""
    if wear is None:
        return
    pos, vel, omega, mat = spheres.pos, spheres.vel, spheres.omega, spheres.material
    params, dt = run.params, run.dt
    tri, vert_vel, facet_mat = surface.tri, surface.vert_vel, surface.facet_mat
    cand_start, cand_facet = lists.cand_start, lists.cand_facet
    point, force, normal, weight, overlap = contacts.c_point, contacts.c_force, contacts.c_normal, contacts.c_weight, \
        contacts.c_overlap
    facet_wear, coefficient, hardness = wear.wear, wear.wear_coefficient, wear.facet_hardness
    for i in range(cand_start.shape[0] - 1):
        for r in range(cand_start[i], cand_start[i + 1]):
            if overlap[r] <= 0.0:
                continue
            f = cand_facet[r]
            nx, ny, nz = normal[r, 0], normal[r, 1], normal[r, 2]
            fn = abs(force[r, 0] * nx + force[r, 1] * ny + force[r, 2] * nz)
            ft = max(0.0, force[r, 0] ** 2 + force[r, 1] ** 2 + force[r, 2] ** 2 - fn * fn) ** 0.5
            if fn <= 0.0 or ft < (1.0 - 1e-9) * params[mat[i], facet_mat[f], MU] * fn:
                continue
            ax, ay, az = point[r, 0] - pos[i, 0], point[r, 1] - pos[i, 1], point[r, 2] - pos[i, 2]
            vx = vel[i, 0] + omega[i, 1] * az - omega[i, 2] * ay
            vy = vel[i, 1] + omega[i, 2] * ax - omega[i, 0] * az
            vz = vel[i, 2] + omega[i, 0] * ay - omega[i, 1] * ax
            for k in range(3):
                corner = tri[f, k]
                vx -= weight[r, k] * vert_vel[corner, 0]
                vy -= weight[r, k] * vert_vel[corner, 1]
                vz -= weight[r, k] * vert_vel[corner, 2]
            vn = vx * nx + vy * ny + vz * nz
            slip = ((vx - vn * nx) ** 2 + (vy - vn * ny) ** 2 + (vz - vn * nz) ** 2) ** 0.5 * dt
            if slip > 0.0:
                _add(facet_wear, f, force[r, 0], force[r, 1], force[r, 2], nx, ny, nz, slip, coefficient, hardness)


def summary(wear: np.ndarray, areas: np.ndarray) -> dict:
    """summary.json's `wear`: total worn volume, the deepest facet's depth (volume over area), the energy
    measures."""
    depth = wear[:, VOLUME] / np.where(areas > 0.0, areas, np.inf)
    return {"volume": float(wear[:, VOLUME].sum()), "max_depth": float(depth.max(initial=0.0)),
            "normal_force_times_slip": float(wear[:, NORMAL_WORK].sum()),
            "friction_work": float(wear[:, SHEAR_WORK].sum())}
