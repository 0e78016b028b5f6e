"""The results directory: summary, resolved scene, manifest, histories and the .pvd indexes."""
from __future__ import annotations

import csv
import json
import math
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from . import scene as scene_mod

PACKAGES = ["dem-fem-cosim", "numpy", "scipy", "numba", "scikit-fem", "meshio", "pyzmq"]


def json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def read_columns(path: Path) -> dict[str, np.ndarray]:
    """A CSV the run wrote (history.csv, convergence.csv) as columns: numbers (an empty cell: nan), or the text
    where a column is words (convergence.csv's state); {} where there is no such file or no row."""
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: _column([r[k] for r in rows]) for k in rows[0]}


def _column(values: list[str]) -> np.ndarray:
    try:
        return np.array([float(v) if v != "" else np.nan for v in values])
    except ValueError:
        return np.array(values)


class ResultsDir:
    def __init__(self, path: Path):
        self.path = path
        self.path.mkdir(parents=True, exist_ok=True)
        self._pvd: dict[str, list[tuple[float, str]]] = {}
        self._csv: dict[str, tuple] = {}

    def write_json(self, name: str, data: dict) -> None:
        """Atomically; a non-finite number is written as null, never as a NaN that reads like a value."""
        tmp = self.path / (name + ".tmp")
        tmp.write_text(json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")
        os.replace(tmp, self.path / name)

    def write_scene(self, scene) -> None:
        (self.path / "scene.resolved.toml").write_text(scene_mod.dumps(scene))

    def write_manifest(self, argv: list[str], scene, threads: int | None, extra: dict,
                       name: str = "manifest.json") -> None:
        versions = {}
        for pkg in PACKAGES:
            try:
                versions[pkg] = metadata.version(pkg)
            except metadata.PackageNotFoundError:
                versions[pkg] = None
        self.write_json(name, {
            "command": argv, "python": sys.version.split()[0], "packages": versions,
            "seeds": {"run": scene.run.seed}, "threads": threads,
            "machine": {"platform": platform.platform(), "processor": platform.machine(),
                        "cpus": os.cpu_count(), "hostname": platform.node()}, **extra})

    def output_count(self) -> int:
        return max((len(v) for v in self._pvd.values()), default=0)

    def outputs_state(self) -> dict:
        return {k: [list(e) for e in v] for k, v in self._pvd.items()}

    def series(self, name: str) -> list[str]:
        return [f for _, f in self._pvd.get(name, [])]

    def add_output(self, series: str, time: float, file_name: str) -> None:
        self._pvd.setdefault(series, []).append((time, file_name))
        self._write_pvd(series)

    def _write_pvd(self, series: str) -> None:
        entries = "\n".join(f'    <DataSet timestep="{t:.9g}" group="" part="0" file="{f}"/>'
                            for t, f in self._pvd[series])
        (self.path / f"{series}.pvd").write_text(
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            f"{entries}\n  </Collection>\n</VTKFile>\n")

    def resume(self, window: int, outputs: dict) -> None:
        """Back to the state of a checkpoint at `window`: later CSV rows dropped, output series as they were."""
        self._pvd = {k: [tuple(e) for e in v] for k, v in outputs.items()}
        for series in self._pvd:
            self._write_pvd(series)
        for name in ("history.csv", "convergence.csv"):
            path = self.path / name
            if not path.exists():
                continue
            with open(path, newline="") as f:
                rows = list(csv.DictReader(f))
            fields = list(rows[0]) if rows else None
            kept = [r for r in rows if int(r["window"]) <= window]
            tmp = path.with_suffix(".tmp")
            with open(tmp, "w", newline="") as f:
                if fields:
                    writer = csv.DictWriter(f, fieldnames=fields)
                    writer.writeheader()
                    writer.writerows(kept)
            os.replace(tmp, path)
            if fields:
                handle = open(path, "a", newline="")
                self._csv[name] = (handle, csv.DictWriter(handle, fieldnames=fields))

    def history_row(self, row: dict) -> None:
        self._csv_row("history.csv", row)

    def convergence_row(self, row: dict) -> None:
        self._csv_row("convergence.csv", row)

    def _csv_row(self, name: str, row: dict) -> None:
        if name not in self._csv:
            handle = open(self.path / name, "w", newline="")
            writer = csv.DictWriter(handle, fieldnames=list(row))
            writer.writeheader()
            self._csv[name] = (handle, writer)
        handle, writer = self._csv[name]
        writer.writerow(row)
        handle.flush()

    def close(self) -> None:
        for handle, _ in self._csv.values():
            handle.close()
