"""Starting the solver processes and making sure none outlives the run."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

MODULES = {"dem": "dem_solver", "fem": "fem_solver"}


def fem_threads(solver: str, threads: int | None) -> int | None:
    """The FE process's BLAS threads: the run's --threads, else one for SuperLU where the user set none.

    SuperLU solves sequentially, so more BLAS threads buy it nothing (74k DOFs: set-up 5.2-5.4 s and a solve
    56-63 ms with one thread or two), and the idle ones spin between its calls and take a core from the DEM and
    the master: the pile's first 0.1 s ran 7.6-8.7 s against 10.1-10.8 s (BENCHMARKS.md, issue 12)."""
    from cosim_common.threads import BLAS_THREAD_VARIABLES
    from fem_solver.preflight import resolve
    if threads or any(name in os.environ for name in BLAS_THREAD_VARIABLES):
        return threads
    return 1 if resolve(solver) == "superlu" else None


def dem_threads(scene, threads: int | None) -> tuple[int, str]:
    """The DEM's thread count and who chose it: the run's --threads, else the scene's dem.threads, else the
    physical cores."""
    from cosim_common.threads import default_threads
    if threads:
        return threads, "--threads"
    if scene.dem.threads:
        return scene.dem.threads, "dem.threads"
    return default_threads(), "physical cores"


def start_solver(role: str, endpoint: str, log_path: Path, threads: int | None,
                 curve_keys: Path | None = None) -> subprocess.Popen:
    cmd = [sys.executable, "-m", MODULES[role], "--connect", endpoint, "--die-with-parent", str(os.getpid())]
    if threads:
        cmd += ["--threads", str(threads)]
    if curve_keys is not None:
        cmd += ["--curve-keys", str(curve_keys)]
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "wb") as log:
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)


def stop(processes: dict[str, subprocess.Popen], grace: float = 2.0, kill: tuple[str, ...] = ()) -> None:
    """Ends every process: they were asked to shut down already; whoever is still there is terminated.

    The roles in `kill` (a solver that hung or broke the protocol) get no grace: a stopped process would
    not even act on SIGTERM.
    """
    for role in kill:
        if role in processes and processes[role].poll() is None:
            processes[role].kill()
    for proc in processes.values():
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.terminate()
    for proc in processes.values():
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def log_tail(path: Path, lines: int = 5) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return "\n".join(text[-lines:])
