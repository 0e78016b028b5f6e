"""The contact tangent K_c = -df/dx of the FE facets' vertex forces f with respect to the facets' end-of-window
displacement x: a model of how the particles answer a deformed tool, for the master's interface Newton step
(`cosim/accelerators/interface_newton.py`).

Each touching contact on an FE facet contributes P_ab k_n n n^T + W_a W_b k_t (I - n n^T) to the 3x3 block of its
facet's vertices a, b (w the barycentric weights that reduce its force to the vertices, n its normal; W = w for a
contact on one facet, the share-weighted mean of its rows' w for a polyhedron's contact on joined facets): k_n the
law's normal tangent dF_n/d delta (`tangent` of each law module) plus its dashpot, k_t the tangential spring
where the contact sticks (none where it slides at the Coulomb limit or has no friction). A sphere touches at a
point, P_ab = w_a w_b. A polyhedron presses on its whole footprint: tilting the facet moves the overlap's
centroid, where its force acts, so P_ab = (1/A) integral of l_a l_b over the footprint (l the facet's linear
shape functions), the consistent stiffness of a bed of springs, which w_a w_b alone underestimates by the
footprint's second moment.

How much of a spring the window-end displacement reaches follows the stepper (`engine.advance_window`):
step s of n places the facets at fraction s/n of the window and moves them at x/T, and the particle answers.
Each contact is taken as its particle's mass m on the contact's spring and dashpot, every other force on it
held (`window_response`, the stepper's own symplectic Euler over the window's n steps): a kinematic or heavy
particle stays put (the last step's normal force then sees (n-1)/n k + c/T of x, the window mean
(n-1)/(2n) k + c/T), a light one follows the facet and pushes back with little more than its inertia, m x/T^2
for a window long against its contact's period. A grain at the bottom of a heap carries the grains
above it, which move with it when the tool gives way over a window long against their contact periods: under
gravity the mass a contact moves is at least the mass its force holds up, |F|/|g|. A particle also held by
others (a grain wedged against a wall) is stiffer than this model, and the implicit iteration corrects it.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .laws import LAWS, dashpot
from .laws.columns import LAW, MU

# A spring at the Coulomb limit is sliding; rounding leaves a capped one a hair below it.
STICK_MARGIN = 1e-9


@dataclass
class FacetContacts:
    """Touching contacts on the FE facets: the state a law's `tangent` reads, and where they act."""
    facet: np.ndarray         # (m,) facet index
    weight: np.ndarray        # (m, 3) barycentric weights of the contact point on the facet
    spread: np.ndarray        # (m, 3, 3) P_ab: how the normal stiffness spreads over the facet's vertices
    normal: np.ndarray        # (m, 3) unit normal out of the facet
    force: np.ndarray         # (m, 3) force on the particle
    rows: np.ndarray          # (m, table columns) the pair's law table row
    overlap: np.ndarray       # (m,) depth (spheres) or volume (polyhedra)
    area: np.ndarray          # (m,) the overlap's cross-section (polyhedra; 0 for spheres)
    share: np.ndarray         # (m,) the row's part of its contact's overlap (a polyhedron's contact on facets joined
                              # by edges spans several rows, poly_facet.patch_forces; 1 for spheres)
    contact: np.ndarray       # (m,) which contact the row is part of (rows of one contact share its shear spring)
    radius: np.ndarray        # (m,) sphere radius (R* against a facet)
    mass: np.ndarray          # (m,) particle mass (m* against a facet; the dashpot's)
    mobile_mass: np.ndarray   # (m,) the mass that moves along the normal: m or what the contact carries, inf for a
                              # kinematic particle
    sliding_mass: np.ndarray  # (m,) the same at the contact point along the facet (a rolling sphere: m/3.5)
    friction: bool            # the rows carry tangential springs


def window_response(stiffness: np.ndarray, damping: np.ndarray, mass: np.ndarray, load: str, steps: int,
                    window: float, tangential: bool = False) -> np.ndarray:
    """Force on a particle of mass m (inf: held) per unit end-of-window displacement of its facet, the facet
    placed at s/n of it at step s and moving at 1/T, on a spring k with a dashpot c: at the last step or the
    window's mean (`load`), by the stepper's symplectic Euler. A tangential spring grows with the facet's
    velocity every step instead of following its position (`coulomb.tangential_force`)."""
    dt = window / steps
    inverse_mass = np.where(np.isfinite(mass), 1.0 / np.where(mass > 0.0, mass, np.inf), 0.0)
    y = np.zeros_like(stiffness)          # the particle's displacement and velocity, per unit x
    v = np.zeros_like(stiffness)
    total = np.zeros_like(stiffness)
    force = total
    for s in range(steps):
        facet = (s + 1) / steps if tangential else s / steps
        force = stiffness * (facet - y) + damping * (1.0 / window - v)
        total = total + force
        v = v + force * inverse_mass * dt
        y = y + v * dt
    return np.maximum(force if load == "window-end" else total / steps, 0.0)


def facet_tangent(contacts: list[FacetContacts], triangles: np.ndarray, n_vertices: int, load: str, steps: int,
                  window: float):
    """K_c over the FE facet vertices, a (3 n_vertices)^2 CSR matrix (DOF 3 v + k), symmetric positive
    semi-definite."""
    import scipy.sparse as sp
    blocks, vertex_a, vertex_b = [], [], []
    for c in contacts:
        if not len(c.facet):
            continue
        k_n = np.zeros(len(c.facet))
        k_t = np.zeros(len(c.facet))
        for law in LAWS:
            mine = np.flatnonzero(c.rows[:, LAW] == law.ID)
            if not len(mine):
                continue
            spring, damping, shear = law.tangent(c.rows[mine], _subset(c, mine))
            # the laws' dashpots act on the half-step rate as the stepper runs them (`laws/dashpot.py`)
            damping = damping * dashpot.velocity.py_func(1.0, damping, c.mass[mine], window / steps)
            k_n[mine] = window_response(spring, damping, c.mobile_mass[mine], load, steps, window)
            k_t[mine] = c.share[mine] * window_response(shear, np.zeros(len(mine)), c.sliding_mass[mine], load,
                                                        steps, window, tangential=True)
        f_n = np.einsum("ij,ij->i", c.force, c.normal)
        f_t = np.linalg.norm(c.force - f_n[:, None] * c.normal, axis=1)
        mu = c.rows[:, MU]
        sticks = c.friction & (mu > 0.0) & (f_t < (1.0 - STICK_MARGIN) * mu * f_n)
        k_t = np.where(sticks, k_t, 0.0)
        k_n = np.where(f_n > 0.0, k_n, 0.0)      # a dashpot-clamped contact pushes with nothing
        nn = c.normal[:, :, None] * c.normal[:, None, :]
        corners = triangles[c.facet]
        normal = k_n[:, None, None] * nn
        for a in range(3):
            for b in range(3):
                blocks.append(c.spread[:, a, b, None, None] * normal)
                vertex_a.append(corners[:, a])
                vertex_b.append(corners[:, b])
        _add_shear(blocks, vertex_a, vertex_b, c, corners, k_t)
    n = 3 * n_vertices
    if not blocks:
        return sp.csr_matrix((n, n))
    data = np.concatenate(blocks)
    va, vb = np.concatenate(vertex_a), np.concatenate(vertex_b)
    k = np.arange(3)
    rows = (3 * va[:, None, None] + k[None, :, None]).repeat(3, axis=2)
    cols = (3 * vb[:, None, None] + k[None, None, :]).repeat(3, axis=1)
    matrix = sp.coo_matrix((data.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n)).tocsr()
    matrix.eliminate_zeros()
    return matrix


def _add_shear(blocks, vertex_a, vertex_b, c: FacetContacts, corners: np.ndarray, k_t: np.ndarray) -> None:
    """The shear springs' blocks: k_t (I - n n^T) W_a W_b per contact, W_a the weight of vertex a in the slip its
    spring sees, the share-weighted mean of its rows' barycentric weights (a sphere's row is a contact of its own:
    W = w); its force goes back to the vertices by the same W."""
    single = np.bincount(c.contact, minlength=int(c.contact.max()) + 1)[c.contact] == 1
    tangential = k_t[:, None, None] * (np.eye(3) - c.normal[:, :, None] * c.normal[:, None, :])
    for a in range(3):
        for b in range(3):
            blocks.append(((c.weight[:, a] * c.weight[:, b]) * single)[:, None, None] * tangential)
            vertex_a.append(corners[:, a])
            vertex_b.append(corners[:, b])
    for contact in np.unique(c.contact[~single]):
        rows = np.flatnonzero(c.contact == contact)
        spring = k_t[rows].sum()
        if spring == 0.0:
            continue
        vertices, index = np.unique(corners[rows], return_inverse=True)
        weight = np.bincount(index.ravel(), (c.weight[rows] * (k_t[rows] / spring)[:, None]).ravel(),
                             minlength=len(vertices))
        n = c.normal[rows[0]]
        block = spring * (np.eye(3) - np.outer(n, n))
        blocks.append((weight[:, None] * weight[None, :]).reshape(-1)[:, None, None] * block)
        vertex_a.append(np.repeat(vertices, len(vertices)))
        vertex_b.append(np.tile(vertices, len(vertices)))


def point_spread(weight: np.ndarray) -> np.ndarray:
    """P_ab = w_a w_b of contacts at a point."""
    return weight[:, :, None] * weight[:, None, :]


def footprint_spread(corners: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """P_ab = (1/A) integral of l_a l_b over a convex footprint polygon (k, 3) on the triangle `corners` (3, 3):
    exact for the linear l, the polygon cut into triangles fanning from its first point, on each
    integral f g = A/12 (sum f_i g_i + sum f_i sum g_i)."""
    e1, e2 = corners[1] - corners[0], corners[2] - corners[0]
    gram = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    st = np.linalg.solve(gram, np.array([(polygon - corners[0]) @ e1, (polygon - corners[0]) @ e2]))
    shape = np.stack([1.0 - st[0] - st[1], st[0], st[1]], axis=1)    # (k, 3): l_a at the polygon's points
    total, area = np.zeros((3, 3)), 0.0
    for i in range(1, len(polygon) - 1):
        tri = shape[[0, i, i + 1]]
        a = 0.5 * np.linalg.norm(np.cross(polygon[i] - polygon[0], polygon[i + 1] - polygon[0]))
        s = tri.sum(axis=0)
        total += a / 12.0 * (tri.T @ tri + np.outer(s, s))
        area += a
    return total / area


def _subset(c: FacetContacts, index: np.ndarray) -> FacetContacts:
    """The contacts `index` of c: every per-contact array cut, the flags kept."""
    return FacetContacts(**{f.name: getattr(c, f.name)[index] if isinstance(getattr(c, f.name), np.ndarray)
                            else getattr(c, f.name) for f in fields(c)})
