"""FE results against theory: patch test, uniaxial tension, cantilever (Timoshenko), a uniformly loaded disc on
a half-space (Boussinesq/Love), and Newmark dynamics (energy). Every reference value is from theory."""
import math

import numpy as np
import pytest

from fem_helpers import fem_spec, graded_axis, uniform_traction_loads, write_graded_block
from fem_solver.assembly import ElasticityAssembler
from fem_solver.body import ElasticBody
from fem_solver.mesh import block_tets, positive_mesh
from fem_solver.solve import ElasticSystem
from fem_solver.stress import StressRecovery

E, NU = 2.0e11, 0.3


def lame(E, nu):
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


@pytest.mark.parametrize("order", [1, 2])
def test_patch_test_reproduces_uniform_stress_on_a_distorted_mesh(order):
    mesh = block_tets([1.0, 1.0, 1.0], [3, 3, 3], [0, 0, 0])
    p = mesh.p.copy()
    interior = np.all((p > 1e-9) & (p < 1 - 1e-9), axis=0)
    rng = np.random.default_rng(3)
    p[:, interior] += rng.uniform(-0.12, 0.12, (3, interior.sum()))
    mesh = positive_mesh(p, mesh.t)
    asm = ElasticityAssembler(mesh.p, mesh.t, order)
    K = asm.assemble(E, NU)
    X = asm.node_coords.T
    grad = np.array([[1.0, 0.4, -0.3], [0.2, -0.5, 0.7], [0.1, 0.3, 0.8]]) * 1e-3   # strain + rotation
    exact = X @ grad.T
    boundary = np.flatnonzero(np.any((X < 1e-9) | (X > 1 - 1e-9), axis=1))
    held = (3 * boundary[:, None] + np.arange(3)).ravel()
    system = ElasticSystem(K, held, exact.ravel()[held], solver="superlu")
    u = system.solve(np.zeros(K.shape[0]))
    assert np.abs(u.reshape(-1, 3) - exact).max() <= 1e-10 * np.abs(exact).max()
    eps = 0.5 * (grad + grad.T)
    lam, mu = lame(E, NU)
    sigma = 2 * mu * eps + lam * np.trace(eps) * np.eye(3)
    voigt = np.array([sigma[0, 0], sigma[1, 1], sigma[2, 2], sigma[1, 2], sigma[0, 2], sigma[0, 1]])
    rec = StressRecovery(asm, E, NU)
    scale = np.abs(voigt).max()
    assert np.abs(rec.element_stress(u) - voigt).max() <= 1e-10 * scale
    assert np.abs(rec.nodal_stress(u) - voigt).max() <= 1e-10 * scale


@pytest.mark.parametrize("order", [1, 2])
def test_uniaxial_tension_with_roller_supports_is_exact(order):
    """A bar held by rollers on three faces and pulled by a uniform traction: u = sigma/E x, lateral -nu
    sigma/E, exactly (a linear field); the supports' reaction balances the load."""
    size = [0.4, 0.1, 0.2]
    spec = fem_spec(order=order, mesh={"size": size, "divisions": [4, 2, 2]}, fixed=[],
                    supports=[{"on": "xmin", "components": ["x"]}, {"on": "ymin", "components": ["y"]},
                              {"on": "bottom", "components": ["z"]}], interface="xmax")
    body = ElasticBody(spec)
    sigma = 5.0e7
    body.solve_interface_load(uniform_traction_loads(body.interface, [sigma, 0, 0]))
    X = body.node_coords
    exact = np.column_stack([sigma / E * X[:, 0], -NU * sigma / E * X[:, 1], -NU * sigma / E * X[:, 2]])
    u = body.u.reshape(-1, 3)
    assert np.abs(u - exact).max() <= 1e-9 * np.abs(exact).max()
    assert np.allclose(body.reaction_total(), [-sigma * size[1] * size[2], 0, 0], rtol=1e-9, atol=1e-6)
    assert abs(body.results()["max_von_mises"] - sigma) <= 1e-7 * sigma


def cantilever_tip(order, n):
    L, h, P = 1.0, 0.1, 1000.0
    spec = fem_spec(order=order, mesh={"size": [L, h, h], "divisions": [10 * n, n, n]}, fixed=["xmin"],
                    interface="xmax")
    body = ElasticBody(spec)
    body.solve_interface_load(uniform_traction_loads(body.interface, [0, 0, -P / h ** 2]))
    return -body.u.reshape(-1, 3)[body.interface.nodes, 2].mean()


def test_cantilever_tip_deflection_against_timoshenko_and_convergence_of_p1_and_p2():
    L, h, P = 1.0, 0.1, 1000.0
    inertia, area, G = h ** 4 / 12, h * h, E / (2 * (1 + NU))
    kappa = 10 * (1 + NU) / (12 + 11 * NU)                   # rectangular section (Cowper)
    timoshenko = P * L ** 3 / (3 * E * inertia) + P * L / (kappa * G * area)
    p2 = {n: cantilever_tip(2, n) for n in (1, 2, 4)}
    p1 = {n: cantilever_tip(1, n) for n in (2, 4, 8)}
    err2 = {n: d / timoshenko - 1 for n, d in p2.items()}
    err1 = {n: d / timoshenko - 1 for n, d in p1.items()}
    assert abs(err2[2]) < 0.02 and abs(err2[4]) < 0.02
    # P1 tets lock in bending: much too stiff on the same meshes, slowly converging.
    assert err1[2] < -0.3 and err1[2] < err1[4] < err1[8] < 0
    assert abs(err1[4]) > 10 * abs(err2[4])
    for n in (2, 4):
        assert p1[n] < p2[n]
    # Observed orders from three meshes each (Richardson): P2 converges far faster than P1.
    order2 = math.log2((p2[2] - p2[1]) / (p2[4] - p2[2]))
    order1 = math.log2((p1[4] - p1[2]) / (p1[8] - p1[4]))
    print(f"cantilever errors vs Timoshenko: P2 {err2}, P1 {err1}; observed orders P2 {order2:.2f}, "
          f"P1 {order1:.2f}")
    assert order2 > 1.5
    assert 0.5 < order1 < 3.0


def test_uniform_pressure_on_a_disc_through_the_footprint_mapping(tmp_path):
    """Love's solution for a uniformly loaded circle on a half-space: centre deflection 2(1-nu^2)pa/E, and on
    the axis at depth z: sigma_z = -p(1 - z^3/(a^2+z^2)^1.5)."""
    from cosim.mapping import FootprintMapping
    a, p = 0.01, 1.0e6
    w_exact = 2 * (1 - NU ** 2) * p * a / E
    z = a
    sz_exact = -p * (1 - z ** 3 / (a * a + z * z) ** 1.5)
    errors = []
    for h in (a, a / 2):
        xs = graded_axis(1.5 * a, h, 25 * a)
        zs = -graded_axis(1.5 * a, h, 25 * a, symmetric=False)[::-1]
        path = tmp_path / f"block_{h / a:g}.vtu"
        write_graded_block(path, xs, xs, zs)
        spec = fem_spec(order=2, mesh={"type": "file", "path": str(path)}, fixed=["bottom"], interface="top",
                        probes=[{"name": "below", "point": [0.0, 0.0, -a]}])
        body = ElasticBody(spec)
        s = body.interface
        footprint = FootprintMapping.build(s.coords, s.triangles, hertz=False)
        force = np.array([[0.0, 0.0, -p * math.pi * a * a]])
        fe_force = footprint.forces_to_fe(np.zeros((1, 3)), force, [a], [[0, 0, 1]])
        f_err, m_err = footprint.conservation(np.zeros((1, 3)), force, fe_force)
        assert f_err < 1e-12 and m_err < 1e-12
        body.solve_interface_load(fe_force)
        centre = np.flatnonzero(np.linalg.norm(body.node_coords, axis=1) < 1e-12)[0]
        w = -body.u.reshape(-1, 3)[centre, 2]
        assert abs(w / w_exact - 1) < 0.05
        probe = body.results()["probes"]["below"]
        errors.append(abs(probe["stress"][2] / sz_exact - 1))
    print(f"disc: sigma_z errors at depth a for h = a, a/2: {errors}")
    assert errors[1] < errors[0] and errors[1] < 0.05


def test_hertz_footprint_gives_the_subsurface_maximum_shear(tmp_path):
    """A sphere's contact circle through the footprint mapping (Hertz's pressure p0 sqrt(1 - r^2/a^2)) on a P2
    half-space refined under the contact: the largest shear (sigma_1 - sigma_3)/2 on the axis is 0.31 p0 at depth
    0.48 a for nu = 0.3 (Johnson, Contact Mechanics, 4.2). A uniform traction of the same force gives 0.22 p0
    at 0.64 a. The maximum of a quartic fitted to probes 0.2-0.8 a deep: the stress is linear within an element,
    so the largest sampled value sits on an element face."""
    from cosim.mapping import FootprintMapping
    a, force = 0.01, 1000.0
    p0 = 3 * force / (2 * math.pi * a * a)
    # 16.5 a to the sides and below: the peak moves by 0.2 % from a block twice as large, at half the solve
    xs = graded_axis(a, a / 4, 12 * a)
    zs = -graded_axis(a, a / 4, 12 * a, symmetric=False)[::-1]
    path = tmp_path / "block.vtu"
    write_graded_block(path, xs, xs, zs)
    depths = np.linspace(0.2, 0.8, 25) * a
    spec = fem_spec(order=2, mesh={"type": "file", "path": str(path)}, fixed=["bottom"], interface="top",
                    probes=[{"name": f"z{i:02d}", "point": [0.0, 0.0, -d]} for i, d in enumerate(depths)])
    body = ElasticBody(spec)
    s = body.interface
    body.solve_interface_load(FootprintMapping.build(s.coords, s.triangles).forces_to_fe(
        np.zeros((1, 3)), np.array([[0.0, 0.0, -force]]), [a], [[0, 0, 1]]))
    probes = body.results()["probes"]
    shear = np.array([np.ptp(probes[f"z{i:02d}"]["principal_stress"]) / 2 for i in range(len(depths))]) / p0
    fit = np.polyfit(depths / a, shear, 4)
    z = np.linspace(0.2, 0.8, 601)
    peak = int(np.argmax(np.polyval(fit, z)))
    print(f"Hertz: max shear {np.polyval(fit, z[peak]):.4f} p0 at {z[peak]:.3f} a")
    assert np.polyval(fit, z[peak]) == pytest.approx(0.31, rel=0.05)
    assert z[peak] == pytest.approx(0.48, rel=0.10)


def test_newmark_average_acceleration_conserves_energy_and_repeats_a_step():
    spec = fem_spec(order=2, mesh={"size": [1.0, 0.1, 0.1], "divisions": [10, 1, 1]}, fixed=["xmin"],
                    interface="xmax", dynamics={"enabled": True})
    E_, rho = spec.material.E, spec.material.rho
    # First bending period of a cantilever: omega = 1.875^2 sqrt(EI/(rho A L^4)).
    omega = 1.875 ** 2 * math.sqrt(E_ * 0.1 ** 4 / 12 / (rho * 0.01))
    dt = 2 * math.pi / omega / 40
    body = ElasticBody(spec, window=dt)
    f = uniform_traction_loads(body.interface, [0, 0, -1e5])
    K, M = body.system.K, body.system.M
    first = body.solve_interface_load(f).copy()
    again = body.solve_interface_load(f)
    assert np.array_equal(first, again)          # a coupling iteration repeats the step from the same state
    f_full = body.f
    energies, tips = [], []
    for _ in range(60):
        body.commit()
        body.solve_nodal(f_full)
        u, v, _, _ = body.system.trial
        energies.append(0.5 * v @ (M @ v) + 0.5 * u @ (K @ u) - f_full @ u)
        tips.append(-u.reshape(-1, 3)[body.interface.nodes, 2].mean())
    energies = np.array(energies)
    assert np.abs(energies - energies[0]).max() <= 1e-8 * abs(energies[0])
    static = ElasticBody(fem_spec(order=2, mesh={"size": [1.0, 0.1, 0.1], "divisions": [10, 1, 1]},
                                  fixed=["xmin"], interface="xmax"))
    static.solve_nodal(f_full)
    tip_static = -static.u.reshape(-1, 3)[static.interface.nodes, 2].mean()
    # A suddenly applied load overshoots to twice the static deflection (undamped).
    assert abs(max(tips) / tip_static - 2) < 0.05
