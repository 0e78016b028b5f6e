"""The DEM's contact tangent K_c = -df/dx (dem_solver/tangent.py) against central finite differences of its own
facet vertex forces, the particles held (kinematic spheres at rest; a polyhedron too heavy to move in a window):
the linear law with its dashpot and sticking friction, Hertz-Mindlin, the volumetric law of polyhedra, for the
last step's forces and for the window mean. Overlaps are small against the radii, so the rotation of the contact
normals (which the frozen tangent leaves out, a term of relative size overlap/radius) stays below the tolerance.
"""
import numpy as np
import pytest

from dem_helpers import plate, solver, sphere

RADIUS = 0.01
DELTA = 2e-6                 # m: the spheres' overlap with the plate
EPS = 1e-9                   # m: the finite-difference step, far below the overlaps (no contact opens)
DT = 1e-5
WINDOW = 10 * DT


def spheres_scene(contact: dict, materials=None) -> dict:
    z = RADIUS - DELTA
    return {"gravity": [0.0, 0.0, 0.0], "dt": DT, "contact": contact,
            "materials": materials or [{"name": "default", "density": 2600.0}],
            "spheres": [sphere(RADIUS, p, kinematic=True) for p in
                        ((0.03, 0.012, z), (0.07, 0.08, z - DELTA),
                         # over the plate's edge x = 0.1: an edge contact, its normal tilted out of the plane
                         (0.1 + 0.3 * RADIUS, 0.03, np.sqrt((RADIUS - DELTA) ** 2 - (0.3 * RADIUS) ** 2)))]}


def cube_scene() -> dict:
    h, turn = 0.01, 0.09     # turned about z, so its face crosses the plate's facets obliquely
    c, s = np.cos(turn), np.sin(turn)
    vertices = [[c * x - s * y, s * x + c * y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)]
    return {"gravity": [0.0, 0.0, 0.0], "dt": DT, "rotation": True,
            "materials": [{"name": "rock", "density": 1e12}],
            "contact": {"law": "volumetric", "volumetric_stiffness": 1e9, "tangential_stiffness": 1e6,
                        "friction_angle": 0.5},
            "polyhedra": [{"vertices": vertices, "position": [0.031, 0.029, h - DELTA], "material": "rock"}]}


def finite_difference(s, load_key, dofs):
    """-(f(x + eps e_j) - f(x - eps e_j)) / (2 eps) for each dof j, from the checkpoint kept in s."""
    x0 = np.zeros((s.n_fe_vertices, 3))
    columns = []
    for j in dofs:
        pair = []
        for sign in (1.0, -1.0):
            s.restore()
            x = x0.copy()
            x.flat[j] = sign * EPS
            mean = s.advance(x)
            pair.append((mean if load_key == "window-mean" else s.vertex_force_last).ravel().copy())
        columns.append(-(pair[0] - pair[1]) / (2 * EPS))
    return np.array(columns).T


def check_tangent(s, load):
    s.advance(None)                         # the contacts form
    s.checkpoint()
    s.advance(np.zeros((s.n_fe_vertices, 3)))
    tangent = s.facet_tangent(load).toarray()
    touched = np.flatnonzero(np.abs(tangent).sum(axis=0) > 0)
    assert len(touched) >= 9, "no contact on the plate"
    fd = finite_difference(s, load, touched)
    scale = np.abs(tangent).max()
    assert np.abs(fd - tangent[:, touched]).max() < 1e-3 * scale
    assert np.allclose(tangent, tangent.T, atol=1e-12 * scale)
    assert np.linalg.eigvalsh(tangent).min() > -1e-9 * scale
    return tangent


@pytest.mark.parametrize("load", ["window-end", "window-mean"])
def test_linear_law_tangent_with_dashpot_and_sticking_friction_matches_finite_differences(load):
    contact = {"law": "linear", "stiffness": 1e4, "restitution": 0.3, "friction": 0.5}
    s = solver(spheres_scene(contact), WINDOW, plate(2, 2, hi=(0.1, 0.1)))
    tangent = check_tangent(s, load)
    # the tangential springs are in it: in-plane stiffness at the first sphere's facet vertices
    assert np.abs(tangent[0::3, 0::3]).max() > 0.0


def test_hertz_mindlin_tangent_matches_finite_differences():
    materials = [{"name": "default", "density": 2600.0, "young": 1e8, "poisson": 0.3}]
    contact = {"law": "hertz_mindlin", "restitution": 0.5, "friction": 0.4}
    s = solver(spheres_scene(contact, materials), WINDOW, plate(2, 2, hi=(0.1, 0.1)))
    check_tangent(s, "window-end")


def test_volumetric_law_tangent_of_a_resting_polyhedron_matches_finite_differences():
    s = solver(cube_scene(), WINDOW, plate(2, 2, hi=(0.1, 0.1)))
    check_tangent(s, "window-end")


def test_a_sliding_contact_has_no_tangential_stiffness():
    """A kinematic sphere dragged along the plate slides at the Coulomb limit: only its normal tangent is left."""
    contact = {"law": "linear", "stiffness": 1e4, "restitution": 1.0, "friction": 0.3}
    dem = {"gravity": [0.0, 0.0, 0.0], "dt": DT, "contact": contact,
           "spheres": [sphere(RADIUS, (0.03, 0.012, RADIUS - DELTA), velocity=(0.5, 0.0, 0.0), kinematic=True)]}
    s = solver(dem, WINDOW, plate(2, 2, hi=(0.1, 0.1)))
    s.advance(None)
    tangent = s.facet_tangent("window-end").toarray()
    in_plane = np.abs(tangent[np.ix_(np.r_[0::3, 1::3], np.r_[0::3, 1::3])]).max()
    assert tangent[2::3, 2::3].max() > 0.0
    assert in_plane == 0.0


def test_a_free_sphere_follows_the_facet_and_its_tangent_is_that_of_its_mass_on_the_spring():
    """A free sphere pressing into the plate over a window as long as 0.3 of its contact period: it gives way
    as the facet moves, and the force the facet feels is well below the held sphere's (here 0.23 of it at the
    window's end); the tangent (`window_response`, the sphere's mass on its contact spring) follows the finite
    differences within 1e-3, with and without friction (in-plane: the contact point of a rolling sphere gives
    way as a mass m/3.5)."""
    dt, steps = 1e-5, 200
    for friction in (0.0, 0.5):
        contact = {"law": "linear", "stiffness": 1e4, "restitution": 0.5, "friction": friction}
        dem = {"gravity": [0.0, 0.0, 0.0], "dt": dt, "contact": contact,
               "spheres": [sphere(RADIUS, (0.0312, 0.0118, RADIUS - DELTA), velocity=(0.0, 0.0, -0.01))]}
        s = solver(dem, steps * dt, plate(2, 2, hi=(0.1, 0.1)))
        s.checkpoint()
        s.advance(np.zeros((s.n_fe_vertices, 3)))
        tangent = s.facet_tangent("window-end").toarray()
        touched = np.flatnonzero(np.abs(tangent).sum(axis=0) > 0)
        fd = finite_difference(s, "window-end", touched)
        scale = np.abs(tangent).max()
        assert np.abs(fd - tangent[:, touched]).max() < 1e-3 * scale
        held = s.spec.contact.parameters["stiffness"] * (steps - 1) / steps
        vertical = [i for i, d in enumerate(touched) if d % 3 == 2]
        assert 0.1 * held < fd[2::3, vertical].sum() < 0.4 * held
