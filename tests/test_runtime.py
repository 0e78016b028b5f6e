"""The solvers' runtime: one work thread for every command, the threading layer and thread count they report,
only the kernels a scene calls for, and `cosim warmup`."""
import os
import subprocess
import sys
import threading

import pytest

from conftest import CONFIGS, read_summary, run_cli
from cosim_common import kernel_cache
from cosim_common.threads import LAYER_PRIORITY
from cosim_common.transport import WorkThread

DEM_ONLY = """
[run]
end_time = 0.01
[coupling]
window = 0.005
[dem]
gravity = [0.0, 0.0, -9.81]
[dem.contact]
law = "linear"
stiffness = 1e4
restitution = 0.5
[[dem.walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[[dem.spheres]]
radius = 0.01
density = 2600.0
position = [0.0, 0.0, 0.0105]
"""


def test_every_job_runs_on_the_one_work_thread_and_its_errors_reach_the_caller():
    worker = WorkThread("test-work")
    idents = [worker.call(threading.get_ident) for _ in range(5)]
    assert len(set(idents)) == 1 and idents[0] != threading.get_ident()
    with pytest.raises(ZeroDivisionError):
        worker.call(lambda: 1 / 0)
    assert worker.call(threading.get_ident) == idents[0]


def _layer_works(layer: str) -> bool:
    """Whether numba can start this layer here (tbb needs the TBB library, omp an OpenMP runtime)."""
    probe = ("import numba; numba.get_num_threads(); print(numba.threading_layer())")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          env={**os.environ, "NUMBA_THREADING_LAYER": layer})
    return done.returncode == 0 and done.stdout.strip() == layer


@pytest.mark.parametrize("layer", ["omp", "tbb", "workqueue", None])
def test_the_dem_reports_the_threading_layer_in_use(write_scene, tmp_path, layer):
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    if layer is not None:
        if not _layer_works(layer):
            pytest.skip(f"numba's {layer} layer is not available here")
        env["NUMBA_THREADING_LAYER"] = layer
    out = tmp_path / "out"
    done = subprocess.run(["cosim", "run", str(write_scene(DEM_ONLY)), "--out", str(out), "--threads", "1",
                           "--quiet", "--no-plots"], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    threading_used = read_summary(out)["dem"]["threading"]
    # a layer asked for is the one used; without one, the first of the DEM's order that runs here, omp wherever
    # it can (TBB's start-up per parallel region costs 10-60 times omp's)
    expected = layer or next(name for name in LAYER_PRIORITY.split() if _layer_works(name))
    assert threading_used["layer"] == expected
    # the count belongs to the thread that sets it: the work thread that runs the kernels reports it
    assert threading_used["threads"] == 1
    assert threading_used["kernels"] == "serial"
    log = (out / "logs" / "dem.log").read_text()
    assert f"numba threading layer {expected}, 1 threads" in log


KERNELS_USED = """
import os, shutil, sys
import dem_solver  # sets NUMBA_CACHE_DIR to the sources' cache
from pathlib import Path
# A copy of the cache without the engine, the serial-or-parallel switches and any parallel kernel: these are
# compiled anew, loading what they call from the cache, so the dispatchers below hold exactly the loops this
# scene's engine calls.
copy = Path(sys.argv[3])
shutil.copytree(os.environ["NUMBA_CACHE_DIR"], copy, dirs_exist_ok=True)
anew = ("advance_window-", "sphere_phases.sphere_pass-", "sphere_sphere.pair_forces-", "_parallel-")
for path in copy.rglob("*"):
    if any(part in path.name for part in anew):
        path.unlink()
os.environ["NUMBA_CACHE_DIR"] = str(copy)
from cosim_common.scene import DemSpec, build
from dem_solver import engine, poly_phases, sphere_phases, wear
from dem_solver.contacts import sphere_bond, sphere_sphere
from dem_solver.warmup import _stand_in_section, compile_for
spec = build(DemSpec, _stand_in_section(int(sys.argv[1] == "polyhedra"), int(sys.argv[2])), "dem")
compile_for(spec, True)
# the types the kernels of wear, bonds and loads were compiled for, in their effect's argument
effect_types = {str(sig[position]) for kernel, position in ((wear.sphere_rows, 5), (wear.polyhedron_rows, 0),
                                                            (sphere_bond.bond_forces, 4), (sphere_bond.gather, 0),
                                                            (engine._add_loads, 0))
                for sig in kernel.signatures}
print(len(engine.advance_window.signatures), len(sphere_phases.sphere_pass_parallel.signatures),
      len(sphere_sphere.pair_forces.signatures), len(sphere_sphere._pair_forces_parallel.signatures),
      len(poly_phases.contact_rows.signatures), len(sphere_phases.rebuild_lists.signatures),
      "+".join(sorted(effect_types)))
"""


@pytest.mark.parametrize("kind, spheres, expected", [("spheres", 2, "1 0 1 0 0 1 none"),
                                                     ("polyhedra", 0, "1 0 0 0 1 0 none")])
def test_a_scene_compiles_only_the_kernels_it_calls(tmp_path, kind, spheres, expected):
    """Small scenes: serial kernels only (no parallel loop compiled nor started); spheres alone: no polyhedron
    kernel; polyhedra without spheres: no sphere kernels at all; a scene without wear, bonds and loads: their
    kernels compiled for None only, which leaves nothing of them. One window loop (the engine's) for both."""
    done = subprocess.run([sys.executable, "-c", KERNELS_USED, kind, str(spheres), str(tmp_path / "cache")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-7:] == expected.split()


def test_a_compiled_variant_is_marked_for_these_sources_in_this_place_only(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not kernel_cache.is_compiled("dem-spheres-serial")
    kernel_cache.mark_compiled("dem-spheres-serial")
    assert kernel_cache.is_compiled("dem-spheres-serial")
    assert not kernel_cache.is_compiled("dem-spheres-parallel")
    monkeypatch.setattr(kernel_cache, "ROOT", tmp_path / "elsewhere")
    assert not kernel_cache.is_compiled("dem-spheres-serial")
    monkeypatch.undo()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernel_cache, "source_hash", lambda: "other-sources")
    assert not kernel_cache.is_compiled("dem-spheres-serial")


def test_warmup_then_a_run_compiles_nothing(tmp_path):
    scene = CONFIGS / "sphere_on_plate.toml"
    warm = run_cli("cosim", "warmup", str(scene))
    assert warm.returncode == 0, warm.stderr
    assert "dem-spheres-serial: " in warm.stdout and "fem-assembly: " in warm.stdout
    out = tmp_path / "out"
    done = run_cli("cosim", "run", str(scene), "--out", str(out), "--no-plots", "--set", "run.end_time=0.01")
    assert done.returncode == 0, done.stderr
    assert "compiling" not in done.stderr
    assert read_summary(out)["dem"]["compile_time_s"] == 0.0


def test_the_compile_of_an_inflow_scene_starts_with_no_sphere_in_it():
    """configs/chute.toml: the stand-in's one tiny step comes before the inflow's first sphere is due, so every
    kernel meets an empty particle set on the FE body's facets (it must not fail the run's start)."""
    from cosim.scene import load_scene
    from dem_solver.solver import DemSolver
    from dem_solver.warmup import STAND_IN_WINDOW, compile_for, stand_in_facets
    scene = load_scene(CONFIGS / "chute.toml", ["dem.generate.0.count=20"])
    compile_for(scene.dem, fe_body=True)        # raises where a kernel fails on the empty set
    solver = DemSolver(scene.dem, stand_in_facets(scene.dem, True), STAND_IN_WINDOW)
    solver.advance(None)
    assert len(solver.state["pos"]) == 0


def test_the_fe_process_gets_one_blas_thread_for_superlu_unless_the_user_chose(monkeypatch):
    from cosim.processes import fem_threads
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    assert fem_threads("superlu", None) == 1
    assert fem_threads("superlu", 2) == 2
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    assert fem_threads("superlu", None) is None
