"""Interface Newton: the Newton step of the interface residual with the DEM's contact tangent and the FE body's
compliance as its model Jacobian, corrected by the window's own iterations (after Sicklinger et al., IJNME 2014).

The window's fixed point is x = S f(x): x the facets' end-of-window displacement the DEM is driven with, f(x) the
facet forces it answers, S the FE body's interface compliance (`cosim/compliance.py`). With the DEM's tangent
K_c = -df/dx (particles held, `dem_solver/tangent.py`) the residual R(x) = S f(x) - x has the model Jacobian
-(I + S K_c), and the Newton step from r = x~ - x is

    d = M r,   M = (I + S K_c)^-1.

K_c is non-zero on the DOFs P of the vertices a contact touches only, so d = r - S[:, P] K_PP d_P with d_P from
(I + S_PP K_PP) d_P = r_P, solved by GMRES to `linear_tolerance`, S_PP applied from its kept columns (or one FE
solve per product where they do not fit).

The model is exact for kinematic particles on linear springs; particles that move within the window, contacts
that open or close, the rotation of the contact normals are what it misses, and on 6-node faces how a contact's
force spreads within its face (S applies H^T to K_c's facet-vertex forces, the exchange the faces' shape
functions: the same resultant and moment, `mapping.ConsistentFaceLoads`). The window's iterations correct it
by a least-squares (multi-secant) update of the model's inverse Jacobian, IQN with a model Jacobian: with
V = [r_k - r_(k-1), ...] and W = [x_k - x_(k-1), ...] from this window (and `reuse` earlier ones), the inverse
Jacobian that maps V to -W exactly and is the model's -M on what V does not span gives the step

    c = argmin |V c - r_k|,   x_(k+1) = x_k + M (r_k - V c) - W c,

one Newton solve per iteration, whatever M was at the iterations the columns come from. The first iteration of
a window with no history takes the plain Newton step x + M r. Where the FE body has no contact (K_c empty)
M = I and the step is IQN-ILS's, relaxed by `omega` while there is no history; the log says so once.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from cosim_common.scene.core import spec

from . import base
from .secants import Secants

NAME = "interface-newton"
DOC = "Newton step with the DEM's contact tangent and the FE compliance, corrected by IQN-ILS"
RANK = 2
OFFERS = "the DEM's contact tangent in a Newton step"
SMALLER = ()    # omega relaxes only the iterations with neither a tangent nor history


@dataclass(kw_only=True)
class Parameters:
    omega: float = spec(0.1, doc="interface-newton: the relaxation of an iteration with neither a contact tangent "
                        "nor history (no contact on the FE body yet)", gt=0, le=1)
    reuse: int = spec(0, doc="interface-newton: past windows whose corrections are reused", ge=0)
    filter: float = spec(1e-2, doc="interface-newton: QR filter limit of the corrections", gt=0, lt=1)
    linear_tolerance: float = spec(1e-6, doc="interface-newton: relative tolerance of the Newton step's GMRES "
                                   "solve (looser saves FE solves where the compliance is applied one vector at "
                                   "a time)", gt=0, lt=1)


@dataclass
class InterfaceModel:
    """What a tangent-using accelerator is given with each iteration: the DEM's K_c (CSR over the DEM facet
    vertex DOFs) and the FE compliance (`cosim.compliance.InterfaceCompliance`)."""
    tangent: object
    compliance: object


class Accelerator(base.Accelerator):
    uses_tangent = True

    def __init__(self, spec: Parameters):
        self.omega = spec.omega
        self.linear_tolerance = spec.linear_tolerance
        self.secants = Secants(spec.reuse, spec.filter)      # columns of residuals (V) and guesses (W)
        self.told_no_tangent = False
        self.newton = False

    def start_window(self) -> None:
        self.secants.start_window()

    def update(self, x: np.ndarray, x_tilde: np.ndarray, model: InterfaceModel | None = None) -> np.ndarray:
        r = (x_tilde - x).ravel()
        self.secants.record(r, x.ravel())
        fit = self.secants.least_squares(r)
        rest, secant = (r, 0.0) if fit is None else (r - fit[1], fit[2])
        tangent = None if model is None else model.tangent
        self.newton = tangent is not None and tangent.nnz > 0
        if self.newton:
            step = self.newton_step(rest, tangent, model.compliance)
        else:
            if not self.told_no_tangent:
                print("interface-newton: no contact on the FE body, so no tangent: IQN-ILS steps until one forms",
                      file=sys.stderr, flush=True)
                self.told_no_tangent = True
            step = rest if fit is not None else self.omega * rest
        return (x.ravel() + step - secant).reshape(x.shape)

    def newton_step(self, r: np.ndarray, tangent, compliance) -> np.ndarray:
        """d = (I + S K_c)^-1 r."""
        from scipy.sparse.linalg import LinearOperator, gmres
        touched = np.flatnonzero(np.diff(tangent.indptr))
        k_pp = tangent[touched][:, touched]
        if compliance.keeps(touched):
            index = compliance.columns_for(touched)
            s_pp = compliance.columns[np.ix_(touched, index)]

            def s_times(v_p):
                return compliance.times(index, v_p)

            def matvec(y):
                return y + s_pp @ (k_pp @ y)
        else:
            def s_times(v_p):
                full = np.zeros(compliance.n_dofs)
                full[touched] = v_p
                return compliance.apply(full)

            def matvec(y):
                return y + s_times(k_pp @ y)[touched]

        n = len(touched)
        # an inexact step is still a step: the outer iteration corrects what GMRES leaves after its budget
        d_p, _ = gmres(LinearOperator((n, n), matvec=matvec), r[touched], rtol=self.linear_tolerance, atol=0.0,
                       restart=min(n, 60), maxiter=20)
        return r - s_times(k_pp @ d_p)

    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None:
        if x is not None:
            self.secants.record((x_tilde - x).ravel(), x.ravel())
        self.secants.end_window()

    @property
    def relaxation(self) -> float | None:
        return None if self.newton or self.secants.used_columns else self.omega

    def state(self) -> dict:
        return self.secants.state()

    def load_state(self, state: dict) -> None:
        self.secants.load_state(state)
