"""Mesh files (Gmsh physical groups, Abaqus/CalculiX node sets, VTU) and boundary selectors."""
import meshio
import numpy as np
import pytest

from cosim_common.scene import SceneError
from fem_helpers import fem_spec
from fem_solver.body import ElasticBody
from fem_solver.mesh import MeshError, block_tets


def block_cells(size=(0.2, 0.1, 0.1), divisions=(4, 2, 2)):
    m = block_tets(list(size), list(divisions), [0, 0, 0])
    boundary = m.boundary_facets()
    tris = m.facets[:, boundary].T
    z = m.p[2][tris]
    return m, tris[np.all(z < 1e-12, axis=1)], tris[np.all(z > size[2] - 1e-12, axis=1)]


def test_gmsh_physical_groups_select_supports_and_interface(tmp_path):
    m, base, top = block_cells()
    mesh = meshio.Mesh(m.p.T, [("tetra", m.t.T), ("triangle", base), ("triangle", top)],
                       cell_data={"gmsh:physical": [np.full(m.t.shape[1], 9), np.full(len(base), 1),
                                                    np.full(len(top), 2)],
                                  "gmsh:geometrical": [np.full(m.t.shape[1], 9), np.full(len(base), 1),
                                                       np.full(len(top), 2)]},
                       field_data={"base": np.array([1, 2]), "contact": np.array([2, 2]), "body": np.array([9, 3])})
    path = tmp_path / "block.msh"
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    for refine in (0, 1):
        body = ElasticBody(fem_spec(order=2, refine=refine, mesh={"type": "file", "path": str(path)},
                                    fixed=["base"], interface="contact"))
        assert len(body.interface.triangles) == len(top) * 4 ** refine
        assert np.allclose(body.interface.normals, [0, 0, 1])
        assert np.allclose(body.node_coords[body.fixed_nodes, 2], 0.0)
    with pytest.raises(MeshError, match="no boundary named 'side'"):
        ElasticBody(fem_spec(mesh={"type": "file", "path": str(path)}, fixed=["side"], interface="contact"))


def test_abaqus_node_sets_and_plane_and_box_selectors(tmp_path):
    m, base, top = block_cells()
    nodes = np.flatnonzero(m.p[0] < 1e-12)              # the x = 0 face
    path = tmp_path / "block.inp"
    meshio.write(path, meshio.Mesh(m.p.T * 1000.0, [("tetra", m.t.T)], point_sets={"CLAMP": nodes}))
    spec = fem_spec(order=2, mesh={"type": "file", "path": str(path), "scale": 1e-3}, fixed=["CLAMP"],
                    boundaries=[{"name": "loaded", "box": {"min": [0.1, 0, 0.1], "max": [0.2, 0.1, 0.1]}},
                                {"name": "end", "plane": {"point": [0.2, 0, 0], "normal": [1, 0, 0]}}],
                    supports=[{"on": "end", "components": ["z"], "displacement": [0, 0, 1e-5]}],
                    interface="loaded")
    body = ElasticBody(spec)
    assert np.allclose(body.node_coords[body.fixed_nodes, 0][np.isin(body.fixed_nodes, body.surface("CLAMP").nodes)],
                       0.0)
    assert np.all(body.interface.coords[:, 0] >= 0.1 - 1e-12) and np.allclose(body.interface.coords[:, 2], 0.1)
    assert len(body.interface.triangles) == len(top) // 2
    # The prescribed displacement is there before any load.
    end = body.surface("end").nodes
    assert np.allclose(body.u.reshape(-1, 3)[end, 2], 1e-5)


def test_vtu_mesh_and_scene_errors(tmp_path):
    m, _, _ = block_cells()
    path = tmp_path / "block.vtu"
    meshio.write(path, meshio.Mesh(m.p.T, [("tetra", m.t.T)]))
    body = ElasticBody(fem_spec(order=1, mesh={"type": "file", "path": str(path)}))
    assert body.n_nodes == m.p.shape[1]
    with pytest.raises(SceneError, match="fem.mesh.path: mesh file .* does not exist"):
        fem_spec(mesh={"type": "file", "path": str(tmp_path / "nope.msh")})
    with pytest.raises(SceneError, match="fem.fixed\\[0\\] = 'base' is no boundary of the block"):
        fem_spec(mesh={"size": [1, 1, 1], "divisions": [1, 1, 1]}, fixed=["base"])
    with pytest.raises(SceneError, match="needs exactly one of plane, box, group"):
        fem_spec(mesh={"size": [1, 1, 1], "divisions": [1, 1, 1]}, boundaries=[{"name": "b"}])
    bad = tmp_path / "tri.vtu"
    meshio.write(bad, meshio.Mesh(m.p.T, [("triangle", np.array([[0, 1, 2]]))]))
    with pytest.raises(MeshError, match="has no tetrahedra"):
        ElasticBody(fem_spec(mesh={"type": "file", "path": str(bad)}))
