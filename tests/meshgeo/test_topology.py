"""Combinatorics: edges, adjacency, boundary, defects, manifoldness, components."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meshgeo import (
    boundary_edges,
    connected_components,
    degenerate_faces,
    duplicated_faces,
    edge_face_counts,
    edges,
    halfedges,
    icosphere,
    is_manifold,
    is_watertight,
    misoriented_edges,
    non_manifold_edges,
    non_manifold_vertices,
    torus,
    unreferenced_vertices,
    vertex_adjacency,
)

TRIANGLE = np.array([[0, 1, 2]])
SQUARE = np.array([[0, 1, 2], [0, 2, 3]])  # unit square split along 0-2
TETRA = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])  # outward for the unit corner tet


def test_halfedges_and_edges_of_one_triangle():
    np.testing.assert_array_equal(halfedges(TRIANGLE), [[[1, 2], [2, 0], [0, 1]]])
    np.testing.assert_array_equal(edges(TRIANGLE), [[0, 1], [0, 2], [1, 2]])


def test_edge_face_counts_square_and_tetra():
    e, counts = edge_face_counts(SQUARE)
    np.testing.assert_array_equal(e, [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]])
    np.testing.assert_array_equal(counts, [1, 2, 1, 1, 1])
    e, counts = edge_face_counts(TETRA)
    assert len(e) == 6 and np.all(counts == 2)


def test_boundary_edges_keep_face_orientation():
    np.testing.assert_array_equal(
        sorted(map(tuple, boundary_edges(SQUARE))), [(0, 1), (1, 2), (2, 3), (3, 0)]
    )
    assert boundary_edges(TETRA).shape == (0, 2)


def test_vertex_adjacency_hand_case_and_symmetry():
    A = vertex_adjacency(SQUARE, n_vertices=5)
    expected = np.zeros((5, 5))
    for i, j in [(0, 1), (0, 2), (0, 3), (1, 2), (2, 3)]:
        expected[i, j] = expected[j, i] = 1
    np.testing.assert_array_equal(A.toarray(), expected)
    v, f = icosphere(2)
    A = vertex_adjacency(f)
    assert (A != A.T).nnz == 0 and A.diagonal().sum() == 0
    degree = np.asarray(A.sum(axis=1)).ravel()
    assert sorted(np.unique(degree)) == [5, 6]  # 12 degree-5 vertices, the rest degree 6
    assert (degree == 5).sum() == 12


def test_vertex_adjacency_ignores_self_loops_of_degenerate_faces():
    A = vertex_adjacency(np.array([[0, 0, 1], [0, 1, 2]]))
    assert A.diagonal().sum() == 0 and A.nnz == 6


def test_vertex_adjacency_errors():
    with pytest.raises(ValueError, match="`n_vertices` must exceed the largest face index 3"):
        vertex_adjacency(SQUARE, n_vertices=3)
    with pytest.raises(TypeError, match="`faces` must be an integer array"):
        vertex_adjacency(SQUARE.astype(float))
    with pytest.raises(ValueError, match=r"`faces` must have shape \(m, 3\)"):
        edges(np.array([[0, 1, 2, 3]]))


def test_defect_finders_hand_cases():
    f = np.array([[0, 1, 2], [2, 1, 0], [1, 2, 0], [0, 0, 3], [2, 3, 4]])
    np.testing.assert_array_equal(duplicated_faces(f), [1, 2])  # first of each vertex set kept
    np.testing.assert_array_equal(degenerate_faces(f), [3])
    np.testing.assert_array_equal(unreferenced_vertices(f, 7), [5, 6])
    with pytest.raises(ValueError, match=r"`faces` must index vertices 0..3"):
        unreferenced_vertices(f, 4)


def test_non_manifold_edges_counts_duplicates_once():
    fin = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])  # three faces on edge 0-1
    np.testing.assert_array_equal(non_manifold_edges(fin), [[0, 1]])
    doubled = np.array([[0, 1, 2], [2, 1, 0]])  # a duplicate, not a non-manifold edge
    assert non_manifold_edges(doubled).shape == (0, 2)


def two_tetras_sharing_a_vertex():
    return np.r_[TETRA, np.where(TETRA == 0, 0, TETRA + 3)]  # vertex 0 in both


def test_pinched_vertex_is_non_manifold():
    f = two_tetras_sharing_a_vertex()
    np.testing.assert_array_equal(non_manifold_vertices(f), [0])
    assert not is_manifold(f)
    assert is_watertight(f)  # every edge has two faces: watertight, yet not manifold
    # A cone of two fans around vertex 0 in the plane: triangles touching only at 0.
    bowtie = np.array([[0, 1, 2], [0, 3, 4]])
    np.testing.assert_array_equal(non_manifold_vertices(bowtie), [0])


def test_is_manifold_and_watertight_on_shapes_and_hand_cases():
    assert is_manifold(TRIANGLE) and not is_watertight(TRIANGLE)
    assert is_manifold(SQUARE) and not is_watertight(SQUARE)
    assert is_manifold(TETRA) and is_watertight(TETRA)
    for f in (icosphere(2)[1], torus(2.0, 0.5, 12, 8)[1]):
        assert is_manifold(f) and is_watertight(f)
    assert not is_manifold(np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))  # fin edge
    assert not is_manifold(np.array([[0, 1, 2], [2, 1, 0]]))  # duplicate
    assert not is_manifold(np.array([[0, 1, 1], [0, 1, 2]]))  # degenerate
    closed_plus_duplicate = np.r_[TETRA, TETRA[:1]]
    assert not is_watertight(closed_plus_duplicate)


def test_misoriented_edges():
    assert misoriented_edges(TETRA).shape == (0, 2)
    flipped = TETRA.copy()
    flipped[0] = flipped[0, ::-1]  # its three edges now run the same way as the neighbours'
    np.testing.assert_array_equal(misoriented_edges(flipped), [[0, 1], [0, 2], [1, 2]])


def test_connected_components_labels_and_unreferenced():
    f = np.array([[0, 1, 2], [5, 6, 7], [2, 3, 4]])
    n, labels = connected_components(f, n_vertices=9)
    assert n == 2
    np.testing.assert_array_equal(labels, [0, 0, 0, 0, 0, 1, 1, 1, -1])
    # Components are numbered by their smallest vertex, whatever the face order.
    n, labels = connected_components(np.array([[5, 6, 7], [0, 1, 2]]))
    assert n == 2
    np.testing.assert_array_equal(labels, [0, 0, 0, -1, -1, 1, 1, 1])


@settings(deadline=None, max_examples=25)
@given(st.integers(min_value=1, max_value=4), st.integers(min_value=0, max_value=2**31 - 1))
def test_connected_components_of_disjoint_copies(copies, seed):
    # k relabelled copies of a sphere are k components, each a whole copy.
    v, f = icosphere(1)
    perm = np.random.default_rng(seed).permutation(copies * len(v))
    faces = np.concatenate([perm[f + k * len(v)] for k in range(copies)])
    n, labels = connected_components(faces)
    assert n == copies
    sizes = np.bincount(labels)
    assert np.all(sizes == len(v))


def test_topology_input_errors():
    with pytest.raises(ValueError, match="`n_vertices` must exceed the largest face index 4"):
        connected_components(np.array([[0, 1, 2], [2, 3, 4]]), n_vertices=4)
    with pytest.raises(TypeError, match="`faces` must be an integer array"):
        is_manifold(np.array([[0.5, 1, 2]]))
    with pytest.raises(ValueError, match="`faces` is empty"):
        is_watertight(np.zeros((0, 3), dtype=int))
    with pytest.raises(ValueError,
                       match=r"`faces` must index vertices 0..2; found indices in \[-1, 2\]"):
        non_manifold_vertices(np.array([[-1, 1, 2]]))


@pytest.mark.parametrize("high", [10, 3_000_000], ids=["keys", "overflow-fallback"])
def test_unique_rows_matches_numpy(rng, high):
    from meshgeo.topology import _unique_rows

    rows = rng.integers(0, high, size=(200, 3))
    rows[50:60] = rows[:10]  # repeats
    expected = np.unique(rows, axis=0, return_index=True, return_inverse=True, return_counts=True)
    got = _unique_rows(rows, return_index=True, return_inverse=True, return_counts=True)
    for e, g in zip(expected, got):
        np.testing.assert_array_equal(np.reshape(e, -1), np.reshape(g, -1))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 30), m=st.integers(1, 30))
def test_components_equal_those_of_the_adjacency(seed, n, m):
    from scipy.sparse.csgraph import connected_components as csgraph_components

    rng = np.random.default_rng(seed)
    f = rng.integers(0, n, size=(m, 3))  # repeated indices (degenerate faces) included
    count, labels = connected_components(f, n)
    used = np.unique(f)
    _, raw = csgraph_components(vertex_adjacency(f, n), directed=False)
    assert count == len(np.unique(raw[used]))
    assert (labels[np.setdiff1d(np.arange(n), used)] == -1).all()
    # the same partition of the used vertices
    pairs = np.c_[labels[used], raw[used]]
    assert len(np.unique(pairs, axis=0)) == count
