"""DEM throughput: a settled bed of spheres in a box on a facet plate (the scene of the DEM issue).

    python benchmarks/dem_spheres.py --n 8000 --steps 2000 [--threads T]

Spheres of radius 5 mm x U(0.95, 1.0), 2600 kg/m^3, linear law k_n = 5e5 N/m, k_s = 1.5e5 N/m, friction
0.546, no viscous damping, Cundall damping 0.3, dt = 7.27e-6 s, gravity -9.81 m/s^2 along z, in a
0.3 x 0.3 m box (4 walls) on a plate of 20 x 20 x 2 triangular facets, placed on a lattice of spacing 2.2 r
and settled for --settle steps (not timed), then --steps timed. Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

R = 0.005
DT = 7.27e-6


def plate(n: int, size: float, ny: int | None = None, size_y: float | None = None):
    """A flat plate at z = 0 of n x ny squares over size x size_y (square by default), two triangles each."""
    ny, size_y = ny or n, size_y or size
    xs, ys = np.linspace(0.0, size, n + 1), np.linspace(0.0, size_y, ny + 1)
    verts = np.array([[x, y, 0.0] for y in ys for x in xs])
    tri = []
    for j in range(ny):
        for i in range(n):
            a = j * (n + 1) + i
            tri += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    return verts, np.array(tri, dtype=np.int64)


def scene(n: int, seed: int, box: float) -> dict:
    rng = np.random.default_rng(seed)
    spacing = 2.2 * R
    per_row = int(box / spacing)
    spheres = []
    for k in range(n):
        layer, rest = divmod(k, per_row * per_row)
        j, i = divmod(rest, per_row)
        spheres.append({"radius": R * rng.uniform(0.95, 1.0), "material": "glass",
                        "position": [(i + 0.5) * spacing, (j + 0.5) * spacing, R * 1.1 + layer * spacing]})
    walls = [{"point": [0.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
             {"point": [box, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
             {"point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0]},
             {"point": [0.0, box, 0.0], "normal": [0.0, -1.0, 0.0]}]
    return {"dt": DT, "gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.3,
            "materials": [{"name": "glass", "density": 2600.0}], "facet_material": "glass",
            "contact": {"law": "linear", "stiffness": 5e5, "tangential_stiffness": 1.5e5, "restitution": 1.0,
                        "friction": 0.546},
            "spheres": spheres, "walls": walls}


def step_records(solver) -> tuple:
    """The records the sphere kernels take at the first step of a window in which nothing moves (the spheres,
    the run, the walls and facets where they are, the lists and the facet rows' contacts), from the solver's
    state, as engine.advance_window builds them."""
    from dem_solver import records
    from dem_solver.contacts import sphere_facet
    st = solver.state
    spheres, _, run, walls, facets, lists, contacts = solver._window_records(st["u_start"], 1, solver._kinematics(1))[:7]
    verts = solver.facets.vertices + st["u_start"]
    normals = np.empty((len(facets.tri), 3))
    sphere_facet.unit_normals(verts, facets.tri, normals)
    surface = records.Surface(verts=verts, vert_vel=np.zeros_like(verts), vert_omega=np.zeros_like(verts),
                              tri=facets.tri, facet_normal=normals, facet_mat=facets.facet_mat,
                              vf_start=facets.vf_start, vf_list=facets.vf_list, depth=facets.depth)
    planes = records.Planes(wall_point=walls.wall_point, wall_normal=walls.wall_normal, wall_vel=walls.wall_vel[0],
                            wall_mat=walls.wall_mat)
    return spheres, run, planes, surface, lists, contacts


def profile(solver, repeats: int = 200) -> dict:
    """CPU time per step of each kernel of a step, called alone on the settled state (the state moves on)."""
    from dem_solver import collider, records, sphere_energy, sphere_phases
    from dem_solver.contacts import sphere_sphere
    st, f = solver.state, solver.facets
    n = len(st["radius"])
    spheres, run, planes, surface, lists, contacts = step_records(solver)
    rows = sphere_phases.list_rows(n, lists)
    verts = surface.verts
    timings = {}

    def timed(name, call):
        call()
        t0 = time.perf_counter()
        for _ in range(repeats):
            call()
        timings[name] = 1e6 * (time.perf_counter() - t0) / repeats

    no_ext = np.zeros((0, 3))
    timed("pair_forces", lambda: sphere_sphere.pair_forces(solver.parallel, spheres, run, lists, rows))

    def sphere_pass(lists):
        blocks = sphere_phases.sphere_blocks(rows.p_start, lists.wcand_start, lists.cand_start)
        totals = records.Totals(force=np.zeros((n, 3)), torque=np.zeros((n, 3)), ext_force=no_ext, ext_torque=no_ext,
                                block_move2=np.zeros(len(blocks) - 1),
                                block_energy=np.zeros((len(blocks) - 1, sphere_energy.BLOCK_COLUMNS)))
        return lambda: sphere_phases.sphere_pass(solver.parallel, blocks, spheres, run, planes, surface, lists, rows,
                                                 contacts, totals)

    timed("sphere_pass (gather, walls, facets, integrate)", sphere_pass(lists))
    no_cand = np.zeros(n + 1, np.int64)
    timed("  of which gather + integrate only", sphere_pass(lists._replace(wcand_start=no_cand, cand_start=no_cand)))
    timings["facet candidates"] = int(st["cand_start"][-1])
    timed("list rebuild (when due)", lambda: (
        collider.build_pairs(solver.parallel, st["pos"], st["radius"], solver.skin, len(st["pair_i"])),
        collider.build_facet_candidates(solver.parallel, st["pos"], st["radius"], verts, f.triangles, solver.depth,
                                        solver.skin, len(st["cand_facet"]))))
    return timings


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=8000)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--settle", type=int, default=20000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--kernels", choices=["auto", "serial", "parallel"], default="auto",
                        help="the solver's choice (auto: by the sphere count and threads), or forced")
    parser.add_argument("--box", type=float, default=0.3, help="box side, m (scaled up for large --n runs)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true", help="also time the kernels separately")
    parser.add_argument("--settled", help="checkpoint file of the settled bed: reused if present, else written")
    args = parser.parse_args(argv)
    import dem_solver  # noqa: F401  (its thread settings must precede numba's thread start)
    import numba
    numba.set_num_threads(args.threads)
    from cosim_common.scene import DemSpec, build
    from dem_solver.shapes import FacetMesh
    from dem_solver.solver import DemSolver

    from dem_solver import sphere_phases
    forced = {"auto": None, "serial": sphere_phases.SERIAL, "parallel": sphere_phases.PARALLEL}

    def make(*solver_args):
        made = DemSolver(*solver_args)
        if args.kernels != "auto":
            made.parallel = forced[args.kernels]
        return made

    spec = build(DemSpec, scene(args.n, args.seed, args.box), "dem")
    chunk = 500
    solver = make(spec, FacetMesh.build(*plate(20, args.box)), chunk * DT)
    started = time.perf_counter()
    if args.settled and os.path.exists(args.settled):
        solver.restore(args.settled)
        solver.state["counters"][3] = 0  # neighbour lists rebuilt by the current code at the first step
    else:
        for _ in range(math.ceil(args.settle / chunk)):
            solver.advance(None)
        if args.settled:
            solver.checkpoint(args.settled)
    settle_s = time.perf_counter() - started
    rebuilds_before = int(solver.state["counters"][1])
    timed = make(spec, solver.facets, args.steps * DT)
    timed.state = solver.state
    timed.checkpoint()  # a short untimed run compiles the kernels for this state, then the state is put back
    short = make(spec, solver.facets, 10 * DT)
    short.state = timed.state
    short.advance(None)
    timed.restore()
    started, cpu_started = time.perf_counter(), time.process_time()
    timed.advance(None)
    elapsed, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    st = timed.state
    pi, pj = st["pair_i"], st["pair_j"]
    d = np.linalg.norm(st["pos"][pj] - st["pos"][pi], axis=1)
    contacts = int(np.sum(d < st["radius"][pi] + st["radius"][pj]) + np.sum(st["c_overlap"] > 0)
                   + np.sum(np.abs(st["wall_force_last"]).sum(axis=1) > 0))
    weight = float(st["mass"].sum() * 9.81)
    result = {"particle_steps_per_s": args.n * args.steps / elapsed, "n": args.n, "steps": args.steps,
              "threads": args.threads,
              "kernels": "serial" if timed.parallel is None else "parallel", "contacts": contacts, "seconds": elapsed,
              "cpu_seconds": cpu,
              "cpu_particle_steps_per_s": args.n * args.steps * args.threads / cpu, "load": os.getloadavg()[0],
              "us_per_step": 1e6 * elapsed / args.steps, "settle_s": settle_s,
              "rebuilds_timed": int(st["counters"][1]) - rebuilds_before, "pairs_listed": int(len(pi)),
              "facet_force_over_weight": float(-st["vertex_force_last"][:, 2].sum() / weight),
              "kinetic_energy": timed.kinetic_energy()}
    if args.profile:
        result["profile_us_per_step"] = profile(timed)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
