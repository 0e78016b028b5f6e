"""`cosim warmup [SCENE...]`: the solvers' kernels compiled into numba's cache ahead of the runs.

One process per set of kernels (a DEM kernel variant, the FE assembly), as many at once as there are cores, so a
user or a CI image pays the compile once and every run after it starts warm. Without scenes: every variant.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from . import scene as scene_mod

FEM_KERNELS = "fem-assembly"


def _compile(job: tuple) -> tuple[str, float | None]:
    """In a worker process: compiles one set; returns (name, seconds), seconds None where it was cached."""
    kind, section, fe_body = job
    if kind == FEM_KERNELS:
        from cosim_common.kernel_cache import is_compiled, mark_compiled
        from fem_solver.preflight import warm_up
        if is_compiled(FEM_KERNELS):
            return FEM_KERNELS, None
        started = time.perf_counter()
        warm_up()
        mark_compiled(FEM_KERNELS)
        return FEM_KERNELS, time.perf_counter() - started
    from dem_solver import preflight
    spec = scene_mod.build(scene_mod.DemSpec, section, "dem")
    state = preflight.warm_up_status(spec)
    if state["compiled"]:
        return state["variant"], None
    return state["variant"], preflight.warm_up(spec, fe_body)


def jobs_for(scenes: list) -> list[tuple]:
    """One job per distinct DEM kernel variant the scenes need (all of them without scenes), and the FE
    assembly where a scene has an FE body (or without scenes)."""
    from dem_solver.preflight import every_kind, kernel_variant
    if scenes:
        dem = [(s.dem, s.fem is not None) for s in scenes]
    else:
        dem = [(spec, True) for spec in every_kind()]
    jobs, seen = [], set()
    for spec, fe_body in dem:
        variant = kernel_variant(spec)
        if variant not in seen:
            seen.add(variant)
            jobs.append(("dem", scene_mod.to_dict(spec), fe_body))
    if not scenes or any(s.fem is not None for s in scenes):
        jobs.append((FEM_KERNELS, None, False))
    return jobs


def warm(scenes: list, processes: int | None = None) -> None:
    """Compiles the jobs' kernel sets and prints a line for each."""
    jobs = jobs_for(scenes)
    workers = max(1, min(len(jobs), processes or os.cpu_count() or 1))
    # spawn: a fork would carry this process's numba state into the workers
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        for name, seconds in pool.map(_compile, jobs):
            print(f"{name}: " + ("in the cache already" if seconds is None else f"compiled in {seconds:.1f} s"))
