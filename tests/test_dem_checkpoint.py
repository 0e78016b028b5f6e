"""DEM checkpoint/restore: a repeated window is bit-identical, in memory and through an .npz file."""
import numpy as np
import pytest

from dem_helpers import plate, solver
from dem_solver.solver import STATE

SCENE = {
    "gravity": [0.0, 0.0, -9.81], "cundall_damping": 0.1,
    "contact": {"law": "linear", "stiffness": 2e4, "tangential_stiffness": 5e3, "restitution": 0.5,
                "friction": 0.5, "rolling_friction": 0.05},
    "generate": [{"lo": [0.0, 0.0, 0.0], "hi": [0.1, 0.1, 0.12], "count": 120, "radius_min": 0.004,
                  "radius_max": 0.006, "material": "default", "seed": 3, "velocity": [0.3, 0.0, -0.5]}],
    "materials": [{"name": "default", "density": 2600.0}],
    "walls": [{"point": [0.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0]},
              {"point": [0.1, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]}],
}
WINDOW = 2e-3


def make():
    return solver(SCENE, WINDOW, facets=plate(6, 6, (-0.01, -0.01), (0.11, 0.11)))


def state_of(s):
    return {k: np.array(s.state[k], copy=True) for k in STATE}


def assert_identical(a, b):
    for key in STATE:
        assert a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key]), key


def test_repeated_window_from_memory_checkpoint_is_bit_identical():
    s = make()
    for _ in range(30):
        s.advance(None)
    assert len(s.state["hist_ss"]) and np.abs(s.state["hist_ss"]).max() > 0, "friction history is exercised"
    s.checkpoint()
    for _ in range(5):
        s.advance(None)
    first = state_of(s)
    s.restore()
    assert s.steps == 30 * s.steps_per_window
    for _ in range(5):
        s.advance(None)
    assert_identical(first, state_of(s))
    assert not np.array_equal(first["pos"], s.memory_checkpoint["pos"])


def test_checkpoint_file_restores_into_a_fresh_solver(tmp_path):
    s = make()
    for _ in range(30):
        s.advance(None)
    path = tmp_path / "dem.npz"
    s.checkpoint(str(path))
    u = np.zeros((49, 3))
    u[:, 2] = -1e-5
    s.advance(u)
    s.advance(None)
    fresh = make()
    fresh.restore(str(path))
    fresh.advance(u)
    fresh.advance(None)
    assert_identical(state_of(s), state_of(fresh))
    assert np.load(path, allow_pickle=False)["pos"].shape == s.state["pos"].shape


def test_restore_rejects_a_foreign_file(tmp_path):
    s = make()
    path = tmp_path / "other.npz"
    np.savez(path, pos=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="not a DEM checkpoint"):
        s.restore(str(path))
    with pytest.raises(ValueError, match="no checkpoint"):
        s.restore()


def test_the_checkpoint_holds_every_array_of_the_state_and_no_other():
    """STATE is read off the sphere stepper's records (records.py): an array added to the state but to no record,
    or to a record's state but never set up, fails here rather than going missing from checkpoints."""
    assert sorted(make().state) == sorted(STATE)
