"""Intrinsic triangulations: the tufted cover of any triangle mesh flipped to intrinsic Delaunay,
and the local tangent-plane triangulations that make a point cloud a (non-manifold) mesh.

The machinery under :func:`spectral.robust_laplacian`, :func:`spectral.point_cloud_laplacian` and
:class:`fmm.PointCloudMarcher` (Sharp & Crane, "A Laplacian for Nonmanifold Triangle Meshes",
SGP 2020); measurements in ``docs/library/robust.md``.
"""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from . import _intrinsic_kernels as _k
from ._checks import as_faces, as_vertices
from ._typing import FloatArray, IntArray
from .tolerances import (
    CLOUD_COLLINEAR_RTOL,
    DELAUNAY_ATOL,
    MAX_FLIPS_PER_EDGE,
    MOLLIFY_FACTOR,
)

#: Default number of neighbours of each point of a cloud (robust-laplacian's).
N_NEIGHBORS = 30
#: The cover's and the cloud's thresholds live in :mod:`meshgeo.tolerances` (names kept here).
COLLINEAR_RTOL = CLOUD_COLLINEAR_RTOL


@dataclass(frozen=True)
class IntrinsicTriangulation:
    """A closed intrinsic triangulation as halfedges: face ``F`` owns slots ``3F .. 3F + 2``.

    Attributes
    ----------
    vert : (3 F,) int64 array
        Tail vertex of each halfedge; ``vert.reshape(-1, 3)`` are the faces.
    twin : (3 F,) int64 array
        The halfedge glued to each one (an involution; a halfedge may be glued to one of its own
        face's).
    edge : (3 F,) int64 array
        Edge of each halfedge.
    edge_he : (E,) int64 array
        One halfedge of each edge.
    length : (E,) float64 array
        Intrinsic length of each edge (mollified).
    n_vertices : int
        Vertices ``0 .. n_vertices - 1``.
    mollification : float
        The length ``ε`` added to every input edge.
    n_flips, n_refused : int
        Edges flipped; non-Delaunay edges that could not be flipped.
    """

    vert: IntArray
    twin: IntArray
    edge: IntArray
    edge_he: IntArray
    length: FloatArray
    n_vertices: int
    mollification: float
    n_flips: int
    n_refused: int

    @property
    def faces(self) -> IntArray:
        """(F, 3) int64 array: the corners of each face."""
        return self.vert.reshape(-1, 3)

    @property
    def face_lengths(self) -> FloatArray:
        """(F, 3) float64 array: ``[F, i]`` the length of the side from corner ``i`` to
        ``i + 1``."""
        return self.length[self.edge].reshape(-1, 3)


def tufted_delaunay(vertices: npt.ArrayLike, faces: npt.ArrayLike, *,
                    mollify_factor: float = MOLLIFY_FACTOR, delaunay_atol: float = DELAUNAY_ATOL,
                    max_flips_per_edge: int = MAX_FLIPS_PER_EDGE) -> IntrinsicTriangulation:
    """The tufted cover of a triangle mesh, mollified and flipped to intrinsic Delaunay.

    Parameters
    ----------
    vertices : (n, 3) float64 array
        Finite; every vertex in some face.
    faces : (m, 3) int array
        Triangles of three distinct vertices each; non-manifold edges and vertices, boundaries,
        duplicated and zero-area faces are all accepted.
    mollify_factor : float, optional
        ``δ = mollify_factor × mean edge length``; every length gains the smallest ``ε ≥ 0`` that
        makes each triangle inequality hold by ``δ``. ``0`` turns it off.
    delaunay_atol : float, optional
        Edges are flipped while their cotan weight is below ``-delaunay_atol``.
    max_flips_per_edge : int, optional
        The guard of the flip queue.

    Returns
    -------
    IntrinsicTriangulation
        ``2 m`` faces (each face and its reverse, glued around every edge in the angular order
        of the faces there), then flipped.

    Raises
    ------
    ValueError
        For malformed input, a face repeating a vertex, a vertex in no face, a mesh whose edges
        all have zero length, or faces degenerate after mollification.
    RuntimeError
        If the flips do not finish within ``max_flips_per_edge`` per edge.

    Notes
    -----
    Everything after the edge lengths is intrinsic, so a rigid motion changes nothing. Cost
    ``O(m log m)`` plus the flips.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> t = tufted_delaunay(v, np.array([[0, 1, 2], [0, 1, 3], [1, 0, 2]]))
    >>> t.faces.shape, len(t.length)  # two sheets of three faces, 3 × 3 edges
    ((6, 3), 9)
    """
    v = as_vertices(vertices)
    f = as_faces(faces, len(v))
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if repeated.any():
        raise ValueError(
            f"`faces`: {int(repeated.sum())} faces repeat a vertex (rows like [i, i, j]); drop "
            "them first"
        )
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        raise ValueError(
            f"`vertices`: {int((~used).sum())} vertices are in no face; compact them first"
        )
    vert, twin, edge, edge_he, length, eps, delta = _k.tufted_cover(v, f, float(mollify_factor))
    if mollify_factor > 0.0 and not delta > 0.0:
        raise ValueError(
            "`vertices`: every edge of the mesh has zero length (all its vertices coincide); "
            "it has no metric to build a Laplacian from"
        )
    _check_triangles(length, edge, mollify_factor)
    n_flips, n_refused = _k.flip_to_delaunay(vert, twin, edge, edge_he, length,
                                             float(delaunay_atol),
                                             max_flips_per_edge * len(length))
    if n_flips < 0:
        raise RuntimeError(
            f"intrinsic Delaunay flips did not finish within {max_flips_per_edge} flips per edge "
            f"of the cover ({len(length)} edges); please report this mesh"
        )
    return IntrinsicTriangulation(vert, twin, edge, edge_he, length, len(v), float(eps),
                                  int(n_flips), int(n_refused))


def _check_triangles(length, edge, factor):
    """ValueError unless every (mollified) input face has a positive Heron area."""
    a, b, c = length[edge[: len(edge) // 2]].reshape(-1, 3).T  # the front faces, unflipped
    s = (a + b + c) / 2.0
    bad = int((~(s * (s - a) * (s - b) * (s - c) > 0)).sum())
    if not bad:
        return
    if factor == 0.0:
        raise ValueError(
            f"{bad} faces are degenerate (zero area: a side as long as the other two together) "
            "and `mollify_factor=0` leaves them so; use mollify_factor > 0 (default 1e-5)"
        )
    raise ValueError(
        f"`mollify_factor={factor:g}` is too small for float64 on this mesh: {bad} degenerate "
        "faces are still degenerate after rounding (use the default, 1e-5)"
    )


def cover_matrices(t: IntrinsicTriangulation) -> tuple[IntArray, IntArray, FloatArray,
                                                      FloatArray, int]:
    """The CSR arrays of the halved cotan Laplacian of an intrinsic triangulation, and its halved
    barycentric lumped mass (:func:`spectral.robust_laplacian` before scaling and unreferenced
    vertices).

    Each edge between distinct vertices adds ``w / 2`` to its vertex pair, ``w`` the sum of its
    two half cotangents (Heron's areas), clamped at 0 (loops cancel and are left out); a pair's
    sum is stored once for both directions, so ``L`` is exactly symmetric. Each face gives a third
    of its Heron area to each corner; both are halved (the tufted cover holds every face twice).

    Parameters
    ----------
    t : IntrinsicTriangulation
        As :func:`tufted_delaunay` returns it.

    Returns
    -------
    indptr : (n + 1,) int64 array
    indices : (nnz,) int64 array
        Columns of each row in increasing order, the diagonal always stored.
    data : (nnz,) float64 array
        ``L = D − W``: off-diagonals ``≤ 0``, rows summing to 0.
    mass : (n,) float64 array
    n_clamped : int
        Edges whose negative weight was raised to 0.

    Raises
    ------
    TypeError
        If ``t`` is not an :class:`IntrinsicTriangulation`.
    ValueError
        If its arrays do not describe a triangulation (shapes, dtypes, indices out of range).

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> indptr, indices, data, mass, _ = cover_matrices(tufted_delaunay(v, np.array([[0, 1, 2]])))
    >>> bool(np.isclose(mass.sum(), 0.5)), indptr.tolist()
    (True, [0, 3, 6, 9])
    """
    _check_triangulation(t)
    indptr, indices, data, mass, n_clamped = _k.cover_matrices(t.vert, t.twin, t.edge,
                                                                t.edge_he, t.length, t.n_vertices)
    return indptr, indices, data, mass, int(n_clamped)


def _check_triangulation(t):
    if not isinstance(t, IntrinsicTriangulation):
        raise TypeError(f"`t` must be an IntrinsicTriangulation; got {type(t).__name__}")
    h = len(t.vert)
    for name in ("vert", "twin", "edge", "edge_he"):
        a = getattr(t, name)
        if not (isinstance(a, np.ndarray) and a.dtype == np.int64 and a.ndim == 1
                and a.flags.c_contiguous):
            raise ValueError(f"`t.{name}` must be a C-contiguous 1-D int64 array")
    if not (isinstance(t.length, np.ndarray) and t.length.dtype == np.float64
            and t.length.ndim == 1 and t.length.flags.c_contiguous):
        raise ValueError("`t.length` must be a C-contiguous 1-D float64 array")
    n_edges = len(t.length)
    if h % 3 or len(t.twin) != h or len(t.edge) != h or len(t.edge_he) != n_edges:
        raise ValueError(
            f"`t`: {h} halfedges (a multiple of 3 expected), {len(t.twin)} twins, {len(t.edge)} "
            f"edge labels, {len(t.edge_he)} edge halfedges for {n_edges} lengths"
        )
    if h and not (0 <= t.vert.min() and t.vert.max() < t.n_vertices):
        raise ValueError(f"`t.vert` holds vertices outside 0 .. {t.n_vertices - 1}")
    if h and not (0 <= t.twin.min() and t.twin.max() < h and 0 <= t.edge.min()
                  and t.edge.max() < n_edges):
        raise ValueError("`t.twin` or `t.edge` holds indices out of range")
    if n_edges and not (0 <= t.edge_he.min() and t.edge_he.max() < h):
        raise ValueError("`t.edge_he` holds halfedges out of range")


def as_point_cloud(points: npt.ArrayLike, n_neighbors: int = N_NEIGHBORS,
                   name: str = "points") -> tuple[FloatArray, int]:
    """Check a point cloud and its neighbourhood size; return ``(points, n_neighbors)``.

    Parameters
    ----------
    points : (n, 3) array_like of float
        Finite, pairwise distinct, not all on one line.
    n_neighbors : int
        At least 2 and below ``n``.
    name : str
        The argument's name in the error messages.

    Returns
    -------
    points : (n, 3) float64 array, C-contiguous
    n_neighbors : int

    Raises
    ------
    ValueError
        For a wrong shape, NaN or inf, a single point, fewer than ``n_neighbors + 1`` points,
        ``n_neighbors < 3`` or points all on a line (duplicates are found by
        :func:`point_cloud_neighbors`).
    TypeError
        For a non-real ``points`` or a non-integer ``n_neighbors``.
    """
    p = as_vertices(points, name)
    if isinstance(n_neighbors, (bool, np.bool_)) or not isinstance(n_neighbors,
                                                                  (int, np.integer)):
        raise TypeError(f"`n_neighbors` must be an integer; got {type(n_neighbors).__name__}")
    k = int(n_neighbors)
    if k < 3:  # a normal needs three neighbours (the kernel's QR of the k × 3 scatter)
        raise ValueError(f"`n_neighbors` must be at least 3 (a normal and a triangle); got {k}")
    n = len(p)
    if n == 1:
        raise ValueError(f"`{name}` holds a single point; a surface needs at least 3")
    if n < k + 1:
        raise ValueError(
            f"`{name}` has {n} points, fewer than `n_neighbors` + 1 = {k + 1} (each point needs "
            f"{k} others); pass n_neighbors <= {n - 1}"
        )
    centred = p - p.mean(axis=0)
    extent = np.linalg.svd(centred, compute_uv=False)
    if not extent[1] > COLLINEAR_RTOL * extent[0]:
        raise ValueError(
            f"`{name}`: all {n} points lie on one line (principal extents {extent[0]:.3g}, "
            f"{extent[1]:.3g}, {extent[2]:.3g}); a point cloud must span a surface"
        )
    return p, k


def point_cloud_neighbors(points: npt.ArrayLike, n_neighbors: int = N_NEIGHBORS, *,
                          n_jobs: int = 1) -> IntArray:
    """The ``n_neighbors`` nearest other points of every point (scipy's ``cKDTree``).

    Parameters
    ----------
    points : (n, 3) float64 array
        Checked as :func:`as_point_cloud` checks it; duplicates are refused here.
    n_neighbors : int
    n_jobs : int
        Threads of the query (``workers`` of ``cKDTree.query``).

    Returns
    -------
    neighbors : (n, n_neighbors) int64 array
        By increasing distance; row ``i`` never holds ``i``.

    Raises
    ------
    ValueError
        As :func:`as_point_cloud`, and for duplicated points (naming a pair).
    """
    p, k = as_point_cloud(points, n_neighbors)
    return _neighbors(p, k, n_jobs)


#: From this many points the k-d tree is queried in Morton (Z-curve) order, which visits the
#: tree's nodes in a cache-friendly order (100 000 points: 1.3-1.6 s instead of 2.1-2.5 s, the
#: same answer; the order of the queries changes nothing in each one).
MORTON_QUERY_MIN = 20_000


def _morton_order(p, bits=10):
    """Indices of ``p`` sorted along a Z-order curve of ``2**bits`` cells a side."""
    extent = float(np.ptp(p, axis=0).max())
    q = ((p - p.min(axis=0)) * ((2**bits - 1) / extent)).astype(np.int64)
    code = np.zeros(len(p), dtype=np.int64)
    for b in range(bits):
        for d in range(3):
            code |= ((q[:, d] >> b) & 1) << (3 * b + d)
    return np.argsort(code, kind="stable")


def _neighbors(p, k, n_jobs):
    from scipy.spatial import cKDTree

    tree = cKDTree(p)
    if len(p) >= MORTON_QUERY_MIN:
        order = _morton_order(p)
        dist = np.empty((len(p), k + 1))
        idx = np.empty((len(p), k + 1), dtype=np.int64)
        dist[order], idx[order] = tree.query(p[order], k + 1, workers=n_jobs)
    else:
        dist, idx = tree.query(p, k + 1, workers=n_jobs)
    zero = dist[:, 1] == 0.0
    if zero.any():
        i = int(np.flatnonzero(zero)[0])
        j = int(idx[i, 1] if idx[i, 1] != i else idx[i, 0])
        raise ValueError(
            f"`points` holds {int(zero.sum())} points equal to another (points {min(i, j)} and "
            f"{max(i, j)} are both {p[i].tolist()}); remove the duplicates first "
            "(np.unique(points, axis=0))"
        )
    return _k.drop_self(np.ascontiguousarray(idx, dtype=np.int64))


def point_cloud_faces(points: npt.ArrayLike, n_neighbors: int = N_NEIGHBORS, *,
                      n_jobs: int = 1) -> IntArray:
    """Triangles of a point cloud: the union of its points' local tangent Delaunay fans.

    For each point: its ``n_neighbors`` nearest others, their normal (the least principal
    direction of their scatter), their projections on that tangent plane, and the triangles of
    the planar Delaunay triangulation there that touch the point (robust-laplacian's
    ``point_cloud_laplacian`` construction, in its order). A triangle of a well-sampled surface
    comes out about three times (once from each corner), so the faces cover it about three times.

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > n_neighbors``.
    n_neighbors : int
        Neighbourhood size (default 30).
    n_jobs : int
        Threads of the neighbour query.

    Returns
    -------
    faces : (m, 3) int64 array
        Rows ``(i, a, b)`` for each point ``i`` in turn, counter-clockwise about its normal.

    Raises
    ------
    ValueError
        As :func:`point_cloud_neighbors`.

    Examples
    --------
    >>> import numpy as np
    >>> x, y = np.meshgrid(np.arange(5.0), np.arange(5.0))
    >>> grid = np.column_stack([x.ravel(), y.ravel() + 0.1 * x.ravel() ** 2, 0 * x.ravel()])
    >>> point_cloud_faces(grid, 8).shape[1]
    3
    """
    p, k = as_point_cloud(points, n_neighbors)
    neigh = _neighbors(p, k, n_jobs)
    return _k.point_cloud_faces(p, neigh, _k.point_cloud_normals(p, neigh, False))


def point_cloud_normals(points: npt.ArrayLike, n_neighbors: int = 6, *,
                        n_jobs: int = 1) -> FloatArray:
    """Unit normals of a point cloud: the least principal direction of each point and its
    ``n_neighbors`` nearest others about their centroid (signs arbitrary).

    Not the normals of :func:`point_cloud_faces`, which follow robust-laplacian's off-centre fit:
    FAUST's vertices with 6 neighbours are 3° (median) from the mesh's vertex normals here; with
    that fit and 8 neighbours, 25°.

    Parameters
    ----------
    points : (n, 3) float64 array
        As :func:`as_point_cloud` takes it.
    n_neighbors : int
        Neighbourhood size (default 6).
    n_jobs : int
        Threads of the neighbour query.

    Returns
    -------
    normals : (n, 3) float64 array

    Examples
    --------
    >>> import numpy as np
    >>> p = np.random.default_rng(0).random((50, 3)) * [1.0, 1.0, 0.0]  # the plane z = 0
    >>> bool(np.allclose(abs(point_cloud_normals(p)[:, 2]), 1.0))
    True
    """
    p, k = as_point_cloud(points, n_neighbors)
    return _k.point_cloud_normals(p, _neighbors(p, k, n_jobs), True)
