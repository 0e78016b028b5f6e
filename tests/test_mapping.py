"""Mappings between DEM loads and the FE surface: conservation on curved and non-matching surfaces, exact
projection, clear errors, the footprint mapping's consistent loads (hand values), and the consistent loads of
contacts on the sub-triangle facets of 6-node faces (closed forms)."""
import numpy as np
import pytest
from scipy.spatial import Delaunay

from cosim.mapping import (ConsistentFaceLoads, FeSurface, FootprintMapping, MappingError, PointLoads, VertexMapping,
                           conservation, faces, vertex)
from fem_solver import mesh as meshing
from fem_solver.mesh import block_tets, positive_mesh


def flat_top(order=2, divisions=(6, 5, 1), size=(0.3, 0.25, 0.05)):
    m = block_tets(list(size), list(divisions), [0, 0, -size[2]])
    body = meshing.FeMesh(m)
    return meshing.surface(m, meshing.select_facets(body, "top", []), order)


def curved_top(order=2, R=0.2):
    """A block bent into a cylindrical shell segment: its top face is a faceted cylinder of radius R."""
    m = block_tets([0.3, 0.1, 0.04], [8, 3, 1], [-0.15, 0, -0.04])
    x, y, z = m.p
    theta, r = x / R, R + z
    bent = positive_mesh(np.vstack([r * np.sin(theta), y, r * np.cos(theta) - R]), m.t)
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


def one_p2_face():
    """A single straight 6-node face (a scalene triangle, tilted out of every coordinate plane)."""
    corners = np.array([[0.02, 0.01, 0.0], [0.13, 0.03, 0.02], [0.05, 0.11, 0.05]])
    coords = np.vstack([corners, 0.5 * (corners[[0, 1, 2]] + corners[[1, 2, 0]])])
    return coords, np.arange(6)[None]


def grid_contacts(coords, n=20):
    """A uniform pressure as point contacts: the face cut into n x n equal triangles, a contact at each centroid
    carrying the pressure's force on it; as the DEM holds them, each on the sub-triangle facet it lies in with
    its barycentric weights there (found from the geometry alone), and the DEM's vertex forces."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = np.column_stack([i.ravel(), j.ravel()])[(i + j).ravel() <= n - 1]
    down = np.column_stack([i.ravel(), j.ravel()])[(i + j).ravel() <= n - 2]
    centroids_st = np.vstack([(up + 1 / 3) / n, (down + 2 / 3) / n])         # (n^2, 2) in the face's (s, t)
    corners = coords[:3]
    points = corners[0] + centroids_st[:, :1] * (corners[1] - corners[0]) + centroids_st[:, 1:] * (corners[2] - corners[0])
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    area = 0.5 * np.linalg.norm(normal)
    pressure = 2.5e4
    force = np.tile(-pressure * area / len(points) * normal / (2 * area), (len(points), 1))
    vertices, facets = faces.dem_facets(np.arange(6)[None])
    vertex_xyz = coords[vertices]
    facet, weight = np.zeros(len(points), np.int64), np.zeros((len(points), 3))
    for k, p in enumerate(points):
        for f, tri in enumerate(facets):
            a, b, c = vertex_xyz[tri]
            w = np.linalg.lstsq(np.column_stack([b - a, c - a]), p - a, rcond=None)[0]
            w = np.r_[1 - w.sum(), w]
            if w.min() >= -1e-12:
                facet[k], weight[k] = f, w
                break
    vertex_force = np.zeros((len(vertices), 3))
    np.add.at(vertex_force, facets[facet].ravel(), (weight[:, :, None] * force[:, None]).reshape(-1, 3))
    reply = {"contact_facet": facet, "contact_weight": weight, "contact_force": force,
             "vertex_force_last": vertex_force}
    return points, force, vertex_xyz, vertex_force, reply, pressure * area


def test_a_uniform_pressure_of_point_contacts_loads_a_p2_face_consistently():
    """A 20 x 20 grid of point contacts on one 6-node face: 0 at the corners, pA/3 at each mid-node (the
    consistent loads of the uniform pressure), where the DEM's own reduction to its sub-triangle facets spread
    on as point loads gives pA/12 and pA/4."""
    coords, triangles = one_p2_face()
    points, force, vertex_xyz, vertex_force, reply, total = grid_contacts(coords)
    assert len(points) == 400
    mapping = vertex.for_coupling(vertex_xyz, coords, triangles, 1e-9, 0.2, fe_facets=True)
    assert isinstance(mapping, ConsistentFaceLoads)
    dem_force, fe, f_err, m_err = mapping.loads(vertex_force, reply)
    direction = force[0] / np.linalg.norm(force[0])
    along = fe @ direction
    corner_error = np.abs(fe[:3]).max() / (total / 3)
    mid_error = np.abs(along[3:] / (total / 3) - 1).max()
    assert corner_error < 0.01 and mid_error < 0.01, (corner_error, mid_error)
    assert np.allclose(fe[3:], np.outer(along[3:], direction), atol=1e-12 * total)
    assert f_err < 1e-12 and m_err < 1e-12
    linear = mapping.vertex_forces_to_fe(vertex_force) @ direction
    np.testing.assert_allclose(linear, np.r_[np.full(3, total / 12), np.full(3, total / 4)], rtol=1e-9)


def test_p2_face_loads_conserve_force_and_moment_for_any_contacts_and_window_mean_forces():
    """Random contacts on the sub-triangles of a curved P2 surface: force and moment exact; loaded with other
    vertex forces than the last step's (the window mean), their difference goes on through H^T, still
    conservative; the displacements the DEM sees are the FE nodes' own, mid-nodes included."""
    rng = np.random.default_rng(9)
    s = curved_top(2)
    nodes, facets = faces.dem_facets(s.triangles)
    assert len(facets) == 4 * len(s.triangles) and len(nodes) == len(s.coords)
    vertex_xyz = s.coords[nodes]
    mapping = vertex.for_coupling(vertex_xyz, s.coords, s.triangles, 1e-9, float(np.ptp(s.coords, axis=0).max()), True)
    facet = rng.integers(0, len(facets), 300)
    weight = rng.dirichlet(np.ones(3), 300)
    force = rng.normal(size=(300, 3)) * 40
    last = np.zeros((len(nodes), 3))
    np.add.at(last, facets[facet].ravel(), (weight[:, :, None] * force[:, None]).reshape(-1, 3))
    reply = {"contact_facet": facet, "contact_weight": weight, "contact_force": force, "vertex_force_last": last}
    mean = last + rng.normal(size=last.shape)
    for given in (last, mean):
        _, fe, f_err, m_err = mapping.loads(given, reply)
        points = np.einsum("ck,ckj->cj", weight, vertex_xyz[facets[facet]])
        extra = given - last
        errors = conservation(np.vstack([points, vertex_xyz]), np.vstack([force, extra]), s.coords, fe)
        assert max(errors) < 1e-12 and f_err < 1e-12 and m_err < 1e-12
    u_fe = rng.normal(size=s.coords.shape)
    np.testing.assert_allclose(mapping.displacements_to_dem(u_fe), u_fe[nodes], atol=1e-14)


def test_p1_faces_and_own_facet_meshes_keep_the_plain_vertex_mapping():
    s1, s2 = flat_top(1), flat_top(2)
    nodes, facets = faces.dem_facets(s1.triangles)
    corner_nodes, corner_facets = np.unique(s1.triangles, return_inverse=True)
    np.testing.assert_array_equal(nodes, corner_nodes)
    np.testing.assert_array_equal(facets.ravel(), corner_facets.ravel())
    assert type(vertex.for_coupling(s1.coords[nodes], s1.coords, s1.triangles, 1e-9, 0.4, True)) is VertexMapping
    corners = np.unique(s2.triangles[:, :3])
    assert type(vertex.for_coupling(s2.coords[corners], s2.coords, s2.triangles, 1e-9, 0.4, False)) is VertexMapping


RESTING_SPHERE = """
[run]
end_time = 0.12
[dem]
gravity = [0.0, 0.0, -9.81]
[dem.contact]
law = "linear"
stiffness = 1.0e5
restitution = 0.3
[[dem.spheres]]
radius = 0.01
density = 2600.0
position = [{x}, {y}, 0.0105]
[fem]
order = 2
fixed = ["bottom"]
interface = "top"
[fem.mesh]
type = "block"
size = [0.1, 0.1, 0.02]
divisions = [4, 4, 1]
origin = [0.0, 0.0, -0.02]
[fem.material]
E = {E}
nu = 0.3
rho = 7850.0
[coupling]
mode = "{mode}"
window = 2.0e-3
[coupling.accelerator]
type = "interface-newton"
[output]
every = 0
"""


@pytest.mark.parametrize("mode, E", [("one-way", 210e9), ("two-way-implicit", 2e7)])
def test_a_sphere_resting_on_a_p2_face_loads_its_six_nodes_with_the_shape_functions_mapping(tmp_path, mode, E):
    """Through `cosim run`: a sphere at rest at face coordinates L = (0.6, 0.3, 0.1) of one 6-node face of the
    block's top puts N_i(L) m g on the face's nodes (0.72, 0.12, 0.24 m g on the mid-nodes, 0.12, -0.12, -0.08
    m g on the corners), nothing elsewhere; force and moment conserved. The DEM's reduction to its sub-triangle
    facet alone would put 0.6 and 0.2 m g on two mid-nodes, 0.2 on a corner."""
    import meshio
    from conftest import read_summary, run_cli
    from cosim.scene import load_scene
    from fem_solver.body import ElasticBody
    corners_of = flat_top(2, divisions=(4, 4, 1), size=(0.1, 0.1, 0.02))
    face = 5
    L = np.array([0.6, 0.3, 0.1])
    x, y, _ = L @ corners_of.coords[corners_of.triangles[face, :3]]
    path = tmp_path / "scene.toml"
    path.write_text(RESTING_SPHERE.format(x=x, y=y, E=E, mode=mode))
    proc = run_cli("cosim", "run", str(path), "--out", str(tmp_path / "run"), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(tmp_path / "run")
    assert summary["coupling"]["force_conservation_error"] < 1e-9
    assert summary["coupling"]["moment_conservation_error"] < 1e-9
    weight = 2600.0 * 4 / 3 * np.pi * 0.01 ** 3 * 9.81
    surface = ElasticBody(load_scene(path).fem).interface
    applied = meshio.read(sorted((tmp_path / "run").rglob("fe_body_*.vtu"))[-1]).point_data["applied_force"]
    expected = np.zeros((len(applied), 3))
    face_nodes = surface.nodes[surface.triangles[face]]
    # the block's interface numbering is the surface's own: the face is found by its geometry, not its index
    assert np.allclose(surface.coords[surface.triangles[face, :3]], corners_of.coords[corners_of.triangles[face, :3]])
    expected[face_nodes, 2] = -weight * np.array([0.12, -0.12, -0.08, 0.72, 0.12, 0.24])
    assert np.abs(applied - expected).max() < 0.01 * weight
    if mode != "one-way":
        assert summary["coupling"]["converged"]
