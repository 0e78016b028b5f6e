"""The neighbour lists: every pair within reach and no other (against a k-d tree), sorted, and the same list
however it is built: one sweep on one thread, the threads' shares closed up, or the threads counting first
where a share overflows (a previous list far shorter than this one)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from dem_helpers import plate
from dem_solver import collider, sphere_phases


# Enough spheres for runs of ~100 (collider.sphere_runs): a share sized from no previous list then holds
# fewer rows than a run has.
def dense_bed(n=50000, seed=4):
    """A box of polydisperse spheres packed so tightly that they overlap: many partners each."""
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.002, 0.004, n)
    side = (n * 4.0 / 3.0 * np.pi * np.mean(radius ** 3) / 1.5) ** (1.0 / 3.0)
    pos = rng.uniform(0.0, side, (n, 3)) - [side / 2, side / 2, 0.0]
    return pos, radius


def reference_pairs(pos, radius, skin):
    reach = 2.0 * radius.max() + skin
    pairs = cKDTree(pos).query_pairs(reach, output_type="ndarray")
    i, j = pairs.min(axis=1), pairs.max(axis=1)
    keep = np.linalg.norm(pos[i] - pos[j], axis=1) < radius[i] + radius[j] + skin
    order = np.lexsort((j[keep], i[keep]))
    return i[keep][order], j[keep][order]


@pytest.mark.parametrize("expected", ["exact", "none"])
def test_pairs_are_those_within_reach_whoever_builds_them(expected):
    pos, radius = dense_bed()
    skin = 0.0005
    want_i, want_j = reference_pairs(pos, radius, skin)
    assert len(want_i) > 3 * len(pos)  # more than a share sized from no previous list holds
    hint = len(want_i) if expected == "exact" else 0
    for kernels in (sphere_phases.SERIAL, sphere_phases.PARALLEL):
        pair_i, pair_j = collider.build_pairs(kernels, pos, radius, skin, hint)
        np.testing.assert_array_equal(pair_i, want_i)
        np.testing.assert_array_equal(pair_j, want_j)


@pytest.mark.parametrize("expected", ["exact", "none"])
def test_facet_candidates_are_the_same_whoever_builds_them(expected):
    rng = np.random.default_rng(9)
    radius = rng.uniform(0.002, 0.004, 1500)
    # a layer on the plate, partly behind it: several facets a sphere
    pos = np.column_stack([rng.uniform(-0.055, 0.055, (1500, 2)), rng.uniform(-0.002, 0.004, 1500)])
    verts, tri = plate(12, 12, (-0.06, -0.06), (0.06, 0.06))
    depth, skin = 0.008, 0.0005
    start, found = collider.build_facet_candidates(sphere_phases.SERIAL, pos, radius, verts, tri, depth, skin, 0)
    assert start[-1] > 3 * len(pos)
    hint = int(start[-1]) if expected == "exact" else 0
    p_start, p_found = collider.build_facet_candidates(sphere_phases.PARALLEL, pos, radius, verts, tri, depth, skin, hint)
    np.testing.assert_array_equal(p_start, start)
    np.testing.assert_array_equal(p_found, found)
    touching = pos[:, 2] < radius
    assert touching.sum() > 1000 and np.all(np.diff(start)[touching] > 0)
