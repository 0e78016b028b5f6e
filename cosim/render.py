"""3D pictures of a run: snapshot.png of an output window and movie.mp4 (or movie.gif) over all of them. The FE
body coloured by a field of its own (output.render_field), the particles by their speed (spheres as spheres,
polyhedra as their faces), the DEM's facets (the FE surface, rigid meshes) and the plane walls in grey; one
camera for every frame, from the bounds of the particles and the FE body, where they meet.

Drawn off-screen by VTK through pyvista (the extra `render`): without a display VTK renders through EGL, which
needs no X server; matplotlib's 3D axes cannot hide a sphere behind another (they sort whole artists, not
pixels), so a bed of beads would not read."""
from __future__ import annotations

import argparse
import importlib.util
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim_common.scene import SceneError

from .errors import MissingExtra, RenderError

SIZE = (1280, 720)   # divisible by 16: what an H.264 encoder takes without padding
UNITS = {"von_mises": "Pa", "displacement": "m", "applied_force": "N", "reaction_force": "N", "fixed": ""}
# The camera: from above the horizontal at this elevation, turned this far about the up direction.
ELEVATION_DEG, AZIMUTH_DEG = 30.0, -55.0
MOVIE_FPS = 8
GREY = "#a0a0a0"
WALL_MARGIN = 0.05   # of the framed bounds' diagonal: how far a wall's patch reaches past them


def require() -> None:
    """The one-line error naming the extra where pyvista is not installed (looked up, not imported)."""
    if importlib.util.find_spec("pyvista") is None:
        raise MissingExtra("3D pictures (snapshot.png, movie, Result.render)", "pyvista", "render")


def in_child(what: str, results: Path, window: int, field: str, path: Path | None, size: tuple[int, int]) -> Path:
    """Draws a snapshot or the movie in a process of its own (`python -m cosim.render`): VTK without an OpenGL
    it can use (no display, no EGL) ends its process with a segmentation fault, which would take a run's
    process or a notebook's kernel with it. Returns the picture's path; its errors are one line."""
    require()
    argv = [sys.executable, "-m", "cosim.render", what, str(results), "--window", str(window), "--field", field,
            "--size", f"{size[0]}x{size[1]}"] + ([] if path is None else ["--out", str(path)])
    proc = subprocess.run(argv, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    lines = proc.stderr.strip().splitlines()
    told = lines[-1].startswith("error: ") if lines else False
    for line in lines[:-1] if told else lines:   # its notes (movie.gif), VTK's warnings
        print(line, file=sys.stderr)
    if proc.returncode == 0:
        return Path(proc.stdout.strip().splitlines()[-1])
    if told:
        raise SceneError(lines[-1][len("error: "):])
    how = (f"died of {signal.Signals(-proc.returncode).name}" if proc.returncode < 0
           else f"exited with {proc.returncode}")
    raise RenderError(f"VTK could not draw off-screen here (its process {how}): without a display it needs EGL "
                      "(Debian's libegl1 and libegl-mesa0) or OSMesa (libosmesa6)")


def pyvista():
    """pyvista set to render off-screen, or the one-line error naming the extra."""
    require()
    import pyvista as pv
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        # VTK tries an X server first and logs its failure; with none to reach it goes straight to EGL
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    pv.OFF_SCREEN = True
    return pv


@dataclass
class Frame:
    """What one output window shows, as pyvista data sets (None: not in this run or window)."""
    time: float
    fe_body: object
    spheres: object
    polyhedra: object
    facets: object
    walls: tuple[np.ndarray, np.ndarray] | None

    def focus(self) -> np.ndarray:
        """The bounds (2 x 3) the camera frames: the particles and the FE body where they meet, the facets in
        the FE body's place where it is not written yet (a one-way run writes it once loaded)."""
        tool = self.fe_body if self.fe_body is not None else self.facets
        sets = [s for s in (tool, self.spheres, self.polyhedra) if s is not None and s.n_points]
        if not sets:
            raise SceneError("nothing to draw: the output window holds no FE body, particles or facets")
        boxes = np.array([np.reshape(s.bounds, (3, 2)).T for s in sets])
        return np.array([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])


def load_frame(pv, result, window: int, field: str) -> Frame:
    def read(series):
        return None if series not in result.outputs else _or_none(lambda: result.file(series, window))

    fe = spheres = poly = facets = walls = None
    path = read("fe_body")
    if path is not None:
        grid = pv.read(path)
        if field not in grid.point_data:
            raise SceneError(f"output.render_field = '{field}': the FE body has no such field (it has "
                             f"{', '.join(grid.point_data.keys())})")
        values = np.asarray(grid.point_data[field])
        grid.point_data["shown"] = np.linalg.norm(values, axis=1) if values.ndim == 2 else values
        fe = grid.extract_surface(algorithm="dataset_surface")
    path = read("particles")
    if path is not None:
        cloud = pv.read(path)
        if cloud.n_points:
            cloud.point_data["speed"] = np.linalg.norm(cloud.point_data["velocity"], axis=1)
            cloud.point_data["diameter"] = 2.0 * np.asarray(cloud.point_data["radius"])
            spheres = cloud
    path = read("polyhedra")
    if path is not None:
        poly = pv.read(path)
        poly.point_data["speed"] = np.linalg.norm(poly.point_data["velocity"], axis=1)
    path = read("facets")
    if path is not None:
        facets = pv.read(path)
    path = read("walls")
    if path is not None:
        w = pv.read(path)
        walls = (np.asarray(w.points), np.asarray(w.point_data["normal"]))
    return Frame(float(result.windows[window]), fe, spheres, poly, facets, walls)


def _or_none(read):
    try:
        return read()
    except SceneError:
        return None


@dataclass
class View:
    """What every frame of a picture or a movie shares: the camera's bounds and up, the colour ranges."""
    bounds: np.ndarray
    up: np.ndarray
    field_range: tuple[float, float] | None
    speed_range: tuple[float, float] | None


def view_of(frames: list[Frame], gravity) -> View:
    boxes = np.array([f.focus() for f in frames])
    g = np.asarray(gravity, float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
    return View(np.array([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)]), up,
                _range([f.fe_body["shown"] for f in frames if f.fe_body is not None]),
                _range([s["speed"] for f in frames for s in (f.spheres, f.polyhedra) if s is not None], 0.0))


def _range(arrays: list[np.ndarray], low: float | None = None) -> tuple[float, float] | None:
    """The colour range of a field over every frame; `low` its fixed lower end (a speed from zero: particles at
    rest are not coloured by their rounding)."""
    values = [a for a in arrays if len(a)]
    if not values:
        return None
    lo = min(float(np.min(a)) for a in values) if low is None else low
    hi = max(float(np.max(a)) for a in values)
    return (lo, hi) if hi > lo else (lo, lo + max(abs(lo), 1.0) * 1e-12)


def draw(pv, frame: Frame, view: View, field: str, title: str, size: tuple[int, int]):
    """A plotter with the frame drawn and the shared camera set; the caller takes its picture and closes it."""
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    plotter.set_background("white")
    bar = {"vertical": True, "height": 0.6, "width": 0.05, "color": "black", "fmt": "%.3g"}
    if frame.facets is not None and frame.facets.n_cells:
        actor = plotter.add_mesh(frame.facets, color=GREY, opacity=1.0)
        # the FE body's own facets lie on its surface: pushed back, the coloured surface wins where they meet
        actor.mapper.SetResolveCoincidentTopologyToPolygonOffset()
        actor.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(2.0, 2.0)
    if frame.fe_body is not None:
        unit = UNITS.get(field, "")
        plotter.add_mesh(frame.fe_body, scalars="shown", cmap="viridis", clim=view.field_range,
                         scalar_bar_args={**bar, "title": f"{field} [{unit}]" if unit else field,
                                          "position_x": 0.9, "position_y": 0.2})
    speed_bar = {**bar, "title": "particle speed [m/s]", "position_x": 0.08, "position_y": 0.2}
    if frame.spheres is not None:
        ball = pv.Sphere(radius=0.5, theta_resolution=14, phi_resolution=10)
        beads = frame.spheres.glyph(geom=ball, scale="diameter", orient=False, factor=1.0)
        plotter.add_mesh(beads, scalars="speed", cmap="plasma", clim=view.speed_range, smooth_shading=True,
                         scalar_bar_args=speed_bar)
    if frame.polyhedra is not None and frame.polyhedra.n_cells:
        plotter.add_mesh(frame.polyhedra, scalars="speed", cmap="plasma", clim=view.speed_range,
                         show_scalar_bar=frame.spheres is None, scalar_bar_args=speed_bar)
    if frame.walls is not None:
        for point, normal in zip(*frame.walls):
            patch = _wall_patch(pv, point, normal, view.bounds)
            # seen from behind (a bin's near side) a wall is left out, its outline stays
            plotter.add_mesh(patch, color=GREY, opacity=0.6, culling="back")
            rim = patch.extract_feature_edges(boundary_edges=True, feature_edges=False, manifold_edges=False,
                                              non_manifold_edges=False)
            plotter.add_mesh(rim, color="#606060", line_width=1.5)
    plotter.add_text(f"{title}   t = {frame.time:.4g} s", font_size=10, color="black")
    _camera(plotter, view)
    return plotter


def _wall_patch(pv, point, normal, bounds: np.ndarray):
    """The plane inside the framed bounds grown to take the wall's own point (a bin's side beyond the beads)
    and a margin, facing along its normal (towards the particles)."""
    box = np.array([np.minimum(bounds[0], point), np.maximum(bounds[1], point)])
    box += np.array([[-1.0], [1.0]]) * WALL_MARGIN * float(np.linalg.norm(box[1] - box[0]))
    centre = box.mean(axis=0)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    size = 2.0 * float(np.linalg.norm(box[1] - box[0]))
    plane = pv.Plane(center=centre - np.dot(centre - point, n) * n, direction=n, i_size=size, j_size=size,
                     i_resolution=1, j_resolution=1)
    return plane.clip_box(box.T.ravel(), invert=False).extract_surface(algorithm="dataset_surface")


def _camera(plotter, view: View) -> None:
    up = view.up
    side = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    front = np.cross(side, up)
    el, az = np.radians(ELEVATION_DEG), np.radians(AZIMUTH_DEG)
    direction = np.cos(el) * (np.cos(az) * front + np.sin(az) * side) + np.sin(el) * up
    centre = view.bounds.mean(axis=0)
    plotter.camera.focal_point = centre
    plotter.camera.position = centre + direction * float(np.linalg.norm(view.bounds[1] - view.bounds[0]) + 1e-9)
    plotter.camera.up = up
    plotter.reset_camera(bounds=view.bounds.T.ravel())


def snapshot(result, window: int, field: str, path: Path, size: tuple[int, int]) -> Path:
    pv = pyvista()
    frame = load_frame(pv, result, window, field)
    plotter = draw(pv, frame, view_of([frame], result.scene.dem.gravity), field, result.scene.name, size)
    try:
        plotter.screenshot(str(path))
    finally:
        plotter.close()
    return path


def movie(result, field: str, path: Path | None, size: tuple[int, int]) -> Path:
    """movie.mp4 through imageio-ffmpeg (in the extra `render`), else an animated GIF through Pillow."""
    pv = pyvista()
    frames = [load_frame(pv, result, i, field) for i in range(len(result.windows))]
    if not frames:
        raise SceneError(f"{str(result.path)!r}: the run wrote no output files to make a movie of")
    view = view_of(frames, result.scene.dem.gravity)
    images = []
    for frame in frames:
        plotter = draw(pv, frame, view, field, result.scene.name, size)
        try:
            images.append(np.ascontiguousarray(plotter.screenshot(return_img=True)[:, :, :3]))
        finally:
            plotter.close()
    try:
        import imageio_ffmpeg
    except ImportError:
        imageio_ffmpeg = None
    if imageio_ffmpeg is not None and (path is None or path.suffix == ".mp4"):
        path = path or result.path / "movie.mp4"
        height, width = images[0].shape[:2]
        writer = imageio_ffmpeg.write_frames(str(path), (width, height), fps=MOVIE_FPS, macro_block_size=1,
                                             ffmpeg_log_level="error")
        writer.send(None)
        for image in images:
            writer.send(image)
        writer.close()
        return path
    from PIL import Image
    if path is None:
        print("note: movie.gif, not movie.mp4: no MP4 encoder (pip install imageio-ffmpeg)", file=sys.stderr)
        path = result.path / "movie.gif"
    pictures = [Image.fromarray(image).convert("P", palette=Image.Palette.ADAPTIVE) for image in images]
    pictures[0].save(path, save_all=True, append_images=pictures[1:], duration=int(1000 / MOVIE_FPS), loop=0)
    return path


def main(argv: list[str] | None = None) -> int:
    """The drawing process of in_child: the picture's path on stdout, or its error as the last line."""
    from .result import Result
    parser = argparse.ArgumentParser(prog="python -m cosim.render")
    parser.add_argument("what", choices=["snapshot", "movie"])
    parser.add_argument("results", type=Path)
    parser.add_argument("--window", type=int, default=-1)
    parser.add_argument("--field", required=True)
    parser.add_argument("--size", default=f"{SIZE[0]}x{SIZE[1]}")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    size = tuple(int(n) for n in args.size.split("x"))
    try:
        result = Result(args.results)
        if args.what == "snapshot":
            path = snapshot(result, args.window, args.field, args.out, size)
        else:
            path = movie(result, args.field, args.out, size)
    except (SceneError, MissingExtra) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
