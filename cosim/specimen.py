"""A packed specimen pulled by two grips (one `dem.pack`, two `dem.grips`): the engineering stress-strain curve
from history.csv, its Young's modulus and its strength.

The test's axis is the grips' relative velocity. Stress: the mean of the two grips' axial forces (the specimen
pulling each back) over the specimen's section across the axis (a cylinder packed along the axis: pi R^2; a box:
its volume over its length along the axis). Strain: the change of the grips' separation over their separation at
the start, the gauge length: the specimen's free length between the grips' inner faces along the axis (the
gripped ends move rigidly and do not strain). Young's modulus: the least-squares slope through the origin of the
rising curve between 10 % and 50 % of the peak stress; strength: the peak.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

LINEAR_FROM, LINEAR_TO = 0.1, 0.5


def applies(scene) -> bool:
    grips = scene.dem.grips
    return len(grips) == 2 and len(scene.dem.pack) == 1 and grips[0].velocity != grips[1].velocity


def _span(lo, hi, axis) -> tuple[float, float]:
    """The extent along `axis` of the axis-aligned box lo..hi."""
    corners = np.array([[(lo, hi)[(k >> d) & 1][d] for d in range(3)] for k in range(8)], float)
    along = corners @ axis
    return float(along.min()), float(along.max())


def geometry(scene) -> tuple[np.ndarray, float, float, float]:
    """(axis, separation speed, section, gauge length) of the test."""
    first, second = scene.dem.grips
    relative = np.subtract(second.velocity, first.velocity)
    speed = float(np.linalg.norm(relative))
    axis = relative / speed
    pack = scene.dem.pack[0]
    extent = np.subtract(pack.hi, pack.lo)
    if pack.region == "cylinder":
        ends = sorted((float(np.dot(pack.lo, axis)), float(np.dot(pack.hi, axis))))
        section = math.pi * pack.cylinder_radius ** 2
    else:
        ends = _span(pack.lo, pack.hi, axis)
        section = float(np.prod(extent)) / (ends[1] - ends[0])
    # the first grip moves back along the axis, the second forward: the free length is between them
    gauge = min(_span(second.lo, second.hi, axis)[0], ends[1]) - max(_span(first.lo, first.hi, axis)[1], ends[0])
    return axis, speed, section, gauge


def write(results: Path, scene) -> dict | None:
    """stress_strain.csv from history.csv; returns the summary's `specimen`, or None before a first row."""
    rows = list(csv.DictReader(open(results / "history.csv", newline="")))
    if not rows:
        return None
    axis, speed, section, gauge = geometry(scene)
    time = np.array([float(r["time"]) for r in rows])
    force = [np.array([[float(r[f"grip{k}_force_{c}"]) for c in "xyz"] for r in rows]) for k in (0, 1)]
    # the specimen pulls the grip moving along the axis back, and the other forward
    stress = 0.5 * (force[0] @ axis - force[1] @ axis) / section
    strain = speed * time / gauge
    with open(results / "stress_strain.csv", "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["time", "strain", "stress"])
        out.writerows(zip(time.tolist(), strain.tolist(), stress.tolist()))
    peak = int(np.argmax(stress))
    rising = slice(0, peak + 1)
    chosen = (stress[rising] >= LINEAR_FROM * stress[peak]) & (stress[rising] <= LINEAR_TO * stress[peak])
    x, y = strain[rising][chosen], stress[rising][chosen]
    modulus = float(x @ y / (x @ x)) if len(x) >= 2 else None
    return {"young_modulus": modulus, "tensile_strength": float(stress[peak]), "strain_at_peak": float(strain[peak]),
            "section": section, "gauge_length": gauge, "linear_points": int(len(x))}
