"""The DEM process's commands with a real `dem-solver` process: checkpoint/restore, a kinematic indenter,
per-contact facet output (the `footprint` mapping's input)."""
import math

import numpy as np
import pytest

from cosim import processes
from cosim_common.transport import MasterTransport, SolverFault
from dem_helpers import plate, sphere

R = 0.01
K = 1e5
SPEED = 0.05
WINDOW = 1e-3
DEM = {"gravity": [0.0, 0.0, 0.0],
       "contact": {"law": "linear", "stiffness": K, "restitution": 0.5, "friction": 0.3},
       "spheres": [sphere(R, (0.105, 0.095, R + 2e-4), velocity=(0.0, 0.0, -SPEED), kinematic=True,
                          group="indenter")]}


@pytest.fixture
def dem(tmp_path):
    transport = MasterTransport()
    proc = processes.start_solver("dem", transport.endpoint, tmp_path / "dem.log", 1)
    transport.watch_process("dem", proc)
    try:
        transport.accept(["dem"], timeout=60)
        yield transport
    finally:
        try:
            transport.send("dem", "shutdown")
        except SolverFault:
            pass
        processes.stop({"dem": proc})
        transport.close()


def init(dem, contacts_output=True):
    verts, tri = plate(10, 10, (0.0, 0.0), (0.2, 0.2))
    return dem.request("dem", "init", {"dem": DEM, "window": WINDOW, "contacts_output": contacts_output},
                       {"facet_vertices": verts, "facet_triangles": tri}).fields


def test_indenter_moves_at_its_speed_and_reports_one_hertz_footprint(dem):
    info = init(dem)
    for _ in range(10):
        reply = dem.request("dem", "advance", {})
    # the last step's forces are those at the start of that step
    overlap = SPEED * (reply.fields["time"] - info["dt"]) - 2e-4
    assert overlap > 0
    force = reply["contact_force"]
    assert reply["contact_point"].shape == force.shape == reply["contact_normal"].shape == (1, 3)
    assert reply["contact_facet"].dtype == np.int64 and reply["contact_radius"].shape == (1,)
    # the indenter is not slowed by the plate: the overlap is exactly the prescribed travel
    assert math.isclose(reply["contact_radius"][0], math.sqrt(R * overlap), rel_tol=1e-9)
    assert force[0, 2] < 0 and abs(force[0, 2]) >= K * overlap * 0.999
    assert np.allclose(reply["contact_normal"][0], [0, 0, 1])
    assert np.allclose(reply["contact_point"][0], [0.105, 0.095, 0.0])
    assert np.allclose(reply["vertex_force_last"].sum(axis=0), force[0], rtol=1e-12)
    assert info["particles"] == 1


def test_checkpoint_restore_commands_repeat_a_window(dem, tmp_path):
    init(dem)
    dem.request("dem", "advance", {})
    dem.request("dem", "checkpoint", {})
    first = dem.request("dem", "advance", {})
    again = dem.request("dem", "restore", {})
    assert again.fields["steps"] == first.fields["steps"] // 2
    second = dem.request("dem", "advance", {})
    assert np.array_equal(first["vertex_force_last"], second["vertex_force_last"])
    assert np.array_equal(first["contact_force"], second["contact_force"])
    path = tmp_path / "cp" / "dem.npz"
    dem.request("dem", "checkpoint", {"path": str(path)})
    third = dem.request("dem", "advance", {})
    dem.request("dem", "restore", {"path": str(path)})
    fourth = dem.request("dem", "advance", {})
    assert third.fields["time"] == fourth.fields["time"]
    assert np.array_equal(third["contact_force"], fourth["contact_force"])


def test_contacts_are_not_sent_unless_asked(dem):
    init(dem, contacts_output=False)
    reply = dem.request("dem", "advance", {})
    assert "contact_force" not in reply.arrays


def test_output_writes_the_force_csvs(dem, tmp_path):
    init(dem)
    for _ in range(10):
        dem.request("dem", "advance", {})
    reply = dem.request("dem", "output", {"path": str(tmp_path / "dem_0003")})
    assert reply.fields["csv_files"] == ["forces_0003.csv", "facet_forces_0003.csv"]
    for name in reply.fields["csv_files"]:
        text = (tmp_path / name).read_text().splitlines()
        assert text[0] == "x,y,z,fx,fy,fz" and len(text) == 2
    row = np.loadtxt(tmp_path / "facet_forces_0003.csv", delimiter=",", skiprows=1)
    assert row[5] < 0 and abs(row[2]) < 1e-12
