"""The contact law of a material pair, evaluated from the parameter table (`table.py`)."""
from numba import njit

from . import coulomb
from .columns import LAW, MU
from .dispatch import by_law

force_and_tangent_stiffness = by_law("force_and_tangent_stiffness", "spheres")
normal_energy = by_law("elastic_energy", "spheres")


# Inlined into its callers (a pair, a wall row, a facet row): called, it cost the 8k bed's pair pass 13 %.
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def contact_force(p, overlap, rate, nx, ny, nz, vtx, vty, vtz, hist, row, m_eff, r_eff, dt):
    """Normal force magnitude (>= 0) and tangential force vector on the first body.

    `hist` has no rows when no pair of the scene has friction: then no tangential work is done at all.
    """
    fn, kt = force_and_tangent_stiffness(p[LAW], p, overlap, rate, r_eff, m_eff, dt)
    if hist.shape[0] == 0 or p[MU] == 0.0:
        return fn, 0.0, 0.0, 0.0
    ftx, fty, ftz = coulomb.tangential_force(hist, row, nx, ny, nz, vtx, vty, vtz, kt, p[MU], fn, dt)
    return fn, ftx, fty, ftz


# a call (at a window's first and last step only): inlined at the three kinds of rows, each copy of the laws'
# chain compiled anew
@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def stored_energy(p, overlap, r_eff, hist, row):
    """The energy a contact's springs hold: the normal law's and the tangential spring's k_t |xi|^2 / 2."""
    u, kt = normal_energy(p[LAW], p, overlap, r_eff)
    if hist.shape[0] == 0 or p[MU] == 0.0:
        return u
    return u + 0.5 * kt * (hist[row, 0] ** 2 + hist[row, 1] ** 2 + hist[row, 2] ** 2)
