"""The stability guard ([dem.guard]): after each window, whether the run has blown up, and if so what, where,
and what to change.

An explicit DEM is stable for the step of the contacts its scene was planned for (timestep.py: the stiffest
contact the scene can form at small overlap). A rock pinched between two stiff surfaces, or driven deep by a
kinematic body with no force limit, sees a stiffer system; the step that was safe is then not, and the
particles gain energy from nowhere. Each check is a ratio to its limit (1: at it):
- energy_error: the energy balance's error (energy.py), and dissipation: the contacts' and the damping's
  dissipation run negative (they can only take energy out), both against the energy the scene was given
  (energy.given), and at least the particles' kinetic energy at the scene's own speed (below): scales a
  blow-up cannot inflate;
- overlap: a sphere's overlap over the smaller radius (pairs, walls, facets), beyond the laws' range;
- depth: a polyhedron's overlap depth over its diameter (its deepest vertex behind the plane of a wall or a
  facet it overlaps, and how deep it overlaps another polyhedron);
- speed: a particle's centre faster than speed_margin x the scene's own speeds (the fastest start, inflow,
  wall, moving mesh or FE facet, kinematic sphere; free fall, with the loads' pull, over the scene's height);
- step: the step against the critical step of the contacts that exist now, each particle's on the springs it
  touches (each law's `tangent`: its normal stiffness at the current overlap, its dashpot, and its shear
  spring as timestep.py counts it), a sphere's along each axis (the springs projected on it, as Yade's
  GlobalStiffnessTimeStepper sums them). The neighbours count twice (they move against it, as Gershgorin's
  row sums bound the highest mode: exact for two free spheres and for a sphere between two walls).
Two polyhedra's overlap keeps no contact state between steps (its volume and area live in the step's workspace
only): the depth check takes a pair's depth from their faces' separating axes, and the step check leaves the
pair out, as it does the polyhedron-sphere rows; a pinched pair shows in the energy and speed checks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import energy
from .contacts.poly_facet import AREA, PATCH, VOLUME
from .laws import LAWS
from .laws.columns import DAMP, LAW, MU
from .laws.volumetric import critical_time_step

CHECKS = ("energy_error", "dissipation", "overlap", "depth", "speed", "step")
# a pair's neighbour moves against it: its spring counts twice in the particle's row sum
NEIGHBOUR = 2.0
RIGID = 1.0


class GuardTrip(RuntimeError):
    """A window the guard undid and could not rescue: the state is back at the window's start, the solver's
    guard_trip says what it found (its message is the guard's line), and advancing again would only repeat it."""


@dataclass
class Finding:
    check: str
    ratio: float
    line: str     # what went wrong and where
    advice: str   # what to change


@dataclass
class _Touching:
    """What a law's `tangent` reads of touching contacts (tangent.FacetContacts' fields it uses)."""
    radius: np.ndarray
    overlap: np.ndarray
    mass: np.ndarray
    area: np.ndarray


class Guard:
    """The checks of one run (`inspect` after each window); the largest ratio of each so far is the state's
    guard_worst (in CHECKS' order), so a resumed run reports what the whole run saw. The scene's speeds are
    gathered as the run goes (a resumed run starts them again from its own first window)."""

    def __init__(self, spec, solver):
        self.spec = spec
        st = solver.state
        self.names = solver.laws.names
        speeds = [np.linalg.norm(st["vel"], axis=1).max(initial=0.0), np.linalg.norm(st["p_vel"], axis=1).max(
            initial=0.0)] + [float(np.linalg.norm(g.velocity)) for g in solver.inflows]
        self.scene_speed = max(speeds)
        # how far anything can fall: the scene's extent along gravity (particles, facets, inflow boxes)
        g = float(np.linalg.norm(solver.gravity))
        points = [st["pos"] + st["radius"][:, None] * [[1.0, 1.0, 1.0]], st["pos"] - st["radius"][:, None],
                  st["p_pos"], solver.facets.vertices] + [np.array([s.lo, s.hi]) for s in solver.spec.generate]
        points = np.concatenate([p.reshape(-1, 3) for p in points])
        # (without gravity a load may pull any way: the scene's diagonal)
        height = 0.0
        if len(points):
            height = float(np.ptp(points @ (solver.gravity / g))) if g > 0 else float(np.linalg.norm(np.ptp(points,
                                                                                                          axis=0)))
        if solver.poly:
            height += 2.0 * float(solver.poly.radius.max())
        # a load pulls its particles as gravity does: its share over the lightest of them
        pull = 0.0
        if solver.spec.loads:
            masses = np.concatenate([st["mass"], solver.p_mass if solver.poly else np.zeros(0)])
            for load, spheres, bodies in zip(solver.spec.loads, solver.loads.spheres, solver.loads.bodies):
                members = np.concatenate([spheres, len(st["mass"]) + bodies]).astype(np.int64)
                pull = max(pull, float(np.linalg.norm(load.force)) / len(members) / masses[members].min())
        self.fall_speed = math.sqrt(2.0 * (g + pull) * height)
        # each moving body's reach from its centre, for its surface's speed
        body = solver.facets.body
        self.body_reach = np.array([np.linalg.norm(solver.vert_local[body == b], axis=1).max(initial=0.0)
                                    for b in range(len(solver.motions))])

    # ------------------------------------------------------------------ the window's driven speeds
    def drive(self, kinematics: tuple, facet_speed: float) -> None:
        """The fastest the scene's own drives move over the coming window: walls, moving bodies' surfaces,
        the FE facets' deformation."""
        _, _, velocity, omega, wall_vel, _ = kinematics
        fastest = facet_speed
        if wall_vel.size:
            fastest = max(fastest, float(np.linalg.norm(wall_vel, axis=2).max()))
        if velocity.size:
            surface = (np.linalg.norm(velocity, axis=2) + np.linalg.norm(omega, axis=2) * self.body_reach[None, :])
            fastest = max(fastest, float(surface.max()))
        self.scene_speed = max(self.scene_speed, fastest)

    # ------------------------------------------------------------------ the checks
    def inspect(self, solver) -> Finding | None:
        """The check furthest over its limit at the window's end (None: all within); the state's guard_worst
        updated."""
        findings = [f for f in (*self._energy(solver), *self._sphere_checks(solver),
                                *self._polyhedron_checks(solver), self._speed(solver)) if f is not None]
        worst = solver.state["guard_worst"]
        for f in findings:
            k = CHECKS.index(f.check)
            worst[k] = max(worst[k], f.ratio)
        over = [f for f in findings if f.ratio > 1.0]
        if not over:
            return None
        trip = max(over, key=lambda f: f.ratio)
        if trip.check in ("energy_error", "dissipation"):
            # the balance is the scene's: where it went wrong is where a particle is closest to its limits
            located = [f for f in findings if f.check not in ("energy_error", "dissipation")]
            if located:
                worst = max(located, key=lambda f: f.ratio)
                trip = Finding(trip.check, trip.ratio, f"{trip.line}; closest to its limits: {worst.check} "
                               f"({worst.ratio:.3g} x), {worst.line}", trip.advice)
        return trip

    def summary(self, state: dict, planned_dt: float) -> dict:
        """summary.json's `guard`: the largest ratio of each check to its limit over the run; with the rescue,
        how often it halved the step and the step now."""
        out = dict(zip(CHECKS, state["guard_worst"].tolist()))
        if self.spec.on_trip == "halve_step":
            out.update(step_halvings=int(state["rescue"][2]), dt_now=float(state["clock"][2]), dt_planned=planned_dt)
        return out

    def _energy(self, solver):
        balance = solver.state["energy"]
        # driven particles alone cannot blow up: what their contacts' accounting leaves at a contact's first
        # step (the flexible plate's indenter: a few nJ) is no instability
        free = bool(solver.poly) or not np.all(solver.state["kinematic"])
        if not balance[energy.STARTED] or not free:
            return ()
        balance[energy.GIVEN] = max(balance[energy.GIVEN], energy.given(balance))
        # at least the particles' energy at the scene's own speed: as a contact starts, the energy given is
        # still next to nothing while the step's error is already there
        given = max(float(balance[energy.GIVEN]),
                    0.5 * solver.total_mass * max(self.scene_speed, self.fall_speed) ** 2)
        if given <= 0.0:
            return ()
        terms = energy.balance(balance)
        limit = self.spec.energy_error * given
        error = Finding("energy_error", abs(terms["error"]) / limit,
                        f"the energy balance is off by {terms['error']:.3g} J, {abs(terms['error']) / given:.2g} "
                        f"of the {given:.3g} J the scene was given", _STEP_ADVICE)
        made = -min(terms["dissipated_in_contacts"], terms["dissipated_by_local_damping"])
        source = ("the contacts" if terms["dissipated_in_contacts"] <= terms["dissipated_by_local_damping"]
                  else "the local damping")
        dissipation = Finding("dissipation", max(made, 0.0) / limit,
                              f"{source} made {made:.3g} J of energy (dissipation can only take it out), "
                              f"{made / given:.2g} of the {given:.3g} J the scene was given", _STEP_ADVICE)
        return error, dissipation

    def _speed(self, solver):
        """Each particle's speed against speed_margin x the scene's own speeds, and at least the speed at which
        it would hold all the energy the scene was given (no particle can be faster and conserve energy)."""
        st = solver.state
        kinematic = st["kinematic"]
        if np.any(kinematic):
            self.scene_speed = max(self.scene_speed, float(np.linalg.norm(st["vel"][kinematic], axis=1).max()))
        own = self.spec.speed_margin * max(self.scene_speed, self.fall_speed)
        given = float(st["energy"][energy.GIVEN])
        candidates = []
        speed = np.where(kinematic, 0.0, np.linalg.norm(st["vel"], axis=1))
        if len(speed):
            ratio = speed / np.maximum(max(own, 1e-300), np.sqrt(2.0 * given / st["mass"]))
            i = int(np.argmax(ratio))
            candidates.append((float(ratio[i]), float(speed[i]), f"sphere {i} ({self._material(st['material'][i])}) "
                                                               f"at {_point(st['pos'][i])}"))
        if solver.poly:
            speed = np.linalg.norm(st["p_vel"], axis=1)
            ratio = speed / np.maximum(max(own, 1e-300), np.sqrt(2.0 * given / solver.p_mass))
            b = int(np.argmax(ratio))
            candidates.append((float(ratio[b]), float(speed[b]), f"polyhedron {b} "
                                                               f"({self._material(solver.p_material[b])}) at "
                                                               f"{_point(st['p_pos'][b])}"))
        if not candidates:
            return None
        ratio, fastest, where = max(candidates)
        return Finding("speed", ratio,
                       f"{where} moves at {fastest:.3g} m/s, above {self.spec.speed_margin:g} x the scene's own "
                       f"speeds ({own / self.spec.speed_margin:.3g} m/s) and faster than all the energy the scene "
                       f"was given ({given:.3g} J) could make it", _STEP_ADVICE)

    # ------------------------------------------------------------------ spheres
    def _sphere_checks(self, solver):
        st = solver.state
        n = len(st["radius"])
        if not n:
            return ()
        pos, radius, mass, mat = st["pos"], st["radius"], st["mass"], st["material"]
        params = solver.params
        kinematic = st["kinematic"]
        parts = []   # (kind, sphere, other, overlap, smaller radius, R*, m*, law rows, unit normal)
        i, j = st["pair_i"], st["pair_j"]
        if len(i):
            centres = pos[j] - pos[i]
            distance = np.linalg.norm(centres, axis=1)
            overlap = radius[i] + radius[j] - distance
            touch = (overlap > 0.0) & ~(kinematic[i] & kinematic[j])
            i, j, overlap = i[touch], j[touch], overlap[touch]
            normal = centres[touch] / distance[touch][:, None]
            r_eff = radius[i] * radius[j] / (radius[i] + radius[j])
            m_eff = mass[i] * mass[j] / (mass[i] + mass[j])
            parts.append(("pair", i, j, overlap, np.minimum(radius[i], radius[j]), r_eff, m_eff,
                          params[mat[i], mat[j]], normal))
        walls = solver.walls
        if len(st["wcand_wall"]):
            owner = _owners(st["wcand_start"])
            w = st["wcand_wall"]
            gap = np.einsum("ij,ij->i", pos[owner] - st["wall_point"][w], walls.normal[w])
            overlap = radius[owner] - gap
            touch = (overlap > 0.0) & ~kinematic[owner]
            owner, w, overlap = owner[touch], w[touch], overlap[touch]
            parts.append(("wall", owner, w, overlap, radius[owner], radius[owner], mass[owner],
                          params[mat[owner], walls.material[w]], walls.normal[w]))
        if len(st["cand_facet"]):
            owner = _owners(st["cand_start"])
            f, overlap = st["cand_facet"], st["c_overlap"]
            touch = (overlap > 0.0) & ~kinematic[owner]
            owner, f, overlap = owner[touch], f[touch], overlap[touch]
            parts.append(("facet", owner, f, overlap, radius[owner], radius[owner], mass[owner],
                          params[mat[owner], solver.facets.material[f]], st["c_normal"][touch]))
        deepest = None
        # each sphere's stiffness and damping along each axis: the normal springs by n_a^2, the shear springs
        # (with the rotation they drive, 3.5 k_t as the laws' critical_dt take it) by 1 - n_a^2
        stiffness, damping = np.zeros((n, 3)), np.zeros((n, 3))
        for kind, a, b, overlap, smaller, r_eff, m_eff, rows, normal in parts:
            if not len(a):
                continue
            ratio = overlap / smaller
            c = int(np.argmax(ratio))
            if deepest is None or ratio[c] > deepest[0]:
                other = (f"sphere {b[c]}" if kind == "pair" else f"{kind} {b[c]}")
                deepest = (float(ratio[c]), f"sphere {a[c]} ({self._material(mat[a[c]])}) overlaps {other} by "
                                            f"{overlap[c]:.3g} m, {ratio[c]:.2g} of the smaller radius")
            k_n, k_t, c_n = _sphere_springs(rows, _Touching(r_eff, overlap, m_eff, np.zeros(len(a))))
            along = normal ** 2
            weight = NEIGHBOUR if kind == "pair" else RIGID
            k = weight * (k_n[:, None] * along + k_t[:, None] * (1.0 - along))
            d = weight * c_n[:, None] * along
            for sphere in ((a, b) if kind == "pair" else (a,)):
                np.add.at(stiffness, sphere, k)
                np.add.at(damping, sphere, d)
        findings = []
        if deepest is not None:
            findings.append(Finding("overlap", deepest[0] / self.spec.max_overlap,
                                    deepest[1] + f", beyond dem.guard.max_overlap = {self.spec.max_overlap:g}",
                                    _OVERLAP_ADVICE))
        free = np.flatnonzero(np.any(stiffness > 0.0, axis=1) & ~kinematic)
        if len(free):
            m = mass[free][:, None]
            k = np.maximum(stiffness[free], 1e-300)
            zeta = damping[free] / (2.0 * np.sqrt(m * k))
            critical = (2.0 * np.sqrt(m / k) * (np.sqrt(1.0 + zeta ** 2) - zeta)).min(axis=1)
            s = int(np.argmin(critical))
            index = int(free[s])
            findings.append(self._step_finding(solver, float(critical[s]),
                                               f"sphere {index} ({self._material(mat[index])}) at "
                                               f"{_point(pos[index])}"))
        return findings

    # ------------------------------------------------------------------ polyhedra
    def _polyhedron_checks(self, solver):
        if not solver.poly:
            return ()
        st, poly = solver.state, solver.poly
        nb = len(st["p_pos"])
        params, mat = solver.params, solver.p_material
        stiffness, shear, damp = np.zeros(nb), np.zeros(nb), np.zeros(nb)
        depth = np.zeros(nb)
        depth_where = [""] * nb
        contact = st["pf_contact"]
        if len(contact):
            owner = _owners(st["pf_start"])
            live = contact[:, VOLUME] > 0.0
            owner, facet, rows_c = owner[live], st["pf_facet"][live], contact[live]
            first = rows_c[:, PATCH].astype(np.int64) == np.flatnonzero(live)
            rows = params[mat[owner], solver.facets.material[facet]]
            # the shear spring is the contact's, kept on its first row (poly_facet.patch_forces)
            self._add_springs(rows, owner, rows_c[:, AREA], first, stiffness, shear, damp, RIGID)
            # how deep: the body's deepest vertex behind the plane of a facet it overlaps (as poly_phases has it)
            corners = solver.facet_positions()[solver.facets.triangles[facet]]
            normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
            normal /= np.linalg.norm(normal, axis=1)[:, None]
            behind = np.array([float(((corners[r, 0] - poly.world_vertices[poly.vbeg[b]:poly.vbeg[b + 1]])
                                      @ normal[r]).max()) for r, b in enumerate(owner)])
            self._deepest(owner, behind, [f"facet {f}" for f in facet], depth, depth_where)
        walls = solver.walls
        for w in range(len(walls.point)):
            point, normal = st["wall_point"][w], walls.normal[w]
            for b in range(nb):
                verts = poly.world_vertices[poly.vbeg[b]:poly.vbeg[b + 1]]
                behind = (point - verts) @ normal
                if behind.max() <= 0.0:
                    continue
                area = _section_area(verts, _edges(poly, b), point, normal)
                rows = params[mat[b], walls.material[w]][None, :]
                self._add_springs(rows, np.array([b]), np.array([area]), np.ones(1, bool), stiffness, shear, damp,
                                  RIGID)
                self._deepest(np.array([b]), np.array([behind.max()]), [f"wall {w}"], depth, depth_where)
        i, j = st["pp_i"], st["pp_j"]
        # the listed pairs whose bounding spheres meet: the others cannot overlap
        near = np.linalg.norm(st["p_pos"][i] - st["p_pos"][j], axis=1) < poly.radius[i] + poly.radius[j]
        for a, b in zip(i[near], j[near]):
            overlap = _pair_depth(poly, int(a), int(b))
            self._deepest(np.array([a, b]), np.array([overlap, overlap]), [f"polyhedron {b}", f"polyhedron {a}"],
                          depth, depth_where)
        findings = []
        size = 2.0 * poly.radius
        ratio = depth / size
        b = int(np.argmax(ratio))
        if depth[b] > 0.0:
            findings.append(Finding("depth", ratio[b] / self.spec.max_depth,
                                    f"polyhedron {b} ({self._material(mat[b])}) is {depth[b]:.3g} m deep in "
                                    f"{depth_where[b]}, {ratio[b]:.2g} of its size, beyond dem.guard.max_depth = "
                                    f"{self.spec.max_depth:g}", _OVERLAP_ADVICE))
        touching = np.flatnonzero(stiffness + shear > 0.0)
        if len(touching):
            critical = []
            for b in touching:
                # without rotation (dem.rotation = false: a zero inverse inertia) there is no rocking mode
                largest = float(np.linalg.eigvalsh(solver.p_inv_inertia[b]).max())
                inertia_min = 1.0 / largest if largest > 0.0 else math.inf
                zeta = min(damp[b], 1.0)
                critical.append((math.sqrt(1.0 + zeta ** 2) - zeta)
                                * critical_time_step(float(solver.p_mass[b]), inertia_min, float(poly.radius[b]),
                                                     float(stiffness[b]), 1.0, float(shear[b])))
            k = int(np.argmin(critical))
            b = int(touching[k])
            findings.append(self._step_finding(solver, critical[k], f"polyhedron {b} ({self._material(mat[b])}) at "
                                                                   f"{_point(st['p_pos'][b])}"))
        return findings

    @staticmethod
    def _add_springs(rows, owner, area, first, stiffness, shear, damp, weight):
        """Each contact's k_n A (the law's tangent at its area), its shear spring once per contact (its first
        row), and the dashpot's ratio (the largest of the body's)."""
        for law, mine in _laws_of(rows, "polyhedra"):
            touching = _Touching(np.zeros(mine.sum()), np.zeros(mine.sum()), np.ones(mine.sum()), area[mine])
            k_n, _, k_s = law.tangent(rows[mine], touching)
            np.add.at(stiffness, owner[mine], weight * k_n)
            np.add.at(shear, owner[mine], weight * np.where(first[mine] & (rows[mine, MU] > 0.0), k_s, 0.0))
            np.maximum.at(damp, owner[mine], rows[mine, DAMP])

    @staticmethod
    def _deepest(owner, depth_of, where, depth, depth_where):
        for c in np.flatnonzero(depth_of > depth[owner]):
            if depth_of[c] > depth[owner[c]]:
                depth[owner[c]] = depth_of[c]
                depth_where[owner[c]] = where[c]

    # ------------------------------------------------------------------ shared
    def _step_finding(self, solver, critical: float, where: str) -> Finding:
        limit = self.spec.step_margin * critical
        return Finding("step", solver.dt / limit,
                       f"{where}: its contacts now allow a step of {critical:.3g} s, the run's is {solver.dt:.3g} s",
                       _STEP_ADVICE)

    def _material(self, index) -> str:
        return self.names[int(index)]


_STEP_ADVICE = ("a smaller step (dem.dt_safety or dem.dt), a softer pair law where it is pinched, or a limit on "
                "the drive of the kinematic body that pinches it (its motion.force_limit)")
_OVERLAP_ADVICE = ("a stiffer pair law, a slower drive, or a limit on the drive of the kinematic body that pushes "
                   "it (its motion.force_limit; dem.guard.max_overlap / max_depth only if the law holds that far)")


def _laws_of(rows, particles: str):
    """Each law of `particles` that some of the contact rows use, with the mask of those rows."""
    for law in LAWS:
        mine = rows[:, LAW] == law.ID
        if law.PARTICLES == particles and np.any(mine):
            yield law, mine


def _sphere_springs(rows, touching: _Touching):
    """Each contact's normal stiffness (the law's tangent at its overlap), its shear spring as the step sees it
    (3.5 k_t: the spring and the rotation it drives, as the laws' critical_dt take it; none without friction)
    and its dashpot."""
    k_n, k_t, c = np.zeros(len(rows)), np.zeros(len(rows)), np.zeros(len(rows))
    for law, mine in _laws_of(rows, "spheres"):
        sub = _Touching(*(getattr(touching, name)[mine] for name in ("radius", "overlap", "mass", "area")))
        normal, damping, shear = law.tangent(rows[mine], sub)
        k_n[mine] = normal
        k_t[mine] = np.where(rows[mine, MU] > 0.0, 3.5 * shear, 0.0)
        c[mine] = damping
    return k_n, k_t, c


def _edges(poly, b: int) -> np.ndarray:
    """Body b's edges as pairs of its local vertex indices (each face's loop)."""
    starts = poly.face_start[poly.fbeg[b] + b: poly.fbeg[b + 1] + b + 1]
    index = poly.face_index[poly.ibeg[b]:poly.ibeg[b + 1]]
    pairs = []
    for f in range(len(starts) - 1):
        loop = index[starts[f]:starts[f + 1]]
        pairs.append(np.stack([loop, np.roll(loop, -1)], axis=1))
    return np.concatenate(pairs)


def _pair_depth(poly, a: int, b: int) -> float:
    """How deep two convex bodies overlap: the least overlap of their projections on the normals of their faces
    (separating axes; without the edges' cross products it can only be more than the true depth, never less)."""
    va, vb = poly.world_vertices[poly.vbeg[a]:poly.vbeg[a + 1]], poly.world_vertices[poly.vbeg[b]:poly.vbeg[b + 1]]
    axes = np.concatenate([poly.world_normals[poly.fbeg[a]:poly.fbeg[a + 1]],
                           poly.world_normals[poly.fbeg[b]:poly.fbeg[b + 1]]])
    pa, pb = va @ axes.T, vb @ axes.T
    return max(float(np.minimum(pa.max(axis=0) - pb.min(axis=0), pb.max(axis=0) - pa.min(axis=0)).min()), 0.0)


def _section_area(verts: np.ndarray, edges: np.ndarray, point: np.ndarray, normal: np.ndarray) -> float:
    """The area of a convex body's cross-section by a plane: the hull of where its edges cross it."""
    d = (verts - point) @ normal
    a, b = edges[:, 0], edges[:, 1]
    crossing = (d[a] < 0.0) != (d[b] < 0.0)
    t = d[a[crossing]] / (d[a[crossing]] - d[b[crossing]])
    points = verts[a[crossing]] + t[:, None] * (verts[b[crossing]] - verts[a[crossing]])
    if len(points) < 3:
        return 0.0
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    xy = np.stack([(points - point) @ u, (points - point) @ v], axis=1)
    centre = xy.mean(axis=0)
    order = np.argsort(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
    x, y = xy[order, 0], xy[order, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _owners(start: np.ndarray) -> np.ndarray:
    """The owner of each row of a CSR list by owner."""
    return np.repeat(np.arange(len(start) - 1), np.diff(start))


def _point(x) -> str:
    return "(" + ", ".join(f"{c:.3g}" for c in x) + ") m"
