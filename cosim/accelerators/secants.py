"""The difference columns of a multi-secant accelerator and their least squares, shared by IQN-ILS and
interface-newton: this window's columns, newest first, and those of up to `reuse` earlier windows.
"""
from __future__ import annotations

import numpy as np


def solve_triangular(*args, **kwargs):
    # scipy.linalg imported on first use, not with the master (whose start-up it would lengthen)
    from scipy.linalg import solve_triangular as solve
    return solve(*args, **kwargs)


class Secants:
    """Columns V = [a_k - a_(k-1), ...] and W = [b_k - b_(k-1), ...] of the quantities a, b an accelerator
    records each iteration; a window's columns, the converged iteration's included, are kept for `reuse` windows."""

    def __init__(self, reuse: int, filter_limit: float):
        self.reuse = reuse
        self.filter = filter_limit
        self.past: list[tuple[list, list]] = []         # (V, W) of converged windows, newest first
        self.V: list[np.ndarray] = []
        self.W: list[np.ndarray] = []
        self.last: tuple[np.ndarray, np.ndarray] | None = None
        self.used_columns = 0

    def start_window(self) -> None:
        self.V, self.W = [], []
        self.last = None

    def record(self, a: np.ndarray, b: np.ndarray) -> None:
        if self.last is not None:
            self.V.insert(0, a - self.last[0])
            self.W.insert(0, b - self.last[1])
        self.last = (a.copy(), b.copy())

    def least_squares(self, r: np.ndarray):
        """(c, V c, W c) with c = argmin |V c - r| over the usable columns; None without one."""
        V = self.V + [v for pv, _ in self.past for v in pv]
        W = self.W + [w for _, pw in self.past for w in pw]
        Qt, R, kept = filtered_qr(V, self.filter)
        self.used_columns = len(kept)
        if not kept:
            return None
        c = solve_triangular(R, Qt @ r, check_finite=False)
        return c, c @ np.array([V[i] for i in kept]), c @ np.array([W[i] for i in kept])

    def end_window(self) -> None:
        if self.reuse > 0 and self.V:
            self.past.insert(0, (list(self.V), list(self.W)))
            del self.past[self.reuse:]
        self.start_window()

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
