"""Whole-array copies of row arrays, as loops.

numba compiles `a[:] = b` between arrays with their broadcasting checks and error messages: ~6 s
of compile for the first one in a kernel set, against well under a second for these loops.
"""
from numba import njit


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def copy_into(dst, src):
    for i in range(dst.shape[0]):
        for k in range(dst.shape[1]):
            dst[i, k] = src[i, k]

