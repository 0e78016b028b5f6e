"""Volumetric contact law of polyhedra (Eliáš 2014): F_n = k_n V_c at the overlap's centroid, elastic-plastic shear.

Against a plane the normal force is the gradient of U = k_n V d (d the depth of the overlap's centroid below
the plane: dU/d(depth) = k_n V), so without a dashpot and friction a bounce keeps its energy (`energy.py`
counts it). The optional dashpot is the linear law's on the contact's tangent stiffness k_n A (A the overlap's
cross-section): c = 2 zeta sqrt(m* k_n A), zeta solved for the scene's restitution as for the linear law, and
its rule for the step (the force averaged over the step, `linear.normal_force`), so a face-first impact (a
linear spring k_n A) rebounds at the restitution asked; an edge or a corner first stiffens as it goes in and
rebounds somewhat higher. Left out, the law has no dashpot.

The shear force is the contact's own history (an array owned by the solver, one row per contact, which the
collider's `carry_rows` keeps across pair-list rebuilds), carried from step to step by rotating it with the
contact frame: first by the rotation taking the previous normal to the current one, then by the twist of the
two bodies about the normal; it then grows by -k_s v_t dt and is capped by Coulomb, |F_s| <= F_n tan(phi).
A contact that opens forgets its history (reset_history).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from cosim_common.scene import SceneError
from cosim_common.scene.core import spec

from . import linear
from .columns import DAMP, KN, KS, MU
from .lazy import kernels_on_first_use

NAME = "volumetric"
ID = 2
PARTICLES = "polyhedra"
DOC = ("the volumetric law of polyhedra, F_n = k_n V (Elias 2014), with an elastic-plastic shear spring; "
       "contacts of polyhedra (spheres included) need it")


@dataclass(kw_only=True)
class Parameters:
    volumetric_stiffness: float = spec(doc="k_n: normal force per overlap volume", unit="N/m^3", gt=0)
    tangential_stiffness: Optional[float] = spec(None, doc="k_s of the shear spring of a contact (a body, a wall, or "
                                                 "the facets joined by edges under a body; left out: no friction)",
                                                 unit="N/m", gt=0)
    friction_angle: float = spec(0.0, doc="the shear force is at most F_n tan(angle) (0: no friction, no shear "
                                 "history)",
                                 unit="rad", ge=0, lt=math.pi / 2)


def fill(row, contact, own: Parameters, material_a, material_b, damping) -> None:
    row[KN] = own.volumetric_stiffness
    # the restitution is optional here: the law is conservative without it
    row[DAMP] = damping(linear.ID, contact.restitution) if contact.restitution is not None else 0.0
    if own.friction_angle > 0.0:
        row[KS] = own.tangential_stiffness
        row[MU] = math.tan(own.friction_angle)


def check(dem, contact, own: Parameters, path: str) -> None:
    if own.friction_angle > 0 and own.tangential_stiffness is None:
        raise SceneError(f"{path}.tangential_stiffness is needed by the volumetric law's friction_angle")


def describe(contact, own: Parameters) -> str:
    damped = f", e = {contact.restitution:g}" if contact.restitution is not None else ", no dashpot"
    return f"k_n = {own.volumetric_stiffness:g} N/m^3" + damped


def critical_dt(rows, particle) -> float:
    """A polyhedron: tangent stiffness k_n A with A = pi r^2 (bounds any cross-section), plus the shear
    springs of its simultaneous contacts (critical_time_step). A sphere against a polyhedron: the cap's
    cross-section is at most pi r^2 and its normal force passes through the centre (no rocking); three shear
    springs act at the surface, a lever of r on I = 0.4 m r^2 (omega^2 = 3.5 k_s / m each). A dashpot lowers
    it as the linear law's does, to 2/w (sqrt(1+z^2) - z)."""
    if not len(rows):
        return math.inf
    r = particle.radius
    kn, ks, zeta = float(rows[:, KN].max()), float(rows[:, KS].max()), float(rows[:, DAMP].max())
    damped = math.sqrt(1.0 + zeta ** 2) - zeta
    if particle.kind == "polyhedron":
        return damped * critical_time_step(particle.pair_mass, particle.pair_inertia, r, kn, math.pi * r * r,
                                           particle.contacts * ks)
    omega2 = (kn * math.pi * r ** 2 + 3.0 * 3.5 * ks) / particle.mass
    return damped * 2.0 / math.sqrt(omega2)


def tangent(rows, contacts):
    """(dF_n/d delta = k_n A with A the overlap's cross-section, the dashpot's c, k_s) of touching contacts."""
    stiffness = rows[:, KN] * contacts.area
    return stiffness, 2.0 * rows[:, DAMP] * np.sqrt(contacts.mass * stiffness), rows[:, KS]


# columns of a contact's history row: shear force (3), the normal it was built in (3); with wear on
# (`wear.py`) a seventh, the last step's Coulomb slip (m)
SHEAR, NORMAL, SLIP = 0, 3, 6
HISTORY_COLUMNS = 6


def critical_time_step(mass: float, inertia_min: float, radius: float, kn: float, area: float,
                       shear_stiffness: float = 0.0) -> float:
    """Stability limit 2/omega of the stiffest mode of one polyhedron on a rigid obstacle.

    The volumetric law's tangent stiffness is k_n A (A the contact's cross-section). Its translational mode has
    omega^2 = k_n A / m; a contact at the lever arm r (at most the bounding radius) rocks the body with
    omega^2 = k_n A r^2 / I, so the effective mass is min(m, I_min / r^2). Pass for A the largest cross-section
    the scene can reach (pi r^2 bounds any), and multiply by a safety factor. With friction, the shear springs
    (k_s each, in parallel over the body's simultaneous contacts: shear_stiffness) act where the body rests,
    moving it sideways and rocking it about its centroid, taken at half the bounding radius (about the height of
    a grain's centroid over the face it rests on; a body balanced on a corner has its lever up to r, so this
    is calibrated, not a bound: the seed's press and drop are stable at 0.82 of it, ring at 1.6):
    omega^2 += shear_stiffness (1/m + (r/2)^2 / I_min). They often dominate: k_s = 1e10 N/m against
    k_n A = 5e10 N/m^3 x 1e-4 m^2, and a body on a plate of small facets touches many at once.
    """
    effective_mass = min(mass, inertia_min / radius ** 2)
    omega2 = kn * area / effective_mass + shear_stiffness * (1.0 / mass + 0.25 * radius ** 2 / inertia_min)
    return 2.0 / math.sqrt(omega2)


KERNELS = ("normal_force", "reset_history", "contact_force")


def _compiled() -> dict:
    """The law's kernels, compiled on first use (`lazy.py`)."""
    from numba import njit

    linear_normal_force = linear.normal_force

    @njit(cache=True, nogil=True)
    def normal_force(volume, kn):
        """Without friction only the normal force is needed (no history arrays)."""
        return kn * volume if volume > 0.0 else 0.0

    @njit(cache=True, nogil=True)
    def reset_history(hist, row):
        if hist.shape[0]:
            for k in range(hist.shape[1]):
                hist[row, k] = 0.0

    @njit(cache=True, nogil=True)
    def contact_force(volume, area, nx, ny, nz, rvx, rvy, rvz, twist, kn, ks, tan_phi, zeta, mass, dt, hist, row):
        """Force on body A (-force on B) of one touching contact (volume > 0); returns (fx, fy, fz).

        n out of B into A, rv the velocity of A's material point at the contact point minus B's, twist the mean
        angular velocity of the two bodies about n (rad/s). area: the overlap's cross-section, zeta the
        dashpot's damping ratio (0: none), mass the pair's effective mass. hist (m, 6) holds every contact's
        history (row `row` is updated; a zero normal marks a new contact); with 0 rows there is no friction.
        """
        fn = kn * volume
        if zeta > 0.0 and area > 0.0:
            # the linear law's spring-dashpot, step average and clamp on the tangent stiffness k_n A, whose
            # overlap V / A makes its spring force k_n V
            fn = linear_normal_force(volume / area, -(rvx * nx + rvy * ny + rvz * nz), kn * area, zeta, mass, dt)
        if hist.shape[0] == 0:
            return fn * nx, fn * ny, fn * nz
        sx, sy, sz = hist[row, SHEAR], hist[row, SHEAR + 1], hist[row, SHEAR + 2]
        px, py, pz = hist[row, NORMAL], hist[row, NORMAL + 1], hist[row, NORMAL + 2]
        if px != 0.0 or py != 0.0 or pz != 0.0:
            # Minimal rotation p -> n (Rodrigues with v = p x n, c = p.n).
            vx = py * nz - pz * ny
            vy = pz * nx - px * nz
            vz = px * ny - py * nx
            c = px * nx + py * ny + pz * nz
            if c > -0.999999:
                vs = vx * sx + vy * sy + vz * sz
                wx = vy * sz - vz * sy
                wy = vz * sx - vx * sz
                wz = vx * sy - vy * sx
                scale = vs / (1.0 + c)
                sx, sy, sz = c * sx + wx + scale * vx, c * sy + wy + scale * vy, c * sz + wz + scale * vz
            else:
                sx, sy, sz = 0.0, 0.0, 0.0
            angle = twist * dt
            if angle != 0.0:
                ca, sa = math.cos(angle), math.sin(angle)
                wx = ny * sz - nz * sy
                wy = nz * sx - nx * sz
                wz = nx * sy - ny * sx
                sx, sy, sz = ca * sx + sa * wx, ca * sy + sa * wy, ca * sz + sa * wz
        along = sx * nx + sy * ny + sz * nz
        sx -= along * nx
        sy -= along * ny
        sz -= along * nz
        vn = rvx * nx + rvy * ny + rvz * nz
        sx -= ks * (rvx - vn * nx) * dt
        sy -= ks * (rvy - vn * ny) * dt
        sz -= ks * (rvz - vn * nz) * dt
        limit = fn * tan_phi
        magnitude = math.sqrt(sx * sx + sy * sy + sz * sz)
        if magnitude > limit:
            ratio = limit / magnitude
            sx, sy, sz = sx * ratio, sy * ratio, sz * ratio
            if hist.shape[1] > SLIP:
                # taken and cleared by the wear kernel each step (coulomb.py says why only here)
                hist[row, SLIP] = (magnitude - limit) / ks
        hist[row, SHEAR], hist[row, SHEAR + 1], hist[row, SHEAR + 2] = sx, sy, sz
        hist[row, NORMAL], hist[row, NORMAL + 1], hist[row, NORMAL + 2] = nx, ny, nz
        return fn * nx + sx, fn * ny + sy, fn * nz + sz

    return {"normal_force": normal_force,
            "reset_history": reset_history,
            "contact_force": contact_force}


__getattr__ = kernels_on_first_use(__name__, KERNELS, _compiled)
