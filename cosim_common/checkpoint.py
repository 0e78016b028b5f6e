"""Run checkpoints: written atomically (a directory renamed into place, then a LATEST pointer replaced), so
an interrupted run never leaves a half-written checkpoint behind, and `--resume` finds the last whole one."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

KEEP = 2


def checkpoint_root(run_dir: Path) -> Path:
    return run_dir / "checkpoints"


def begin(run_dir: Path, window: int) -> Path:
    tmp = checkpoint_root(run_dir) / f"window_{window:07d}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    return tmp


def commit(run_dir: Path, tmp: Path, state: dict, arrays: dict[str, np.ndarray]) -> Path:
    np.savez(tmp / "coupling.npz", **arrays)
    (tmp / "coupling.json").write_text(json.dumps(state))
    final = tmp.with_suffix("")
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    root = checkpoint_root(run_dir)
    pointer = root / "LATEST.tmp"
    pointer.write_text(final.name)
    os.replace(pointer, root / "LATEST")
    older = sorted(p for p in root.glob("window_*") if p.is_dir() and p != final)
    for old in older[:max(0, len(older) - (KEEP - 1))]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def latest(run_dir: Path) -> Path | None:
    pointer = checkpoint_root(run_dir) / "LATEST"
    if not pointer.is_file():
        return None
    path = checkpoint_root(run_dir) / pointer.read_text().strip()
    return path if (path / "coupling.json").is_file() else None


def load(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    state = json.loads((path / "coupling.json").read_text())
    with np.load(path / "coupling.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return state, arrays


def save_npz(path, arrays: dict[str, np.ndarray]) -> None:
    """A solver's state file, written under a temporary name and renamed: never half-written."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def load_npz(path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}
