"""Small FE bodies and hand-computable loads shared by the FEM tests."""
from __future__ import annotations

import numpy as np

from cosim_common.scene import FemSpec, build


def fem_spec(**fem) -> FemSpec:
    data = {"material": {"E": 2.0e11, "nu": 0.3}}
    data.update(fem)
    spec = build(FemSpec, data, "fem")
    spec.check("fem")
    return spec


def uniform_traction_loads(surface, traction) -> np.ndarray:
    """Exact consistent nodal loads (n_nodes, 3) of a uniform traction on the surface's triangles:
    integral of each shape function = area/3 at the corners (P1), 0 at the corners and area/3 at the
    mid-edge nodes (P2)."""
    tri = surface.triangles
    x = surface.coords[tri[:, :3]]
    area = 0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1)
    out = np.zeros((len(surface.coords), 3))
    nodes = tri[:, :3] if tri.shape[1] == 3 else tri[:, 3:]
    np.add.at(out, nodes.ravel(), np.repeat(area / 3.0, 3)[:, None] * np.asarray(traction, float)[None])
    return out


def graded_axis(fine_half: float, h: float, reach: float, symmetric: bool = True) -> np.ndarray:
    """Coordinates 0, h, 2h, ... up to fine_half, then cells doubling until reach (mirrored if symmetric)."""
    x = list(np.arange(0.0, fine_half + 1e-12 * h, h))
    step = h
    while x[-1] < reach - 1e-12 * reach:
        step *= 2.0
        x.append(x[-1] + step)
    x = np.array(x)
    return np.concatenate([-x[:0:-1], x]) if symmetric else x


def write_graded_block(path, xs, ys, zs) -> None:
    """A VTU tetra mesh of the rectilinear grid xs x ys x zs, each cell cut into 6 Kuhn tets."""
    import meshio
    from fem_solver.mesh import block_tets
    unit = block_tets([len(xs) - 1, len(ys) - 1, len(zs) - 1], [len(xs) - 1, len(ys) - 1, len(zs) - 1], [0, 0, 0])
    idx = np.rint(unit.p).astype(int)
    points = np.column_stack([xs[idx[0]], ys[idx[1]], zs[idx[2]]])
    meshio.write(path, meshio.Mesh(points, [("tetra", unit.t.T)]))
