"""Two-way coupling where it matters: an indenter driven into a soft cantilever plate (configs/flexible_plate.toml).

At equilibrium the contact force follows the series-spring law F = d / (1/k_c + c), with c the FE compliance at
the contact point from a unit-load solve, and c agrees with beam theory; one-way overestimates F by 1 + k_c c.
"""
import numpy as np
import pytest

from conftest import CONFIGS, read_summary, run_cli
from cosim.mapping import faces, vertex
from cosim.scene import load_scene
from dem_solver.laws import own_parameters

SCENE = CONFIGS / "flexible_plate.toml"


def fe_compliance_at(scene, point):
    """Vertical displacement at `point` of the top face under a unit vertical load there (same path as coupling:
    the load through the face's shape functions at the point, the displacement as the DEM's facet has it)."""
    from fem_solver.body import ElasticBody
    body = ElasticBody(scene.fem)
    surface = body.interface
    nodes, facets = faces.dem_facets(surface.triangles)
    vertices = surface.coords[nodes]
    mapping = vertex.for_coupling(vertices, surface.coords, surface.triangles, 1e-9, 1.0, fe_facets=True)
    for facet, tri in enumerate(facets):
        a, b, c = vertices[tri]
        m = np.column_stack([b[:2] - a[:2], c[:2] - a[:2]])
        wb, wc = np.linalg.solve(m, point[:2] - a[:2])
        weights = np.array([1 - wb - wc, wb, wc])
        if weights.min() >= -1e-12:
            break
    load = faces.contact_loads(surface.triangles, len(surface.coords), [facet], weights[None], [[0.0, 0.0, -1.0]])
    u = mapping.displacements_to_dem(body.solve_interface_load(load))
    return -float(weights @ u[tri, 2])


@pytest.fixture(scope="module")
def runs(tmp_path_factory, shared_run):
    """The scene as it is (two-way implicit, the session's one run of it) and one-way."""
    proc, implicit = shared_run(SCENE)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path_factory.mktemp("flexible_plate") / "one-way"
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet", "--no-plots",
                   "--set", "coupling.mode=one-way")
    assert proc.returncode == 0, proc.stderr
    return {"two-way-implicit": read_summary(implicit), "one-way": read_summary(out)}


def test_contact_force_follows_the_series_spring_law(runs):
    scene = load_scene(SCENE)
    sphere = scene.dem.spheres[0]
    k_c = own_parameters(scene.dem.contact).stiffness
    d = -sphere.velocity[2] * scene.run.end_time
    contact = np.array([sphere.position[0], sphere.position[1], scene.fem.mesh.size[2]])
    c = fe_compliance_at(scene, contact)
    E, b, h = scene.fem.material.E, scene.fem.mesh.size[1], scene.fem.mesh.size[2]
    c_beam = contact[0] ** 3 / (3 * E * b * h ** 3 / 12)
    assert abs(c - c_beam) / c_beam < 0.03
    assert k_c * c >= 2.0

    implicit = runs["two-way-implicit"]
    force = np.linalg.norm(implicit["coupling"]["force_total"])
    assert abs(force - d / (1 / k_c + c)) / force < 0.01
    assert implicit["coupling"]["converged"]
    reaction = np.array(implicit["fem"]["reaction_total"])
    assert np.allclose(reaction, -np.array(implicit["coupling"]["force_total"]), rtol=1e-8, atol=1e-9)

    rigid = np.linalg.norm(runs["one-way"]["coupling"]["force_total"])
    assert abs(rigid - k_c * d) / rigid < 0.01
    assert rigid / force == pytest.approx(1 + k_c * c, rel=0.01)
    assert rigid / force >= 1.3


def test_plain_fixed_point_iteration_is_reported_as_diverging(tmp_path):
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(tmp_path / "run"), "--quiet",
                   "--set", "coupling.accelerator.type=constant", "--set", "coupling.accelerator.omega=1")
    assert proc.returncode == 4
    assert "diverged" in proc.stderr and "iqn-ils" in proc.stderr
    assert "Traceback" not in proc.stderr and "nan" not in proc.stderr.lower()
    summary = read_summary(tmp_path / "run")
    assert summary["coupling"]["converged"] is False and "diverged" in summary["error"]
    text = (tmp_path / "run" / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text


def iterations(tmp_path, accelerator, omega):
    out = tmp_path / f"{accelerator}-{omega}"
    proc = run_cli("cosim", "run", str(SCENE), "--out", str(out), "--quiet",
                   "--set", "run.end_time=0.1", "--set", "coupling.predictor=constant",
                   "--set", f"coupling.accelerator.type={accelerator}", "--set", f"coupling.accelerator.omega={omega}")
    assert proc.returncode == 0, proc.stderr
    summary = read_summary(out)
    assert summary["coupling"]["converged"]
    return summary["coupling"]["iterations_total"]


def test_quasi_newton_and_aitken_need_far_fewer_iterations_than_the_best_constant_relaxation(tmp_path):
    best_constant = min(iterations(tmp_path, "constant", omega) for omega in (0.3, 0.4, 0.5))
    assert iterations(tmp_path, "iqn-ils", 0.5) < 0.5 * best_constant
    assert iterations(tmp_path, "aitken", 0.5) < 0.5 * best_constant


def test_implicit_with_a_large_window_matches_explicit_with_a_small_one(tmp_path):
    soft = ["--set", "dem.contact.stiffness=200", "--set", "run.end_time=0.2", "--quiet"]
    implicit = run_cli("cosim", "run", str(SCENE), "--out", str(tmp_path / "imp"), *soft,
                       "--set", "coupling.window=0.02", "--set", "dem.dt=0.002")
    explicit = run_cli("cosim", "run", str(SCENE), "--out", str(tmp_path / "exp"), *soft,
                       "--set", "coupling.mode=two-way-explicit", "--set", "coupling.window=0.0005",
                       "--set", "dem.dt=0.0005")
    assert implicit.returncode == 0 and explicit.returncode == 0, implicit.stderr + explicit.stderr
    f_imp = np.linalg.norm(read_summary(tmp_path / "imp")["coupling"]["force_total"])
    f_exp = np.linalg.norm(read_summary(tmp_path / "exp")["coupling"]["force_total"])
    assert abs(f_imp - f_exp) / f_imp < 0.01
