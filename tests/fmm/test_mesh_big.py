"""Issue #26 on the ladder's small rung (the 40 962-vertex icosphere): the internal relabelling
is invisible, the marcher's memory is what the docs state, nothing is timed."""

import numpy as np
import pytest

from fmm import MeshMarcher, _mesh_kernels, _mesh_table
from fmm.mesh import STENCILS
from meshgeo.tolerances import ZERO_AREA_RTOL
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


def _numpy_morton_order(v):
    # the codes as numpy computed them before session 12 (cells, clip, five spreading steps)
    lo = v.min(axis=0)
    span = float(np.max(v.max(axis=0) - lo))
    top = (1 << _mesh_table.MORTON_BITS) - 1
    q = np.clip(np.floor((v - lo) * (top / span if span > 0 else 0.0)), 0, top).astype(np.uint64)

    def spread(x):
        x = x & np.uint64(0x1FFFFF)
        for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF),
                            (8, 0x100F00F00F00F00F), (4, 0x10C30C30C30C30C3),
                            (2, 0x1249249249249249)):
            x = (x | (x << np.uint64(shift))) & np.uint64(mask)
        return x

    code = spread(q[:, 0]) | (spread(q[:, 1]) << np.uint64(1)) | (spread(q[:, 2]) << np.uint64(2))
    return np.argsort(code, kind="stable")


@pytest.mark.parametrize("case", ["sphere", "cloud", "ties", "equal", "tiny", "huge"])
def test_the_morton_kernel_gives_numpys_order(sphere, case):
    rng = np.random.default_rng(7)
    v = {"sphere": sphere[0], "cloud": rng.standard_normal((3000, 3)),
         "ties": np.round(rng.random((2000, 3)), 2), "equal": np.ones((5, 3)),
         "tiny": rng.random((500, 3)) * 1e-300, "huge": rng.random((500, 3)) * 1e300}[case]
    order, rank = _mesh_table.locality_order(v)
    np.testing.assert_array_equal(order, _numpy_morton_order(v))
    np.testing.assert_array_equal(rank[order], np.arange(len(v)))


def test_the_bounds_kernel_is_numpys_extent():
    rng = np.random.default_rng(8)
    v = rng.standard_normal((1000, 3)) * [1.0, 1e-3, 1e3]
    used = rng.random(1000) < 0.3
    lo, hi = _mesh_table.vertex_bounds(v, used)
    np.testing.assert_array_equal(lo, v[used].min(axis=0))
    np.testing.assert_array_equal(hi, v[used].max(axis=0))
    lo, hi = _mesh_table.vertex_bounds(v, np.ones(0, np.bool_))  # empty: every vertex
    np.testing.assert_array_equal(hi - lo, np.ptp(v, axis=0))


def test_a_marcher_holds_the_bytes_the_docs_state(sphere):
    v, f = sphere
    marcher = MeshMarcher(v, f)
    wide = marcher.nbytes / len(v)
    compact = MeshMarcher(v, f, stencil="compact").nbytes / len(v)
    # docs/library/mesh.md: 398 B a vertex (issue #26: at most 400); 494 with the groups of two
    # entries, 525 also with a heap of n items, pos beside state, the inverse relabelling and a
    # per-thread distance buffer (so the bound fails if any comes back)
    assert 395 < wide <= 400
    assert 203 < compact < 208  # 206 B


@pytest.mark.parametrize("sources", [[17], [17, 900, 30000, 40000]])
def test_a_heap_smaller_than_the_front_grows_to_the_same_distances(sphere, sources):
    v, f = sphere
    expected = MeshMarcher(v, f).distance(sources)
    scale = float(np.ptp(v, axis=0).max())  # as the marcher does
    table, _, _, rank = _mesh_table.build_update_table(v / scale, f, STENCILS["wide"],
                                                       ZERO_AREA_RTOL)
    capacity = _mesh_kernels.heap_capacity(table)
    assert 256 <= capacity < len(v) // 20  # the front's size at first, not the mesh's
    n = len(v)
    keys = np.empty(1)  # far smaller than the front: grown inside the march
    none = np.empty(0, np.int64)
    out = np.empty(n)
    accepted, keys, bits, nodes = _mesh_kernels.march(
        table, np.empty(0), False, rank[sources], np.inf, none, np.empty(0), np.empty(n), keys,
        keys.view(np.int64), np.empty(1, np.int64), np.empty(n + 1, np.int32), rank, scale, out)
    assert accepted == n
    assert keys.shape[0] > 1 and bits.shape == keys.shape == nodes.shape
    np.testing.assert_array_equal(out, expected)
