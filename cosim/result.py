"""A finished run read back from its results directory: the summary, the histories as numpy structured arrays
(pandas DataFrames where pandas is installed), each output window's FE body, particles and facets as meshio
meshes, and its 3D pictures (cosim/render.py)."""
from __future__ import annotations

import json
import tomllib
import xml.etree.ElementTree as ElementTree
from functools import cached_property
from pathlib import Path

import numpy as np

from cosim_common.scene import SceneError

from .errors import MissingExtra
from .results import read_columns


class Result:
    def __init__(self, path: str | Path):
        path = Path(path)
        if not (path / "summary.json").is_file():
            raise SceneError(f"{str(path)!r} holds no finished run (no summary.json)")
        self.path = path
        self.summary: dict = json.loads((path / "summary.json").read_text())

    @classmethod
    def open(cls, path: str | Path) -> Result:
        return cls(path)

    def __repr__(self) -> str:
        return f"Result({str(self.path)!r}: {self.summary.get('scene')}, {self.summary.get('mode')}, " \
               f"{len(self.windows)} output windows)"

    @cached_property
    def scene(self):
        """The scene as it ran (scene.resolved.toml), a typed cosim.scene.Scene."""
        from .scene import scene_from_dict
        return scene_from_dict(tomllib.loads((self.path / "scene.resolved.toml").read_text()))

    @property
    def history(self) -> np.ndarray:
        """history.csv, a row per written coupling window (README: its columns)."""
        return _structured(read_columns(self.path / "history.csv"))

    @property
    def convergence(self) -> np.ndarray:
        """convergence.csv (two-way implicit, auto): a row per coupling iteration; empty for other modes."""
        return _structured(read_columns(self.path / "convergence.csv"))

    def history_frame(self):
        return _frame(self.path / "history.csv", "history_frame()")

    def convergence_frame(self):
        return _frame(self.path / "convergence.csv", "convergence_frame()")

    @cached_property
    def outputs(self) -> dict[str, list[tuple[float, str]]]:
        """Series name (fe_body, particles, polyhedra, facets, walls, bonds, footprints) -> its (time, file) in
        order, from the .pvd indexes."""
        series = {}
        for pvd in sorted(self.path.glob("*.pvd")):
            entries = ElementTree.parse(pvd).getroot().iter("DataSet")
            series[pvd.stem] = [(float(e.get("timestep")), e.get("file")) for e in entries]
        return series

    @property
    def windows(self) -> np.ndarray:
        """The simulated times of the output windows (output.every, and the end), which window=i indexes."""
        return np.array(sorted({t for entries in self.outputs.values() for t, _ in entries}))

    def file(self, series: str, window: int = -1) -> Path:
        """The file of a series at output window `window` (negative: from the last)."""
        times = self.windows
        if not len(times):
            raise SceneError(f"{str(self.path)!r}: the run wrote no output files")
        if not -len(times) <= window < len(times):
            raise SceneError(f"window {window}: the run has {len(times)} output windows (0 to {len(times) - 1})")
        time = times[window]
        for t, name in self.outputs.get(series, []):
            if t == time:
                return self.path / name
        raise SceneError(f"the run wrote no {series} at output window {window} (t = {time:.6g} s)"
                         + ("" if series in self.outputs else f"; its series: {', '.join(self.outputs)}"))

    def fe_body(self, window: int = -1):
        """The FE body (meshio Mesh) where it was, with its point fields: displacement, von_mises, stress,
        principal_stress, applied_force, reaction_force, fixed."""
        return _mesh(self.file("fe_body", window))

    def particles(self, window: int = -1):
        """The spheres (a meshio point cloud: velocity, angular_velocity, radius, mass, force)."""
        return _mesh(self.file("particles", window))

    def polyhedra(self, window: int = -1):
        """The polyhedra's surfaces (triangles; velocity per vertex, body and force per face)."""
        return _mesh(self.file("polyhedra", window))

    def facets(self, window: int = -1):
        """The DEM's facets, the FE body's surface and rigid meshes (triangles; force per vertex)."""
        return _mesh(self.file("facets", window))

    def walls(self, window: int = -1):
        """The plane walls where they were (a point, its normal and the contact force per wall)."""
        return _mesh(self.file("walls", window))

    def render(self, window: int = -1, field: str | None = None, path: str | Path | None = None,
               size: tuple[int, int] | None = None) -> Path:
        """A 3D picture of output window `window` (README: snapshot.png), the FE body coloured by `field`
        (default the scene's output.render_field); written to `path` (default snapshot.png in the results
        directory, window_NNNN.png for another window). Needs the extra `render` (pyvista)."""
        from . import render
        if path is None:
            index = window % max(len(self.windows), 1)
            last = index == len(self.windows) - 1
            path = self.path / ("snapshot.png" if last else f"window_{index:04d}.png")
        return render.in_child("snapshot", self.path, window, field or self.scene.output.render_field, Path(path),
                               size or render.SIZE)

    def movie(self, field: str | None = None, path: str | Path | None = None,
              size: tuple[int, int] | None = None) -> Path:
        """Every output window in turn: movie.mp4 (imageio-ffmpeg), else movie.gif. Needs the extra `render`."""
        from . import render
        return render.in_child("movie", self.path, -1, field or self.scene.output.render_field,
                               None if path is None else Path(path), size or render.SIZE)


def _structured(columns: dict[str, np.ndarray]) -> np.ndarray:
    if not columns:
        return np.zeros(0, dtype=[])
    out = np.zeros(len(next(iter(columns.values()))), dtype=[(k, v.dtype) for k, v in columns.items()])
    for k, v in columns.items():
        out[k] = v
    return out


def _frame(path: Path, what: str):
    try:
        import pandas
    except ImportError:
        raise MissingExtra(f"Result.{what}", "pandas", "pandas") from None
    return pandas.read_csv(path) if path.is_file() else pandas.DataFrame()


def _mesh(path: Path):
    import meshio
    return meshio.read(path)
