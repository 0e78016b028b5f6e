"""The contact law of a material pair, evaluated from the parameter table (`table.py`)."""
from numba import njit

from . import coulomb, hertz_mindlin, linear
from .table import DAMP, E_STAR, G_STAR, KN, KS, LAW, MU

LINEAR = 0


@njit(cache=True, nogil=True)
def contact_force(p, overlap, rate, nx, ny, nz, vtx, vty, vtz, hist, row, m_eff, r_eff, dt):
    """Normal force magnitude (>= 0) and tangential force vector on the first body.

    `hist` has no rows when no pair of the scene has friction: then no tangential work is done at all.
    """
    if p[LAW] == LINEAR:
        fn = linear.normal_force(overlap, rate, p[KN], p[DAMP], m_eff)
        kt = p[KS]
    else:
        fn = hertz_mindlin.normal_force(overlap, rate, p[E_STAR], r_eff, p[DAMP], m_eff)
        kt = hertz_mindlin.tangential_stiffness(overlap, p[G_STAR], r_eff)
    if hist.shape[0] == 0 or p[MU] == 0.0:
        return fn, 0.0, 0.0, 0.0
    ftx, fty, ftz = coulomb.tangential_force(hist, row, nx, ny, nz, vtx, vty, vtz, kt, p[MU], fn, dt)
    return fn, ftx, fty, ftz
