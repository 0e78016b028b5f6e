"""Dense random packings of a region (`dem.pack`), reproducibly from a seed: a bonded specimen's spheres.

The count is the region's volume times the solid fraction over the mean sphere volume of the size distribution
(uniform radii), and the drawn radii are scaled a little so that their volume is exactly that fraction of the
region's. The spheres start at random centres with half their radii and grow to their full radii in
GROWTH_STAGES stages; after each, the overlaps are relaxed away by moving both spheres of each overlapping pair
apart by half their overlap along their line of centres (all pairs at once) and keeping every sphere inside the
region, until the largest overlap is below the stage's tolerance. The last stage goes on to FINAL_OVERLAP of the
smallest radius, and the radii are then shrunk by what is left, so that no pair overlaps at all (a preload a
bond made at rest would hold): the solid fraction is the one asked for less at most 3 FINAL_OVERLAP.
"""
from __future__ import annotations

import math

import numpy as np

GROWTH_STAGES = 20
STAGE_OVERLAP = 0.02          # of the smallest radius, between stages
FINAL_OVERLAP = 1e-3          # of the smallest radius, at the end
MAX_SWEEPS = 3000


class PackingError(ValueError):
    """The region cannot hold the spheres at that solid fraction without overlaps."""


def region_volume(spec) -> float:
    if spec.region == "box":
        return float(np.prod(np.subtract(spec.hi, spec.lo)))
    return math.pi * spec.cylinder_radius ** 2 * math.dist(spec.lo, spec.hi)


def radii(spec) -> np.ndarray:
    """The packing's radii (the count and sizes follow from the spec and its seed alone: the critical step and
    the kernels' choice ask for them before any packing is made)."""
    rng = np.random.default_rng(spec.seed)
    volume = region_volume(spec)
    lo_r, hi_r = spec.radius_min, spec.radius_max
    mean_volume = (math.pi / 3.0 * (hi_r ** 4 - lo_r ** 4) / (hi_r - lo_r) if hi_r > lo_r
                   else 4.0 / 3.0 * math.pi * lo_r ** 3)
    n = max(1, round(spec.solid_fraction * volume / mean_volume))
    drawn = rng.uniform(lo_r, hi_r, n) if hi_r > lo_r else np.full(n, lo_r)
    return drawn * (spec.solid_fraction * volume / np.sum(4.0 / 3.0 * math.pi * drawn ** 3)) ** (1.0 / 3.0)


def pack(spec, key: str = "dem.pack") -> tuple[np.ndarray, np.ndarray]:
    """Centres (n, 3) and radii (n,) of the packing."""
    full = radii(spec)
    n = len(full)
    region = _Region(spec)
    centres = region.sample(np.random.default_rng([spec.seed, 1]), n)
    smallest = float(full.min())
    for stage in range(1, GROWTH_STAGES + 1):
        grown = full * (0.5 + 0.5 * stage / GROWTH_STAGES)
        tolerance = (FINAL_OVERLAP if stage == GROWTH_STAGES else STAGE_OVERLAP) * smallest
        worst = _relax(centres, grown, region, tolerance)
        if worst > tolerance and stage == GROWTH_STAGES:
            raise PackingError(f"{key}: {n} spheres do not fit the region at solid fraction "
                               f"{spec.solid_fraction:g} (an overlap of {worst / smallest:.2g} of the smallest "
                               f"radius is left after {MAX_SWEEPS} relaxations): ask for less")
    # what overlap is left, shrunk away: no pair starts pressed (a preload a bond made at rest would hold)
    return centres, full * (1.0 - worst / (2.0 * smallest))


def _relax(centres: np.ndarray, radii: np.ndarray, region: "_Region", tolerance: float) -> float:
    """Moves overlapping pairs apart and back into the region until the largest overlap is at most
    `tolerance`; returns that overlap."""
    from scipy.spatial import cKDTree
    reach = 2.0 * float(radii.max())
    worst = math.inf
    for _ in range(MAX_SWEEPS):
        region.keep_inside(centres, radii)
        pairs = cKDTree(centres).query_pairs(reach, output_type="ndarray")
        if not len(pairs):
            return 0.0
        i, j = pairs[:, 0], pairs[:, 1]
        d = centres[j] - centres[i]
        dist = np.linalg.norm(d, axis=1)
        overlap = radii[i] + radii[j] - dist
        touching = overlap > 0.0
        worst = float(overlap.max(initial=0.0))
        if worst <= tolerance:
            return worst
        i, j, d, dist, overlap = i[touching], j[touching], d[touching], dist[touching], overlap[touching]
        push = (0.5 * overlap / np.where(dist > 0.0, dist, 1.0))[:, None] * d
        move = np.zeros_like(centres)
        np.add.at(move, i, -push)
        np.add.at(move, j, push)
        centres += move
    return worst


class _Region:
    def __init__(self, spec):
        self.spec = spec
        self.lo, self.hi = np.array(spec.lo, dtype=float), np.array(spec.hi, dtype=float)
        if spec.region == "cylinder":
            self.axis = (self.hi - self.lo) / np.linalg.norm(self.hi - self.lo)
            self.length = float(np.linalg.norm(self.hi - self.lo))

    def sample(self, rng, n: int) -> np.ndarray:
        if self.spec.region == "box":
            return self.lo + rng.random((n, 3)) * (self.hi - self.lo)
        # uniform in the disc and along the axis, in a frame of the axis
        u = np.cross(self.axis, [1.0, 0.0, 0.0] if abs(self.axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(self.axis, u)
        r = self.spec.cylinder_radius * np.sqrt(rng.random(n))
        angle = 2.0 * math.pi * rng.random(n)
        t = self.length * rng.random(n)
        return (self.lo + t[:, None] * self.axis + (r * np.cos(angle))[:, None] * u
                + (r * np.sin(angle))[:, None] * v)

    def keep_inside(self, centres: np.ndarray, radii: np.ndarray) -> None:
        if self.spec.region == "box":
            np.clip(centres, self.lo + radii[:, None], self.hi - radii[:, None], out=centres)
            return
        rel = centres - self.lo
        t = rel @ self.axis
        radial = rel - t[:, None] * self.axis
        distance = np.linalg.norm(radial, axis=1)
        room = self.spec.cylinder_radius - radii
        scale = np.where(distance > room, room / np.where(distance > 0.0, distance, 1.0), 1.0)
        t = np.clip(t, radii, self.length - radii)
        centres[:] = self.lo + t[:, None] * self.axis + radial * scale[:, None]
