"""Combinatorics of a triangle mesh: edges, adjacency, boundary."""

import numpy as np
import scipy.sparse as sp

from ._checks import as_faces


def _as_faces_any(faces):
    array = np.asarray(faces)
    n = int(array.max()) + 1 if array.size and np.issubdtype(array.dtype, np.integer) else 1
    return as_faces(array, n)


def halfedges(faces):
    """Directed edges of every face, ``(m, 3, 2)``: ``[k, c]`` is the edge opposite corner ``c``.

    Edge ``c`` of face ``k`` runs from ``faces[k, (c + 1) % 3]`` to ``faces[k, (c + 2) % 3]``.
    """
    f = _as_faces_any(faces)
    return np.stack([f[:, [1, 2]], f[:, [2, 0]], f[:, [0, 1]]], axis=1)


def _edge_table(faces):
    """Sorted undirected edges of every face corner, their unique rows and the inverse map."""
    pairs = np.sort(halfedges(faces).reshape(-1, 2), axis=1)
    unique, inverse, counts = np.unique(pairs, axis=0, return_inverse=True, return_counts=True)
    return unique, inverse.reshape(-1), counts


def edges(faces):
    """Unique undirected edges, ``(e, 2)`` int64 with ``edges[:, 0] < edges[:, 1]``, sorted by rows."""
    return _edge_table(faces)[0]


def edge_face_counts(faces):
    """Unique edges and how many faces share each: ``(edges (e, 2), counts (e,))``.

    A count of 1 marks a boundary edge, 2 an interior manifold edge, 3 or more a non-manifold edge.
    """
    unique, _, counts = _edge_table(faces)
    return unique, counts


def boundary_edges(faces):
    """Edges used by exactly one face, ``(b, 2)`` int64, each oriented as in its face."""
    directed = halfedges(faces).reshape(-1, 2)
    _, inverse, counts = _edge_table(faces)
    return directed[counts[inverse] == 1]


def vertex_adjacency(faces, n_vertices=None):
    """Sparse symmetric vertex adjacency: ``A[i, j] = 1`` when ``i`` and ``j`` share an edge.

    Parameters
    ----------
    faces : (m, 3) int array
    n_vertices : int, optional
        Number of vertices ``n``; defaults to ``faces.max() + 1``. Vertices in no face have no
        neighbours.

    Returns
    -------
    adjacency : (n, n) scipy.sparse.csr_matrix of float64, zero diagonal
    """
    e = edges(faces)
    n = int(e.max()) + 1 if n_vertices is None else int(n_vertices)
    if n <= e.max():
        raise ValueError(f"`n_vertices` must exceed the largest face index {e.max()}; got {n}")
    rows = np.r_[e[:, 0], e[:, 1]]
    cols = np.r_[e[:, 1], e[:, 0]]
    return sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
