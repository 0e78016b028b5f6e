"""Loads (dem.loads): a force spread in equal shares over the free spheres and the polyhedra of a box, ramped in
time; their records for the engine and what the run reports of them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import bonds, records


@dataclass
class LoadSet:
    specs: list
    spheres: list[np.ndarray]   # each load's spheres
    bodies: list[np.ndarray]    # and polyhedra
    origin: list[np.ndarray]    # their mean position at the start

    @classmethod
    def build(cls, specs: list, state: dict, has_bonds: bool) -> LoadSet:
        """Each load's particles: the free spheres with their centre in its box at the start (with bonds, those of
        the bonded body with the most spheres there) and the polyhedra with their centroid there."""
        pos, p_pos, free = state["pos"], state["p_pos"], ~state["kinematic"]
        in_boxes = [np.all((pos >= g.lo) & (pos <= g.hi), axis=1) & free for g in specs]
        spheres = [bonds.loaded_spheres(in_box, state["bond_pair"]) if has_bonds else np.flatnonzero(in_box)
                   for in_box in in_boxes]
        bodies = [np.flatnonzero(np.all((p_pos >= g.lo) & (p_pos <= g.hi), axis=1)) for g in specs]
        for k, (members, bodies_in) in enumerate(zip(spheres, bodies)):
            if not len(members) and not len(bodies_in):
                raise ValueError(f"dem.loads[{k}] acts on no particle: no free sphere's centre and no polyhedron's "
                                 "centroid is in its box at the start")
        origin = [np.concatenate([pos[members], p_pos[bodies_in]]).mean(axis=0)
                  for members, bodies_in in zip(spheres, bodies)]
        return cls(specs, spheres, bodies, origin)

    def record(self, state: dict, times: np.ndarray) -> records.Loads:
        """Each load's share per sphere and per polyhedron at full strength ((n_loads, n, 3), (n_loads, n_bodies,
        3)) and its strength at each of the window's steps (at `times`), from its ramp (steps, n_loads)."""
        n, nb = len(state["radius"]), len(state["p_pos"])
        share, body_share = np.zeros((len(self.specs), n, 3)), np.zeros((len(self.specs), nb, 3))
        for k, (load, members, bodies_in) in enumerate(zip(self.specs, self.spheres, self.bodies)):
            each = np.asarray(load.force) / (len(members) + len(bodies_in))
            share[k, members] = each
            body_share[k, bodies_in] = each
        steps = len(times)
        factor = np.array([np.minimum(1.0, times / load.ramp) if load.ramp > 0.0 else np.ones(steps)
                           for load in self.specs]).T.reshape(steps, len(self.specs))
        return records.Loads(sphere_load=share, body_load=body_share, load_factor=np.ascontiguousarray(factor))

    def states(self, state: dict, time: float) -> list[dict]:
        """Each load's force at `time` and its particles' mean displacement since the start."""
        out = []
        for load, members, bodies_in, origin in zip(self.specs, self.spheres, self.bodies, self.origin):
            factor = min(1.0, max(time, 0.0) / load.ramp) if load.ramp > 0.0 else 1.0
            where = np.concatenate([state["pos"][members], state["p_pos"][bodies_in]])
            out.append({"force": (factor * np.asarray(load.force)).tolist(),
                        "displacement": (where.mean(axis=0) - origin).tolist()})
        return out
