"""The scene's materials and per-pair laws as one array params[material_a, material_b, column], each row
filled by its law's module (the columns: `columns.py`), built once from a scene's [dem] and asked by everyone
who needs it: the solver's set-up, the time step, the effects, the master's check."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import LAWS, read
from .columns import DAMP, E_STAR, G_STAR, KN, KS, LAW, MU, MU_ROLL, N_COLUMNS  # noqa: F401 (the table's layout)
from .restitution import damping_for_restitution

SPHERE_LAW_IDS = [law.ID for law in LAWS if law.PARTICLES == "spheres"]
POLYHEDRA_LAW_IDS = [law.ID for law in LAWS if law.PARTICLES == "polyhedra"]


@dataclass(frozen=True)
class LawTable:
    names: list[str]  # the materials, in the order of the table's rows
    params: np.ndarray  # (materials, materials, N_COLUMNS)
    contacts: list  # the scene's contact entries: dem.contact, then dem.contact_pairs
    own: list  # each entry's own parameters (laws.read)

    def own_of(self, contact):
        return self.own[next(i for i, c in enumerate(self.contacts) if c is contact)]

    def _of(self, ids: list[int]) -> np.ndarray:
        return np.isin(self.params[:, :, LAW], ids)

    def friction_used(self) -> bool:
        return bool(np.any((self.params[:, :, MU] > 0.0) & self._of(SPHERE_LAW_IDS)))

    def volumetric_friction_used(self) -> bool:
        return bool(np.any((self.params[:, :, MU] > 0.0) & (self.params[:, :, KS] > 0.0)
                           & self._of(POLYHEDRA_LAW_IDS)))

    def rolling_used(self) -> bool:
        return bool(np.any(self.params[:, :, MU_ROLL] > 0.0))


def build(dem, own: list | None = None) -> LawTable:
    """The table of a scene's [dem]; `own`: its contact entries as `laws.read` read them (read here if not)."""
    own = read(dem) if own is None else own
    names = dem.material_names()
    table = LawTable(names, np.zeros((len(names), len(names), N_COLUMNS)), [dem.contact] + dem.contact_pairs, own)
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            contact = dem.law_for(a, b)
            law = LAWS[contact.law]
            table.params[i, j, LAW] = law.ID
            law.fill(table.params[i, j], contact, table.own_of(contact), dem.material(a), dem.material(b),
                     damping_for_restitution)
    return table
