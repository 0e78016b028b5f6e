"""IQN-ILS: interface quasi-Newton with an inverse Jacobian from least squares (Degroote et al. 2009).

From the differences of residuals V = [dr_i] and of operator outputs W = [dx~_i] of this window's iterations
(and of up to `reuse` past windows), c = argmin |V c + r_k| and x_next = x~_k + W c. Columns are QR-filtered:
a column whose part orthogonal to the newer ones is below `filter` times its norm is dropped, so
near-dependent columns (and zero residual differences) never reach the least-squares solve. With no usable
column (first iteration of the first window) it falls back to constant relaxation.
"""
from __future__ import annotations

import numpy as np


class IQNILS:
    def __init__(self, spec):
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

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        r = (x_tilde - x).ravel()
        xt = x_tilde.ravel()
        if self.last_r is not None:
            self.V.insert(0, r - self.last_r)
            self.W.insert(0, xt - self.last_xt)
        self.last_r, self.last_xt = r.copy(), xt.copy()
        V = self.V + [v for pv, _ in self.past for v in pv]
        W = self.W + [w for _, pw in self.past for w in pw]
        Q, R, kept = self._filtered_qr(V)
        self.used_columns = len(kept)
        if not kept:
            return x + self.omega * (x_tilde - x)
        c = np.linalg.solve(R, -(Q.T @ r))
        step = np.column_stack([W[i] for i in kept]) @ c
        return (xt + step).reshape(x.shape)

    def _filtered_qr(self, columns: list[np.ndarray]):
        """Modified Gram-Schmidt over the columns, newest first, dropping near-dependent ones."""
        q_cols, r_rows, kept = [], [], []
        for index, v in enumerate(columns):
            norm = float(np.linalg.norm(v))
            if norm == 0.0 or not np.isfinite(norm):
                continue
            w = v.copy()
            coeffs = []
            for q in q_cols:
                coeff = float(q @ w)
                w -= coeff * q
                coeffs.append(coeff)
            rest = float(np.linalg.norm(w))
            if rest < self.filter * norm:
                continue
            q_cols.append(w / rest)
            r_rows.append(coeffs + [rest])
            kept.append(index)
        if not kept:
            return None, None, []
        n = len(kept)
        R = np.zeros((n, n))
        for j, row in enumerate(r_rows):
            R[:len(row), j] = row
        return np.column_stack(q_cols), R, kept

    def end_window(self) -> None:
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
