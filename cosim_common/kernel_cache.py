"""Where numba keeps the solvers' compiled kernels: one directory per state of their sources.

numba keys a cached kernel by the time stamp of its own file only. A kernel that inlined a function from
another file loads stale once that file has changed (an old polyhedron stepper with a new clipping routine
crashed this way), and so would an installed update that leaves some files untouched. A directory named by a
hash of all the solvers' sources never holds a kernel built from other sources.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KERNEL_PACKAGES = ("dem_solver", "fem_solver")


def source_hash() -> str:
    digest = hashlib.sha256()
    for package in KERNEL_PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            digest.update(path.relative_to(ROOT).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def use_cache_per_source() -> None:
    """Before numba is imported (it reads NUMBA_CACHE_DIR once): one directory per state of the sources, under a
    user's own NUMBA_CACHE_DIR if set (a developer's per-worktree cache included: there numba's own check by
    file stamp would load a kernel that inlined an edited function of another file), else under the user's cache
    directory. A process started by one that chose already (its NUMBA_CACHE_DIR ends in the hash) keeps it;
    where no directory can be made numba keeps its default (next to the sources)."""
    digest = source_hash()
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen and Path(chosen).name == digest:
        return
    base = (Path(chosen) if chosen
            else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "dem-fem-cosim" / "numba")
    path = base / digest
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(path)


def _marker(variant: str) -> Path | None:
    """numba files its cache under each source file's path as well: a checkout elsewhere compiles anew, so the
    marker names the checkout's place too."""
    cache = os.environ.get("NUMBA_CACHE_DIR")
    place = hashlib.sha256(str(ROOT).encode()).hexdigest()[:8]
    return Path(cache) / "compiled" / f"{variant}-{source_hash()}-{place}" if cache else None


def is_compiled(variant: str) -> bool:
    """Whether a run of these sources, in this place, compiled this set of kernels into the cache already."""
    marker = _marker(variant)
    return marker is not None and marker.exists()


def mark_compiled(variant: str) -> None:
    marker = _marker(variant)
    if marker is None:
        return
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    except OSError:
        pass
