"""Spheres read from a file (`[[dem.sphere_files]]`): a bed of 10^5-10^6 spheres settled once, by this code or
another, is a table of numbers, not a million TOML tables (each of which costs the master and the DEM process
a few kB of Python objects).

Formats, by the file's suffix:
- `.npz`: arrays `position` (n, 3) and `radius` (n,), optionally `velocity` and `angular_velocity` (n, 3).
  A DEM checkpoint's names (`pos`, `radius`, `vel`, `omega`) are read too, so a checkpoint of a settled run
  starts the next scene.
- `.csv`: a header line naming the columns, `x,y,z,radius` and optionally `vx,vy,vz` and `wx,wy,wz`, in any
  order; further columns are ignored.
- `.vtu`, `.vtk`: a point cloud with point data `radius` (optionally `velocity`, `angular_velocity`), as the
  DEM's own `particles_*.vtu` results are.
"""
from __future__ import annotations

import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import meshfiles

SUFFIXES = (".npz", ".csv", ".vtu", ".vtk")


class SphereFileError(ValueError):
    """The file holds no sphere table this module reads; the message is one line, without the path."""


@dataclass(frozen=True)
class SphereTable:
    position: np.ndarray          # (n, 3) m
    radius: np.ndarray            # (n,) m
    velocity: np.ndarray          # (n, 3) m/s
    angular_velocity: np.ndarray  # (n, 3) rad/s

    def __len__(self) -> int:
        return len(self.radius)


def read(path: str, offset=(0.0, 0.0, 0.0)) -> SphereTable:
    """The file's spheres, their centres moved by `offset`; SphereFileError for anything that is not a table
    of finite centres and positive radii."""
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise SphereFileError(f"unknown format '{suffix}' (known: {', '.join(SUFFIXES)})")
    reader = {".npz": _npz, ".csv": _csv}.get(suffix, _points)
    position, radius, velocity, omega = reader(path)
    n = len(radius)
    table = SphereTable(_column(position, (n, 3), "position") + np.asarray(offset, dtype=float),
                        _column(radius, (n,), "radius"),
                        np.zeros((n, 3)) if velocity is None else _column(velocity, (n, 3), "velocity"),
                        np.zeros((n, 3)) if omega is None else _column(omega, (n, 3), "angular_velocity"))
    if n == 0:
        raise SphereFileError("it holds no sphere")
    for name in ("position", "radius", "velocity", "angular_velocity"):
        bad = ~np.isfinite(getattr(table, name))
        if bad.any():
            raise SphereFileError(f"sphere {int(np.argwhere(bad)[0, 0])}: {name} is not a finite number")
    if (table.radius <= 0.0).any():
        first = int(np.argmax(table.radius <= 0.0))
        raise SphereFileError(f"sphere {first}: radius must be > 0, got {table.radius[first]:g}")
    return table


def _column(values, shape: tuple, name: str) -> np.ndarray:
    array = np.asarray(values)
    if not np.issubdtype(array.dtype, np.number):
        raise SphereFileError(f"{name} is not numeric")
    if array.shape != shape:
        raise SphereFileError(f"{name} has shape {array.shape}, expected {shape}")
    return np.ascontiguousarray(array, dtype=float)


def _npz(path: str):
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise SphereFileError(f"not an .npz archive numpy reads ({' '.join(str(exc).split())})") from None
    with data:
        names = set(data.files)
        key = {"position": "position" if "position" in names else "pos",
               "velocity": "velocity" if "velocity" in names else "vel",
               "angular_velocity": "angular_velocity" if "angular_velocity" in names else "omega"}
        for need in ("position", "radius"):
            if key.get(need, need) not in names:
                raise SphereFileError(f"no array '{need}' (it has: {', '.join(sorted(names)) or 'none'})")
        try:
            return (data[key["position"]], data["radius"],
                    data[key["velocity"]] if key["velocity"] in names else None,
                    data[key["angular_velocity"]] if key["angular_velocity"] in names else None)
        except ValueError as exc:  # an object array, which would need pickle
            raise SphereFileError(" ".join(str(exc).split())) from None


def _csv(path: str):
    with open(path, encoding="utf-8", errors="replace") as f:
        header = [name.strip().lower() for name in f.readline().split(",")]
        try:
            with warnings.catch_warnings():  # no rows: reported below as a file without spheres
                warnings.simplefilter("ignore", UserWarning)
                rows = np.loadtxt(f, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise SphereFileError(f"not a table of numbers below the header ({' '.join(str(exc).split())})") \
                from None
    if rows.size and rows.shape[1] != len(header):
        raise SphereFileError(f"the header names {len(header)} columns, the rows have {rows.shape[1]}")
    column = {name: k for k, name in enumerate(header)}
    missing = [name for name in ("x", "y", "z", "radius") if name not in column]
    if missing:
        raise SphereFileError(f"the header has no column {', '.join(missing)} (it needs x,y,z,radius; "
                              "optionally vx,vy,vz and wx,wy,wz)")

    def triple(names):
        have = [name in column for name in names]
        if any(have) and not all(have):
            raise SphereFileError(f"the header has {', '.join(n for n, h in zip(names, have) if h)} but not "
                                  f"{', '.join(n for n, h in zip(names, have) if not h)}")
        return rows[:, [column[name] for name in names]] if all(have) else None

    rows = rows.reshape(-1, len(header))
    return (triple(("x", "y", "z")), rows[:, column["radius"]], triple(("vx", "vy", "vz")),
            triple(("wx", "wy", "wz")))


def _points(path: str):
    try:
        mesh = meshfiles.read(path)
    except meshfiles.MeshFileError as exc:
        raise SphereFileError(str(exc)) from None
    data = mesh.point_data
    if "radius" not in data:
        raise SphereFileError(f"no point data 'radius' (it has: {', '.join(sorted(data)) or 'none'})")
    return (mesh.points, np.asarray(data["radius"]).reshape(-1), data.get("velocity"),
            data.get("angular_velocity"))
