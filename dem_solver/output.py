"""DEM result files: particles as a VTU point cloud, the facets as a triangle mesh with their forces, and
the force CSVs (header x,y,z,fx,fy,fz, SI units): one row per contact, and one per loaded facet (centroid)."""
from __future__ import annotations

import meshio
import numpy as np

from . import bonds, wear

CSV_HEADER = "x,y,z,fx,fy,fz"


def write_particles(path, state) -> None:
    n = len(state["radius"])
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    meshio.write(path, meshio.Mesh(state["pos"], cells, point_data={
        "velocity": state["vel"], "angular_velocity": state["omega"], "radius": state["radius"],
        "mass": state["mass"], "force": state["sphere_force_last"]}))


def write_walls(path, points, normals, forces) -> None:
    """Each plane wall where it is now: a point of it, its normal (towards the particles) and the contact force
    on it; a picture draws the plane from these (cosim/render.py)."""
    cells = [("vertex", np.arange(len(points), dtype=np.int64).reshape(-1, 1))]
    meshio.write(path, meshio.Mesh(np.asarray(points, float), cells, point_data={
        "normal": np.asarray(normals, float), "force": np.asarray(forces, float)}))


def write_bonds(path, state, wall_ends) -> None:
    """Each bond as a line between its spheres' centres (a bond to a wall: from the sphere's centre to its foot
    on the wall; to a facet: to its anchor; `wall_ends` the walls' and then the facets' in bond order); per line whether it holds (1) or broke (0), its normal force
    (compression positive), shear force, twisting and bending moments (on the first sphere, world axes), and its
    largest tensile and shear stresses against the strengths (zero once broken)."""
    p, s = state["bond_param"], state["bond_state"]
    pair = state["bond_pair"].copy()
    to_wall = pair[:, 1] < 0
    points = np.concatenate([state["pos"], wall_ends])
    pair[to_wall, 1] = len(state["pos"]) + np.arange(int(to_wall.sum()))
    shear = s[:, bonds.SHEAR_FORCE:bonds.SHEAR_FORCE + 3]
    bending = s[:, bonds.BENDING:bonds.BENDING + 3]
    tension = -s[:, bonds.NORMAL_FORCE] / p[:, bonds.AREA] \
        + np.linalg.norm(bending, axis=1) * p[:, bonds.RADIUS] / p[:, bonds.INERTIA]
    shear_stress = np.linalg.norm(shear, axis=1) / p[:, bonds.AREA] \
        + np.abs(s[:, bonds.TWIST]) * p[:, bonds.RADIUS] / p[:, bonds.POLAR]
    meshio.write(path, meshio.Mesh(points, [("line", pair)], cell_data={
        "intact": [state["bond_intact"].astype(float)], "normal_force": [s[:, bonds.NORMAL_FORCE]],
        "shear_force": [shear], "twisting_moment": [s[:, bonds.TWIST]], "bending_moment": [bending],
        "tensile_stress": [np.where(state["bond_intact"] == 1, tension, 0.0)],
        "shear_stress": [np.where(state["bond_intact"] == 1, shear_stress, 0.0)]}))


def write_polyhedra(path, bodies, state) -> None:
    """Each polyhedron's surface, its faces fanned into triangles; per vertex the body's velocity, per cell the
    body index and the body's contact force."""
    verts = bodies.world_vertices
    owner = np.repeat(np.arange(len(bodies.vbeg) - 1), np.diff(bodies.vbeg))
    triangles = []
    for b in range(len(bodies.vbeg) - 1):
        starts = bodies.face_start[bodies.fbeg[b] + b:bodies.fbeg[b + 1] + b + 1]
        index = bodies.face_index[bodies.ibeg[b]:bodies.ibeg[b + 1]] + bodies.vbeg[b]
        for f in range(len(starts) - 1):
            face = index[starts[f]:starts[f + 1]]
            triangles += [(face[0], face[k], face[k + 1]) for k in range(1, len(face) - 1)]
    triangles = np.array(triangles, dtype=np.int64).reshape(-1, 3)
    body = owner[triangles[:, 0]]
    rel = verts - state["p_pos"][owner]
    velocity = state["p_vel"][owner] + np.cross(state["p_omega"][owner], rel)
    meshio.write(path, meshio.Mesh(verts, [("triangle", triangles)], point_data={"velocity": velocity},
                                   cell_data={"body": [body], "force": [state["p_force_last"][body]]}))


def write_footprints(path, polygons: list[np.ndarray], forces: np.ndarray) -> None:
    """Each polyhedron-facet contact's footprint polygon (where the overlap meets the facet plane), with the
    contact's force on the facet; polygons of equal size share a cell block."""
    points = np.concatenate(polygons) if polygons else np.zeros((0, 3))
    first = np.concatenate([[0], np.cumsum([len(p) for p in polygons])])[:-1].astype(np.int64)
    cells, data = [], []
    for size in sorted({len(p) for p in polygons}):
        rows = [k for k, p in enumerate(polygons) if len(p) == size]
        kind = "triangle" if size == 3 else "quad" if size == 4 else "polygon"
        cells.append((kind, first[rows][:, None] + np.arange(size)[None, :]))
        data.append(forces[rows])
    meshio.write(path, meshio.Mesh(points, cells, cell_data={"force": data} if cells else {}))


def write_facets(path, positions, triangles, vertex_force, facet_wear=None, areas=None) -> None:
    """The facets with their vertex forces; with wear on, per facet the worn volume and depth (volume over
    area) and the energy measures (wear.py)."""
    cells = {}
    if facet_wear is not None:
        cells = {"wear_volume": [facet_wear[:, wear.VOLUME]],
                 "wear_depth": [facet_wear[:, wear.VOLUME] / np.where(areas > 0.0, areas, np.inf)],
                 "normal_force_times_slip": [facet_wear[:, wear.NORMAL_WORK]],
                 "friction_work": [facet_wear[:, wear.SHEAR_WORK]]}
    meshio.write(path, meshio.Mesh(positions, [("triangle", triangles)], point_data={"force": vertex_force},
                                   cell_data=cells))


def write_force_csvs(folder, instant: str, contacts: dict, facet_forces) -> list[str]:
    per_contact = np.hstack([contacts["contact_point"], contacts["contact_force"]])
    _, centroid, total = facet_forces
    names = [f"forces_{instant}.csv", f"facet_forces_{instant}.csv"]
    for name, rows in zip(names, (per_contact, np.hstack([centroid, total]))):
        np.savetxt(folder / name, rows.reshape(-1, 6), delimiter=",", header=CSV_HEADER, comments="", fmt="%.9e")
    return names
