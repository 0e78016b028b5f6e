"""Contact-law terms of the production DEM (DemSolver from a scene dict) against closed forms.

1. Coulomb friction of the volumetric law in the polyhedron stepper: a slab sliding on a wall decelerates at
   mu g with mu = tan(friction_angle) and stops after v0^2 / (2 mu g); on an incline (gravity tilted) it sticks
   below the friction angle and slides above it at g (sin(theta) - cos(theta) tan(phi)).
2. Rolling resistance of spheres (torque mu_r R F_n against the spin): a sphere rolling on a wall or a facet
   plate decelerates at (5/7) mu_r g; without it, it rolls on at its speed.
3. The Mindlin tangential stiffness of Hertz-Mindlin, k_t = 8 G* sqrt(R* delta): a sphere resting on a wall
   under its weight, nudged sideways, sticks and swings on its tangential spring: F_t = -k_t u, period
   2 pi sqrt(m / k_t) (no rotation) or 2 pi / sqrt(k_t (1/m + (R - delta)^2 / I)) (with rotation).

Each of them fails when the term it checks does nothing (see the docstrings).
"""
import math

import numpy as np
import pytest

from dem_helpers import plate, solver, sphere

G = 9.81

# ---------------------------------------------------------------- 1. volumetric friction of polyhedra

PHI = 0.5                                  # friction angle, mu = tan(PHI) = 0.546
KN = 1e9                                   # N/m^3
KS = 1e6                                   # N/m
SLAB = (0.04, 0.04, 0.01)                  # half sizes: a flat slab, so the friction moment never lifts an edge
RHO = 2700.0


def slab_scene(velocity=(0.0, 0.0, 0.0), gravity=(0.0, 0.0, -G), cundall=0.0):
    ax, ay, az = SLAB
    vertices = [[x, y, z] for x in (-ax, ax) for y in (-ay, ay) for z in (-az, az)]
    mass = RHO * 8 * ax * ay * az
    # resting at the depth where k_n V carries the normal part of the weight (no normal oscillation to start)
    sink = mass * -gravity[2] / (KN * 4 * ax * ay)
    return {"gravity": list(gravity), "cundall_damping": cundall, "dt_safety": 0.2,
            "materials": [{"name": "rock", "density": RHO}],
            "contact": {"law": "volumetric", "volumetric_stiffness": KN, "tangential_stiffness": KS,
                        "friction_angle": PHI},
            "polyhedra": [{"vertices": vertices, "position": [0.0, 0.0, az - sink], "velocity": list(velocity),
                           "material": "rock"}],
            "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1]}]}


def test_polyhedron_sliding_on_a_wall_decelerates_at_mu_g_and_stops_after_v0_squared_over_2_mu_g():
    """A slab sent along a wall at v0: Coulomb friction F = tan(phi) m g against the motion, so
    v(t) = v0 - mu g t until t_stop = v0 / (mu g), and the travel is v0^2 / (2 mu g) (2.3 cm here).
    Checked: v at t_stop/4, /2, 3/4 within 1% of v0, the travel within 1%, stopped afterwards.
    Without the shear force (or with another mu) it slides on (or stops elsewhere)."""
    v0 = 0.5
    mu = math.tan(PHI)
    t_stop = v0 / (mu * G)
    window = t_stop / 40
    s = solver(slab_scene(velocity=(v0, 0.0, 0.0)), window)
    assert s.poly is not None and s.p_friction
    st = s.state
    for n in range(1, 61):
        s.advance(None)
        if n in (10, 20, 30):
            t = n * window
            assert st["p_vel"][0, 0] == pytest.approx(v0 - mu * G * t, abs=0.01 * v0), f"t = {t:.4g} s"
    # 1.5 t_stop: stopped where it should (it swings on the shear spring, undamped, by mu g sqrt(m / k_s),
    # 3e-3 m/s)
    assert abs(st["p_vel"][0, 0]) < 0.01 * v0
    assert st["p_pos"][0, 0] == pytest.approx(v0 ** 2 / (2 * mu * G), rel=0.01)
    assert abs(st["p_pos"][0, 1]) < 1e-9


@pytest.mark.parametrize("above", [False, True])
def test_polyhedron_on_an_incline_sticks_below_the_friction_angle_and_slides_above_it(above):
    """Gravity tilted by theta instead of the wall, the slab released at rest.
    Above, theta = phi + 0.1: it slides with a = g (sin(theta) - cos(theta) tan(phi)) = 1.12 m/s^2; checked as
    the slope of v(t) over 0.02..0.1 s within 1% (at the start the shear spring takes ~0.7 ms to reach the
    Coulomb limit, during which the slab gains ~2e-3 m/s more than a t: the slope leaves that out).
    Below, theta = phi - 0.1: static friction holds it; it moves no more than a few elastic deflections of the
    shear spring, |x| < 4 m g sin(theta) / k_s (5e-6 m, a first swing past the limit slips a little;
    frictionless it would slide 19 mm), and comes to rest (|v| < 1e-5 m/s). Cundall damping (0.3) only there,
    where nothing slides (it would take alpha |F| off the sliding slab's net force): undamped, the suddenly
    loaded shear spring swings on at ~5e-4 m/s about the same place."""
    theta = PHI + (0.1 if above else -0.1)
    gravity = (G * math.sin(theta), 0.0, -G * math.cos(theta))
    s = solver(slab_scene(gravity=gravity, cundall=0.0 if above else 0.3), 0.005)
    times, speeds = [], []
    for _ in range(20):
        s.advance(None)
        times.append(s.time)
        speeds.append(s.state["p_vel"][0, 0])
    x, v = s.state["p_pos"][0, 0], s.state["p_vel"][0, 0]
    if above:
        a = G * (math.sin(theta) - math.cos(theta) * math.tan(PHI))
        slope = np.polyfit(times[3:], speeds[3:], 1)[0]
        assert slope == pytest.approx(a, rel=0.01)
        assert v == pytest.approx(a * s.time, abs=0.005)
    else:
        deflection = s.p_mass[0] * G * math.sin(theta) / KS
        assert abs(x) < 4 * deflection and abs(v) < 1e-5


# ---------------------------------------------------------------- 2. rolling resistance of spheres

def rolling_scene(mu_r, v0, plane):
    R, k, rho = 0.01, 1e5, 2600.0
    m = 4 / 3 * math.pi * R ** 3 * rho
    delta = m * G / k                          # resting overlap of the linear law
    dem = {"gravity": [0.0, 0.0, -G], "dt_safety": 0.2,
           "contact": {"law": "linear", "stiffness": k, "restitution": 0.5, "friction": 0.5,
                       "rolling_friction": mu_r},
           # rolling without slip from the start: the contact point (arm R - delta) at rest
           "spheres": [sphere(R, (0.0, 0.0, R - delta), rho, (v0, 0.0, 0.0),
                              angular_velocity=[0.0, v0 / (R - delta), 0.0])]}
    facets = None
    if plane == "wall":
        dem["walls"] = [{"point": [0, 0, 0], "normal": [0, 0, 1]}]
    else:
        facets = plate(4, 1, (-0.02, -0.02), (0.18, 0.02))
    return dem, facets, R


@pytest.mark.parametrize("plane", ["wall", "facet"])
def test_rolling_sphere_decelerates_at_five_sevenths_mu_r_g(plane):
    """A sphere rolling without slip, with the constant rolling-resistance torque M = mu_r R m g against its
    spin: m a = F_t and I alpha = -F_t R - M with a = R alpha and I = 2/5 m R^2 give a = -(5/7) mu_r g (the
    friction then pushes it forward at 5/7 mu_r m g, far below mu m g: it keeps rolling). Checked: v(t) at
    three times before it stops within 1% of the loss v0 - v, the travel v0 t - a t^2 / 2 within 0.5%, and
    omega R = v (rolling) within 0.01 v0 (the undamped tangential spring swings at about 5e-4 m/s). Without the torque it would not slow down at all."""
    mu_r, v0 = 0.05, 0.1
    a = 5 / 7 * mu_r * G
    dem, facets, R = rolling_scene(mu_r, v0, plane)
    t_stop = v0 / a                            # 0.29 s
    window = t_stop / 40
    s = solver(dem, window, facets)
    assert s.rolling
    st = s.state
    for n in range(1, 31):
        s.advance(None)
        if n in (10, 20, 30):
            t = s.time
            v = st["vel"][0, 0]
            assert v0 - v == pytest.approx(a * t, rel=0.01), f"t = {t:.4g} s"
            # it rolls: the contact point's slip stays the swing of the tangential spring (about 5e-4 m/s)
            assert abs(st["omega"][0, 1] * R - v) < 0.01 * v0
    t = s.time
    assert st["pos"][0, 0] == pytest.approx(v0 * t - 0.5 * a * t * t, rel=0.005)


@pytest.mark.parametrize("plane", ["wall", "facet"])
def test_rolling_sphere_without_rolling_resistance_keeps_its_speed(plane):
    """The control: rolling_friction = 0, the same sphere rolls on at v0 (within 1e-4 v0 over the same time)."""
    v0 = 0.1
    dem, facets, R = rolling_scene(0.0, v0, plane)
    s = solver(dem, 0.2 / 30, facets)
    assert not s.rolling
    for _ in range(30):
        s.advance(None)
    assert s.state["vel"][0, 0] == pytest.approx(v0, rel=1e-4)
    assert s.state["pos"][0, 0] == pytest.approx(v0 * s.time, rel=1e-4)


# ---------------------------------------------------------------- 3. Hertz-Mindlin tangential stiffness

E, NU, RHO_S, R_S = 1e7, 0.3, 2600.0, 0.01


def mindlin_sphere(g, rotation, v0=1e-3, dt=None):
    """A soft sphere resting on a rigid wall under gravity g at its Hertz overlap, moving sideways at v0."""
    m = 4 / 3 * math.pi * R_S ** 3 * RHO_S
    e_star = E / (1 - NU ** 2)                               # the wall is rigid
    g_star = E / (2 * (2 - NU) * (1 + NU))
    delta = (m * g / (4 / 3 * e_star * math.sqrt(R_S))) ** (2 / 3)
    k_t = 8 * g_star * math.sqrt(R_S * delta)
    dem = {"gravity": [0.0, 0.0, -g], "rotation": rotation, "facet_material": "rigid",
           "materials": [{"name": "soft", "density": RHO_S, "young": E, "poisson": NU}, {"name": "rigid"}],
           "contact": {"law": "hertz_mindlin", "restitution": 0.5, "friction": 0.5},
           "spheres": [sphere(R_S, (0.0, 0.0, R_S - delta), RHO_S, (v0, 0.0, 0.0), material="soft")],
           "walls": [{"point": [0, 0, 0], "normal": [0, 0, 1], "material": "rigid"}]}
    if dt is not None:
        dem["dt"] = dt
    return dem, m, delta, k_t


@pytest.mark.parametrize("g", [G, 8 * G])
def test_hertz_mindlin_tangential_force_is_k_t_times_the_tangential_displacement(g):
    """No rotation, so the contact point moves with the centre: the sticking contact's tangential force is
    F_t = -k_t (x - x_0) + const with k_t = 8 G* sqrt(R* delta), G* = E / (2 (2 - nu)(1 + nu)) (rigid wall),
    delta = (m g / (4/3 E* sqrt(R)))^(2/3). Checked: the slope of F_x against x, step by step, within 1e-4,
    and the swing's period 2 pi sqrt(m / k_t) within 1%. The two weights (delta 4x apart, k_t 2x) catch a
    stiffness that does not grow as sqrt(delta); zero k_t (no tangential spring) gives neither slope nor swing."""
    dem, m, delta, k_t = mindlin_sphere(g, rotation=False)
    period = 2 * math.pi * math.sqrt(m / k_t)
    dt = period / 400
    dem["dt"] = dt
    s = solver(dem, dt)                                    # one step per window: the force of the step's x
    assert s.friction and s.steps_per_window == 1
    st = s.state
    xs, fs, vs = [], [], []
    for _ in range(int(3.2 * period / dt)):
        xs.append(st["pos"][0, 0])
        s.advance(None)
        fs.append(st["sphere_force_last"][0, 0])
        vs.append(st["vel"][0, 0])
    xs, fs, vs = np.array(xs), np.array(fs), np.array(vs)
    # it sticks: the tangential force stays well below mu F_n, the normal force is the weight
    assert np.abs(fs).max() < 0.5 * 0.5 * m * g
    assert abs(st["sphere_force_last"][0, 2] - m * g) < 1e-3 * m * g
    slope = np.polyfit(xs, fs, 1)[0]
    # the overlap stays the resting one, so the spring is exactly linear: the slope is k_t to round-off
    assert -slope == pytest.approx(k_t, rel=1e-4)
    # the period: sign changes of v (every half period), the mean spacing of the first and the last
    down = np.nonzero(np.diff(np.sign(vs)) != 0)[0]
    assert len(down) >= 5
    measured = 2 * (down[-1] - down[0]) * dt / (len(down) - 1)
    assert measured == pytest.approx(period, rel=0.01)


def test_hertz_mindlin_sticking_sphere_swings_with_its_rotation_at_the_mindlin_frequency():
    """With rotation the contact point's slip u = x + (R - delta) theta obeys
    u'' = -k_t (1/m + (R - delta)^2 / I) u with I = 2/5 m R^2 (about 3.5 k_t / m): the period
    2 pi / sqrt(k_t (1/m + (R - delta)^2 / I)) within 1%, from the sign changes of the tangential force."""
    dem, m, delta, k_t = mindlin_sphere(G, rotation=True)
    inertia = 0.4 * m * R_S ** 2
    omega = math.sqrt(k_t * (1 / m + (R_S - delta) ** 2 / inertia))
    period = 2 * math.pi / omega
    dt = period / 400
    dem["dt"] = dt
    s = solver(dem, dt)
    fs = []
    for _ in range(int(3.2 * period / dt)):
        s.advance(None)
        fs.append(s.state["sphere_force_last"][0, 0])
    fs = np.array(fs)
    assert np.abs(fs).max() < 0.5 * 0.5 * m * G
    crossings = np.nonzero(np.diff(np.sign(fs)) != 0)[0]
    assert len(crossings) >= 5
    measured = 2 * (crossings[-1] - crossings[0]) * dt / (len(crossings) - 1)
    assert measured == pytest.approx(period, rel=0.01)
