"""Combinatorics of a triangle mesh: edges, adjacency, boundary."""

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _csgraph_components

from ._checks import as_faces
from ._typing import IntArray


def _as_faces_any(faces):
    array = np.asarray(faces)
    n = int(array.max()) + 1 if array.size and np.issubdtype(array.dtype, np.integer) else 1
    return as_faces(array, n)


def _unique_rows(rows, return_index=False, return_inverse=False, return_counts=False):
    """``np.unique(rows, axis=0, ...)`` for non-negative int rows, through scalar keys.

    Each row becomes one int64 key in base ``rows.max() + 1``, which preserves the lexicographic
    order; falls back to ``np.unique(axis=0)`` when the key would overflow.
    """
    rows = np.asarray(rows, dtype=np.int64)
    base = int(rows.max()) + 1 if rows.size else 1
    if rows.size == 0 or base ** rows.shape[1] >= 2**63:
        return np.unique(
            rows, axis=0, return_index=return_index, return_inverse=return_inverse,
            return_counts=return_counts,
        )
    key = rows[:, 0].copy()
    for column in range(1, rows.shape[1]):
        key = key * base + rows[:, column]
    _, index, inverse, counts = np.unique(key, return_index=True, return_inverse=True,
                                          return_counts=True)
    out = [rows[index]]
    if return_index:
        out.append(index)
    if return_inverse:
        out.append(inverse.reshape(-1))
    if return_counts:
        out.append(counts)
    return tuple(out) if len(out) > 1 else out[0]


def halfedges(faces: npt.ArrayLike) -> IntArray:
    """Directed edges of every face, ``(m, 3, 2)``: ``[k, c]`` is the edge opposite corner ``c``.

    Edge ``c`` of face ``k`` runs from ``faces[k, (c + 1) % 3]`` to ``faces[k, (c + 2) % 3]``.
    """
    f = _as_faces_any(faces)
    return np.stack([f[:, [1, 2]], f[:, [2, 0]], f[:, [0, 1]]], axis=1)


def _edge_table(faces):
    """Sorted undirected edges of every face corner, their unique rows and the inverse map."""
    pairs = np.sort(halfedges(faces).reshape(-1, 2), axis=1)
    unique, inverse, counts = _unique_rows(pairs, return_inverse=True, return_counts=True)
    return unique, inverse, counts


def _edge_defects(faces, fans=True):
    """``(non-manifold edges, misoriented edges, fans per vertex or None)`` of ``faces`` (without
    duplicated or degenerate faces), from one sort of the half-edges: what
    :func:`non_manifold_edges`, :func:`misoriented_edges` and :func:`non_manifold_vertices` find.
    """
    f = np.asarray(faces, dtype=np.int64)
    directed = halfedges(f).reshape(-1, 2)
    unique, inverse, counts = _unique_rows(np.sort(directed, axis=1), return_inverse=True,
                                           return_counts=True)
    forward = (directed[:, 0] < directed[:, 1]).astype(np.int64)
    n_forward = np.bincount(inverse, weights=forward, minlength=len(unique))
    nm_edges = unique[counts > 2]
    misoriented = unique[(counts == 2) & (n_forward != 1)]
    if not fans:
        return nm_edges, misoriented, None
    return nm_edges, misoriented, _fan_counts(f, _corner_fans(f, inverse), int(f.max()) + 1)


def _fan_counts(faces, labels, n):
    """Fans at each vertex ``0 .. n - 1`` from the corners' fan labels: a fan holds the corners of
    one vertex only (its links join corners of one vertex), so each label names one vertex."""
    vertex_of = np.empty(int(labels.max()) + 1, dtype=np.int64)
    vertex_of[labels.ravel()] = np.asarray(faces).ravel()
    return np.bincount(vertex_of, minlength=n)


def edges(faces: npt.ArrayLike) -> IntArray:
    """Unique undirected edges, ``(e, 2)`` int64 with ``edges[:, 0] < edges[:, 1]``, sorted by
    rows."""
    return _edge_table(faces)[0]


def edge_face_counts(faces: npt.ArrayLike) -> tuple[IntArray, IntArray]:
    """Unique edges and how many faces share each: ``(edges (e, 2), counts (e,))``.

    A count of 1 marks a boundary edge, 2 an interior manifold edge, 3 or more a non-manifold edge.
    """
    unique, _, counts = _edge_table(faces)
    return unique, counts


def boundary_edges(faces: npt.ArrayLike) -> IntArray:
    """Edges used by exactly one face, ``(b, 2)`` int64, each oriented as in its face."""
    directed = halfedges(faces).reshape(-1, 2)
    _, inverse, counts = _edge_table(faces)
    return directed[counts[inverse] == 1]


def vertex_adjacency(faces: npt.ArrayLike, n_vertices: int | None = None) -> sp.csr_matrix:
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
    e = e[e[:, 0] != e[:, 1]]  # a degenerate face (a, a, b) does not make a adjacent to itself
    rows = np.r_[e[:, 0], e[:, 1]]
    cols = np.r_[e[:, 1], e[:, 0]]
    return sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))


def degenerate_faces(faces: npt.ArrayLike) -> IntArray:
    """Indices of faces with a repeated vertex index, such as ``(a, a, b)``: ``(d,)`` int64."""
    f = _as_faces_any(faces)
    return np.flatnonzero((f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0]))


def duplicated_faces(faces: npt.ArrayLike) -> IntArray:
    """Indices of faces on the same vertex set as an earlier face (any order or orientation).

    The first face of each group is kept out of the list, so removing the returned faces leaves
    one face per vertex set. Returns an ascending ``(d,)`` int64 array.
    """
    f = _as_faces_any(faces)
    _, first = _unique_rows(np.sort(f, axis=1), return_index=True)
    keep = np.zeros(len(f), dtype=bool)
    keep[first] = True
    return np.flatnonzero(~keep)


def unreferenced_vertices(faces: npt.ArrayLike, n_vertices: int) -> IntArray:
    """Vertices ``0 .. n_vertices - 1`` used by no face, ``(u,)`` int64 ascending."""
    f = as_faces(faces, int(n_vertices))
    return np.flatnonzero(np.bincount(f.ravel(), minlength=int(n_vertices)) == 0)


def non_manifold_edges(faces: npt.ArrayLike) -> IntArray:
    """Edges shared by three or more faces, ``(e, 2)`` int64 with ``edges[:, 0] < edges[:, 1]``.

    Duplicated faces are counted once (see :func:`duplicated_faces`), so a face repeated on a
    boundary is reported as a duplicate, not also as a non-manifold edge.
    """
    f = _as_faces_any(faces)
    unique_faces = np.delete(f, duplicated_faces(f), axis=0)
    e, counts = edge_face_counts(unique_faces)
    return e[counts > 2]


def _corner_fans(faces, edge_ids=None):
    """Label every corner by the fan it belongs to, ``(m, 3)`` int64.

    Two corners of the same vertex are in the same fan when their faces share an edge through that
    vertex (any edge, manifold or not), transitively. Degenerate faces form fans of their own.
    ``edge_ids``: the undirected edge of every half-edge ``3 k + c`` (the edge opposite corner
    ``c`` of face ``k``), when known (faces without degenerate ones only).
    """
    f = np.asarray(faces)
    m = len(f)
    if edge_ids is None:
        a, b = f[:, [1, 2, 0]].ravel(), f[:, [2, 0, 1]].ravel()
        edge_key = np.minimum(a, b) * (int(f.max()) + 1) + np.maximum(a, b)
        proper = np.flatnonzero(a != b)
        order = proper[np.argsort(edge_key[proper], kind="stable")]
        key = edge_key[order]
    else:  # every face proper: the stable order of the edge ids is that of the keys
        order = np.argsort(edge_ids, kind="stable")
        key = edge_ids[order]
    kk, cc = np.divmod(order, 3)
    start, end = (cc + 1) % 3, (cc + 2) % 3
    flat = f.ravel()
    forward = flat[3 * kk + start] < flat[3 * kk + end]
    low = np.where(forward, start, end) + 3 * kk  # corners as 3 k + c
    high = np.where(forward, end, start) + 3 * kk
    same = np.flatnonzero(key[1:] == key[:-1])  # consecutive half-edges on one edge: link them
    rows = np.r_[low[same], high[same]]
    cols = np.r_[low[same + 1], high[same + 1]]
    graph = sp.csr_matrix((np.ones(len(rows), dtype=np.int32), (rows, cols)), shape=(3 * m, 3 * m))
    _, labels = _csgraph_components(graph, directed=False)
    return labels.reshape(m, 3)


def _fans_per_vertex(faces):
    """Number of fans at every vertex ``0 .. faces.max()`` (0 if unused); degenerate faces
    ignored."""
    f = _as_faces_any(faces)
    n = int(f.max()) + 1
    proper = np.delete(f, degenerate_faces(f), axis=0)
    counts = np.zeros(n, dtype=np.int64)
    if len(proper):
        counts += _fan_counts(proper, _corner_fans(proper), n)
    return counts


def non_manifold_vertices(faces: npt.ArrayLike) -> IntArray:
    """Vertices whose faces form two or more fans (pinch points), ``(p,)`` int64 ascending.

    The faces around a manifold vertex form one fan: each can be reached from any other by
    crossing edges through the vertex. A vertex where two surfaces touch, or a cone of two fans,
    has several. Degenerate faces are ignored; non-manifold edges join the fans they touch, so a
    vertex is not reported merely for lying on a non-manifold edge (see
    :func:`non_manifold_edges`).
    """
    return np.flatnonzero(_fans_per_vertex(faces) > 1)


def is_manifold(faces: npt.ArrayLike) -> bool:
    """Whether a triangle mesh is a 2-manifold, possibly with boundary.

    True when all of these hold:

    - no degenerate face (repeated vertex index) and no duplicated face (same vertex set);
    - edge-manifold: every edge belongs to one (boundary) or two (interior) faces;
    - vertex-manifold: the faces around every vertex form a single fan (a disk, or a half-disk on
      the boundary), see :func:`non_manifold_vertices`.

    Orientation is not checked (a Möbius strip is manifold); unreferenced vertices do not matter.
    """
    f = _as_faces_any(faces)
    if len(degenerate_faces(f)) or len(duplicated_faces(f)):
        return False
    if edge_face_counts(f)[1].max() > 2:
        return False
    return not len(non_manifold_vertices(f))


def is_watertight(faces: npt.ArrayLike) -> bool:
    """Whether every edge is shared by exactly two faces (closed, no boundary, no fins).

    This is the edge-count definition (as in trimesh): a closed surface pinched at a vertex is
    watertight yet not manifold; use :func:`is_manifold` as well to exclude that. Duplicated or
    degenerate faces make a mesh not watertight (they leave edges with 1 or 3+ faces).
    """
    f = _as_faces_any(faces)
    return bool(np.all(edge_face_counts(f)[1] == 2))


def connected_components(faces: npt.ArrayLike, n_vertices: int | None = None
                         ) -> tuple[int, IntArray]:
    """Connected components of the vertices, through the edges of the faces.

    Parameters
    ----------
    faces : (m, 3) int array
    n_vertices : int, optional
        Number of vertices ``n``; defaults to ``faces.max() + 1``.

    Returns
    -------
    n_components : int
        Number of components made of referenced vertices.
    labels : (n,) int64 array
        Component of every vertex, ``0 .. n_components - 1``, numbered in the order of their
        smallest vertex index; ``-1`` for vertices used by no face (they belong to no component).

    Notes
    -----
    Faces sharing only a vertex are in the same component (connectivity through vertices).
    """
    f = _as_faces_any(faces)
    if len(f) == 0:
        adjacency = vertex_adjacency(f, n_vertices)  # its message for no faces
    else:
        # the faces' edges as they are, repeats and all: the components need no unique edge
        # list (vertex_adjacency's sort of the edges took 0.8 s of CPU at 1.31 million faces)
        n = int(f.max()) + 1 if n_vertices is None else int(n_vertices)
        if n <= f.max():
            raise ValueError(f"`n_vertices` must exceed the largest face index {f.max()}; "
                             f"got {n}")
        rows, cols = f.ravel(), f[:, [1, 2, 0]].ravel()
        adjacency = sp.csr_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(n, n))
    n = adjacency.shape[0]
    referenced = np.zeros(n, dtype=bool)
    referenced[f.ravel()] = True
    _, raw = _csgraph_components(adjacency, directed=False)
    labels = np.full(n, -1, dtype=np.int64)
    # Renumber the components of referenced vertices by first appearance (smallest index first).
    _, first, inverse = np.unique(raw[referenced], return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    labels[referenced] = rank[inverse.reshape(-1)]
    return len(first), labels


def misoriented_edges(faces: npt.ArrayLike) -> IntArray:
    """Edges whose two faces traverse them in the same direction, ``(e, 2)`` int64 sorted pairs.

    On a consistently oriented manifold mesh every interior edge is traversed once in each
    direction, so this is empty; edges with one or three or more faces are not considered.
    """
    f = _as_faces_any(faces)
    directed = halfedges(f).reshape(-1, 2)
    pairs = np.sort(directed, axis=1)
    unique, inverse, counts = _unique_rows(pairs, return_inverse=True, return_counts=True)
    forward = (directed[:, 0] < directed[:, 1]).astype(np.int64)
    n_forward = np.bincount(inverse, weights=forward, minlength=len(unique))
    return unique[(counts == 2) & (n_forward != 1)]
