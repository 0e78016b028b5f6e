"""Blocks of a parallel loop handed out as the threads ask for them.

numba's prange splits its range into equal, contiguous shares, one per thread (omp's static schedule). On a
machine whose cores are shared (a virtual machine, a laptop running other work) a thread that is held up
holds up the whole region: every other thread waits at its end. Here a region's `LANES` iterations each take
blocks from a shared counter until none is left, so a thread that runs takes over the blocks of one that
does not. Which thread does a block changes no number: a block's results are its own.
"""
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# More lanes than any machine's threads, so that every thread has at least one; a lane that finds the
# counter past the end costs one atomic add.
LANES = 64


@intrinsic
def _fetch_add_one(typingctx, counter, index):
    """counter[index] += 1 as one atomic instruction; the value before."""
    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])
        pointer = cgutils.get_item_pointer(context, builder, array_type, array, [args[1]])
        return builder.atomic_rmw("add", pointer, context.get_constant(types.int64, 1), "monotonic")
    return types.int64(counter, index), codegen


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def next_block(counter):
    """The next block nobody has taken (counter: one int64, 0 at the region's start)."""
    return _fetch_add_one(counter, 0)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def counter():
    return np.zeros(1, np.int64)
