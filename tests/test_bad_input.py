"""A catalogue of malformed inputs, each run through the real commands as a user would hit it.

Every case must end with a non-zero exit, exactly one line on stderr that names the input (key path or file)
and what is wrong, no traceback, and nothing left behind: no results directory, no half-written file.
"""
import re
import socket

import meshio
import numpy as np
import pytest

from conftest import CONFIGS, run_cli

BASE = (CONFIGS / "sphere_on_plate.toml").read_text()
# A small FE block keeps the runs that get as far as starting solvers short.
SMALL = BASE.replace("divisions = [10, 10, 2]", "divisions = [3, 3, 1]")


def edit(old, new, text=BASE):
    assert old in text, old
    return text.replace(old, new, 1)


def with_file_mesh(path, extra="", text=BASE):
    """The base scene with its FE block replaced by a mesh file."""
    return re.sub(r"\[fem\.mesh\]\n.*?\n\n", f"[fem.mesh]\ntype = 'file'\npath = '{path}'\n{extra}\n", text,
                  flags=re.S)


def block_points_tets(divisions=(2, 2, 1)):
    from fem_solver.mesh import block_tets
    m = block_tets([0.3, 0.3, 0.1], list(divisions), [0.0, 0.0, -0.1])
    return m.p.T.copy(), m.t.T.copy()


def write_mesh(path, points, tets, cells=None):
    meshio.write(path, meshio.Mesh(points, cells or [("tetra", tets)]))
    return path.name


def write_stl(path, flip_one=False, flat_one=False):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
                   dtype=float) * 0.3
    quads = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    tri = [[a, b, c] for a, b, c, d in quads] + [[a, c, d] for a, b, c, d in quads]
    if flip_one:
        tri[4] = tri[4][::-1]
    if flat_one:
        pts = np.vstack([pts, (pts[0] + pts[1]) / 2])
        tri.append([0, 8, 1])
    meshio.write(path, meshio.Mesh(pts, [("triangle", np.array(tri))]), binary=True)
    return path.name


DEM_MESH = "\n[[dem.meshes]]\nfile = '{}'\nflip_normals = true\n"


SPHERE_FILE = "[[dem.sphere_files]]\nfile = '{}'\ndensity = 2600.0\n\n"


def dem_mesh_scene(name):
    return edit("[fem]", DEM_MESH.format(name) + "\n[fem]")


# ---------------------------------------------------------------- the catalogue
# id -> (files(tmp) -> scene text, expected fragments of the one-line error). Checked with `cosim check`.
def scene_cases():
    return {
        "unknown-top-level-key": (lambda d: "colour = 'red'\n" + BASE, ["unknown key 'colour'"]),
        "unknown-nested-key": (lambda d: edit("[fem.material]\n", "[fem.material]\nyoung = 1.0\n"),
                               ["unknown key 'fem.material.young'"]),
        "unknown-key-in-array-of-tables": (lambda d: edit("radius = 0.01\n", "radis = 0.01\n"),
                                           ["unknown key 'dem.spheres[0].radis'", "did you mean 'radius'"]),
        "string-for-number": (lambda d: edit("stiffness = 1.0e5", "stiffness = 'stiff'"),
                              ["dem.contact.stiffness must be a number, got 'stiff'"]),
        "boolean-for-number": (lambda d: edit("end_time = 0.4 ", "end_time = true "),
                               ["run.end_time must be a number, got True"]),
        "number-for-table": (lambda d: edit('interface = "top"', 'interface = "top"\nmaterial = 3',
                                            edit("[fem.material]\nE = 210.0e9             # Pa\nnu = 0.3\n"
                                                 "rho = 7850.0", "")), ["fem.material must be a table, got 3"]),
        "integer-expected": (lambda d: edit("order = 2", "order = 1.5"), ["fem.order must be one of 1, 2"]),
        "array-of-wrong-length": (lambda d: edit("position = [0.05, 0.05, 0.03]", "position = [0.05, 0.05]"),
                                  ["dem.spheres[0].position must have 3 entries, got 2"]),
        "negative-stiffness": (lambda d: edit("stiffness = 1.0e5", "stiffness = -1.0e5"),
                               ["dem.contact.stiffness must be > 0, got -100000"]),
        "zero-stiffness": (lambda d: edit("stiffness = 1.0e5", "stiffness = 0.0"),
                           ["dem.contact.stiffness must be > 0, got 0"]),
        "zero-density": (lambda d: edit("density = 2600.0", "density = 0.0"),
                         ["dem.spheres[0].density must be > 0, got 0"]),
        "negative-material-density": (lambda d: edit("[dem.contact]", "[[dem.materials]]\nname = 'sand'\n"
                                                     "density = -1600.0\n\n[dem.contact]"),
                                      ["dem.materials[0].density must be > 0, got -1600"]),
        "negative-fe-density": (lambda d: edit("rho = 7850.0", "rho = -7850.0"),
                                ["fem.material.rho must be > 0, got -7850"]),
        "zero-particle-radius": (lambda d: edit("radius = 0.01\n", "radius = 0.0\n"),
                                 ["dem.spheres[0].radius must be > 0, got 0"]),
        "negative-particle-radius": (lambda d: edit("radius = 0.01\n", "radius = -0.01\n"),
                                     ["dem.spheres[0].radius must be > 0, got -0.01"]),
        "zero-box-size": (lambda d: edit("size = [0.3, 0.3, 0.1]", "size = [0.3, 0.0, 0.1]"),
                          ["fem.mesh.size[1] must be > 0, got 0"]),
        "negative-box-size": (lambda d: edit("size = [0.3, 0.3, 0.1]", "size = [0.3, 0.3, -0.1]"),
                              ["fem.mesh.size[2] must be > 0, got -0.1"]),
        "generation-box-too-small": (lambda d: edit("[fem]", "[[dem.generate]]\nlo = [0, 0, 0.1]\n"
                                                    "hi = [0.3, 0.3, 0.105]\ncount = 10\nradius_min = 0.004\n"
                                                    "radius_max = 0.005\n\n[dem.materials]\n"
                                                    "\n[fem]").replace("\n[dem.materials]\n", ""),
                                     ["dem.generate[0]", "wider than a particle diameter"]),
        "zero-youngs-modulus": (lambda d: edit("E = 210.0e9", "E = 0.0"), ["fem.material.E must be > 0, got 0"]),
        "negative-youngs-modulus": (lambda d: edit("E = 210.0e9", "E = -2e11"),
                                    ["fem.material.E must be > 0, got -2e+11"]),
        "poisson-one-half": (lambda d: edit("nu = 0.3", "nu = 0.5"), ["fem.material.nu must be < 0.5, got 0.5"]),
        "poisson-above-one-half": (lambda d: edit("nu = 0.3", "nu = 0.7"),
                                   ["fem.material.nu must be < 0.5, got 0.7"]),
        "poisson-minus-one": (lambda d: edit("nu = 0.3", "nu = -1.0"), ["fem.material.nu must be > -1, got -1"]),
        "dem-poisson-one-half": (lambda d: edit("[dem.contact]", "[[dem.materials]]\nname = 'rock'\n"
                                                "density = 2600.0\nyoung = 1e9\npoisson = 0.5\n\n[dem.contact]"),
                                 ["dem.materials[0].poisson must be < 0.5, got 0.5"]),
        "dt-above-critical": (lambda d: edit("[dem]\n", "[dem]\ndt = 1.0e-3\n"),
                              ["dem.dt = 0.001 s is above the critical time step", "allow_unstable_dt"]),
        "dt-longer-than-window": (lambda d: edit("[dem]\n", "[dem]\ndt = 5.0e-3\nallow_unstable_dt = true\n"),
                                  ["dem.dt = 0.005 s is longer than coupling.window = 0.002 s"]),
        "nan-coordinate": (lambda d: edit("position = [0.05, 0.05, 0.03]", "position = [nan, 0.05, 0.03]"),
                           ["dem.spheres[0].position[0] must be a finite number, got nan"]),
        "infinite-coordinate": (lambda d: edit("position = [0.05, 0.05, 0.03]", "position = [0.05, 0.05, inf]"),
                                ["dem.spheres[0].position[2] must be a finite number, got inf"]),
        "infinite-velocity": (lambda d: edit("position = [0.05, 0.05, 0.03]",
                                             "position = [0.05, 0.05, 0.03]\nvelocity = [0, 0, -inf]"),
                              ["dem.spheres[0].velocity[2] must be a finite number, got -inf"]),
        "nan-material-constant": (lambda d: edit("E = 210.0e9", "E = nan"),
                                  ["fem.material.E must be a finite number, got nan"]),
        "overlapping-particles": (lambda d: edit("position = [0.24, 0.07, 0.05]", "position = [0.06, 0.05, 0.03]"),
                                  ["dem.spheres[0] and dem.spheres[1] overlap by 1.2 of the smaller radius",
                                   "dem.max_initial_overlap"]),
        "particle-inside-a-wall": (lambda d: edit("[fem]", "[[dem.walls]]\npoint = [0, 0, 0.035]\n"
                                                  "normal = [0, 0, 1]\n\n[fem]"),
                                   ["dem.spheres[0] starts 1.5 of its radius inside dem.walls[0]"]),
        "unknown-coupling-mode": (lambda d: edit('mode = "one-way"', 'mode = "sideways"'),
                                  ["coupling.mode must be one of 'one-way'", "got 'sideways'"]),
        "unknown-accelerator": (lambda d: BASE + "\n[coupling.accelerator]\ntype = 'anderson'\n",
                                ["coupling.accelerator.type must be one of", "got 'anderson'"]),
        "interface-newton-without-fe-body": (lambda d: BASE[:BASE.index("[fem]")] + BASE[BASE.index("[coupling]"):]
                                             + "\n[coupling.accelerator]\ntype = 'interface-newton'\n",
                                             ["coupling.accelerator.type = 'interface-newton' needs an FE body"]),
        "unknown-convergence-criterion": (lambda d: BASE + "\n[coupling.convergence]\nmeasure = 'energy'\n",
                                          ["coupling.convergence.measure must be one of", "got 'energy'"]),
        "unknown-mapping": (lambda d: edit('mapping = "vertex"', 'mapping = "nearest"'),
                            ["coupling.mapping must be one of", "got 'nearest'"]),
        "window-longer-than-run": (lambda d: edit("window = 2.0e-3", "window = 1.0"),
                                   ["coupling.window = 1 s is longer than run.end_time = 0.4 s"]),
        "fe-mesh-file-missing": (lambda d: with_file_mesh("nope.msh"),
                                 ["fem.mesh.path: mesh file", "nope.msh", "does not exist"]),
        "fe-mesh-file-not-a-mesh": (lambda d: (d / "notes.vtu").write_text("just some notes\n")
                                    and with_file_mesh("notes.vtu"), ["fem.mesh.path: cannot read mesh file",
                                                                      "notes.vtu"]),
        "fe-mesh-without-tetrahedra": (lambda d: with_file_mesh(write_mesh(
            d / "tri.vtu", *block_points_tets(), cells=[("triangle", np.array([[0, 1, 2]]))])),
            ["fem.mesh.path", "tri.vtu", "has no tetrahedra"]),
        "degenerate-tetrahedron": (lambda d: with_file_mesh(_degenerate(d / "flat.vtu")),
                                   ["fem.mesh.path", "flat.vtu", "1 degenerate (zero-volume) tetrahedra",
                                    "tetrahedron 24"]),
        "inverted-tetrahedron": (lambda d: with_file_mesh(_inverted(d / "inv.vtu")),
                                 ["fem.mesh.path", "inv.vtu", "1 inverted tetrahedra", "tetrahedron 5"]),
        "nan-in-mesh-file": (lambda d: with_file_mesh(_nan_mesh(d / "nan.vtu")),
                             ["fem.mesh.path", "nan.vtu", "node 3 has non-finite coordinates"]),
        "mesh-group-missing": (lambda d: with_file_mesh(write_mesh(d / "b.vtu", *block_points_tets()),
                                                        text=edit('interface = "top"', 'interface = "contact"')),
                               ["fem.interface: no boundary named 'contact'"]),
        "boundary-selects-nothing": (lambda d: edit("[fem.mesh]", "[[fem.boundaries]]\nname = 'face'\n"
                                                    "plane = {point = [0, 0, 5], normal = [0, 0, 1]}\n\n[fem.mesh]",
                                                    edit('interface = "top"', 'interface = "face"')),
                                     ["fem.interface: boundary 'face' selects no boundary triangle"]),
        "supports-leave-body-free": (lambda d: edit("[fem.mesh]", '[[fem.supports]]\non = "bottom"\n'
                                                    'components = ["z"]\n\n[fem.mesh]',
                                                    edit('fixed = ["bottom"]', 'fixed = []')),
                                     ["fem.fixed and fem.supports leave the body free to move",
                                      "translation x", "rotation about z"]),
        "stl-zero-area-facet": (lambda d: dem_mesh_scene(write_stl(d / "flat.stl", flat_one=True)),
                                ["dem.meshes[0].file", "flat.stl", "1 facets of zero area", "facet 12"]),
        "stl-inconsistent-orientation": (lambda d: dem_mesh_scene(write_stl(d / "flip.stl", flip_one=True)),
                                         ["dem.meshes[0].file", "flip.stl", "inconsistent orientation"]),
        "stl-missing": (lambda d: dem_mesh_scene("gone.stl"),
                        ["dem.meshes[0].file", "gone.stl", "does not exist"]),
        "stl-not-a-mesh": (lambda d: (d / "junk.stl").write_bytes(b"\x00\x01junk") and dem_mesh_scene("junk.stl"),
                           ["dem.meshes[0].file", "cannot read surface mesh file", "junk.stl"]),
        "sphere-file-missing": (lambda d: edit("[fem]", SPHERE_FILE.format("gone.csv") + "[fem]"),
                                ["dem.sphere_files[0].file", "gone.csv", "does not exist"]),
        "sphere-file-unknown-format": (lambda d: edit("[fem]", SPHERE_FILE.format("bed.xyz") + "[fem]"),
                                       ["dem.sphere_files[0].file", "bed.xyz", "none of the formats read"]),
        "sphere-file-zero-radius": (lambda d: (d / "bed.csv").write_text("x,y,z,radius\n0.1,0.1,0.1,0\n")
                                    and edit("[fem]", SPHERE_FILE.format("bed.csv") + "[fem]"),
                                    ["dem.sphere_files[0].file: sphere 0: radius must be > 0, got 0"]),
        "sphere-file-overlaps-a-listed-sphere": (
            lambda d: (d / "bed.csv").write_text("x,y,z,radius\n0.3,0.3,0.3,0.01\n0.055,0.05,0.03,0.01\n")
            and edit("[fem]", SPHERE_FILE.format("bed.csv") + "[fem]"),
            ["dem.spheres[0] and dem.sphere_files[0] sphere 1 overlap by 1.5 of the smaller radius"]),
        "drive-limit-without-motion": (
            lambda d: edit("[fem]", "[[dem.walls]]\npoint = [0.0, 0.0, 1.0]\nnormal = [0.0, 0.0, -1.0]\n"
                           "motion = { force_limit = 10.0 }\n\n[fem]"),
            ["dem.walls[0].motion.force_limit limits the body's drive: give it a motion to hold"]),
        "wall-torque-limit": (
            lambda d: edit("[fem]", "[[dem.walls]]\npoint = [0.0, 0.0, 1.0]\nnormal = [0.0, 0.0, -1.0]\n"
                           "velocity = [0.0, 0.0, -0.1]\nmotion = { torque_limit = 10.0 }\n\n[fem]"),
            ["dem.walls[0].motion.torque_limit: a wall does not turn"]),
        "drive-limit-on-a-dynamic-body": (
            lambda d: edit("[fem.mesh]", "[fem.dynamics]\nenabled = true\n\n[fem.motion]\nvelocity = [0.1, 0.0, "
                           "0.0]\nforce_limit = 100.0\n\n[fem.mesh]"),
            ["fem.motion's limits hold the body's frame", "fem.dynamics"]),
        "scene-not-toml": (lambda d: "this is [not toml\n", ["scene.toml: not valid TOML"]),
        "scene-not-text": (lambda d: "\udcff", ["scene.toml: not a text file"]),
    }


def _degenerate(path):
    points, tets = block_points_tets()
    a, b, c = tets[0, :3]
    points = np.vstack([points, (points[a] + points[b] + points[c]) / 3.0])
    return write_mesh(path, points, np.vstack([tets, [[a, b, c, len(points) - 1]]]))


def _inverted(path):
    points, tets = block_points_tets()
    tets[5, [1, 2]] = tets[5, [2, 1]]
    return write_mesh(path, points, tets)


def _nan_mesh(path):
    points, tets = block_points_tets()
    points[3, 0] = np.nan
    return write_mesh(path, points, tets)


def assert_one_line_error(proc, expected):
    err = proc.stderr.strip()
    assert proc.returncode != 0, proc.stdout
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: "), err
    for fragment in expected:
        assert fragment in err, err


def listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("case", sorted(scene_cases()))
def test_bad_scene_is_one_line_naming_the_key(tmp_path, case):
    make, expected = scene_cases()[case]
    text = make(tmp_path)
    scene = tmp_path / "scene.toml"
    if text == "\udcff":
        scene.write_bytes(b"\xff\xfe\x00binary")
    else:
        scene.write_text(text)
    before = listing(tmp_path)
    proc = run_cli("cosim", "check", str(scene), cwd=tmp_path)
    assert_one_line_error(proc, expected)
    assert listing(tmp_path) == before


# Cases hit through `cosim run`: it must stop before it makes a results directory.
@pytest.mark.parametrize("case", ["degenerate-tetrahedron", "stl-inconsistent-orientation", "overlapping-particles",
                                  "supports-leave-body-free"])
def test_bad_scene_stops_cosim_run_before_anything_is_written(tmp_path, case):
    make, expected = scene_cases()[case]
    scene = tmp_path / "scene.toml"
    scene.write_text(make(tmp_path))
    before = listing(tmp_path)
    proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "out"), "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, expected)
    assert listing(tmp_path) == before


def test_missing_scene_file(tmp_path):
    proc = run_cli("cosim", "run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert_one_line_error(proc, ["scene file", "nope.toml", "does not exist"])
    assert listing(tmp_path) == []


@pytest.mark.parametrize("override, expected", [
    ("coupling.mode", ["--set 'coupling.mode' must be KEY=VALUE"]),
    ("dem.spheres.9.radius=0.01", ["--set 'dem.spheres.9.radius=0.01': no such key in the scene"]),
    ("run.end_time.x=1", ["--set 'run.end_time.x=1': no such key in the scene"]),
    ("coupling.mdoe=one-way", ["unknown key 'coupling.mdoe'", "did you mean 'mode'"]),
    ("fem.refine=many", ["fem.refine must be an integer, got 'many'"]),
])
def test_bad_set_syntax(tmp_path, override, expected):
    scene = tmp_path / "scene.toml"
    scene.write_text(BASE)
    proc = run_cli("cosim", "check", str(scene), "--set", override, cwd=tmp_path)
    assert_one_line_error(proc, expected)


def test_dt_above_critical_is_accepted_with_a_warning_when_allowed(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(edit("[dem]\n", "[dem]\ndt = 1.0e-3\nallow_unstable_dt = true\n"))
    proc = run_cli("cosim", "check", str(scene), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "warning: dem.dt = 0.001 s is above the critical time step" in proc.stderr


def test_endpoint_in_use(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "out"), "--quiet",
                       "--bind", f"tcp://127.0.0.1:{port}", cwd=tmp_path)
    assert_one_line_error(proc, [f"cannot bind tcp://127.0.0.1:{port}", "in use"])
    assert not (tmp_path / "out").exists()


def test_malformed_endpoint(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    proc = run_cli("cosim", "run", str(scene), "--out", str(tmp_path / "out"), "--quiet", "--bind", "nowhere",
                   cwd=tmp_path)
    assert_one_line_error(proc, ["cannot bind nowhere"])
    assert not (tmp_path / "out").exists()


def test_results_directory_is_never_overwritten_silently(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    proc = run_cli("cosim", "run", str(scene), "--out", str(out), "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, ["results directory", "exists and is not empty", "--overwrite"])
    assert listing(out) == ["keep.txt"]


# ---------------------------------------------------------------- force files (`fem-solver solve --forces`)
FORCE_CASES = {
    "missing-columns": ("x,y,z,fx\n0.1,0.1,0,1\n", ["f.csv", "missing fy,fz"]),
    "text-in-numbers": ("x,y,z,fx,fy,fz\n0.1,0.1,0,0,0,-1\n0.1,0.2,0,0,0,heavy\n",
                        ["f.csv", "line 3 is not numeric"]),
    "ragged-row": ("x,y,z,fx,fy,fz\n0.1,0.1,0,0,0\n", ["f.csv", "line 2 has 5 values, the header 6"]),
    "nan-force": ("x,y,z,fx,fy,fz\n0.1,0.1,0,0,0,nan\n", ["f.csv", "non-finite value at line 2"]),
    "point-far-off-the-surface": ("x,y,z,fx,fy,fz\n0.1,0.1,0,0,0,-1\n0.1,0.1,0.02,0,0,-1\n",
                                  ["f.csv", "point 1", "0.02 m"]),
    "empty-file": ("", ["f.csv", "empty force file"]),
    "negative-footprint-radius": ("x,y,z,fx,fy,fz,radius\n0.1,0.1,0,0,0,-1,-0.01\n", ["f.csv", "radius must be >= 0"]),
}


@pytest.mark.parametrize("case", sorted(FORCE_CASES))
def test_bad_force_file(tmp_path, case):
    text, expected = FORCE_CASES[case]
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    (tmp_path / "f.csv").write_text(text)
    before = listing(tmp_path)
    proc = run_cli("fem-solver", "solve", str(scene), "--forces", str(tmp_path / "f.csv"),
                   "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert_one_line_error(proc, expected)
    assert listing(tmp_path) == before


def test_missing_force_file_and_bad_fem_scene(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    proc = run_cli("fem-solver", "solve", str(scene), "--forces", str(tmp_path / "gone.csv"),
                   "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert_one_line_error(proc, ["force file", "gone.csv", "does not exist"])
    scene.write_text(with_file_mesh(_inverted(tmp_path / "inv.vtu"), text=SMALL))
    (tmp_path / "f.csv").write_text("x,y,z,fx,fy,fz\n0.1,0.1,0,0,0,-1\n")
    proc = run_cli("fem-solver", "solve", str(scene), "--forces", str(tmp_path / "f.csv"),
                   "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert_one_line_error(proc, ["fem.mesh.path", "inv.vtu", "inverted"])
    assert not (tmp_path / "out").exists()
