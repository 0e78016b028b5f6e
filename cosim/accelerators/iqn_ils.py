"""IQN-ILS: interface quasi-Newton with an inverse Jacobian from least squares (Degroote et al. 2009).

From the differences of residuals V = [dr_i] and of operator outputs W = [dx~_i] of this window's iterations
(and of up to `reuse` past windows, the converged iteration's difference included, as preCICE keeps it),
c = argmin |V c + r_k| and x_next = x~_k + W c. Columns are QR-filtered:
a column whose part orthogonal to the newer ones is below `filter` times its norm is dropped, so
near-dependent columns (and zero residual differences) never reach the least-squares solve. With no usable
column (first iteration of the first window) it falls back to constant relaxation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim_common.scene.core import spec

NAME = "iqn-ils"
DOC = "IQN-ILS quasi-Newton"


@dataclass(kw_only=True)
class Parameters:
    omega: float = spec(0.1, doc="iqn-ils: the relaxation of an iteration with no usable history", gt=0, le=1)
    reuse: int = spec(8, doc="iqn-ils: past windows whose iterations are reused", ge=0)
    filter: float = spec(1e-2, doc="iqn-ils: QR filter limit (drop near-dependent columns)", gt=0, lt=1)


def solve_triangular(*args, **kwargs):
    # scipy.linalg imported on first use, not with the master (whose start-up it would lengthen)
    from scipy.linalg import solve_triangular as solve
    return solve(*args, **kwargs)


class Accelerator:
    uses_tangent = False

    def __init__(self, spec: Parameters):
        self.omega = spec.omega
        self.reuse = spec.reuse
        self.filter = spec.filter
        self.past: list[tuple[np.ndarray, np.ndarray]] = []  # (V, W) of converged windows, newest first
        self.V: list[np.ndarray] = []
        self.W: list[np.ndarray] = []
        self.last_r: np.ndarray | None = None
        self.last_xt: np.ndarray | None = None
        self.used_columns = 0

    def start_window(self) -> None:
        self.V, self.W = [], []
        self.last_r = self.last_xt = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray:
        r = (x_tilde - x).ravel()
        xt = x_tilde.ravel()
        if self.last_r is not None:
            self.V.insert(0, r - self.last_r)
            self.W.insert(0, xt - self.last_xt)
        self.last_r, self.last_xt = r.copy(), xt.copy()
        V = self.V + [v for pv, _ in self.past for v in pv]
        W = self.W + [w for _, pw in self.past for w in pw]
        Qt, R, kept = filtered_qr(V, self.filter)
        self.used_columns = len(kept)
        if not kept:
            return x + self.omega * (x_tilde - x)
        c = solve_triangular(R, -(Qt @ r), check_finite=False)
        step = c @ np.array([W[i] for i in kept])
        return (xt + step).reshape(x.shape)

    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None:
        if x is not None and self.last_r is not None:
            self.V.insert(0, (x_tilde - x).ravel() - self.last_r)
            self.W.insert(0, x_tilde.ravel() - self.last_xt)
        if self.reuse > 0 and self.V:
            self.past.insert(0, (list(self.V), list(self.W)))
            del self.past[self.reuse:]
        self.V, self.W = [], []
        self.last_r = self.last_xt = None

    @property
    def relaxation(self) -> float:
        return None if self.used_columns else self.omega

    def state(self) -> dict:
        state = {}
        for i, (pv, pw) in enumerate(self.past):
            state[f"V{i}"], state[f"W{i}"] = np.array(pv), np.array(pw)
        return state

    def load_state(self, state: dict) -> None:
        self.past = []
        while f"V{len(self.past)}" in state:
            i = len(self.past)
            self.past.append((list(state[f"V{i}"]), list(state[f"W{i}"])))


def filtered_qr(columns: list[np.ndarray], limit: float):
    """QR of the columns, newest first, without the near-dependent ones: (Q^T, R, kept indices).

    The filter runs Gram-Schmidt on the small Gram matrix V^T V: a column whose part orthogonal to the kept
    newer ones is below `limit` times its norm is dropped. The kept columns are then factorized by
    Cholesky-QR twice (orthogonal to rounding once the filter bounds their condition number). Both passes
    are matrix products over the interface, where a Python Gram-Schmidt or LAPACK's Householder QR of a
    tall, narrow matrix took seconds at 300k unknowns.
    """
    kept = [i for i, v in enumerate(columns) if np.isfinite(norm := float(np.linalg.norm(v))) and norm > 0.0]
    if not kept:
        return None, None, []
    Vt = np.array([columns[i] for i in kept])  # rows: a row-major stack is ~10x faster than column_stack
    chosen, R = _filter(Vt @ Vt.T, limit)
    kept = [kept[i] for i in chosen]
    Qt = solve_triangular(R, Vt[chosen], trans="T", check_finite=False)
    R2 = np.linalg.cholesky(Qt @ Qt.T).T
    return solve_triangular(R2, Qt, trans="T", check_finite=False), R2 @ R, kept


def _filter(gram: np.ndarray, limit: float) -> tuple[list[int], np.ndarray]:
    """Columns kept in order, and the Cholesky factor R (R^T R = their Gram matrix)."""
    k = gram.shape[0]
    R = np.zeros((k, k))
    chosen: list[int] = []
    for i in range(k):
        j = len(chosen)
        r = solve_triangular(R[:j, :j], gram[chosen, i], trans="T", check_finite=False) if j else np.zeros(0)
        rest2 = gram[i, i] - float(r @ r)
        if rest2 <= limit ** 2 * gram[i, i]:
            continue
        R[:j, j] = r
        R[j, j] = np.sqrt(rest2)
        chosen.append(i)
    return chosen, R[:len(chosen), :len(chosen)]
