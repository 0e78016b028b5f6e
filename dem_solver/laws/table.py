"""The scene's materials and per-pair laws as one array params[material_a, material_b, column]."""
from __future__ import annotations

import math

import numpy as np

from .restitution import HERTZ, LINEAR, damping_for_restitution

LAW, KN, KS, DAMP, MU, MU_ROLL, E_STAR, G_STAR = range(8)
N_COLUMNS = 8
# The volumetric law of polyhedra: KN is k_n in N/m^3, KS k_s in N/m (0: no friction), MU tan(friction angle).
VOLUMETRIC = 2


def _inverse_modulus(material) -> tuple[float, float]:
    """(1 - nu^2)/E and 2 (2 - nu)(1 + nu)/E of one side of a Hertz-Mindlin contact (0 when rigid)."""
    if material.young is None:
        return 0.0, 0.0
    nu = material.poisson
    return (1.0 - nu * nu) / material.young, 2.0 * (2.0 - nu) * (1.0 + nu) / material.young


def law_for(dem, a: str, b: str):
    for pair in dem.contact_pairs:
        if sorted(pair.materials) == sorted([a, b]):
            return pair
    return dem.contact


def build(dem) -> tuple[list[str], np.ndarray]:
    names = dem.material_names()
    params = np.zeros((len(names), len(names), N_COLUMNS))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            law = law_for(dem, a, b)
            row = params[i, j]
            if law.law == "volumetric":
                row[LAW] = VOLUMETRIC
                row[KN] = law.volumetric_stiffness
                if law.friction_angle > 0.0:
                    row[KS] = law.tangential_stiffness
                    row[MU] = math.tan(law.friction_angle)
                continue
            if law.law == "linear":
                row[LAW] = LINEAR
                row[KN] = law.stiffness
                row[KS] = law.tangential_stiffness if law.tangential_stiffness is not None else 2 / 7 * law.stiffness
                row[DAMP] = damping_for_restitution(LINEAR, law.restitution)
            else:
                ea, ga = _inverse_modulus(dem.material(a))
                eb, gb = _inverse_modulus(dem.material(b))
                row[LAW] = HERTZ
                # two rigid materials (e.g. the implicit 'default' no particle uses) make no Hertz contact
                row[E_STAR] = 1.0 / (ea + eb) if ea + eb > 0 else 0.0
                row[G_STAR] = 1.0 / (ga + gb) if ga + gb > 0 else 0.0
                row[DAMP] = damping_for_restitution(HERTZ, law.restitution)
            row[MU] = law.friction
            row[MU_ROLL] = law.rolling_friction
    return names, params


def friction_used(params: np.ndarray) -> bool:
    return bool(np.any((params[:, :, MU] > 0.0) & (params[:, :, LAW] != VOLUMETRIC)))


def volumetric_friction_used(params: np.ndarray) -> bool:
    return bool(np.any((params[:, :, MU] > 0.0) & (params[:, :, KS] > 0.0) & (params[:, :, LAW] == VOLUMETRIC)))


def rolling_used(params: np.ndarray) -> bool:
    return bool(np.any(params[:, :, MU_ROLL] > 0.0))
