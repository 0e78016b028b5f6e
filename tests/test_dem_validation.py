"""DEM validation against analytic results (Hertz impacts, restitution, energy, equilibrium, facets)."""
import math

import numpy as np
import pytest

from dem_helpers import plate, solver, sphere

# ---------------------------------------------------------------- Hertz (Chung & Ooi 2011)


def hertz_theory(m_eff, r_eff, e_eff, v):
    delta = (15.0 * m_eff * v * v / (16.0 * e_eff * math.sqrt(r_eff))) ** 0.4
    force = 4.0 / 3.0 * e_eff * math.sqrt(r_eff) * delta ** 1.5
    duration = 2.868 * (m_eff ** 2 / (r_eff * e_eff ** 2 * v)) ** 0.2
    return force, delta, duration


def impact_history(s, overlap_of, steps_per_window=1, max_windows=200_000):
    """Runs until the contact has opened again; the largest force, overlap and the contact duration."""
    peak_force = peak_overlap = 0.0
    touching = 0
    for _ in range(max_windows):
        s.advance(None)
        f = float(np.linalg.norm(s.state["sphere_force_last"][0]))
        if f > 0.0:
            touching += 1
            peak_force = max(peak_force, f)
            peak_overlap = max(peak_overlap, overlap_of(s))
        elif touching:
            break
    return peak_force, peak_overlap, touching * s.dt


def test_hertz_head_on_impact_of_two_glass_spheres():
    E, nu, rho, R, v = 48e9, 0.2, 2800.0, 0.01, 10.0
    m = 4.0 / 3.0 * math.pi * R ** 3 * rho
    force, delta, duration = hertz_theory(m / 2, R / 2, 1.0 / (2 * (1 - nu ** 2) / E), 2 * v)
    dt = duration / 2000
    dem = {"dt": dt, "gravity": [0.0, 0.0, 0.0],
           "materials": [{"name": "glass", "density": rho, "young": E, "poisson": nu}],
           "contact": {"law": "hertz_mindlin", "restitution": 1.0},
           "spheres": [sphere(R, (0, 0, 0), rho, (v, 0, 0), material="glass"),
                       sphere(R, (2 * R + 2 * v * dt, 0, 0), rho, (-v, 0, 0), material="glass")]}
    s = solver(dem, dt)

    def overlap(s):
        p = s.state["pos"]
        return 2 * R - float(np.linalg.norm(p[1] - p[0]))
    f_max, d_max, t_c = impact_history(s, overlap)
    assert f_max == pytest.approx(force, rel=1e-5)        # measured 1.5e-7 at 2000 steps a contact
    assert d_max == pytest.approx(delta, rel=1e-5)        # 1.0e-7
    # the time in whole steps (1/2000) against Chung & Ooi's rounded 2.868 (2.94 (15/16)^0.4 = 2.865)
    assert t_c == pytest.approx(duration, rel=2e-3)
    # elastic: the spheres leave at their impact speed
    assert s.state["vel"][0, 0] == pytest.approx(-v, rel=1e-3)


@pytest.mark.parametrize("plane", ["wall", "facet"])
def test_hertz_impact_of_an_aluminium_sphere_on_a_rigid_plane(plane):
    E, nu, rho, R, v = 70e9, 0.3, 2699.0, 0.1, 0.2
    m = 4.0 / 3.0 * math.pi * R ** 3 * rho
    force, delta, duration = hertz_theory(m, R, E / (1 - nu ** 2), v)
    dt = duration / 2000
    dem = {"dt": dt, "gravity": [0.0, 0.0, 0.0], "facet_material": "rigid",
           "materials": [{"name": "al", "density": rho, "young": E, "poisson": nu}, {"name": "rigid"}],
           "contact": {"law": "hertz_mindlin", "restitution": 1.0},
           "spheres": [sphere(R, (0.5, 0.5, R + v * dt), rho, (0, 0, -v), material="al")]}
    facets = None
    if plane == "wall":
        dem["walls"] = [{"point": [0, 0, 0], "normal": [0, 0, 1], "material": "rigid"}]
    else:
        facets = plate(2, 2)
    s = solver(dem, dt, facets)
    f_max, d_max, t_c = impact_history(s, lambda s: R - float(s.state["pos"][0, 2]))
    assert f_max == pytest.approx(force, rel=1e-5)        # measured 1.5e-7 at 2000 steps a contact
    assert d_max == pytest.approx(delta, rel=1e-5)        # 1.0e-7
    # the time in whole steps (1/2000) against Chung & Ooi's rounded 2.868 (2.94 (15/16)^0.4 = 2.865)
    assert t_c == pytest.approx(duration, rel=2e-3)


# ---------------------------------------------------------------- restitution, no tension, energy


def bounce(law: dict, v=1.0, facet=False):
    R = 0.01
    dem = {"gravity": [0.0, 0.0, 0.0], "dt_safety": 0.02, "contact": law,
           "materials": [{"name": "default", "density": 2600.0, "young": 5e9, "poisson": 0.25}],
           "spheres": [sphere(R, (0.5, 0.5, R * 1.001), velocity=(0, 0, -v))]}
    if not facet:
        dem["walls"] = [{"point": [0, 0, 0], "normal": [0, 0, 1]}]
    s = solver(dem, 1.0, plate(2, 2) if facet else None)
    s = solver(dem, s.dt * 1, plate(2, 2) if facet else None)
    forces = []
    while True:
        s.advance(None)
        forces.append(s.state["sphere_force_last"][0].copy())
        if s.state["pos"][0, 2] > R * 1.01 and s.state["vel"][0, 2] > 0:
            break
    return s.state["vel"][0, 2] / v, np.array(forces)


@pytest.mark.parametrize("e", [0.3, 0.7, 0.95])
def test_linear_law_gives_the_input_restitution(e):
    measured, forces = bounce({"law": "linear", "stiffness": 1e5, "restitution": e})
    assert measured == pytest.approx(e, rel=0.01)
    # the dashpot never pulls the sphere back onto the wall
    assert forces[:, 2].min() >= 0.0
    assert np.abs(forces[:, :2]).max() == 0.0


def test_textbook_damping_would_miss_the_restitution_with_the_clamp():
    """Why the damping is solved with the clamp: the closed-form zeta(e) gives a visibly higher e."""
    from dem_solver.laws import linear
    from dem_solver.laws.restitution import damping_for_restitution
    log_e = math.log(0.3)
    textbook = -log_e / math.sqrt(math.pi ** 2 + log_e ** 2)
    assert damping_for_restitution(linear.ID, 0.3) > 1.3 * textbook


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_hertz_law_gives_the_input_restitution_at_any_speed(e):
    for v in (0.1, 2.0):
        measured, _ = bounce({"law": "hertz_mindlin", "restitution": e}, v=v, facet=True)
        assert measured == pytest.approx(e, rel=0.01)


def test_undamped_bouncing_sphere_conserves_energy_over_ten_bounces():
    R, h, g = 0.01, 0.05, 9.81
    dem = {"gravity": [0.0, 0.0, -g], "dt_safety": 0.05,
           "contact": {"law": "linear", "stiffness": 1e5, "restitution": 1.0},
           "spheres": [sphere(R, (0.5, 0.5, R + h))], "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]}
    s = solver(dem, 1e-3)
    m = s.state["mass"][0]

    def energy():
        return 0.5 * m * float(s.state["vel"][0] @ s.state["vel"][0]) + m * g * float(s.state["pos"][0, 2] - R)
    e0 = energy()
    bounces, in_contact, worst = 0, False, 0.0
    while bounces < 10:
        s.advance(None)
        touching = s.state["sphere_force_last"][0, 2] > 0
        if touching and not in_contact:
            bounces += 1
        in_contact = touching
        if not touching:
            worst = max(worst, abs(energy() - e0) / e0)
    assert worst < 0.005
    assert s.time > 10 * 2 * math.sqrt(2 * h / g) * 0.9


# ---------------------------------------------------------------- friction and rotation


def test_sliding_sphere_starts_rolling_at_five_sevenths_of_its_speed():
    R, v0, mu = 0.01, 1.0, 0.3
    dem = {"gravity": [0.0, 0.0, -9.81], "dt_safety": 0.1,
           "contact": {"law": "linear", "stiffness": 1e5, "restitution": 0.3, "friction": mu},
           "spheres": [sphere(R, (0, 0, R - 2.6e-6), velocity=(v0, 0, 0))],
           "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]}
    s = solver(dem, 1e-3)
    for _ in range(400):
        s.advance(None)
    vx, wy = s.state["vel"][0, 0], s.state["omega"][0, 1]
    assert vx == pytest.approx(5 / 7 * v0, rel=0.01)
    assert wy * R == pytest.approx(vx, rel=0.01)
    # friction decelerates it at mu*g until it rolls, at t = 2 v0 / (7 mu g), then it rolls on at 5/7 v0
    g = 9.81
    t_roll = 2 * v0 / (7 * mu * g)
    travel = v0 * t_roll - 0.5 * mu * g * t_roll ** 2 + 5 / 7 * v0 * (s.time - t_roll)
    assert s.state["pos"][0, 0] == pytest.approx(travel, rel=0.01)


def test_friction_off_keeps_no_tangential_history():
    dem = {"contact": {"law": "linear", "stiffness": 1e5},
           "spheres": [sphere(0.01, (0, 0, 0.0099)), sphere(0.01, (0, 0, 0.0297))],
           "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]}
    s = solver(dem, 1e-3, plate(2, 2, (-0.1, -0.1), (0.1, 0.1)))
    s.advance(None)
    assert not s.friction
    assert len(s.state["pair_i"]) == 1 and len(s.state["cand_facet"]) > 0
    assert s.state["hist_ss"].shape == s.state["hist_sf"].shape == s.state["hist_sw"].shape == (0, 3)


# ---------------------------------------------------------------- facets


def test_settled_bed_on_a_facet_plate_carries_its_weight():
    L = 0.08
    dem = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3, "facet_material": "plate",
           "materials": [{"name": "grain", "density": 2600.0}, {"name": "plate"}, {"name": "side"}],
           "contact": {"law": "linear", "stiffness": 1e4, "restitution": 0.5, "friction": 0.5},
           # frictionless side walls carry no weight, so all of it must reach the plate
           "contact_pairs": [{"materials": ["grain", "side"], "law": "linear", "stiffness": 1e4,
                              "restitution": 0.5}],
           "generate": [{"lo": [0, 0, 0.001], "hi": [L, L, 0.05], "count": 300, "radius_min": 0.0025,
                         "radius_max": 0.0035, "material": "grain", "seed": 7}],
           "walls": [{"point": [0, 0, 0], "normal": n, "material": "side"} for n in
                     ([1, 0, 0], [0, 1, 0])] + [{"point": [L, L, 0], "normal": n, "material": "side"}
                                                for n in ([-1, 0, 0], [0, -1, 0])],
           "stop": {"unbalanced_force_below": 1e-4, "min_time": 0.1}}
    s = solver(dem, 0.01, plate(8, 8, (0, 0), (L, L)))
    assert len(s.state["radius"]) == 300
    p, r = s.state["pos"], s.state["radius"]
    gaps = np.linalg.norm(p[:, None] - p[None], axis=2) - (r[:, None] + r[None])
    assert gaps[np.triu_indices(300, 1)].min() >= 0, "generated without overlaps"
    for _ in range(300):
        s.advance(None)
        if s.stop_reason:
            break
    assert s.stop_reason == "unbalanced_force"
    weight = float(s.state["mass"].sum() * 9.81)
    assert -s.vertex_force_last[:, 2].sum() == pytest.approx(weight, rel=1e-3)
    assert abs(s.state["wall_force_last"][:, 2]).max() < 1e-9 * weight
    assert len(s.state["pair_i"]) > 300 and s.state["hist_ss"].shape[0] == len(s.state["pair_i"])


def fan(apex_height: float, n: int = 6, radius: float = 0.05):
    """n facets around a shared apex vertex 0, outward normals up."""
    angles = 2 * np.pi * np.arange(n) / n
    verts = np.vstack([[0.0, 0.0, apex_height], np.c_[radius * np.cos(angles), radius * np.sin(angles),
                                                      np.zeros(n)]])
    tri = np.array([[0, 1 + k, 1 + (k + 1) % n] for k in range(n)], dtype=np.int64)
    return verts, tri


@pytest.mark.parametrize("apex_height", [0.0, 0.01])
def test_sphere_on_a_vertex_shared_by_six_facets_is_one_contact(apex_height):
    R = 0.01
    dem = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.5,
           "contact": {"law": "linear", "stiffness": 1e5, "restitution": 0.3},
           "spheres": [sphere(R, (0.0, 0.0, apex_height + R))]}
    s = solver(dem, 1e-3, fan(apex_height), contacts_output=True)
    for _ in range(200):
        s.advance(None)
    weight = float(s.state["mass"][0] * 9.81)
    contacts = s.facet_contacts()
    assert len(contacts["contact_facet"]) == 1
    assert -s.vertex_force_last[:, 2].sum() == pytest.approx(weight, rel=1e-6)
    assert s.state["sphere_force_last"][0, 2] == pytest.approx(weight, rel=1e-6)
    assert np.allclose(contacts["contact_point"][0], [0, 0, apex_height], atol=1e-12)


def test_sphere_on_a_shared_edge_is_one_contact():
    R = 0.01
    verts = np.array([[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]])
    tri = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    dem = {"gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.5,
           "contact": {"law": "linear", "stiffness": 1e5, "restitution": 0.3},
           "spheres": [sphere(R, (0.01, 0.01, R))]}
    s = solver(dem, 1e-3, (verts, tri), contacts_output=True)
    for _ in range(200):
        s.advance(None)
    assert len(s.facet_contacts()["contact_facet"]) == 1
    assert -s.vertex_force_last[:, 2].sum() == pytest.approx(float(s.state["mass"][0] * 9.81), rel=1e-6)


def test_fast_sphere_does_not_pass_through_a_single_facet():
    R, v = 0.005, 10.0
    m = 4 / 3 * math.pi * R ** 3 * 2600
    k = m * (v / (1.6 * R)) ** 2  # the centre would go 1.6 R deep: through the plane of the facet
    # 1.6 R deep is far beyond any law's range, and the guard would stop it there: what is tested is the facet
    # contact's geometry alone
    dem = {"gravity": [0.0, 0.0, -9.81], "dt_safety": 0.05,
           "contact": {"law": "linear", "stiffness": k, "restitution": 0.9},
           "spheres": [sphere(R, (0.0, 0.0, R + 0.001), velocity=(0, 0, -v))], "guard": {"enabled": False}}
    verts = np.array([[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.0, 0.05, 0.0]])
    s = solver(dem, 1e-4, (verts, np.array([[0, 1, 2]], dtype=np.int64)))
    lowest = np.inf
    for _ in range(200):
        s.advance(None)
        lowest = min(lowest, s.state["pos"][0, 2])
    assert lowest < 0.0, "the centre crossed the facet's plane"
    assert s.state["pos"][0, 2] > R and s.state["vel"][0, 2] > 0.0
