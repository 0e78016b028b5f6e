"""The results directory: summary, resolved scene, manifest, histories and the .pvd indexes."""
from __future__ import annotations

import csv
import json
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

from . import scene as scene_mod

PACKAGES = ["dem-fem-cosim", "numpy", "scipy", "numba", "scikit-fem", "meshio", "pyzmq"]


class ResultsDir:
    def __init__(self, path: Path):
        self.path = path
        self.path.mkdir(parents=True, exist_ok=True)
        self._pvd: dict[str, list[tuple[float, str]]] = {}
        self._csv: dict[str, tuple] = {}

    def write_json(self, name: str, data: dict) -> None:
        tmp = self.path / (name + ".tmp")
        tmp.write_text(json.dumps(data, indent=2, allow_nan=True) + "\n")
        os.replace(tmp, self.path / name)

    def write_scene(self, scene) -> None:
        (self.path / "scene.resolved.toml").write_text(scene_mod.dumps(scene))

    def write_manifest(self, argv: list[str], scene, threads: int | None, extra: dict) -> None:
        versions = {}
        for pkg in PACKAGES:
            try:
                versions[pkg] = metadata.version(pkg)
            except metadata.PackageNotFoundError:
                versions[pkg] = None
        self.write_json("manifest.json", {
            "command": argv, "python": sys.version.split()[0], "packages": versions,
            "seeds": {"run": scene.run.seed}, "threads": threads,
            "machine": {"platform": platform.platform(), "processor": platform.machine(),
                        "cpus": os.cpu_count(), "hostname": platform.node()}, **extra})

    def add_output(self, series: str, time: float, file_name: str) -> None:
        self._pvd.setdefault(series, []).append((time, file_name))
        entries = "\n".join(f'    <DataSet timestep="{t:.9g}" group="" part="0" file="{f}"/>'
                            for t, f in self._pvd[series])
        (self.path / f"{series}.pvd").write_text(
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            f"{entries}\n  </Collection>\n</VTKFile>\n")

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
