"""Restitution at the automatic time step whatever the point of a step at which a contact starts.

With 8 to 22 steps a contact at the default dt_safety, where in a step the contact begins used to move the
restitution by up to 30 % (e = 0.1, linear law); the rule of `dem_solver/laws/dashpot.py` removes that. Each
impact here is head-on without gravity, so the rebound over the impact speed is the restitution itself, and is
compared with the asked e.
"""
import numpy as np
import pytest

from dem_helpers import plate, solver, sphere

PHASES = 20
RESTITUTIONS = (0.1, 0.3, 0.5, 0.8, 0.95)
R = 0.01


def scene(law: str, e: float, target: str, v: float, gap: float) -> tuple[dict, object]:
    """A sphere at speed v a gap away from a wall, a facet plate or an equal sphere (then both move, v apart)."""
    contact = {"law": law, "restitution": e}
    if law == "linear":
        contact["stiffness"] = 1e5
    dem = {"gravity": [0.0, 0.0, 0.0], "contact": contact,
           "materials": [{"name": "default", "density": 2600.0, "young": 5e9, "poisson": 0.25}]}
    facets = None
    if target == "sphere":
        dem["spheres"] = [sphere(R, (0.5, 0.5, 0.5), velocity=(0, 0, v / 2)),
                          sphere(R, (0.5, 0.5, 0.5 + 2 * R + gap), velocity=(0, 0, -v / 2))]
    else:
        dem["spheres"] = [sphere(R, (0.5, 0.5, R + gap), velocity=(0, 0, -v))]
        if target == "wall":
            dem["walls"] = [{"point": [0, 0, 0], "normal": [0, 0, 1]}]
        else:
            facets = plate(2, 2)
    return dem, facets


def restitutions(law: str, e: float, target: str, v: float = 1.0) -> np.ndarray:
    """The measured restitution for arrivals spread over one step: the first touching step's overlap goes from
    almost a whole step's travel to almost none."""
    dem, facets = scene(law, e, target, v, 0.0)
    dt = solver(dem, 1.0, facets).dt  # the automatic step (no dem.dt, the default dt_safety)
    out = []
    for k in range(PHASES):
        dem, facets = scene(law, e, target, v, v * dt * (k + 0.5) / PHASES)
        s = solver(dem, 400 * dt, facets)
        assert s.dt == pytest.approx(dt, rel=1e-12)
        s.advance(None)
        vel = s.state["vel"][:, 2]
        out.append((vel[-1] - vel[0]) / v if target == "sphere" else vel[0] / v)
    return np.array(out)


@pytest.mark.parametrize("target", ["wall", "facet", "sphere"])
@pytest.mark.parametrize("law", ["linear", "hertz_mindlin"])
def test_restitution_is_the_asked_one_at_every_arrival_phase_at_the_default_step(law, target):
    # measured: the mean within 0.41 % (Hertz between spheres at e = 0.1), every phase within 1.22 % (the same)
    for e in RESTITUTIONS:
        measured = restitutions(law, e, target)
        assert measured.mean() == pytest.approx(e, rel=0.005), (e, measured)
        assert np.abs(measured / e - 1.0).max() < 0.015, (e, measured)


@pytest.mark.parametrize("speed", [0.2, 5.0])
def test_hertz_restitution_holds_at_slow_and_fast_impacts(speed):
    """The Hertz contact is shorter the faster the impact (t ~ v^-1/5), so 5 m/s has fewer steps than 1 m/s
    (measured at e = 0.1 and 5 m/s: the mean 0.82 % low, the worst phase 1.8 %)."""
    for e in RESTITUTIONS:
        measured = restitutions("hertz_mindlin", e, "wall", speed)
        assert measured.mean() == pytest.approx(e, rel=0.01), (e, measured)
        assert np.abs(measured / e - 1.0).max() < 0.02, (e, measured)
