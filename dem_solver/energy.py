"""The energy balance of a scene: kinetic + gravitational + elastic + dissipated = the start's energy (and what
inflows bring in) + the work of the moving walls, facets (FE tools included), grips and loads.

Each step the engine records, in one array the solver owns (`SIZE` entries):
- the energies at this step's positions: kinetic with the time-centred velocity (the mean of the half-step
  velocities before and after the step, as the leapfrog defines it), gravitational (-m g.x) and elastic: a
  volumetric contact against a plane stores U = k_n V d (d the depth of the overlap's centroid below the plane,
  so that dU/d(depth) = k_n V: the law is the gradient of U), a shear spring |F_s|^2 / (2 k_s);
- the powers, integrated by the trapezoidal rule: of the walls and facets on the bodies, of the contact forces
  on the bodies (forces and torques), and of the local (Cundall) damping.
The contacts then dissipate D = W_walls - W_contacts - (U - U_0): friction and dashpots, exactly zero for an
undamped frictionless contact up to the step's error. What is left, K + G + U + D + D_local - E_0 - W_walls,
is the integrator's energy error, O(dt^2) (`balance`).

Between two polyhedra the volumetric law is the gradient of no energy in general; their U is taken as that of
the lens k_n V h / 2 with h = V / A the overlap's thickness (exact for two parallel faces). The spheres' terms
are sphere_energy.py's; a polyhedron-sphere contact's U is not taken (what it holds shows in D while it lasts).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .contacts.poly_facet import CENTROID, PATCH, TOP, VOLUME
from .laws.table import KN, KS
from .laws.volumetric import SHEAR

KINETIC, GRAVITY, ELASTIC = 0, 1, 2
# integrated powers; the slot after each holds the half step past this step's sample, taken off when reported
WALL_WORK, CONTACT_WORK, LOCAL_DAMPING = 3, 5, 7
START_MECHANICAL, START_ELASTIC, STARTED, PEAK_KINETIC = 9, 10, 11, 12
# the start's gravitational part (with the inflows'), and the most energy the scene has been given so far, a
# scale no blow-up inflates (the stability guard's: guard.py)
START_GRAVITY, GIVEN = 13, 14
SIZE = 15


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def shear(hist, row, ks):
    if hist.shape[0] == 0 or ks <= 0.0:
        return 0.0
    return 0.5 * (hist[row, SHEAR] ** 2 + hist[row, SHEAR + 1] ** 2 + hist[row, SHEAR + 2] ** 2) / ks


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def plane_contact(volume, depth, kn, ks, hist, row):
    """U of one volumetric contact against a plane: overlap volume, its centroid's depth behind the plane."""
    return kn * volume * depth + shear(hist, row, ks)


@njit(cache=True, nogil=True)
def facet_contacts(cand_facet, owner, contact, facet_normals, facet_offsets, mat, facet_mat, params, hist):
    """U of the bodies' facet contacts: each row against its facet's plane, the shear spring once per
    contact (its first row, poly_facet.patch_forces)."""
    total = 0.0
    for r in range(cand_facet.shape[0]):
        volume = contact[r, VOLUME]
        if volume <= 0.0:
            continue
        f = cand_facet[r]
        p = params[mat[owner[r]], facet_mat[f]]
        depth = facet_offsets[f, TOP] - (facet_normals[f, TOP, 0] * contact[r, CENTROID]
                                         + facet_normals[f, TOP, 1] * contact[r, CENTROID + 1]
                                         + facet_normals[f, TOP, 2] * contact[r, CENTROID + 2])
        total += p[KN] * volume * depth
        if int(contact[r, PATCH]) == r:
            total += shear(hist, r, p[KS])
    return total


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def pair_contacts(pair_i, pair_j, contact, mat, params, hist):
    """U of the polyhedron pairs (columns of poly_poly's contact: volume 0, area 7), as lenses."""
    total = 0.0
    for p in range(pair_i.shape[0]):
        volume, area = contact[p, 0], contact[p, 7]
        if volume <= 0.0:
            continue
        law = params[mat[pair_i[p]], mat[pair_j[p]]]
        if area > 0.0:
            total += 0.5 * law[KN] * volume * volume / area
        total += shear(hist, p, law[KS])
    return total


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def add_power(energy, slot, power, dt):
    """Trapezoidal rule over the steps: this step's power counts half now and half once the next step's sample
    is taken (the half kept apart in slot + 1 until then)."""
    energy[slot] += (0.5 if energy[STARTED] == 0.0 else 1.0) * power * dt
    energy[slot + 1] = 0.5 * power * dt


@njit(cache=True, nogil=True, inline="always")
def sample(energy, kinetic, gravity, elastic):
    energy[KINETIC], energy[GRAVITY], energy[ELASTIC] = kinetic, gravity, elastic
    energy[PEAK_KINETIC] = max(energy[PEAK_KINETIC], kinetic)
    if energy[STARTED] == 0.0:
        energy[START_MECHANICAL] = kinetic + gravity + elastic
        energy[START_ELASTIC] = elastic
        energy[START_GRAVITY] = gravity
        energy[STARTED] = 1.0


def add_inflow(energy: np.ndarray, kinetic: float, gravity: float) -> None:
    """Particles that enter the scene bring their kinetic and gravitational energy: it counts as the start's
    (before the first sample, the first sample takes them in by itself)."""
    if energy[STARTED]:
        energy[START_MECHANICAL] += kinetic + gravity
        energy[START_GRAVITY] += gravity


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def wall_power(vertex_force, vert_vel, wall_force, wall_vel):
    """The power of the facets and the walls on the particles (minus that of the particles' forces on them;
    wall_vel this step's: zero for a wall that waits or is held)."""
    power = 0.0
    for v in range(vertex_force.shape[0]):
        for k in range(3):
            power -= vertex_force[v, k] * vert_vel[v, k]
    for w in range(wall_force.shape[0]):
        for k in range(3):
            power -= wall_force[w, k] * wall_vel[w, k]
    return power


def _work(energy: np.ndarray, slot: int) -> float:
    return float(energy[slot] - energy[slot + 1])


def given(energy: np.ndarray) -> float:
    """The energy the scene was given up to now: at the start (kinetic and elastic, with the inflows'), the
    work of gravity (its fall from the start), the work of the walls, facets, grips and loads. A blow-up takes
    its energy from none of these, so measured against this a blow-up shows (the stability guard's scale)."""
    start = float(energy[START_MECHANICAL] - energy[START_GRAVITY])
    fallen = float(energy[START_GRAVITY] - energy[GRAVITY])
    return abs(start) + max(fallen, 0.0) + abs(_work(energy, WALL_WORK))


def balance(energy: np.ndarray) -> dict:
    """The balance at the last step, in J (summary.json's `energy`)."""
    kinetic, gravity, elastic = (float(energy[k]) for k in (KINETIC, GRAVITY, ELASTIC))
    walls, contacts, local = (_work(energy, k) for k in (WALL_WORK, CONTACT_WORK, LOCAL_DAMPING))
    start = float(energy[START_MECHANICAL])
    dissipated = walls - contacts - (elastic - float(energy[START_ELASTIC]))
    error = kinetic + gravity + elastic + dissipated + local - start - walls
    # what the scene moved about: the gravitational energy's zero is the scene's origin, no scale
    scale = max(float(energy[PEAK_KINETIC]), abs(walls), abs(dissipated), abs(local), elastic, 1e-300)
    return {"kinetic": kinetic, "gravitational": gravity, "elastic": elastic,
            "dissipated_in_contacts": dissipated, "dissipated_by_local_damping": local,
            "work_of_walls_and_facets": walls, "at_start": start, "largest_kinetic": float(energy[PEAK_KINETIC]),
            "error": error,
            "relative_error": error / scale}
