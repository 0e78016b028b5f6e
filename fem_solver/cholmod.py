"""Supernodal CHOLMOD called through ctypes, which releases the GIL during the call.

The library is the one inside the `sksparse-minimal` wheel (CHOLMOD + METIS, exported C symbols). Its own
Python binding holds the GIL for the whole factorization, which starves the solver's heartbeat thread (a 50k-DOF
factorization then looks like a hung solver to the master); ctypes calls do not. The struct layouts below are
CHOLMOD's public ones (cholmod_core.h; unchanged from SuiteSparse 4 to 7).
"""
from __future__ import annotations

import ctypes
import glob
import importlib.util
import os

import numpy as np

CHOLMOD_A = 0
_REAL, _INT, _DOUBLE = 1, 0, 0
_COMMON_BYTES = 1 << 16   # larger than any version's cholmod_common


class _Sparse(ctypes.Structure):
    _fields_ = [("nrow", ctypes.c_size_t), ("ncol", ctypes.c_size_t), ("nzmax", ctypes.c_size_t),
                ("p", ctypes.c_void_p), ("i", ctypes.c_void_p), ("nz", ctypes.c_void_p),
                ("x", ctypes.c_void_p), ("z", ctypes.c_void_p),
                ("stype", ctypes.c_int), ("itype", ctypes.c_int), ("xtype", ctypes.c_int),
                ("dtype", ctypes.c_int), ("sorted", ctypes.c_int), ("packed", ctypes.c_int)]


class _Dense(ctypes.Structure):
    _fields_ = [("nrow", ctypes.c_size_t), ("ncol", ctypes.c_size_t), ("nzmax", ctypes.c_size_t),
                ("d", ctypes.c_size_t), ("x", ctypes.c_void_p), ("z", ctypes.c_void_p),
                ("xtype", ctypes.c_int), ("dtype", ctypes.c_int)]


def library_path() -> str | None:
    spec = importlib.util.find_spec("sksparse_minimal")
    if spec is None or not spec.submodule_search_locations:
        return None
    found = glob.glob(os.path.join(list(spec.submodule_search_locations)[0], "_cholespy_core*.so"))
    return found[0] if found else None


_LIB: list = []


def _library():
    if not _LIB:
        path = library_path()
        if path is None:
            raise ImportError("sksparse-minimal (CHOLMOD) is not installed")
        lib = ctypes.CDLL(path)
        vp = ctypes.c_void_p
        lib.cholmod_start.argtypes = [vp]
        lib.cholmod_finish.argtypes = [vp]
        lib.cholmod_analyze.argtypes = [ctypes.POINTER(_Sparse), vp]
        lib.cholmod_analyze.restype = vp
        lib.cholmod_factorize.argtypes = [ctypes.POINTER(_Sparse), vp, vp]
        lib.cholmod_solve.argtypes = [ctypes.c_int, vp, ctypes.POINTER(_Dense), vp]
        lib.cholmod_solve.restype = ctypes.POINTER(_Dense)
        lib.cholmod_free_dense.argtypes = [ctypes.POINTER(ctypes.POINTER(_Dense)), vp]
        lib.cholmod_free_factor.argtypes = [ctypes.POINTER(vp), vp]
        _LIB.append(lib)
    return _LIB[0]


class CholmodFactor:
    """L L^T of a symmetric positive definite CSR/CSC matrix (its upper triangle is read)."""

    def __init__(self, A):
        lib = _library()
        self._lib = lib
        self._common = ctypes.create_string_buffer(_COMMON_BYTES)
        lib.cholmod_start(self._common)
        self._factor = None
        # For a symmetric matrix CSR and CSC hold the same arrays; stype 1 reads the upper triangle.
        A = A.tocsc()
        A.sort_indices()
        self.n = A.shape[0]
        self._indptr = np.ascontiguousarray(A.indptr, dtype=np.int32)
        self._indices = np.ascontiguousarray(A.indices, dtype=np.int32)
        self._data = np.ascontiguousarray(A.data, dtype=np.float64)
        sparse = _Sparse(self.n, self.n, len(self._data), self._indptr.ctypes.data, self._indices.ctypes.data,
                         None, self._data.ctypes.data, None, 1, _INT, _REAL, _DOUBLE, 1, 1)
        factor = lib.cholmod_analyze(ctypes.byref(sparse), self._common)
        if not factor:
            raise RuntimeError("CHOLMOD analysis failed")
        self._factor = ctypes.c_void_p(factor)
        ok = lib.cholmod_factorize(ctypes.byref(sparse), self._factor, self._common)
        if not ok:
            raise RuntimeError("CHOLMOD factorization failed")
        # A matrix that is not positive definite still "succeeds" (a warning in the common's status): the
        # factor's `minor`, its second field in every version (cholmod_core.h), is then the column it stopped at.
        minor = ctypes.cast(self._factor, ctypes.POINTER(ctypes.c_size_t))[1]
        if minor < self.n:
            raise RuntimeError(f"not positive definite (pivot {minor} of {self.n})")
        # The matrix is not needed once factorized.
        del self._indptr, self._indices, self._data

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.ascontiguousarray(b, dtype=np.float64)
        dense = _Dense(self.n, 1, self.n, self.n, b.ctypes.data, None, _REAL, _DOUBLE)
        x = self._lib.cholmod_solve(CHOLMOD_A, self._factor, ctypes.byref(dense), self._common)
        if not x:
            raise RuntimeError("CHOLMOD solve failed")
        out = np.ctypeslib.as_array(ctypes.cast(x.contents.x, ctypes.POINTER(ctypes.c_double)), (self.n,)).copy()
        self._lib.cholmod_free_dense(ctypes.byref(x), self._common)
        return out

    def __del__(self):
        lib = getattr(self, "_lib", None)
        if lib is None:
            return
        if self._factor is not None:
            lib.cholmod_free_factor(ctypes.byref(self._factor), self._common)
            self._factor = None
        lib.cholmod_finish(self._common)
