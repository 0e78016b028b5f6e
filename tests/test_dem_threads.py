"""The DEM's answer does not depend on its thread count: a bed of spheres with friction and rolling resistance
on a facet plate, spheres on two polyhedra and on 64, 1000 steps on one thread (serial and parallel
kernels), two and three, in a process of its own (numba's thread pool is sized once, at its start)."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dem_solver.poly_phases import PARALLEL_FROM_BODIES

HERE = Path(__file__).resolve().parent

RUNS = textwrap.dedent("""
    import json, sys
    import numpy as np
    import dem_solver
    import numba
    from dem_helpers import plate, solver
    from dem_solver import sphere_phases
    from dem_solver.solver import STATE

    scenes = json.loads(sys.argv[1])
    out = sys.argv[2]
    arrays = {}
    for name, scene in scenes.items():
        for threads, kernels in ((1, sphere_phases.SERIAL), (1, sphere_phases.PARALLEL), (2, sphere_phases.PARALLEL),
                                 (3, sphere_phases.PARALLEL)):
            numba.set_num_threads(threads)
            s = solver(scene, 1e-3, facets=plate(8, 8, (-0.06, -0.06), (0.06, 0.06)))
            s.parallel = kernels   # small beds run the serial kernels by themselves
            for _ in range(10):
                s.advance(None)
            tag = f"{name}-{threads}-{'serial' if kernels is None else 'parallel'}"
            for key in STATE:
                if key in s.state:
                    arrays[f"{tag}:{key}"] = s.state[key]
    np.savez(out, **arrays)
""")

FRICTION = {"friction": 0.5, "rolling_friction": 0.05}
WALLS = [{"point": [-0.05, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
         {"point": [0.05, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
         {"point": [0.0, -0.05, 0.0], "normal": [0.0, 1.0, 0.0]},
         {"point": [0.0, 0.05, 0.0], "normal": [0.0, -1.0, 0.0]}]
# Soft springs hit hard, to load every kernel: past the stability guard's overlap, which is not what is tested
UNGUARDED = {"guard": {"enabled": False}}
BED = {
    "dt": 1e-5, "gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.1, **UNGUARDED,
    "contact": {"law": "linear", "stiffness": 2e4, "tangential_stiffness": 5e3, "restitution": 0.5, **FRICTION},
    "generate": [{"lo": [-0.05, -0.05, 0.0], "hi": [0.05, 0.05, 0.06], "count": 400, "radius_min": 0.003,
                  "radius_max": 0.0045, "seed": 5, "velocity": [0.2, -0.1, -0.8]}],
    "materials": [{"name": "default", "density": 2600.0}], "walls": WALLS,
}
HALF = 0.02
CUBE = [[x, y, z] for x in (-HALF, HALF) for y in (-HALF, HALF) for z in (-HALF, HALF)]
SAND = {"law": "linear", "stiffness": 2e4, "tangential_stiffness": 5e3, "restitution": 0.5, **FRICTION}
ON_ROCKS = {
    "dt": 1e-5, "gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.1, **UNGUARDED,
    "contact": {"law": "volumetric", "volumetric_stiffness": 1e9, "tangential_stiffness": 1e5, "friction_angle": 0.5},
    "contact_pairs": [{"materials": ["sand", "sand"], **SAND}, {"materials": ["sand", "steel"], **SAND}],
    "materials": [{"name": "rock", "density": 2700.0}, {"name": "sand", "density": 2600.0}, {"name": "steel"}],
    "facet_material": "steel",
    "polyhedra": [{"vertices": CUBE, "position": [-0.025, 0.0, HALF + 1e-4], "material": "rock"},
                  {"vertices": CUBE, "position": [0.025, 0.0, HALF + 2e-3], "material": "rock"}],
    "generate": [{"lo": [-0.05, -0.05, 0.0425], "hi": [0.05, 0.05, 0.075], "count": 250, "radius_min": 0.003,
                  "radius_max": 0.0045, "seed": 7, "material": "sand", "velocity": [0.0, 0.1, -1.5]}],
    "walls": WALLS,
}

# Enough polyhedra for the parallel kernels to share their rows among the threads (poly_phases.
# PARALLEL_FROM_BODIES): 64 cubes pressed into the plate and into each other, spheres falling onto them.
SIDE = 0.004
SMALL = [[x, y, z] for x in (-SIDE, SIDE) for y in (-SIDE, SIDE) for z in (-SIDE, SIDE)]
ROCKS = {**ON_ROCKS,
         "polyhedra": [{"vertices": SMALL, "material": "rock",
                        "position": [-0.028 + (2 * SIDE - 2e-5) * (k % 8), -0.028 + (2 * SIDE - 2e-5) * (k // 8),
                                     SIDE - 1e-4],
                        "velocity": [0.02 if k % 8 < 4 else -0.02, 0.0, 0.0]} for k in range(64)],
         "generate": [{**ON_ROCKS["generate"][0], "lo": [-0.04, -0.04, 0.012], "hi": [0.04, 0.04, 0.04],
                       "count": 120}]}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("threads") / "runs.npz"
    env = {**os.environ, "NUMBA_NUM_THREADS": "3", "PYTHONPATH": os.pathsep.join([str(HERE), str(HERE.parent)])}
    subprocess.run([sys.executable, "-c", RUNS, json.dumps({"bed": BED, "on_rocks": ON_ROCKS, "rocks": ROCKS}), str(out)],
                   check=True, env=env, timeout=900)
    with np.load(out) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("scene", ["bed", "on_rocks", "rocks"])
def test_forces_torques_and_positions_are_the_same_on_1_2_and_3_threads(runs, scene):
    reference = f"{scene}-1-serial"
    keys = [k.split(":", 1)[1] for k in runs if k.startswith(reference + ":")]
    assert {"pos", "vel", "omega", "sphere_force_last", "hist_ss", "vertex_force_last"} <= set(keys)
    # a bed that does something: spheres pressed together with their tangential springs stretched
    assert np.abs(runs[f"{reference}:hist_ss"]).max() > 0.0
    assert np.abs(runs[f"{reference}:vertex_force_last"]).sum() > 0.0
    if scene == "rocks":
        assert len(ROCKS["polyhedra"]) >= PARALLEL_FROM_BODIES
        for rows in ("hist_pp", "hist_pf", "hist_ps"):  # every kind of polyhedron row, in contact
            assert np.abs(runs[f"{reference}:{rows}"]).max() > 0.0, rows
    for other in (f"{scene}-1-parallel", f"{scene}-2-parallel", f"{scene}-3-parallel"):
        for key in keys:
            a, b = runs[f"{reference}:{key}"], runs[f"{other}:{key}"]
            assert a.shape == b.shape and np.array_equal(a, b), f"{other}: {key}"

