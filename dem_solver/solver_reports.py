"""What the DEM solver reports from its state: the facet contacts (the coupling's and the output's), the
footprints, the contact tangent for interface-newton, the forces and torques on the tool, the energy balance,
the effects' summaries (each effect's own module makes it: wear.py, bonds.py, loads) and the DEM's history
columns, the finiteness check."""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sparse

from . import bonds, effects, energy, stops, tangent, wear
from .contacts import poly_facet
from .solver_setup import STATE


class Reports:
    @property
    def vertex_force_last(self) -> np.ndarray:
        """The last step's facet vertex forces; after a penetration_peak stop, those of the deepest step."""
        key = "vertex_force_peak" if self.at_peak else "vertex_force_last"
        return self.state[key][:self.n_fe_vertices]

    @property
    def coupling_force_last(self) -> np.ndarray:
        """vertex_force_last in the FE body's own axes (the frame its elastic solve and its displacements are in:
        turned by the last step's rotation when the body turns), as the coupling exchanges them."""
        return self._in_fe_axes(self.vertex_force_last)

    @property
    def fe_body(self) -> int:
        """The FE body's index among the moving bodies (solver.motions), -1 where it does not move or is not
        there."""
        return int(self.facets.body[0]) if self.n_fe_vertices else -1

    def _in_fe_axes(self, vectors: np.ndarray) -> np.ndarray:
        """Vectors (n, 3) of the world turned into the FE body's axes as the last step had them (R^T v)."""
        body = self.fe_body
        if body < 0:
            return np.array(vectors, dtype=float, copy=True)
        return np.asarray(vectors, dtype=float) @ self._poses(self.time - self.dt)[0][body]

    @property
    def vertex_force_last_all(self) -> np.ndarray:
        """vertex_force_last over every facet (FE and rigid meshes)."""
        return self.state["vertex_force_peak" if self.at_peak else "vertex_force_last"]

    @property
    def n_particles(self) -> int:
        return int(len(self.state["radius"]) + len(self.state["p_pos"]))

    @property
    def total_mass(self) -> float:
        return float(self.state["mass"].sum() + (self.p_mass.sum() if self.poly else 0.0))

    @property
    def max_penetration(self) -> float:
        """Deepest penetration into a facet so far (polyhedra), or the largest sphere-facet overlap now (with
        both: the larger)."""
        st = self.state
        spheres = float(st["c_overlap"].max()) if len(st["c_overlap"]) else 0.0
        return (max(float(st["pen"][stops.PEN_MAX]), spheres) if self.poly or self.spec.stop.penetration_peak
                else spheres)

    def kinetic_energy(self) -> float:
        st = self.state
        m, r = st["mass"], st["radius"]
        spheres = float(0.5 * np.sum(m * np.einsum("ij,ij->i", st["vel"], st["vel"]))
                        + 0.5 * np.sum(0.4 * m * r ** 2 * np.einsum("ij,ij->i", st["omega"], st["omega"])))
        if not self.poly:
            return spheres
        return spheres + float(0.5 * np.sum(self.p_mass * np.einsum("ij,ij->i", st["p_vel"], st["p_vel"]))
                               + 0.5 * np.sum(np.einsum("ij,ij->i", st["p_omega"], st["p_angmom"])))

    def energy_balance(self) -> dict | None:
        """The energy balance at the last step (energy.py; spheres: sphere_energy.py), None before the first
        step."""
        if not self.state["energy"][energy.STARTED]:
            return None
        return energy.balance(self.state["energy"])

    def tool_torque(self) -> list[float] | None:
        """The moment of the last step's forces on the FE body's facets about its motion's centre (as it is at
        that step; the origin for a body at rest), None without FE facets."""
        if not self.n_fe_facets:
            return None
        at = self.time - self.dt
        points = self.facet_positions(at)[:self.n_fe_vertices]
        body = self.fe_body
        centre = self._poses(at)[1][body] if body >= 0 else np.zeros(3)
        force = self.vertex_force_last
        return np.cross(points - centre, force).sum(axis=0).tolist()

    def load_states(self) -> list[dict] | None:
        """Each load's force now and its particles' mean displacement since the start (None without dem.loads)."""
        if not self.spec.loads:
            return None
        return self.loads.states(self.state, self.time_at(int(self.state["counters"][0]) - 1))

    def grip_forces(self) -> list[list[float]] | None:
        """The last step's force on each grip's spheres from the rest (None without dem.grips)."""
        if not self.grip_members:
            return None
        force = self.state["sphere_force_last"]
        return [force[members].sum(axis=0).tolist() for members in self.grip_members]

    def bond_summary(self) -> dict | None:
        """The bonds' count, how many broke and when the first did (bonds.py), None without dem.bonds."""
        if not self.spec.bonds:
            return None
        st = self.state
        return bonds.summary(st["bond_intact"], st["bond_log"], self.time_at)

    def wear_summary(self) -> dict | None:
        """The facets' wear so far (wear.py), None without [dem.wear]."""
        if self.spec.wear is None:
            return None
        return wear.summary(self.state["wear"], self.facet_areas())

    def limited_drives(self) -> list[int]:
        """The drives with a limit (drives.py), by their row."""
        return [] if self.drive_limits is None else \
            [j for j, (f, t) in enumerate(zip(*self.drive_limits)) if np.isfinite(f) or np.isfinite(t)]

    def drive_summary(self) -> list[dict] | None:
        """Each limited drive: its key, limits, the last step's force and torque on it (the load cell's reading),
        how long it has been held so far and whether it holds now (None: no drive of the scene has a limit)."""
        if self.drive_limits is None:
            return None
        st, (force, torque) = self.state, self.drive_limits
        return [{"motion": self.drive_keys[j], "force_limit": float(force[j]) if np.isfinite(force[j]) else None,
                 "torque_limit": float(torque[j]) if np.isfinite(torque[j]) else None,
                 "force": float(st["drive_force"][j]), "torque": float(st["drive_torque"][j]),
                 "held_time": float(st["motion_lag"][j]), "held_now": bool(st["drive_held"][j])}
                for j in self.limited_drives()]

    def effect_summaries(self) -> dict:
        """Each present effect's summary under its summary.json key."""
        found = {"energy": self.energy_balance(), "wear": self.wear_summary(), "bonds": self.bond_summary(),
                 "loads": self.load_states(), "drives": self.drive_summary(),
                 "guard": self.guard.summary(self.state, self.planned_dt) if self.guard is not None else None}
        return {name: value for name, value in found.items() if value is not None}

    def history_columns(self) -> dict[str, float]:
        """The DEM's columns of a history.csv row, in their order: the same keys every window of a run."""
        facet_force = self.vertex_force_last.sum(axis=0).tolist() if self.n_fe_facets else [0.0, 0.0, 0.0]
        row = {"kinetic_energy": self.kinetic_energy()}
        row.update(zip(("facet_force_x", "facet_force_y", "facet_force_z"), facet_force))
        row.update(zip(("wall_force_x", "wall_force_y", "wall_force_z"),
                       self.state["wall_force_last"].sum(axis=0).tolist()))
        for k, force in enumerate(self.grip_forces() or []):
            row.update(zip((f"grip{k}_force_x", f"grip{k}_force_y", f"grip{k}_force_z"), force))
        for k, load in enumerate(self.load_states() or []):
            row.update(zip((f"load{k}_force_x", f"load{k}_force_y", f"load{k}_force_z"), load["force"]))
            row.update(zip((f"load{k}_displacement_x", f"load{k}_displacement_y", f"load{k}_displacement_z"),
                           load["displacement"]))
        torque = self.tool_torque()
        if torque is not None:
            row.update(zip(("tool_torque_x", "tool_torque_y", "tool_torque_z"), torque))
        for k, j in enumerate(self.limited_drives()):
            row[f"drive{k}_force"] = float(self.state["drive_force"][j])
            row[f"drive{k}_torque"] = float(self.state["drive_torque"][j])
            row[f"drive{k}_held_time"] = float(self.state["motion_lag"][j])    # the motion's lag behind the clock
        if self.guard is not None and self.spec.guard.on_trip == "halve_step":
            row["dem_dt"] = self.dt     # the guard's rescue halves it
        balance = self.energy_balance()
        if balance is not None:
            row.update(elastic_energy=balance["elastic"],
                       dissipated_energy=balance["dissipated_in_contacts"] + balance["dissipated_by_local_damping"],
                       energy_error=balance["error"])
        return row

    def fe_vertex_wear_depth(self) -> np.ndarray:
        """The FE facets' worn depth at their vertices: the mean of the touching facets' depths weighted by their
        areas (the worn volume over the area around the vertex)."""
        tri = self.facets.triangles[:self.n_fe_facets]
        areas = self.facet_areas()[:self.n_fe_facets]
        volume, around = np.zeros(self.n_fe_vertices), np.zeros(self.n_fe_vertices)
        for k in range(3):
            np.add.at(volume, tri[:, k], self.state["wear"][:self.n_fe_facets, wear.VOLUME])
            np.add.at(around, tri[:, k], areas)
        return volume / np.where(around > 0.0, around, np.inf)

    def facet_areas(self) -> np.ndarray:
        corners = self.facet_positions()[self.facets.triangles]
        return 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)

    def facet_positions(self, time: float | None = None) -> np.ndarray:
        """The facet vertices at `time` (left out: now), as the engine places them."""
        rot, centre = self._poses(self.time if time is None else time)
        x = self.vert_local + self.state["u_start"]
        body = self.facets.body
        moving = body >= 0
        x[moving] = np.einsum("vij,vj->vi", rot[body[moving]], x[moving]) + centre[body[moving]]
        return x

    def fe_motion_time(self) -> float:
        """The time the FE body's rigid motion has reached (drives.py: behind the clock by the time its drive held)."""
        body = self.fe_body
        return self.time - (float(self.state["motion_lag"][body]) if body >= 0 else 0.0)

    def _poses(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """(rotation (nb, 3, 3), centre (nb, 3)) of the moving bodies at `time`."""
        rot, centre = np.empty((len(self.motions), 3, 3)), np.empty((len(self.motions), 3))
        for b, motion in enumerate(self.motions):
            r, d, _, _ = motion.at(np.array([time - self.state["motion_lag"][b]]))
            rot[b], centre[b] = r[0], motion.center + d[0]
        return rot, centre

    def _in_body_frame(self, points: np.ndarray, facets: np.ndarray) -> np.ndarray:
        """Points on facets (m, 3), as the last step saw them, in the frame of the facets' body as the scene
        draws it (their rigid motion taken off)."""
        rot, centre = self._poses(self.time - self.dt)
        body = self.facets.body[self.facets.triangles[facets, 0]]
        out = np.array(points, dtype=float, copy=True).reshape(-1, 3)
        moving = body >= 0
        if np.any(moving):
            b = body[moving]
            local = np.einsum("mji,mj->mi", rot[b], out[moving] - centre[b])
            out[moving] = local + np.array([m.center for m in self.motions])[b]
        return out

    def facet_contacts(self, fe_only: bool = False) -> dict[str, np.ndarray]:
        """The last step's facet contacts (with `fe_only`, those on the FE body's facets): point, force on the
        facet, facet, the barycentric weights of the point on it (those its force went to the facet's vertices
        with), contact radius, normal, and the point in the frame of its facet mesh (its kinematic rigid motion
        taken off).

        A polyhedron's contact point is its overlap's centroid projected on the facet plane, its radius that of
        the disc as large as its footprint, and its footprint polygon contact c's rows polygon_start[c]:
        polygon_start[c + 1] of contact_polygon_body (none for a sphere: its footprint is the disc). Polyhedra's
        contacts come first, then the spheres'."""
        parts = ([self._polyhedron_facet_contacts(fe_only)] if self.poly else []) \
            + [self._sphere_facet_contacts(fe_only)]
        out = {key: np.concatenate([p[key] for p in parts]) for key in parts[0] if key != "contact_polygon_start"}
        counts = np.concatenate([np.diff(p["contact_polygon_start"]) for p in parts])
        out["contact_polygon_start"] = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return out

    def _polyhedron_facet_contacts(self, fe_only: bool) -> dict[str, np.ndarray]:
        st = self.state
        facet, contact, force, polygon, count = (
            (st["pk_facet"], st["pk_contact"], st["pk_force"], st["pk_footprint"], st["pk_count"]) if self.at_peak
            else (st["pf_facet"], st["pf_contact"], st["pf_force"], st["pf_footprint"], st["pf_count"]))
        live = contact[:, 0] > 0.0
        if fe_only:
            live &= facet < self.n_fe_facets
        live = np.flatnonzero(live)
        normal = contact[live, 4:7]
        corners = self.facets.triangles[facet[live]]
        on_plane = self.facet_positions()[corners[:, 0]]
        centroid = contact[live, 1:4]
        point = centroid - np.einsum("ij,ij->i", centroid - on_plane, normal)[:, None] * normal
        sizes = np.where(count[live] >= 3, count[live], 0)
        polygons = [self._in_body_frame(polygon[c, :k], np.full(k, facet[c])) for c, k in zip(live, sizes)]
        # the deepest step kept no weights: the point's on the facet as it is now, which it was projected on
        weight = _barycentric(point, self.facet_positions()[corners]) if self.at_peak else st["pf_weight"][live]
        return {"contact_point": point, "contact_force": -force[live],
                "contact_facet": facet[live].astype(np.int64), "contact_weight": weight,
                "contact_point_body": self._in_body_frame(point, facet[live]),
                "contact_radius": np.sqrt(np.maximum(contact[live, 7], 0.0) / math.pi),
                "contact_normal": normal,
                "contact_polygon_start": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
                "contact_polygon_body": np.concatenate(polygons) if polygons else np.zeros((0, 3))}

    def _sphere_facet_contacts(self, fe_only: bool) -> dict[str, np.ndarray]:
        st = self.state
        # after a penetration_peak stop: the deepest step's rows
        start, facets, force, point, weight, normal, overlap = (
            (st[f"pk_{key}"] for key in ("cand_start", "cand_facet", "c_force", "c_point", "c_weight", "c_normal",
                                         "c_overlap")) if self.at_peak else
            (st[key] for key in ("cand_start", "cand_facet", "c_force", "c_point", "c_weight", "c_normal",
                                 "c_overlap")))
        live = overlap > 0.0
        if fe_only:
            live &= facets < self.n_fe_facets
        live = np.flatnonzero(live)
        owner = np.repeat(np.arange(len(start) - 1), np.diff(start))[live]
        facet = facets[live].astype(np.int64)
        return {"contact_point": point[live], "contact_force": -force[live], "contact_facet": facet,
                "contact_weight": weight[live],
                "contact_point_body": self._in_body_frame(point[live], facet),
                "contact_radius": np.sqrt(st["radius"][owner] * overlap[live]),
                "contact_normal": normal[live],
                "contact_polygon_start": np.zeros(len(live) + 1, np.int64),
                "contact_polygon_body": np.zeros((0, 3))}

    def coupling_contacts(self) -> dict[str, np.ndarray]:
        """The last step's contacts on the FE body's facets (facet_contacts), their forces and normals in the
        body's own axes, as the coupling's mappings load the FE body with them."""
        out = self.facet_contacts(fe_only=True)
        for key in ("contact_force", "contact_normal"):
            out[key] = self._in_fe_axes(out[key])
        return out

    def facet_tangent(self, load: str):
        """K_c of the FE facets' vertex forces against their end-of-window displacement (`tangent.py`), from the
        last step's contacts: a CSR matrix over 3 x the FE facet vertices, in the FE body's own axes (R^T K R,
        the last step's rotation R)."""
        k = tangent.facet_tangent(self._tangent_contacts(), self.facets.triangles, self.n_fe_vertices, load,
                                  self.last_steps, self.last_steps * self.dt)
        body = self.fe_body
        if body < 0 or not self.motions[body].spec.turns:
            return k
        turn = sparse.kron(sparse.identity(self.n_fe_vertices), self._poses(self.time - self.dt)[0][body],
                           format="csr")
        return (turn.T @ k @ turn).tocsr()

    def _tangent_contacts(self) -> list[tangent.FacetContacts]:
        st, material = self.state, self.facets.material
        live = np.flatnonzero((st["c_overlap"] > 0.0) & (st["cand_facet"] < self.n_fe_facets))
        owner = np.repeat(np.arange(len(st["radius"])), np.diff(st["cand_start"]))[live]
        facet = st["cand_facet"][live]
        mass = st["mass"][owner]
        mobile = np.where(st["kinematic"][owner], np.inf, np.maximum(mass, self._carried_mass(st["c_force"][live])))
        # a sphere that rolls gives way at its contact point as a mass m / (1 + m R^2 / I) = m / 3.5
        parts = [tangent.FacetContacts(
            facet, st["c_weight"][live], tangent.point_spread(st["c_weight"][live]), st["c_normal"][live],
            st["c_force"][live], self.params[st["material"][owner], material[facet]], st["c_overlap"][live],
            np.zeros(len(live)), np.ones(len(live)), np.arange(len(live)), st["radius"][owner], mass, mobile,
            mobile / 3.5 if self.rotation else mobile, self.friction)]
        if self.poly:
            contact = st["pf_contact"]
            live = np.flatnonzero((contact[:, poly_facet.VOLUME] > 0.0) & (st["pf_facet"] < self.n_fe_facets))
            owner = np.repeat(np.arange(len(st["p_pos"])), np.diff(st["pf_start"]))[live]
            facet = st["pf_facet"][live]
            # the footprints are the last step's: the facets one step's kinematic motion back
            at_step = self.facet_positions(self.time - self.dt)
            spread = tangent.point_spread(st["pf_weight"][live])
            for row, c in enumerate(live):
                if st["pf_count"][c] >= 3:
                    spread[row] = tangent.footprint_spread(at_step[self.facets.triangles[facet[row]]],
                                                           st["pf_footprint"][c, :st["pf_count"][c]])
            parts.append(tangent.FacetContacts(
                facet, st["pf_weight"][live], spread, contact[live, poly_facet.NORMAL:poly_facet.NORMAL + 3],
                st["pf_force"][live], self.params[self.p_material[owner], material[facet]],
                contact[live, poly_facet.VOLUME], contact[live, poly_facet.AREA],
                contact[live, poly_facet.VOLUME] / contact[live, poly_facet.PATCH_VOLUME],
                contact[live, poly_facet.PATCH].astype(np.int64), self.poly.radius[owner], self.p_mass[owner],
                np.maximum(self.p_mass[owner], self._carried_mass(st["pf_force"][live])), self.p_mass[owner],
                bool(self.p_friction)))
        return parts

    def _carried_mass(self, force: np.ndarray) -> np.ndarray:
        """The mass a contact holds up against gravity, |F| / |g| (none without gravity): a grain at the bottom
        of a heap carries the grains above it, and they move with it when the tool gives way slowly."""
        g = float(np.linalg.norm(self.gravity))
        return np.linalg.norm(force, axis=1) / g if g > 0.0 else np.zeros(len(force))

    def footprints(self) -> tuple[list[np.ndarray], np.ndarray]:
        """The last step's (after a penetration_peak stop: the deepest step's) polyhedron-facet footprint polygons
        (3 or more points) and their contacts' forces on the facets."""
        st = self.state
        contact, force, polygon, count = ((st["pk_contact"], st["pk_force"], st["pk_footprint"], st["pk_count"])
                                          if self.at_peak else
                                          (st["pf_contact"], st["pf_force"], st["pf_footprint"], st["pf_count"]))
        live = [c for c in np.flatnonzero(contact[:, 0] > 0.0) if count[c] >= 3]
        return [polygon[c, :count[c]].copy() for c in live], -force[live].reshape(-1, 3)

    def facet_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Loaded facets: index, centroid, total force on the facet (the last step's)."""
        contacts = self.facet_contacts()
        nf = len(self.facets.triangles)
        total = np.zeros((nf, 3))
        np.add.at(total, contacts["contact_facet"], contacts["contact_force"])
        loaded = np.unique(contacts["contact_facet"])
        centroid = self.facet_positions()[self.facets.triangles[loaded]].mean(axis=1)
        return loaded, centroid, total[loaded]

    def effects(self) -> dict[str, bool]:
        """The effects this solver built in (effects.py)."""
        return effects.switched_on(self.spec, self.laws)

    def state_bytes(self) -> int:
        """The bytes of the arrays that evolve (what a checkpoint holds)."""
        return sum(self.state[key].nbytes for key in STATE)

    def tangential_history_rows(self) -> int:
        st = self.state
        return int(len(st["hist_ss"]) + len(st["hist_sf"]) + len(st["hist_sw"]) + len(st["hist_pp"])
                   + len(st["hist_pf"]) + len(st["hist_pw"]) + len(st["hist_ps"]))

    def check_finite(self) -> None:
        """NaN or infinity anywhere in the evolving state ends the run, naming the first body that has it."""
        st = self.state
        for name, what, arr in (("position", "particle", st["pos"]), ("velocity", "particle", st["vel"]),
                                ("angular velocity", "particle", st["omega"]),
                                ("contact force", "particle", st["sphere_force_last"]),
                                ("position", "wall", st["wall_point"]),
                                ("contact force", "wall", st["wall_force_last"]),
                                ("displacement", "facet vertex", st["u_start"]),
                                ("contact force", "facet vertex", st["vertex_force_last"]),
                                ("position", "polyhedron", st["p_pos"]), ("velocity", "polyhedron", st["p_vel"]),
                                ("angular velocity", "polyhedron", st["p_omega"])):
            finite = np.isfinite(arr)
            bad = np.flatnonzero(~(finite.all(axis=1) if arr.ndim > 1 else finite))
            if len(bad):
                raise FloatingPointError(f"non-finite {name} of {what} {bad[0]} ({len(bad)} {what}s) at "
                                         f"t = {self.time:.6g} s")
        with np.errstate(over="ignore"):
            energy = st["mass"] * np.einsum("ij,ij->i", st["vel"], st["vel"])
        bad = np.flatnonzero(~np.isfinite(energy))
        if len(bad):
            raise FloatingPointError(f"non-finite kinetic energy of particle {bad[0]} (velocity component "
                                     f"{np.abs(st['vel'][bad[0]]).max():.3g} m/s; {len(bad)} particles) at "
                                     f"t = {self.time:.6g} s")


def _barycentric(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Barycentric weights (m, 3) of points (m, 3) in the planes of triangles (m, 3, 3) they lie on."""
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    rel = points - corners[:, 0]
    g11, g12, g22 = (np.einsum("ij,ij->i", u, v) for u, v in ((e1, e1), (e1, e2), (e2, e2)))
    r1, r2 = np.einsum("ij,ij->i", rel, e1), np.einsum("ij,ij->i", rel, e2)
    det = g11 * g22 - g12 * g12
    wb, wc = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
    return np.column_stack([1.0 - wb - wc, wb, wc])
