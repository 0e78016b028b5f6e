"""A contact law is its module and its line in dem_solver.laws.LAWS: every law module in the package is
registered and declares what the table, the time step, the restitution and the scene reference ask of it, so
that no third place can creep back."""
import dataclasses
import importlib
import math
import pkgutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import CONFIGS
from cosim.scene.reference import render
from cosim_common.scene.dem import ContactSpec, MaterialSpec
from dem_solver import laws
from dem_solver.laws import columns
from dem_solver.laws.restitution import damping_for_restitution
from dem_solver.timestep import Particle

LAW_MODULES = [importlib.import_module(f"dem_solver.laws.{m.name}") for m in pkgutil.iter_modules(laws.__path__)]
DECLARED = [m for m in LAW_MODULES if hasattr(m, "NAME")]


def test_every_law_module_is_registered_once_with_its_own_id():
    assert DECLARED, "no law module found"
    assert sorted(m.__name__ for m in DECLARED) == sorted(law.__name__ for law in laws.LAWS)
    assert len({law.ID for law in laws.LAWS}) == len(laws.LAWS)
    assert len({law.NAME for law in laws.LAWS}) == len(laws.LAWS)


@pytest.mark.parametrize("law", laws.LAWS, ids=lambda law: law.NAME)
def test_a_law_declares_what_the_solver_asks_of_it(law):
    assert law.PARTICLES in ("spheres", "polyhedra") and law.DOC
    assert dataclasses.is_dataclass(law.Parameters)
    for name in ("fill", "critical_dt", "describe"):
        assert callable(getattr(law, name)), name
    if law.PARTICLES == "spheres":
        # the contact kernels and the restitution call these through the registry's dispatch
        assert callable(law.force_and_tangent_stiffness) and callable(law.unit_impact_force)
        # the energy balance's: a law without it would be given the last law's in the dispatch chain
        assert callable(law.elastic_energy)


@pytest.mark.parametrize("law", [law for law in laws.LAWS if law.PARTICLES == "spheres"], ids=lambda law: law.NAME)
def test_a_sphere_law_has_a_damping_for_every_restitution(law):
    """Fully elastic: no damping; the more a contact loses, the larger its damping."""
    assert damping_for_restitution(law.ID, 1.0) == 0.0
    dampings = [damping_for_restitution(law.ID, e) for e in (0.9, 0.5, 0.1)]
    assert 0.0 < dampings[0] < dampings[1] < dampings[2]


@pytest.mark.parametrize("law", laws.LAWS, ids=lambda law: law.NAME)
def test_a_law_has_a_finite_critical_step_that_shrinks_with_its_stiffness(law):
    """Its own table row filled from its own defaults (required keys at 1e5 of their unit), stiffened 100x."""
    def row(scale):
        own = {f.name: 1e5 * scale for f in dataclasses.fields(law.Parameters)
               if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}
        contact = ContactSpec(law=law.NAME, restitution=0.5, friction=0.3)
        steel = MaterialSpec(name="steel", young=2e11 * scale, poisson=0.3)
        r = np.zeros(columns.N_COLUMNS)
        r[columns.LAW] = law.ID
        law.fill(r, contact, law.Parameters(**own), steel, steel, damping_for_restitution)
        return r[None, :]
    kind = "polyhedron" if law.PARTICLES == "polyhedra" else "sphere"
    steel = MaterialSpec(name="steel", young=2e11, poisson=0.3)
    particle = Particle(kind, steel, 0.01, 7850.0, 0.03, 0.015, 1e-6, 3.0)
    soft = law.critical_dt(row(1.0), particle)
    assert 0.0 < soft < math.inf
    if law.NAME == "hertz_mindlin":
        particle = dataclasses.replace(particle, material=MaterialSpec(name="steel", young=2e13, poisson=0.3))
    assert law.critical_dt(row(100.0), particle) < soft


def test_the_masters_scene_check_reads_the_laws_without_loading_numba():
    """The laws' kernels are compiled on first use: numba's import would add 0.25 s to every run's start."""
    probe = ("import sys; from cosim.scene import load_scene; load_scene(sys.argv[1]); "
             "print('numba' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", probe, str(CONFIGS / "sphere_on_plate.toml")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"


def test_every_law_and_its_own_keys_are_in_the_scene_reference():
    reference = render()
    for law in laws.LAWS:
        assert f'law = "{law.NAME}"' in reference
        for f in dataclasses.fields(law.Parameters):
            assert f"`dem.contact.{f.name}`" in reference, (law.NAME, f.name)
