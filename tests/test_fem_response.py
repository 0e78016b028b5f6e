"""The FE body's interface compliance (`respond`): the displacement answering an extra interface load, asked
without changing the body's state, static and under Newmark dynamics (its effective stiffness), for SuperLU
(which solves a block of loads at once) and for a back-end solving one load at a time."""
import numpy as np
import pytest

from fem_helpers import fem_spec
from fem_solver.body import ElasticBody

PLATE = {"order": 2, "fixed": ["xmin"], "interface": "top",
         "mesh": {"type": "block", "size": [0.3, 0.03, 0.01], "divisions": [6, 2, 1]},
         "material": {"E": 1e9, "nu": 0.3, "rho": 1200.0}}


def loads(body, k, seed=1):
    return np.random.default_rng(seed).normal(size=(k, len(body.interface.nodes), 3))


@pytest.mark.parametrize("dynamic", [False, True])
def test_response_is_the_difference_of_two_solves_and_leaves_the_state(dynamic):
    spec = fem_spec(**PLATE, dynamics={"enabled": dynamic})
    body = ElasticBody(spec, window=1e-3)
    base = loads(body, 1, seed=7)[0]
    u0 = body.solve_interface_load(base).copy()
    state = {k: np.array(v, copy=True) for k, v in body.state().items()}
    extra = loads(body, 3)
    response = body.interface_response(extra)
    assert response.shape == extra.shape
    for load, answer in zip(extra, response):
        u = body.solve_interface_load(base + load)
        assert np.allclose(u - u0, answer, rtol=1e-8, atol=1e-12 * np.abs(u0).max())
    body.set_state(state)
    assert np.allclose(body.solve_interface_load(base), u0)
    # reciprocity: the compliance is symmetric
    a, b = extra[0].ravel(), extra[1].ravel()
    assert a @ response[1].ravel() == pytest.approx(b @ response[0].ravel(), rel=1e-9)


def test_one_load_at_a_time_back_end_gives_the_block_answer():
    body = ElasticBody(fem_spec(**PLATE), window=1e-3)
    extra = loads(body, 2)
    block = body.interface_response(extra)
    body.system.backend.solves_blocks = False
    assert np.allclose(body.interface_response(extra), block, rtol=1e-12, atol=0.0)
