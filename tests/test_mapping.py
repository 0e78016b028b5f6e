"""Mappings between DEM loads and the FE surface: conservation on curved and non-matching surfaces, exact
projection, clear errors, and the footprint mapping's consistent loads (hand values)."""
import numpy as np
import pytest
from scipy.spatial import Delaunay

from cosim.mapping import FeSurface, FootprintMapping, MappingError, PointLoads, VertexMapping, conservation
from fem_solver import mesh as meshing
from fem_solver.mesh import block_tets, _positive_mesh


def flat_top(order=2, divisions=(6, 5, 1), size=(0.3, 0.25, 0.05)):
    m = block_tets(list(size), list(divisions), [0, 0, -size[2]])
    body = meshing.FeMesh(m)
    return meshing.surface(m, meshing.select_facets(body, "top", []), order)


def curved_top(order=2, R=0.2):
    """A block bent into a cylindrical shell segment: its top face is a faceted cylinder of radius R."""
    m = block_tets([0.3, 0.1, 0.04], [8, 3, 1], [-0.15, 0, -0.04])
    x, y, z = m.p
    theta, r = x / R, R + z
    bent = _positive_mesh(np.vstack([r * np.sin(theta), y, r * np.cos(theta) - R]), m.t)
    boundary = bent.boundary_facets()
    radius = np.hypot(bent.p[0], bent.p[2] + R)[bent.facets[:, boundary]]
    facets = boundary[np.all(np.abs(radius - R) < 1e-12, axis=0)]
    return meshing.surface(bent, facets, order)


def random_surface_points(surface, n, rng):
    tri = rng.integers(0, len(surface.triangles), n)
    w = rng.dirichlet(np.ones(3), n)
    corners = surface.coords[surface.triangles[tri, :3]]
    return np.einsum("nk,nkc->nc", w, corners)


@pytest.mark.parametrize("order", [1, 2])
def test_point_loads_on_a_curved_surface_conserve_force_and_moment(order):
    rng = np.random.default_rng(1)
    s = curved_top(order)
    points = random_surface_points(s, 200, rng)
    forces = rng.normal(size=(200, 3)) * 100
    fe = PointLoads.build(s.coords, s.triangles, 1e-9).forces_to_fe(points, forces)
    f_err, m_err = conservation(points, forces, s.coords, fe)
    assert f_err <= 1e-10 and m_err <= 1e-10
    vm = VertexMapping.build(points, s.coords, s.triangles, 1e-9)
    assert max(vm.conservation(forces, vm.forces_to_fe(forces))) <= 1e-10


def test_vertex_mapping_on_a_non_matching_plate_is_conservative_and_consistent():
    """An STL-like plate triangulated independently of the FE mesh over the FE body's top face."""
    rng = np.random.default_rng(2)
    s = flat_top(2)
    inner = np.column_stack([rng.uniform(0, 0.3, 150), rng.uniform(0, 0.25, 150)])
    corners = np.array([[0, 0], [0.3, 0], [0.3, 0.25], [0, 0.25]])
    plate2d = np.vstack([corners, inner])
    plate = np.column_stack([plate2d, np.zeros(len(plate2d))])
    assert len(Delaunay(plate2d).simplices) > 2 * len(s.triangles) // 3
    vm = VertexMapping.build(plate, s.coords, s.triangles, 1e-9)
    forces = rng.normal(size=(len(plate), 3))
    fe = vm.forces_to_fe(forces)
    assert max(vm.conservation(forces, fe)) <= 1e-10
    # Consistency: a linear displacement field of the FE nodes is reproduced exactly at the plate's vertices.
    A = rng.normal(size=(3, 3)) * 1e-4
    u_fe = s.coords @ A.T + np.array([1e-5, -2e-5, 3e-5])
    assert np.abs(vm.displacements_to_dem(u_fe) - (plate @ A.T + np.array([1e-5, -2e-5, 3e-5]))).max() < 1e-15
    # The same matrix both ways: the work done is equal on both sides.
    assert np.isclose(np.sum(forces * vm.displacements_to_dem(u_fe)), np.sum(fe * u_fe), rtol=1e-12)


def test_a_point_farther_than_the_tolerance_is_a_one_line_error():
    s = flat_top(2)
    points = np.array([[0.1, 0.1, 0.0], [0.2, 0.1, 0.003]])
    with pytest.raises(MappingError) as err:
        PointLoads.build(s.coords, s.triangles, 1e-6).forces_to_fe(points, np.ones((2, 3)))
    message = str(err.value)
    assert "point 1" in message and "0.003 m from the FE surface" in message and "\n" not in message
    with pytest.raises(MappingError):
        VertexMapping.build(points, s.coords, s.triangles, 1e-6)


def test_projection_is_exact_among_triangles_of_very_different_sizes():
    rng = np.random.default_rng(4)
    big = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0]], float)
    small = np.column_stack([rng.uniform(2, 3, (40, 2)), rng.uniform(0.01, 0.3, 40)])
    coords = np.vstack([big, small, small + [0.02, 0, 0], small + [0, 0.02, 0]])
    triangles = np.vstack([[0, 1, 2], np.column_stack([3 + np.arange(40), 43 + np.arange(40), 83 + np.arange(40)])])
    surface = FeSurface(coords, triangles)
    points = np.column_stack([rng.uniform(-1, 8, 300), rng.uniform(-1, 8, 300), rng.uniform(-0.5, 0.5, 300)])
    _, _, dist = surface.project(points)
    from cosim.mapping.geometry import closest_on_triangles
    brute = np.full(len(points), np.inf)
    for t in triangles:
        _, d = closest_on_triangles(points, *(np.repeat(coords[t[k]][None], len(points), 0) for k in range(3)))
        brute = np.minimum(brute, d)
    assert np.allclose(dist, brute, rtol=0, atol=1e-14)


@pytest.mark.parametrize("curved", [False, True])
def test_footprint_mapping_conserves_force_and_moment(curved):
    rng = np.random.default_rng(5)
    s = curved_top(2) if curved else flat_top(2)
    points = random_surface_points(s, 40, rng)          # many near edges and corners of the surface
    forces = rng.normal(size=(40, 3)) * 50
    radii = rng.uniform(0.002, 0.06, 40)
    fm = FootprintMapping.build(s.coords, s.triangles)
    fe = fm.forces_to_fe(points, forces, radii, None)
    f_err, m_err = fm.conservation(points, forces, fe)
    assert f_err <= 1e-10 and m_err <= 1e-10


def _reference_integral(corners2d, function, n=12):
    """Integral of function(points (q, 2)) over a triangle, by a Gauss-Legendre rule on the collapsed square
    (Duffy), exact far beyond the mapping's own rule."""
    g, w = np.polynomial.legendre.leggauss(n)
    u, wu = (g + 1) / 2, w / 2
    uu, vv = np.meshgrid(u, u, indexing="ij")
    weights = (np.outer(wu, wu) * (1 - uu)).ravel()
    s_, t_ = uu.ravel(), (vv * (1 - uu)).ravel()
    points = np.stack([1 - s_ - t_, s_, t_], axis=1) @ corners2d
    e1, e2 = corners2d[1] - corners2d[0], corners2d[2] - corners2d[0]
    return abs(e1[0] * e2[1] - e1[1] * e2[0]) * float(weights @ function(points))


@pytest.mark.parametrize("order", [1, 2])
def test_footprint_of_a_disc_gives_the_consistent_loads_of_hertz_pressure(order):
    """A sphere's contact circle: p = p0 sqrt(1 - r^2/a^2), p0 = 3F / (2 pi a^2). Nodes whose triangles all lie
    inside the circle get the integrals of their shape functions times that pressure (computed here by a rule of
    its own); a uniform traction (2/3 p0 at the centre) is far outside the tolerance."""
    s = flat_top(order, divisions=(12, 12, 1), size=(0.3, 0.3, 0.05))
    centre, radius, force = np.array([0.15, 0.15, 0.0]), 0.1, np.array([0.0, 0.0, -1000.0])
    fe = FootprintMapping.build(s.coords, s.triangles, sides=256).forces_to_fe(centre[None], force[None],
                                                                                [radius], [[0, 0, 1]])
    p0 = 3 * abs(force[2]) / (2 * np.pi * radius ** 2)

    def pressure(points):
        return p0 * np.sqrt(np.maximum(0.0, 1 - ((points - centre[:2]) ** 2).sum(axis=1) / radius ** 2))

    def shape_functions(points, corners2d):
        """(q, 3 or 6): the triangle's linear l_a, or the 6-node l_a (2 l_a - 1) and 4 l_a l_b (edges ab)."""
        l_ = np.linalg.solve(np.vstack([corners2d.T, np.ones(3)]), np.vstack([points.T, np.ones(len(points))])).T
        if order == 1:
            return l_
        return np.column_stack([l_ * (2 * l_ - 1), 4 * l_ * np.roll(l_, -1, axis=1)])

    corners = s.coords[s.triangles[:, :3]]
    inside = np.all(np.linalg.norm(corners - centre, axis=2) < radius * 0.97, axis=1)
    expected = np.zeros(len(s.coords))
    for t in np.flatnonzero(inside):
        c2 = corners[t, :, :2]
        loads = [_reference_integral(c2, lambda q, i=i: pressure(q) * shape_functions(q, c2)[:, i])
                 for i in range(s.triangles.shape[1])]
        np.add.at(expected, s.triangles[t], loads)
    touched = np.zeros(len(s.coords), bool)
    touched[s.triangles[~inside].ravel()] = True
    interior = np.unique(s.triangles[inside].ravel())
    interior = interior[~touched[interior]]
    assert len(interior) > 20
    scale = np.abs(expected[interior]).max()
    np.testing.assert_allclose(fe[interior, 2], -expected[interior], rtol=0, atol=3e-3 * scale)
    assert np.allclose(fe.sum(axis=0), force, rtol=1e-12)


def test_footprint_of_zero_radius_is_the_point_load():
    rng = np.random.default_rng(6)
    s = flat_top(2)
    points = random_surface_points(s, 10, rng)
    forces = rng.normal(size=(10, 3))
    fm = FootprintMapping.build(s.coords, s.triangles)
    point = PointLoads.build(s.coords, s.triangles, 1e-9).forces_to_fe(points, forces)
    assert np.allclose(fm.forces_to_fe(points, forces, np.zeros(10)), point, atol=1e-14)


@pytest.mark.parametrize("order", [1, 2])
def test_footprint_polygon_over_whole_triangles_gives_their_consistent_loads(order):
    """A polyhedron's footprint polygon that covers two FE triangles exactly (one block cell, the contact at its
    centre): each triangle gets the uniform traction's consistent loads, P2 all on the mid-edge nodes."""
    s = flat_top(order, divisions=(6, 5, 1), size=(0.3, 0.25, 0.05))
    cell = np.array([[0.1, 0.1, 0.0], [0.15, 0.1, 0.0], [0.15, 0.15, 0.0], [0.1, 0.15, 0.0]])
    centre = cell.mean(axis=0)
    force = np.array([30.0, -20.0, -1000.0])
    fm = FootprintMapping.build(s.coords, s.triangles)
    for polygon in (cell, cell[::-1]):                  # either orientation
        fe = fm.forces_to_fe(centre[None], force[None], [0.0], [[0, 0, 1]], np.array([0, 4]), polygon)
        corners = s.coords[s.triangles[:, :3]]
        inside = np.all((corners[..., 0] > 0.1 - 1e-9) & (corners[..., 0] < 0.15 + 1e-9)
                        & (corners[..., 1] > 0.1 - 1e-9) & (corners[..., 1] < 0.15 + 1e-9), axis=1)
        assert inside.sum() == 2
        expected = np.zeros((len(s.coords), 3))
        nodes = s.triangles[inside][:, 3:] if order == 2 else s.triangles[inside]
        np.add.at(expected, nodes.ravel(), np.tile(force / 2 / 3, (nodes.size, 1)))
        np.testing.assert_allclose(fe, expected, atol=1e-9 * np.abs(force).max())


def test_footprint_polygons_conserve_force_and_moment_anywhere():
    rng = np.random.default_rng(8)
    s = curved_top(2)
    points = random_surface_points(s, 30, rng)
    forces = rng.normal(size=(30, 3)) * 50
    polygons, start = [], [0]
    for p in points:
        angles = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 9)))
        r = rng.uniform(0.002, 0.03)
        polygons.append(p + r * np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)]))
        start.append(start[-1] + len(angles))
    fm = FootprintMapping.build(s.coords, s.triangles)
    fe = fm.forces_to_fe(points, forces, np.zeros(30), None, np.array(start), np.concatenate(polygons))
    f_err, m_err = fm.conservation(points, forces, fe)
    assert f_err <= 1e-10 and m_err <= 1e-10
