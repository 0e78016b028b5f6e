"""Prescribed rigid motion, one schema for the FE body (`fem.motion`), rigid facet meshes (`dem.meshes[i].motion`)
and walls (`dem.walls[i].motion`), and its evaluation (`RigidMotion`), owned here so that every process places
a body the same way.

A body drawn in the scene at its rest pose moves as x(t) = R(t) (X - c0) + c0 + d(t): R(t) turns it about its
`center` c0, d(t) carries that centre. Its surface velocity at a point x is d'(t) + omega(t) x (x - c(t)),
c(t) = c0 + d(t). The parts compose: a constant `velocity`, a constant `angular_velocity` about `center` (its
direction the axis), a sinusoidal `oscillation` of the centre, d = A (sin(2 pi f t + phase) - sin(phase)), so
the body starts where the scene draws it; or a `table` alone (a CSV: time, x, y, z of the centre's
displacement, and the rotation about it as a rotation vector rx, ry, rz (axis times angle, rad) or a
quaternion qw, qx, qy, qz), interpolated by cubic splines: the centre's position C2 in time, the rotation on
the rotation group (scipy's RotationSpline, continuous angular velocity and acceleration), so a table of a
constant rotation is that rotation to round-off. Before the table's first time the body stays at its first
row, after the last at its last.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from .core import SceneError, spec

ROTATION_VECTOR = ("rx", "ry", "rz")
QUATERNION = ("qw", "qx", "qy", "qz")


@dataclass(kw_only=True)
class OscillationSpec:
    amplitude: list[float] = spec(doc="amplitude of the centre's displacement, a vector", unit="m", length=3)
    frequency: float = spec(doc="frequency", unit="Hz", gt=0)
    phase: float = spec(0.0, doc="phase at t = 0 (the displacement starts at zero whatever the phase)",
                        unit="rad")


@dataclass(kw_only=True)
class MotionSpec:
    velocity: list[float] = spec(doc="constant velocity (a tool dragged through the bulk)", unit="m/s",
                                 length=3, factory=lambda: [0.0, 0.0, 0.0])
    angular_velocity: list[float] = spec(doc="constant angular velocity about `center`, its direction the axis",
                                         unit="rad/s", length=3, factory=lambda: [0.0, 0.0, 0.0])
    center: Optional[list[float]] = spec(None, doc="a point of the rotation's axis as the scene draws the body "
                                         "(it moves with the translation); left out: the origin", unit="m",
                                         length=3)
    oscillation: Optional[OscillationSpec] = spec(None, doc="a sinusoidal displacement of the centre on top")
    table: Optional[str] = spec(None, doc="a CSV motion table (columns time, x, y, z and rx, ry, rz or qw, qx, "
                                "qy, qz), instead of the keys above (relative paths: from the scene file's "
                                "folder)")
    force_limit: Optional[float] = spec(None, doc="the most force the body's drive can push with (a press on a "
                                        "load cell, a roller on springs): while the particles' force on the body "
                                        "is at or above it, the body holds where it is and goes on along its "
                                        "motion once the force falls below", unit="N", gt=0)
    torque_limit: Optional[float] = spec(None, doc="the same for the particles' torque about the body's centre "
                                         "(a turning body's drive)", unit="N m", gt=0)

    def check(self, path: str) -> None:
        turning = any(self.angular_velocity)
        if self.center is not None and not turning and self.table is None:
            raise SceneError(f"{path}.center is the centre of a rotation: give {path}.angular_velocity (a "
                             "nonzero vector, its direction the axis)")
        if self.table is not None:
            others = [k for k, given in (("velocity", any(self.velocity)), ("angular_velocity", turning),
                                         ("oscillation", self.oscillation is not None)) if given]
            if others:
                raise SceneError(f"{path}.table is the whole motion: leave out {path}.{others[0]}")
            read_table(self.table, f"{path}.table")

    @property
    def limited(self) -> bool:
        return self.force_limit is not None or self.torque_limit is not None

    def moving_as(self, velocity: list[float]) -> MotionSpec:
        """This motion, or where it gives none a constant `velocity` (the body's own shorthand), its drive's
        limits kept."""
        if self.moves:
            return self
        return MotionSpec(velocity=list(velocity), force_limit=self.force_limit, torque_limit=self.torque_limit)

    @property
    def moves(self) -> bool:
        return any(self.velocity) or any(self.angular_velocity) or self.oscillation is not None \
            or self.table is not None

    @property
    def turns(self) -> bool:
        return any(self.angular_velocity) or (self.table is not None and _table_turns(self.table))

    def displacement(self, time: float) -> list[float]:
        """The centre's displacement at `time` (for a motion without rotation, the whole body's)."""
        return RigidMotion(self).at(np.array([time]))[1][0].tolist()


def check_drive(motion: MotionSpec, path: str) -> None:
    """A drive's limits (`motion`: the body's whole rigid motion, its shorthand velocity included) need a motion
    to hold."""
    if motion.limited and not motion.moves:
        key = "force_limit" if motion.force_limit is not None else "torque_limit"
        raise SceneError(f"{path}.{key} limits the body's drive: give it a motion to hold")


def describe_motion(motion: MotionSpec) -> str:
    """The motion in a few words (cosim check's plan)."""
    if motion.table is not None:
        return f"moving by the table {Path(motion.table).name}"
    parts = [f"moving at {motion.velocity} m/s"] if any(motion.velocity) else []
    if any(motion.angular_velocity):
        parts.append(f"turning at {motion.angular_velocity} rad/s about {motion.center or [0.0, 0.0, 0.0]}")
    if motion.oscillation is not None:
        parts.append(f"oscillating {motion.oscillation.amplitude} m at {motion.oscillation.frequency:g} Hz")
    return ", ".join(parts)


def read_table(path: str, key: str) -> dict[str, np.ndarray]:
    """The table's columns by name; a missing column, a non-number or a time that does not increase is a
    SceneError naming `key`."""
    if not Path(path).is_file():
        raise SceneError(f"{key}: motion table {path!r} does not exist")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        names = [n.strip() for n in reader.fieldnames or []]
        rows = [[value.strip() for value in row] for row in csv.reader(f)]
    for column in ("time", "x", "y", "z"):
        if column not in names:
            raise SceneError(f"{key}: {path} has no column '{column}' (it needs time, x, y, z and rx, ry, rz or "
                             "qw, qx, qy, qz)")
    rotation = [c for c in (ROTATION_VECTOR, QUATERNION) if all(n in names for n in c)]
    if len(rotation) != 1:
        raise SceneError(f"{key}: {path} needs the rotation as rx, ry, rz or as qw, qx, qy, qz (one of them)")
    try:
        values = np.array([[float(v) for v in row] for row in rows if row], dtype=float)
    except ValueError as exc:
        raise SceneError(f"{key}: {path}: {exc}") from None
    if values.ndim != 2 or values.shape[0] < 2 or values.shape[1] != len(names):
        raise SceneError(f"{key}: {path} needs at least two full rows")
    table = {name: values[:, i] for i, name in enumerate(names)}
    steps = np.diff(table["time"])
    if np.any(steps <= 0.0) or not np.all(np.isfinite(values)):
        row = int(np.argmax(steps <= 0.0)) + 3 if np.any(steps <= 0.0) else 0
        raise SceneError(f"{key}: {path}: time must increase from row to row (row {row} of the file does not)")
    if rotation[0] is QUATERNION and np.any(np.linalg.norm(np.c_[tuple(table[c] for c in QUATERNION)], axis=1)
                                            == 0.0):
        raise SceneError(f"{key}: {path}: a quaternion of length zero")
    return table


def _table_turns(path: str) -> bool:
    table = read_table(path, "table")
    if all(c in table for c in ROTATION_VECTOR):
        return bool(np.any(np.c_[tuple(table[c] for c in ROTATION_VECTOR)]))
    q = np.c_[tuple(table[c] for c in QUATERNION)]
    return bool(np.any(np.abs(q[:, 1:]) > 0.0))


class RigidMotion:
    """A MotionSpec evaluated at times: (R (n, 3, 3), d (n, 3), the centre's velocity d' (n, 3), omega (n, 3)
    in the world frame), with c0 = `center`."""

    def __init__(self, motion: MotionSpec):
        self.spec = motion
        self.center = np.array(motion.center if motion.center is not None else [0.0, 0.0, 0.0], dtype=float)
        self._table = None
        if motion.table is not None:
            from scipy.interpolate import CubicSpline
            from scipy.spatial.transform import Rotation, RotationSpline
            table = read_table(motion.table, "table")
            time = table["time"]
            position = np.c_[table["x"], table["y"], table["z"]]
            if all(c in table for c in ROTATION_VECTOR):
                rotations = Rotation.from_rotvec(np.c_[tuple(table[c] for c in ROTATION_VECTOR)])
            else:
                q = np.c_[tuple(table[c] for c in QUATERNION)]
                rotations = Rotation.from_quat(q[:, [1, 2, 3, 0]])      # scipy's order: x, y, z, w
            self._table = (time, CubicSpline(time, position, axis=0), RotationSpline(time, rotations))

    def _on_table(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The table's times nearest `times` (it holds its end poses beyond its ends), whether each is within
        the table ((n, 1): the rates are zero beyond), and R at them."""
        time, _, rotation = self._table
        t = np.clip(times, time[0], time[-1])
        inside = ((times >= time[0]) & (times <= time[-1]))[:, None]
        return t, inside, rotation(t).as_matrix().reshape(len(times), 3, 3)

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        times = np.asarray(times, dtype=float)
        n = len(times)
        if self._table is not None:
            _, position, rotation = self._table
            t, inside, R = self._on_table(times)
            # RotationSpline's rate is in the body's frame: omega = R rate in the world
            omega = np.einsum("nij,nj->ni", R, rotation(t, 1).reshape(n, 3)) * inside
            return R, position(t).reshape(n, 3), position(t, 1).reshape(n, 3) * inside, omega
        m = self.spec
        velocity = np.array(m.velocity, dtype=float)
        d = np.outer(times, velocity)
        dv = np.tile(velocity, (n, 1))
        if m.oscillation is not None:
            o = m.oscillation
            amplitude, w = np.array(o.amplitude, dtype=float), 2.0 * math.pi * o.frequency
            d += np.outer(np.sin(w * times + o.phase) - math.sin(o.phase), amplitude)
            dv += np.outer(w * np.cos(w * times + o.phase), amplitude)
        omega = np.array(m.angular_velocity, dtype=float)
        return _rotations(np.outer(times, omega)), d, dv, np.tile(omega, (n, 1))

    def frame_rates(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the body's own frame feels at `times`, in its axes: the centre's acceleration R^T d'', the angular
        velocity R^T omega and the angular acceleration R^T omega' (n, 3) each (the FE body's inertial loads)."""
        times = np.asarray(times, dtype=float)
        n = len(times)
        if self._table is not None:
            _, position, rotation = self._table
            t, inside, R = self._on_table(times)
            # RotationSpline's rate and its derivative are the body frame's already
            return (np.einsum("nji,nj->ni", R, position(t, 2).reshape(n, 3)) * inside,
                    rotation(t, 1).reshape(n, 3) * inside, rotation(t, 2).reshape(n, 3) * inside)
        m = self.spec
        acceleration = np.zeros((n, 3))
        if m.oscillation is not None:
            o = m.oscillation
            w = 2.0 * math.pi * o.frequency
            acceleration -= np.outer(w * w * np.sin(w * times + o.phase), np.array(o.amplitude, dtype=float))
        omega = np.array(m.angular_velocity, dtype=float)
        R = _rotations(np.outer(times, omega))
        # a turn about a fixed axis leaves that axis, the angular velocity, as it is in the body's axes
        return np.einsum("nji,nj->ni", R, acceleration), np.tile(omega, (n, 1)), np.zeros((n, 3))


def _rotations(rotation_vectors: np.ndarray) -> np.ndarray:
    """exp of each rotation vector (Rodrigues)."""
    angle = np.linalg.norm(rotation_vectors, axis=1)
    axis = rotation_vectors / np.where(angle > 0.0, angle, 1.0)[:, None]
    k = np.zeros((len(angle), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)
