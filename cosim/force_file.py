"""One-way from a force file (`fem-solver solve`): the scene's FE body loaded by the forces in a CSV.

It is the master's job without a DEM: the mapping (cosim.mapping) takes the forces to the FE body, built in this
process, so that a user can load the FE body with forces from any source, as in the seed. The command line is
the FE solver's (fem_solver/cli.py), which this module plugs into (`command`, the entry point `solve` of the
group fem_solver.commands in pyproject.toml).
"""
from __future__ import annotations

import json
import shutil
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from cosim_common.scene import FemSpec, SceneError, build
from fem_solver import preflight as fem_preflight

from .mapping import FootprintMapping, MappingError, PointLoads
from .results import json_safe
from .scene import apply_override, parse_override, resolve_paths


def command(args) -> int:
    """`fem-solver solve` with its parsed arguments: runs it and prints its line, or its error."""
    try:
        summary = run(args.scene, args.forces, args.out, args.overrides, args.tolerance, args.overwrite)
    except OneWayError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        fem = summary["fem"]
        print(f"{summary['out']}: {fem['dofs']} DOF P{fem['order']}, {summary['coupling']['loaded_points']} loads, "
              f"max displacement {fem['max_displacement']:.4g} m, max von Mises {fem['max_von_mises']:.4g} Pa "
              f"(mesh-dependent under point loads)")
    return 0


class OneWayError(ValueError):
    """A user error of `fem-solver solve`; one line."""


def load_fem_spec(scene_path: str | Path, overrides: list[str]) -> FemSpec:
    path = Path(scene_path)
    if not path.is_file():
        raise OneWayError(f"scene file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise OneWayError(f"{path}: not valid TOML: {exc}") from None
    try:
        for text in overrides:
            keys, value = parse_override(text)
            if keys[0] != "fem":
                raise SceneError(f"--set {text!r}: fem-solver solve uses only the [fem] section")
            apply_override(data, keys, value)
        if "fem" not in data:
            raise SceneError(f"{path} has no [fem] section")
        resolve_paths(data, path.parent)
        spec = build(FemSpec, data["fem"], "fem")
        spec.check("fem")
        for text in fem_preflight.check(spec):
            print(f"warning: {text}", file=sys.stderr, flush=True)
        return spec
    except SceneError as exc:
        raise OneWayError(str(exc)) from None
    except (IndexError, ValueError, TypeError, AttributeError):
        raise OneWayError(f"--set: no such key in the scene ({', '.join(overrides)})") from None


def read_forces(csv_path: str | Path) -> dict[str, np.ndarray]:
    path = Path(csv_path)
    if not path.is_file():
        raise OneWayError(f"force file {str(path)!r} does not exist")
    lines = [(number, ln) for number, ln in enumerate(path.read_text(errors="replace").splitlines(), start=1)
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise OneWayError(f"{path}: empty force file (header x,y,z,fx,fy,fz expected)")
    header = [h.strip() for h in lines[0][1].split(",")]
    missing = [k for k in ("x", "y", "z", "fx", "fy", "fz") if k not in header]
    if missing:
        raise OneWayError(f"{path}: header must name x,y,z,fx,fy,fz (missing {','.join(missing)}; got "
                          f"{','.join(header)})")
    rows = []
    for number, line in lines[1:]:
        cells = line.split(",")
        if len(cells) != len(header):
            raise OneWayError(f"{path}: line {number} has {len(cells)} values, the header {len(header)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise OneWayError(f"{path}: line {number} is not numeric: {line.strip()!r}") from None
    table = np.array(rows, dtype=float).reshape(-1, len(header))
    bad = np.flatnonzero(~np.all(np.isfinite(table), axis=1))
    if len(bad):
        raise OneWayError(f"{path}: non-finite value at line {lines[1 + bad[0]][0]} ({len(bad)} such rows)")
    col = {h: table[:, i] for i, h in enumerate(header)}
    out = {"points": np.column_stack([col["x"], col["y"], col["z"]]),
           "forces": np.column_stack([col["fx"], col["fy"], col["fz"]])}
    if "radius" in col:
        if np.any(col["radius"] < 0):
            raise OneWayError(f"{path}: radius must be >= 0")
        out["radii"] = col["radius"]
        if all(k in col for k in ("nx", "ny", "nz")):
            out["normals"] = np.column_stack([col["nx"], col["ny"], col["nz"]])
    return out


def run(scene_path, forces_path, out, overrides=(), tolerance=None, overwrite=False) -> dict:
    started = time.perf_counter()
    spec = load_fem_spec(scene_path, list(overrides))
    loads = read_forces(forces_path)
    out = Path(out) if out else Path("results") / f"{Path(scene_path).stem}-fem"
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise OneWayError(f"results directory {str(out)!r} exists; pass --overwrite to replace it")
        shutil.rmtree(out)
    try:
        body = fem_preflight.elastic_body(spec)
    except (fem_preflight.MeshError, fem_preflight.SolverUnavailable, ValueError) as exc:
        raise OneWayError(str(exc).splitlines()[0]) from None
    s = body.interface
    tol = tolerance if tolerance is not None else 1e-6 * float(np.linalg.norm(np.ptp(s.coords, axis=0)))
    # Absurd forces overflow in the checks below; the solution itself is checked for NaN/inf, and numpy's
    # warnings would only add lines to a one-line error.
    with np.errstate(over="ignore", invalid="ignore"):
        return _solve_and_write(body, loads, tol, forces_path, out, scene_path, started)


def _solve_and_write(body, loads, tol, forces_path, out, scene_path, started) -> dict:
    s = body.interface
    points, forces = loads["points"], loads["forces"]
    try:
        if "radii" in loads:
            mapping = FootprintMapping.build(s.coords, s.triangles, tol)
            fe_force = mapping.forces_to_fe(points, forces, loads["radii"], loads.get("normals"))
            conservation = mapping.conservation(points, forces, fe_force)
            name = "footprint"
        else:
            mapping = PointLoads.build(s.coords, s.triangles, tol)
            fe_force = mapping.forces_to_fe(points, forces)
            from cosim.mapping import conservation as check
            conservation = check(points, forces, s.coords, fe_force)
            name = "point"
        _, _, distance = mapping.surface.project(points) if len(points) else (None, None, np.zeros(0))
    except MappingError as exc:
        raise OneWayError(f"{forces_path}: {exc} (data rows counted from 0; --tolerance sets the limit)") from None
    try:
        body.solve_interface_load(fe_force)
    except fem_preflight.NonFiniteSolution as exc:
        raise OneWayError(f"{forces_path}: {exc}") from None
    out.mkdir(parents=True, exist_ok=True)
    body.write_vtu(out / "fe_body.vtu")
    fem = body.results()
    fem["wall_time_s"] = time.perf_counter() - started
    summary = {"scene": Path(scene_path).stem, "mode": "fem-only", "wall_time_s": time.perf_counter() - started,
               "forces_file": str(forces_path), "fem": fem,
               "coupling": {"mapping": name, "loaded_points": int(len(points)),
                            "force_total": forces.sum(axis=0).tolist(),
                            "force_conservation_error": conservation[0],
                            "moment_conservation_error": conservation[1],
                            "max_projection_distance": float(distance.max()) if len(distance) else 0.0,
                            "tolerance": tol}}
    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2, allow_nan=False))
    summary["out"] = str(out)
    return summary
