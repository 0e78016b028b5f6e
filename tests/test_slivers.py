"""Sliver tetrahedra in an FE mesh file: a warning naming how many and the worst quality; the solution is
still finite and still carries the load."""
import json
import math
import re

import meshio
import numpy as np

from conftest import CONFIGS, run_cli
from fem_solver.mesh import SLIVER_QUALITY, block_tets, tet_quality

BASE = (CONFIGS / "sphere_on_plate.toml").read_text()


def sliver_mesh(path):
    """A 2x2x2 block whose centre node is pushed to 0.1 % short of the opposite face of the first incident
    tetrahedron it would flatten (volumes are linear in one node's position): no element is inverted, that
    one (and its neighbour across the face) become slivers."""
    m = block_tets([0.3, 0.3, 0.1], [2, 2, 2], [0.0, 0.0, -0.1])
    p, t = m.p.T.copy(), m.t.T.copy()
    centre = int(np.argmin(np.linalg.norm(p - p.mean(axis=0), axis=1)))
    direction = np.array([1.0, 0.3, 0.1]) / np.linalg.norm([1.0, 0.3, 0.1])

    def volumes(points):
        a, b, c, d = (points[t[:, r]] for r in range(4))
        return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)

    moved = p.copy()
    moved[centre] += direction
    v0 = volumes(p)
    rate = volumes(moved) - v0
    incident = np.flatnonzero((t == centre).any(axis=1) & (rate < 0))
    p[centre] += 0.999 * min(v0[i] / -rate[i] for i in incident) * direction
    q = tet_quality(p, t)
    meshio.write(path, meshio.Mesh(p, [("tetra", t)]))
    return int((q < SLIVER_QUALITY).sum()), float(q.min()), int(np.argmin(q))


def test_slivers_are_warned_and_the_solution_stays_finite(tmp_path):
    count, worst, element = sliver_mesh(tmp_path / "sliver.vtu")
    assert count >= 1 and 0 < worst < 0.2 * SLIVER_QUALITY
    scene = tmp_path / "scene.toml"
    scene.write_text(re.sub(r"\[fem\.mesh\]\n.*?\n\n", "[fem.mesh]\ntype = 'file'\npath = 'sliver.vtu'\n\n", BASE,
                            flags=re.S))
    warning = (f"warning: fem.mesh.path: {count} sliver tetrahedra (quality 6*sqrt(2)*V/l_rms^3 below "
               f"{SLIVER_QUALITY:g}; worst {worst:.3g} at tetrahedron {element})")
    check = run_cli("cosim", "check", str(scene))
    assert check.returncode == 0, check.stderr
    assert warning in check.stderr, check.stderr

    forces = tmp_path / "f.csv"
    forces.write_text("x,y,z,fx,fy,fz\n0.15,0.15,0.0,0,0,-1000\n0.1,0.2,0.0,50,0,-500\n")
    out = tmp_path / "out"
    proc = run_cli("fem-solver", "solve", str(scene), "--forces", str(forces), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert warning in proc.stderr
    fem = json.loads((out / "summary.json").read_text())["fem"]
    assert math.isfinite(fem["max_displacement"]) and 0 < fem["max_displacement"] < 1e-3
    assert math.isfinite(fem["max_von_mises"]) and fem["max_von_mises"] > 0
    assert np.allclose(fem["reaction_total"], [-50.0, 0.0, 1500.0], rtol=1e-8, atol=1e-8)
    vtu = meshio.read(out / "fe_body.vtu")
    assert np.all(np.isfinite(vtu.point_data["displacement"])) and np.all(np.isfinite(vtu.point_data["von_mises"]))
