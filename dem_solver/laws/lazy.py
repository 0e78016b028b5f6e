"""A law module's kernels made on first use, so that reading a law loads no numba."""
from __future__ import annotations

import functools


def kernels_on_first_use(module: str, names: tuple[str, ...], build):
    """A law module's `__getattr__` (PEP 562): its compiled kernels, made by `build()` the first time a solver's
    kernel asks for one of `names`. The master's pre-flight reads a law's declarations (names, keys, checks)
    without loading numba, which would add 0.25 s to every run's start."""
    built = functools.cache(build)

    def kernel(name: str):
        if name in names:
            return built()[name]
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    return kernel
