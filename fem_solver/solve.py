"""Linear solves with the matrix factorized (or the preconditioner built) once per run and reused.

Back-ends, chosen by `fem.solver` (measured in BENCHMARKS.md, "## FEM"):
  cholmod  supernodal sparse Cholesky with METIS (pip: sksparse-minimal; called through ctypes so that the
           GIL is free for the heartbeat; OpenBLAS from cmeel-openblas makes it ~6x faster);
  pardiso  MKL PARDISO, SPD (pip: pypardiso, which pulls the ~230 MB mkl wheel: the optional extra `fast`);
  superlu  scipy's SuperLU, symmetric mode, in METIS's nested-dissection order (pip: pymetis, a dependency:
           the default install's back-end);
  pyamg    CG preconditioned by smoothed-aggregation AMG given the rigid-body modes, warm-started from the
           previous solution (coupling iterations change the load a little).
`auto` takes the first installed of AUTO_ORDER.
"""
from __future__ import annotations

import importlib.util
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import SolverUnavailable

AUTO_ORDER = ("cholmod", "pardiso", "superlu")


FRAME_ITERATIONS = 50
FRAME_TOLERANCE = 1e-12


class FrameDivergence(ValueError):
    """A turning body's frame loads did not reach a fixed point within the step."""


class SingularStiffness(ValueError):
    """The back-end could not factorize the reduced stiffness (a material constant at the end of the float
    range, or a mesh the checks at load did not catch); one line for the user."""


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def nested_dissection(A, node_of_row: np.ndarray) -> np.ndarray:
    """METIS's nested-dissection order of the rows of the SPD matrix A, on the graph of the FE nodes (the rows of
    a node consecutive in `node_of_row`, and kept together); returns p with A[p][:, p] the reordered matrix."""
    import pymetis
    A = sp.csr_matrix(A)
    nodes, group, sizes = np.unique(node_of_row, return_inverse=True, return_counts=True)
    rows = np.repeat(group, np.diff(A.indptr))
    G = sp.csr_matrix((np.ones(A.nnz), (rows, group[A.indices])), shape=(len(nodes), len(nodes)))
    G.setdiag(0)
    G.eliminate_zeros()
    G.sort_indices()
    graph = pymetis.CSRAdjacency(adj_starts=G.indptr.astype(np.int32), adjacent=G.indices.astype(np.int32))
    order, _ = pymetis.nested_dissection(graph, vweights=sizes.astype(np.int32))
    order = np.asarray(order)
    first = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    k = np.arange(sizes.max())[None, :]
    return (first[order][:, None] + k)[k < sizes[order][:, None]]


class SuperLU:
    """scipy's SuperLU on the matrix in METIS's nested-dissection order (pymetis): 50k-DOF P2 set-up 7.4 s
    against 15-21 s with SuperLU's own MMD ordering, and 30 % less memory (BENCHMARKS.md, "FEM")."""
    name = "superlu"
    solves_blocks = True

    def __init__(self, A, near_null=None, node_of_row=None):
        self.p = nested_dissection(A, np.arange(A.shape[0]) if node_of_row is None else node_of_row)
        self.inverse = np.empty_like(self.p)
        self.inverse[self.p] = np.arange(len(self.p))
        reordered = sp.csc_matrix(A)[self.p][:, self.p].tocsc()
        # SPD: no pivoting, and NATURAL keeps METIS's order (SuperLU still postorders the elimination tree)
        self.lu = spla.splu(reordered, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})

    def solve(self, b, x0=None):
        return self.lu.solve(b[self.p])[self.inverse]


_OPENBLAS: list = []


def preload_openblas() -> str | None:
    """Loads an unprefixed OpenBLAS with RTLD_GLOBAL so that CHOLMOD's dense kernels (dgemm_, dpotrf_, ...)
    bind to it instead of the reference BLAS its wheel bundles: ~6x faster factorization. Must run before
    CHOLMOD is imported. Sources: the PyPI wheel cmeel-openblas (needs the system libgfortran.so.5), then
    Debian's libopenblas0-pthread. Without either, nothing happens and CHOLMOD still works, slower."""
    import ctypes
    import glob
    import os
    import sysconfig
    if _OPENBLAS:
        return _OPENBLAS[0]
    if os.environ.get("FEM_SOLVER_NO_OPENBLAS"):
        _OPENBLAS.append(None)
        return None
    candidates = glob.glob(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "lib",
                                        "libopenblas.so.0"))
    candidates.append("/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0")
    loaded = None
    for path in candidates:
        if os.path.exists(path):
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
                loaded = path
                break
            except OSError:
                continue
    _OPENBLAS.append(loaded)
    return loaded


class Cholmod:
    name = "cholmod"

    def __init__(self, A, near_null=None, node_of_row=None):
        self.blas = preload_openblas()
        from .cholmod import CholmodFactor
        self.factor = CholmodFactor(A)

    def solve(self, b, x0=None):
        return self.factor.solve(b)


class Pardiso:
    name = "pardiso"
    solves_blocks = True

    def __init__(self, A, near_null=None, node_of_row=None):
        import pypardiso
        self.upper = sp.triu(A, format="csr")
        self.upper.sort_indices()
        self.solver = pypardiso.PyPardisoSolver(mtype=2)
        self.solver.factorize(self.upper)
        # pypardiso compares the matrix with the factorized one on every call (~a copy of A); it is ours
        # and never changes, so skip that check.
        self.solver._is_already_factorized = lambda A: True

    def solve(self, b, x0=None):
        return self.solver.solve(self.upper, b)


class AmgCg:
    name = "pyamg"
    rtol = 1e-10

    def __init__(self, A, near_null=None, node_of_row=None):
        import pyamg
        block = A.tobsr(blocksize=(3, 3)) if A.shape[0] % 3 == 0 else A
        self.ml = pyamg.smoothed_aggregation_solver(block, B=near_null, strength=("symmetric", {"theta": 0.0}),
                                                    max_coarse=300)
        self.A = A.tocsr()
        self.M = self.ml.aspreconditioner(cycle="V")
        self.iterations = 0

    def solve(self, b, x0=None):
        count = [0]

        def tick(_):
            count[0] += 1
        x, info = spla.cg(self.A, b, x0=x0, rtol=self.rtol, atol=0.0, maxiter=1000, M=self.M, callback=tick)
        self.iterations = count[0]
        if info != 0:
            raise RuntimeError(f"CG with AMG did not reach rtol {self.rtol:g} in 1000 iterations")
        return x


BACKENDS = {"superlu": (SuperLU, "pymetis"), "cholmod": (Cholmod, "sksparse_minimal"),
            "pardiso": (Pardiso, "pypardiso"), "pyamg": (AmgCg, "pyamg")}


def available(name: str) -> bool:
    if name == "cholmod":
        from .cholmod import library_path
        return library_path() is not None
    modules = BACKENDS[name][1]
    return any(_installed(m) for m in ((modules,) if isinstance(modules, str) else modules))


def resolve(name: str) -> str:
    if name == "auto":
        return next(n for n in AUTO_ORDER if available(n))
    if not available(name):
        raise SolverUnavailable(f"'{name}' is not installed (pip install "
                                f"{ {'cholmod': 'sksparse-minimal', 'pardiso': 'pypardiso'}.get(name, name)}); "
                                f"'auto' uses the best installed one")
    return name


def factorize(A, name: str = "auto", near_null=None, node_of_row=None):
    """`near_null`: AMG's near-null space; `node_of_row`: the FE node of each row (orderings keep a node's rows
    together)."""
    largest = float(abs(A.data).max()) if A.nnz else 0.0
    if largest < np.finfo(float).tiny:
        # subnormal stiffnesses: CHOLMOD factorizes them and solves to infinity, SuperLU calls them singular
        raise ValueError(f"its largest entry, {largest:.3g}, is below the smallest normal number")
    return BACKENDS[resolve(name)][0](A, near_null, node_of_row)


def rigid_body_modes(coords: np.ndarray) -> np.ndarray:
    """The 6 rigid-body modes (3n, 6) of nodes at coords (n, 3), DOF 3i + c: AMG's near-null space."""
    x = coords - coords.mean(axis=0)
    n = len(x)
    B = np.zeros((n, 3, 6))
    B[:, 0, 0] = B[:, 1, 1] = B[:, 2, 2] = 1.0
    B[:, 0, 3], B[:, 1, 3] = -x[:, 1], x[:, 0]
    B[:, 1, 4], B[:, 2, 4] = -x[:, 2], x[:, 1]
    B[:, 0, 5], B[:, 2, 5] = x[:, 2], -x[:, 0]
    return B.reshape(3 * n, 6)


class ElasticSystem:
    """K u = f with supports (held DOFs at prescribed values), statically or stepped in time by Newmark-beta
    (average acceleration: beta = 1/4, gamma = 1/2, unconditionally stable, no numerical damping).

    Dynamic: each `solve` is one step of length dt from the last committed state; solving again for the same
    step (coupling iterations) starts from the same state, `commit` moves on.
    """

    def __init__(self, K, held_dofs, held_values, solver="auto", coords=None, M=None, dt=None,
                 damping=(0.0, 0.0)):
        started = time.perf_counter()
        n = K.shape[0]
        self.K = K.tocsr()
        self.held = np.asarray(held_dofs, dtype=np.int64)
        self.held_values = np.asarray(held_values, dtype=float)
        free = np.ones(n, dtype=bool)
        free[self.held] = False
        self.free = np.flatnonzero(free)
        self.dynamic = M is not None
        alpha, beta = damping
        A = self.K
        if self.dynamic:
            self.M = M.tocsr()
            self.C = alpha * self.M + beta * self.K if (alpha or beta) else None
            self.dt = float(dt)
            A = self.K + (4.0 / self.dt ** 2) * self.M + ((2.0 / self.dt) * self.C if self.C is not None else 0)
            A = A.tocsr()
            self.u = np.zeros(n)
            self.u[self.held] = self.held_values
            self.v = np.zeros(n)
            self.a = np.zeros(n)
            self.trial = None
        A_ff = A[self.free][:, self.free].tocsr()
        A_ff.sort_indices()
        self.A_fh = A[self.free][:, self.held].tocsr()
        near_null = rigid_body_modes(coords)[self.free] if coords is not None else None
        try:
            # DOF 3i + c is component c of node i (the assembler's numbering, as in rigid_body_modes)
            self.backend = factorize(A_ff, solver, near_null, self.free // 3)
        except SolverUnavailable:
            raise
        except Exception as exc:  # noqa: BLE001 - each back-end has its own error types
            raise SingularStiffness(f"the stiffness matrix cannot be factorized ({resolve(solver)}: "
                                    f"{' '.join(str(exc).split()) or type(exc).__name__}); check fem.material.E "
                                    f"and the supports") from None
        self.solver_name = self.backend.name
        self.setup_time = time.perf_counter() - started
        self._previous = None
        self.last_solve_time = 0.0

    def _solve_free(self, rhs_full):
        started = time.perf_counter()
        b = rhs_full[self.free] - self.A_fh @ self.held_values
        x = self.backend.solve(b, self._previous)
        self._previous = x
        u = np.empty(len(rhs_full))
        u[self.free] = x
        u[self.held] = self.held_values
        self.last_solve_time = time.perf_counter() - started
        return u

    def solve(self, f: np.ndarray, frame_load=None, frame_depends: bool = False) -> np.ndarray:
        """`frame_load(u, v)`: a moving frame's load at the step's end (dynamic only, `frame.py`). Where it
        depends on the displacement and velocity (a turning body), it is iterated to a fixed point with the
        factorized matrix: against the step's inertia 4 M / dt^2 the Coriolis load 2 omega M v (v = 2 du / dt)
        makes each iteration contract by about omega dt, the angle the body turns in a step."""
        if not self.dynamic:
            return self._solve_free(f)
        dt = self.dt
        inertia = self.M @ ((4 / dt ** 2) * self.u + (4 / dt) * self.v + self.a)
        rhs = f + inertia
        if self.C is not None:
            rhs = rhs + self.C @ ((2 / dt) * self.u + self.v)
        extra = np.zeros_like(rhs) if frame_load is None else frame_load(self.u, self.v)
        for _ in range(FRAME_ITERATIONS):
            u = self._solve_free(rhs + extra)
            a = (4 / dt ** 2) * (u - self.u) - (4 / dt) * self.v - self.a
            v = self.v + 0.5 * dt * (self.a + a)
            if not frame_depends:
                break
            previous, extra = extra, frame_load(u, v)
            if np.linalg.norm(extra - previous) <= FRAME_TOLERANCE * np.linalg.norm(extra):
                break
        else:
            raise FrameDivergence(f"the moving frame's loads did not settle in {FRAME_ITERATIONS} iterations of "
                                  "the step: fem.motion turns the body through "
                                  "too large an angle in one coupling window (keep it well below a radian)")
        self.trial = (u, v, a, extra)
        return u

    def response(self, loads: np.ndarray) -> np.ndarray:
        """Displacements (n_dofs, k) answering extra loads (n_dofs, k) on top of whatever the last solve carried:
        the held DOFs stay, and under dynamics it is the Newmark step's effective stiffness that answers. Changes
        no state (the coupling's interface Newton step asks it for its model of the tool)."""
        rhs = np.asarray(loads, dtype=float)[self.free]
        if getattr(self.backend, "solves_blocks", False):
            x = self.backend.solve(rhs)
        else:
            x = np.column_stack([self.backend.solve(np.ascontiguousarray(rhs[:, j])) for j in range(rhs.shape[1])])
        out = np.zeros((len(loads), rhs.shape[1]))
        out[self.free] = x
        return out

    def commit(self) -> None:
        if self.dynamic and self.trial is not None:
            self.u, self.v, self.a, _ = self.trial
            self.trial = None

    def reactions(self, u: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Nodal forces the supports exert on the body (zero at free DOFs), inertia and a moving frame's loads
        included when dynamic."""
        r = np.zeros_like(f)
        internal = self.K[self.held] @ u
        if self.dynamic and self.trial is not None:
            _, v, a, frame = self.trial
            internal = internal + self.M[self.held] @ a + (self.C[self.held] @ v if self.C is not None else 0) \
                - frame[self.held]
        r[self.held] = internal - f[self.held]
        return r
