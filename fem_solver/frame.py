"""The FE body's own frame when it moves (`fem.motion`): where the body is, and the loads its frame adds.

The body is solved in its own axes, its nodes X placed in the world at R(t) (X - c0 + u) + c0 + d(t) (the rigid
motion of cosim_common.scene.motion, the same the DEM places its facets with). Contact loads arrive in these axes
(the DEM turns them in at each of its steps). With `fem.dynamics`, a point at r = X - c0 + u accelerates in the
world as R (a + alpha x r + omega x (omega x r) + 2 omega x u' + u''), with a, omega, alpha the centre's
acceleration, the angular velocity and the angular acceleration in the body's axes. So the body frame adds the
load -M (a + alpha x r + omega x (omega x r) + 2 omega x u'): the linear acceleration's, the Euler, the
centrifugal and the Coriolis load. The consistent mass M is m_ij times the identity of each node pair, so it
commutes with a cross product taken node by node, and the load is exact for the element's field. A static body
(no `fem.dynamics`) feels none of it: it is loaded by its contacts only.
"""
from __future__ import annotations

import numpy as np

from cosim_common.scene.motion import MotionSpec, RigidMotion


class MovingFrame:
    """The rigid motion of a body whose nodes are at `coords` (n, 3) as the scene draws them."""

    def __init__(self, motion: MotionSpec, coords: np.ndarray):
        self.motion = RigidMotion(motion)
        self.local = np.asarray(coords, dtype=float) - self.motion.center
        self.moves = motion.moves
        # a constant velocity is an inertial frame: no load, and nothing to turn
        self.accelerates = motion.turns or motion.oscillation is not None or motion.table is not None

    def place(self, time: float, points_local: np.ndarray) -> np.ndarray:
        """World positions of points given relative to the centre in the body's axes."""
        R, d, _, _ = self.motion.at(np.array([time]))
        return points_local @ R[0].T + self.motion.center + d[0]

    def rotation(self, time: float) -> np.ndarray:
        return self.motion.at(np.array([time]))[0][0]

    def inertial_load(self, M, time: float):
        """The frame's load at `time` as a function of the body's displacement and velocity (n_dofs,) each,
        (None for a frame that does not accelerate), and whether it depends on them (it does when the body
        turns: spin softening, Euler and Coriolis)."""
        if not self.accelerates:
            return None, False
        a, omega, alpha = (v[0] for v in self.motion.frame_rates(np.array([time])))
        n = len(self.local)

        def load(u: np.ndarray, v: np.ndarray) -> np.ndarray:
            r = self.local + u.reshape(n, 3)
            field = a + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r)) + 2.0 * np.cross(omega,
                                                                                                  v.reshape(n, 3))
            return -(M @ field.ravel())
        return load, bool(np.any(omega) or np.any(alpha))
