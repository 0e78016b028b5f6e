"""A polyhedron on facets joined by their edges is one contact, as on a wall: the stick displacement, the time step
and the push on a convex edge do not follow how finely the tool is cut into facets (poly_facet.patch_forces)."""
import itertools
import math

import numpy as np
import pytest

from dem_helpers import plate, solver
from dem_solver.contacts import poly_facet
from dem_solver.poly_drop import Drop
from dem_solver.polyhedra.rotation import matrix_from_quaternion
from poly_helpers import box

HALF = 0.05
CUBE = [list(p) for p in itertools.product((-HALF, HALF), repeat=3)]
KN, KS, PHI, RHO = 5e10, 1e10, 0.5, 2700.0
TILT = 0.3        # gravity's angle off the plate's normal: tan(0.3) = 0.31 < tan(PHI) = 0.55, the cube sticks
MASS = RHO * (2 * HALF) ** 3


def cube_on(case: str, window=1e-3):
    """The 0.1 m cube resting on its face, gravity tilted: on a wall or on a 0.3 m plate of 200 or 2048 facets."""
    g = 9.81 * np.array([math.sin(TILT), 0.0, -math.cos(TILT)])
    sink = MASS * 9.81 * math.cos(TILT) / (KN * (2 * HALF) ** 2)       # the equilibrium depth of its face
    dem = {"gravity": list(g), "cundall_damping": 0.3, "dt_safety": 0.4,
           "contact": {"law": "volumetric", "volumetric_stiffness": KN, "tangential_stiffness": KS,
                       "friction_angle": PHI},
           "materials": [{"name": "default", "density": RHO}],
           "polyhedra": [{"vertices": CUBE, "position": [0.003, -0.002, HALF - sink]}]}
    facets = None
    if case == "wall":
        dem["walls"] = [{"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}]
    else:
        n = {"200 facets": 10, "2048 facets": 32}[case]
        facets = plate(n, n, (-0.15, -0.15), (0.15, 0.15))
    return solver(dem, window, facets)


def bottom_centre(s) -> np.ndarray:
    st = s.state
    return st["p_pos"][0] + matrix_from_quaternion(st["p_quat"][0]) @ np.array([0.0, 0.0, -HALF])


def test_a_cube_sticks_on_a_plate_of_any_facet_count_as_on_a_wall():
    lateral_force = MASS * 9.81 * math.sin(TILT)
    results = {}
    for case in ("wall", "200 facets", "2048 facets"):
        s = cube_on(case)
        start = bottom_centre(s)[0]
        totals = []
        for _ in range(40):
            s.advance(None)
            on_tool = s.state["wall_force_last"] if case == "wall" else s.vertex_force_last
            totals.append(on_tool.sum(axis=0))
        results[case] = s.dt, bottom_centre(s)[0] - start, np.array(totals), s
    stick = lateral_force / KS                        # one shear spring holds the lateral load
    for case, (dt, displacement, totals, s) in results.items():
        assert displacement == pytest.approx(stick, rel=0.02), case
        assert dt == pytest.approx(results["wall"][0], rel=0.1), case
        # settled, no ringing: the last windows' loads on the tool are the cube's weight, steady
        np.testing.assert_allclose(totals[-10:], np.tile([lateral_force, 0.0, -MASS * 9.81 * math.cos(TILT)],
                                                         (10, 1)), rtol=1e-6, atol=1e-6 * MASS * 9.81)
    # on facets: one contact, whose share on each facet is its share of the overlap
    s = results["2048 facets"][3]
    contact, force = s.state["pf_contact"], s.state["pf_force"]
    touching = contact[:, poly_facet.VOLUME] > 0.0
    assert touching.sum() > 100
    share = contact[touching, poly_facet.VOLUME] / contact[touching, poly_facet.PATCH_VOLUME]
    np.testing.assert_allclose(force[touching], share[:, None] * force[touching].sum(axis=0), rtol=1e-9,
                               atol=1e-12 * MASS * 9.81)


def ridge(width=0.2, length=0.3, n=8):
    """A tool's 90-degree convex edge along y: the facets of z = -|x|, normals (+-1, 0, 1)/sqrt 2."""
    verts, tri = plate(2 * n, n, (-width, -length / 2), (width, length / 2))
    verts[:, 2] = -np.abs(verts[:, 0])
    return verts, tri


@pytest.mark.parametrize("off_centre", [False, True])
def test_on_a_convex_right_angled_edge_the_push_is_kn_times_the_overlap(off_centre):
    """A cube pressed face down onto the ridge, d deep: the overlap is a prism of triangles d high, d^2 L; with the
    cube's side at x = -d/2 an eighth of it is cut off. One push per facet along its own normal gave
    k_n V / sqrt 2."""
    d = 0.004
    drop = Drop(box([-HALF, -HALF, -HALF], [HALF, HALF, HALF]), kn=KN, ks=KS, friction_angle=PHI, damping=0.0,
                gravity=(0.0, 0.0, 0.0), plate=ridge(), facet_depth=0.05)
    drop.place([HALF - d / 2 if off_centre else 0.0, 0.0, HALF - d])
    drop.run(1)                                         # the forces of the placed cube, before it moves
    volume = (7 / 8 if off_centre else 1.0) * d * d * 2 * HALF
    push = drop.contact_forces.sum(axis=0)
    assert np.linalg.norm(push) == pytest.approx(KN * volume, rel=0.01)
    if off_centre:
        assert push[0] > 0.0                          # more footprint on the right flank: pushed right too
    else:
        assert abs(push[0]) < 1e-9 * push[2]


def test_facets_join_across_flat_and_convex_edges_and_shallow_folds_not_across_sharp_concave_ones():
    n = 2
    verts, tri = ridge(n=n)
    edges = {tuple(sorted((int(t[e]), int(t[(e + 1) % 3])))) for t in tri for e in range(3)}
    inner = [e for e in edges if np.sum(np.any(tri == e[0], axis=1) & np.any(tri == e[1], axis=1)) == 2]
    crest = [e for e in inner if verts[e[0], 0] == 0.0 and verts[e[1], 0] == 0.0]
    assert len(crest) == n

    def joined(z_of_x):
        v = verts.copy()
        v[:, 2] = z_of_x(v[:, 0])
        return int((poly_facet.facet_neighbours(v, tri) >= 0).sum())

    assert joined(lambda x: -np.abs(x)) == 2 * len(inner)                      # convex right angle: one contact
    assert joined(lambda x: np.tan(0.1) * np.abs(x)) == 2 * len(inner)          # a curved tool's shallow fold
    assert joined(lambda x: np.abs(x)) == 2 * (len(inner) - len(crest))         # a concave corner: a pinch
