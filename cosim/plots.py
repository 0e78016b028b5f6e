"""The plots `cosim run` leaves in the results directory (PNG): contact force history, coupling convergence
per window (implicit runs), von Mises on the FE body's loaded surface, the facets' wear (dem.wear), a
specimen's stress-strain curve (dem.pack with two dem.grips). Each one
only when there is something to plot; every one is drawn from files already in the results directory."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim_common.fe_numbering import FACE_SUBTRIANGLES

from .results import read_columns


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def force_history(results: Path, title: str) -> Path | None:
    """Total facet (FE body) force and total wall force against time, from history.csv."""
    h = read_columns(results / "history.csv")
    if not h:
        return None
    facet = np.linalg.norm(np.column_stack([h[f"facet_force_{c}"] for c in "xyz"]), axis=1)
    wall = np.linalg.norm(np.column_stack([h[f"wall_force_{c}"] for c in "xyz"]), axis=1)
    if not (facet.any() or wall.any()):
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    if facet.any():
        ax.plot(h["time"], facet, lw=1.2, label="on the FE body / facets |F|")
    if wall.any():
        ax.plot(h["time"], wall, lw=1.2, label="on the walls |F|")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("contact force [N]")
    ax.set_title(f"{title}: contact force history", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, lw=0.3, alpha=0.5)
    return _save(plt, fig, results / "contact_force.png")


def convergence(results: Path, title: str, tolerance: float) -> Path | None:
    """Iterations per window and each window's final convergence measure, from convergence.csv."""
    c = read_columns(results / "convergence.csv")
    if not c:
        return None
    windows = c["window"].astype(int)
    uniq, last = np.unique(windows[::-1], return_index=True)
    last = len(windows) - 1 - last
    iterations = c["iteration"][last]
    measure = c["measure"][last]
    converged = c["converged"][last] > 0
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a1.bar(uniq, iterations, width=1.0, color=np.where(converged, "#4c72b0", "#c44e52"))
    a1.set_ylabel("iterations")
    a1.set_title(f"{title}: coupling convergence per window" + ("" if converged.all() else
                 " (red: not converged)"), fontsize=10)
    a2.semilogy(uniq, np.maximum(measure, 1e-300), ".", ms=3, color="#4c72b0", label="final measure")
    a2.semilogy(windows, np.maximum(c["measure"], 1e-300), ".", ms=1.5, color="0.6", label="every iteration")
    a2.axhline(tolerance, color="#c44e52", lw=0.8, ls="--", label="tolerance")
    a2.set_xlabel("window")
    a2.set_ylabel("convergence measure")
    a2.legend(fontsize=7)
    for ax in (a1, a2):
        ax.grid(True, lw=0.3, alpha=0.5)
    return _save(plt, fig, results / "convergence.png")


def surface_von_mises(results: Path, vtu: Path, nodes: np.ndarray, triangles: np.ndarray,
                      title: str) -> Path | None:
    """The von Mises stress on the interface surface, seen along the coordinate axis closest to its mean
    normal (for a top face: from above)."""
    import meshio
    mesh = meshio.read(vtu)
    vm = np.asarray(mesh.point_data["von_mises"])[nodes]
    points = np.asarray(mesh.points)[nodes]
    # a 6-node face drawn as its 4 straight sub-triangles
    tri = triangles if triangles.shape[1] == 3 else triangles[:, FACE_SUBTRIANGLES].reshape(-1, 3)
    a, b, c = (points[triangles[:, k]] for k in range(3))
    view = int(np.argmax(np.abs(np.cross(b - a, c - a).sum(axis=0))))
    plt, fig, ax, u, v = _surface_axes(points, view)
    shade = ax.tripcolor(points[:, u], points[:, v], tri, vm, shading="gouraud", cmap="viridis")
    fig.colorbar(shade, ax=ax, label="von Mises [Pa]", shrink=0.9)
    ax.set_title(f"{title}: von Mises on the loaded surface (seen along {'xyz'[view]}), max {vm.max():.3g} Pa",
                 fontsize=9)
    return _save(plt, fig, results / "surface_von_mises.png")


def _surface_axes(points: np.ndarray, view: int):
    """A figure of a surface seen along axis `view`, sized to its extent: (plt, fig, ax, u, v), u and v the
    axes drawn."""
    u, v = [k for k in range(3) if k != view]
    plt = _pyplot()
    extent = np.ptp(points, axis=0)
    aspect = extent[v] / extent[u] if extent[u] > 0 else 1.0
    fig, ax = plt.subplots(figsize=(7.5, max(2.2, min(7.0, 6.5 * aspect + 1.2))))
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[u]} [m]")
    ax.set_ylabel(f"{'xyz'[v]} [m]")
    return plt, fig, ax, u, v


def wear_map(results: Path, facets_vtu: Path, title: str) -> Path | None:
    """The facets' worn depth (dem.wear), seen along the coordinate axis closest to the worn facets' mean
    normal; only when something wore."""
    import meshio
    mesh = meshio.read(facets_vtu)
    if "wear_depth" not in mesh.cell_data:
        return None
    depth = np.asarray(mesh.cell_data["wear_depth"][0])
    if not np.any(depth > 0.0):
        return None
    points, tri = np.asarray(mesh.points), np.asarray(mesh.cells_dict["triangle"])
    a, b, c = (points[tri[:, k]] for k in range(3))
    normal = (np.cross(b - a, c - a) * (depth > 0.0)[:, None]).sum(axis=0)
    view = int(np.argmax(np.abs(normal)))
    plt, fig, ax, u, v = _surface_axes(points, view)
    shade = ax.tripcolor(points[:, u], points[:, v], tri, facecolors=depth, cmap="magma")
    fig.colorbar(shade, ax=ax, label="worn depth [m]", shrink=0.9)
    ax.set_title(f"{title}: Archard wear of the facets (seen along {'xyz'[view]}), deepest {depth.max():.3g} m",
                 fontsize=9)
    return _save(plt, fig, results / "wear.png")


def stress_strain(results: Path, title: str) -> Path | None:
    """The specimen's engineering stress against strain (stress_strain.csv), with its Young's modulus' line."""
    import json
    curve = read_columns(results / "stress_strain.csv")
    if not curve:
        return None
    specimen = json.loads((results / "summary.json").read_text()).get("specimen") or {}
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(curve["strain"] * 1e3, curve["stress"] / 1e6, color="tab:blue", label="specimen")
    modulus = specimen.get("young_modulus")
    if modulus:
        top = specimen["tensile_strength"]
        ax.plot([0.0, top / modulus * 1e3], [0.0, top / 1e6], "--", color="tab:gray",
                label=f"E = {modulus / 1e9:.3g} GPa")
        ax.axhline(top / 1e6, color="tab:red", lw=0.8, label=f"strength {top / 1e6:.3g} MPa")
    ax.set_xlabel("strain [1e-3]")
    ax.set_ylabel("engineering stress [MPa]")
    ax.set_title(f"{title}: tension test", fontsize=9)
    ax.legend(fontsize=8)
    return _save(plt, fig, results / "stress_strain.png")


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
