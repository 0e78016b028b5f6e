"""A call, inside numba kernels, of the kernel of whichever registered law a contact uses.

Built from the registry (`LAWS` in this package) when a kernel calling it is compiled, as a chain of inlined
id tests in registry order, so a new law is its own module and one registration line; the compiled kernels
(numba's cache) hold the chain as if it were written out by hand. numba inlines no closure called with *args,
so each number of arguments a law kernel takes has its link written out.
"""
from __future__ import annotations

import inspect

from numba import njit
from numba.extending import overload


def _link3(law_id, kernel, tail):
    if tail is None:
        # the last law needs no test: the scene's checks admit no other id
        @njit(inline="always", no_cpython_wrapper=True)
        def last(which, a, b, c):
            return kernel(a, b, c)
        return last

    @njit(inline="always", no_cpython_wrapper=True)
    def link(which, a, b, c):
        if which == law_id:
            return kernel(a, b, c)
        return tail(which, a, b, c)
    return link


def _link6(law_id, kernel, tail):
    if tail is None:
        @njit(inline="always", no_cpython_wrapper=True)
        def last(which, a, b, c, d, e, f):
            return kernel(a, b, c, d, e, f)
        return last

    @njit(inline="always", no_cpython_wrapper=True)
    def link(which, a, b, c, d, e, f):
        if which == law_id:
            return kernel(a, b, c, d, e, f)
        return tail(which, a, b, c, d, e, f)
    return link


def _chain(kernels, link):
    (law_id, kernel), rest = kernels[0], kernels[1:]
    return link(law_id, kernel, _chain(rest, link) if rest else None)


def by_law(kernel_name: str, particles: str):
    """A function `call(law_id, *args)` for njit code: `kernel_name(*args)` of the law `law_id`, among the
    registered laws of these particles that have such a kernel (they all take the same arguments)."""
    from . import LAWS
    kernels = [(law.ID, getattr(law, kernel_name)) for law in LAWS
               if law.PARTICLES == particles and hasattr(law, kernel_name)]
    arity = len(inspect.signature(kernels[0][1].py_func).parameters)
    if arity == 3:
        def call(law_id, a, b, c):
            raise NotImplementedError("for numba kernels only")

        @overload(call, inline="always")
        def _call3(law_id, a, b, c):
            chained = _chain(kernels, _link3)

            def impl(law_id, a, b, c):
                return chained(law_id, a, b, c)
            return impl
    else:
        def call(law_id, a, b, c, d, e, f):
            raise NotImplementedError("for numba kernels only")

        @overload(call, inline="always")
        def _call6(law_id, a, b, c, d, e, f):
            chained = _chain(kernels, _link6)

            def impl(law_id, a, b, c, d, e, f):
                return chained(law_id, a, b, c, d, e, f)
            return impl
    call.__name__ = call.__qualname__ = f"{kernel_name}_by_law"
    return call
