"""The scene's materials and per-pair laws as one array params[material_a, material_b, column], each row
filled by its law's module (the columns: `columns.py`)."""
from __future__ import annotations

import numpy as np

from . import LAWS, own_parameters
from .columns import DAMP, E_STAR, G_STAR, KN, KS, LAW, MU, MU_ROLL, N_COLUMNS  # noqa: F401 (the table's layout)
from .restitution import damping_for_restitution

SPHERE_LAW_IDS = [law.ID for law in LAWS if law.PARTICLES == "spheres"]
POLYHEDRA_LAW_IDS = [law.ID for law in LAWS if law.PARTICLES == "polyhedra"]


def build(dem) -> tuple[list[str], np.ndarray]:
    names = dem.material_names()
    params = np.zeros((len(names), len(names), N_COLUMNS))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            contact = dem.law_for(a, b)
            law = LAWS[contact.law]
            params[i, j, LAW] = law.ID
            law.fill(params[i, j], contact, own_parameters(contact), dem.material(a), dem.material(b),
                     damping_for_restitution)
    return names, params


def _of(params: np.ndarray, ids: list[int]) -> np.ndarray:
    return np.isin(params[:, :, LAW], ids)


def friction_used(params: np.ndarray) -> bool:
    return bool(np.any((params[:, :, MU] > 0.0) & _of(params, SPHERE_LAW_IDS)))


def volumetric_friction_used(params: np.ndarray) -> bool:
    return bool(np.any((params[:, :, MU] > 0.0) & (params[:, :, KS] > 0.0) & _of(params, POLYHEDRA_LAW_IDS)))


def rolling_used(params: np.ndarray) -> bool:
    return bool(np.any(params[:, :, MU_ROLL] > 0.0))
