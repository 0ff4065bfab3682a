"""Issue #26 on the ladder's small rung (the 40 962-vertex icosphere): the internal relabelling
is invisible, the marcher's memory is what the docs state, nothing is timed."""

import numpy as np
import pytest

from fmm import MeshMarcher, _mesh_table
from validation.ladder import rung


@pytest.fixture(scope="module")
def sphere():
    return rung("sphere-41k")


def test_relabelled_vertices_give_the_relabelled_distances_exactly(sphere):
    v, f = sphere
    rng = np.random.default_rng(3)
    perm = rng.permutation(len(v))  # new vertex i is old vertex perm[i]
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(v))
    d = MeshMarcher(v, f).distance(17)
    d_relabelled = MeshMarcher(v[perm], inverse[f]).distance(int(inverse[17]))
    # the internal order follows the positions (a Morton curve), not the labels: bitwise equal
    np.testing.assert_array_equal(d_relabelled, d[perm])


def test_the_internal_order_is_a_morton_curve_of_the_positions(sphere):
    v, _ = sphere
    order, rank = _mesh_table.locality_order(v)
    assert sorted(order.tolist()) == list(range(len(v)))
    np.testing.assert_array_equal(rank[order], np.arange(len(v)))
    # consecutive labels are close in space: the mean step is a few edge lengths (a random order
    # would step about the sphere's radius, 1)
    step = np.linalg.norm(np.diff(v[order], axis=0), axis=1)
    assert np.median(step) < 0.05


def test_a_marcher_holds_the_bytes_the_docs_state(sphere):
    v, f = sphere
    marcher = MeshMarcher(v, f)
    wide = marcher.nbytes / len(v)
    compact = MeshMarcher(v, f, stencil="compact").nbytes / len(v)
    # docs/library/mesh.md: 525 B a vertex; 533 B with the int64 relabelling before (so the
    # bound fails if order/rank go back to int64)
    assert 515 < wide < 530
    assert 275 < compact < 290  # 285 B
