"""Geodesic distance on a point cloud: fast marching over its local tangent triangulations.

Measurements (against the exact mesh geodesic and potpourri3d's heat method) and the methods
that were tried and not kept are in ``docs/library/robust.md``.
"""

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from meshgeo import MeshWarning, point_cloud_normals
from meshgeo.intrinsic import N_NEIGHBORS, as_point_cloud, point_cloud_faces, point_cloud_neighbors

from .mesh import MeshMarcher

#: The triangles are marched with MeshMarcher's compact stencil: the wide one splits acute
#: corners across manifold edges, which the union of local fans mostly lacks (same error on
#: FAUST's cloud, 1.8 times the time).
STENCIL = "compact"


#: A triangle of the fans is taken for a bridge between two sheets of the surface (two parts
#: that come within a sample spacing) when one of its sides makes an angle above
#: ``arcsin(BRIDGE_SLOPE)`` (64°) with the tangent plane at one of its ends. Measured on FAUST's
#: cloud (``docs/library/robust.md``): 5.7 % -> 4.2 % mean error, no point cut off.
BRIDGE_SLOPE = 0.9
#: Neighbourhood size of the marcher's fans: smaller neighbourhoods bridge less (FAUST's cloud,
#: bridges cut: 4.3 % mean error at 30, 4.0 % at 20; below 16 some points are cut off).
MARCH_NEIGHBORS = 20
#: Neighbours of the normals that judge the slopes (a small neighbourhood fits the sheet the point
#: is on, not the one across the gap).
BRIDGE_NORMAL_NEIGHBORS = 6
#: Oriented normals (:func:`oriented_normals`): neighbours of each normal, of the spanning graph,
#: and the weight of an edge's slope in its cost. Chosen on five FAUST poses (000, 011, 025, 047,
#: 083; ``docs/library/robust.md``): mean error 4.7 % -> 3.6 % over the five with the opposite-
#: normal cut; 6 normal neighbours or no slope weight flip more of the body (08-10 % of the points
#: against the mesh's orientation instead of 5-8 %).
#: A fan triangle is dropped when its plane is tilted from the tangent plane at one of its
#: corners (6-neighbour normals) by more than ``arccos(FACE_ALIGNMENT)`` (57°): the shortcuts
#: between parts that touch are such triangles. Measured on 22 FAUST poses (every fifth, and
#: 047, 083; ``docs/library/robust.md``): the ratio to potpourri3d's error 0.48 -> 0.39 on their
#: mean, 10 -> 2 of them above 0.5 (0.41 at 0.65; on 13 of them 0.51 -> 0.44 at 0.5 and 0.6).
FACE_ALIGNMENT = 0.55
ORIENT_NORMAL_NEIGHBORS = 8
ORIENT_GRAPH_NEIGHBORS = 10
ORIENT_SLOPE_WEIGHT = 5.0


def cloud_triangles(points: npt.ArrayLike, n_neighbors: int = N_NEIGHBORS, *,
                    max_slope: float | None = BRIDGE_SLOPE,
                    cut_opposite: bool = False,
                    min_alignment: float | None = None) -> npt.NDArray[np.int64]:
    """The distinct triangles of the union of a cloud's local tangent Delaunay fans, bridges cut.

    :func:`meshgeo.intrinsic.point_cloud_faces` holds most triangles about three times (once
    from each corner, in either orientation); each is kept once here, as its sorted corners.
    With ``max_slope``, a triangle with a side steeper than ``max_slope`` (the sine of its angle
    to the tangent plane, :func:`meshgeo.point_cloud_normals` with 6 neighbours) at either end is
    dropped, unless that would split a connected part of the union (then the dropped triangles of
    the split-off points come back, or, if that is not enough, all of them). With
    ``cut_opposite``, the normals are then oriented consistently (:func:`oriented_normals`) and a
    triangle two of whose corners have opposite normals (two sheets facing each other) is dropped
    too, with the same safety net. With ``min_alignment``, last, a triangle whose unit normal
    ``n_t`` has ``|n_t · n_i| < min_alignment`` at one of its corners ``i`` (the 6-neighbour
    normals) is dropped, with the same safety net: the shortcuts between parts that touch
    (thighs, a hand on a hip) are tilted against both parts' tangent planes.

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > n_neighbors``.
    n_neighbors : int
        Neighbourhood size.
    max_slope : float or None
        In ``(0, 1]``; ``None`` keeps every triangle.
    cut_opposite : bool
        Also cut the triangles between oppositely oriented normals.
    min_alignment : float or None
        In ``(0, 1]``: also cut the triangles tilted from a corner's tangent plane by more than
        ``arccos(min_alignment)``; ``None``: not.

    Returns
    -------
    faces : (m, 3) int64 array
        Lexicographically sorted rows, each row increasing.

    Examples
    --------
    >>> import numpy as np
    >>> x, y = np.meshgrid(np.arange(6.0), np.arange(6.0))
    >>> grid = np.column_stack([x.ravel() + 0.01 * y.ravel() ** 2, y.ravel(), 0 * x.ravel()])
    >>> faces = cloud_triangles(grid, 8)  # a 5 x 5 grid of squares: 50 triangles, and slivers
    >>> faces.shape[1], bool((np.diff(faces, axis=1) > 0).all())  # of the boundary fans
    (3, True)
    """
    if max_slope is not None and not (isinstance(max_slope, (int, float, np.floating))
                                      and 0.0 < float(max_slope) <= 1.0):
        raise ValueError(f"`max_slope` must be a number in (0, 1] or None; got {max_slope!r}")
    if min_alignment is not None and not (
            isinstance(min_alignment, (int, float, np.floating))
            and not isinstance(min_alignment, bool) and 0.0 < float(min_alignment) <= 1.0):
        raise ValueError(f"`min_alignment` must be a number in (0, 1] or None; got "
                         f"{min_alignment!r}")
    p, k = as_point_cloud(points, n_neighbors)
    faces = np.unique(np.sort(point_cloud_faces(p, k), axis=1), axis=0)
    if max_slope is None or len(p) <= BRIDGE_NORMAL_NEIGHBORS:
        return faces
    normals = point_cloud_normals(p, BRIDGE_NORMAL_NEIGHBORS)
    slope = np.zeros(len(faces))
    for a, b in ((0, 1), (1, 2), (2, 0)):
        side = p[faces[:, b]] - p[faces[:, a]]
        side /= np.linalg.norm(side, axis=1)[:, None]
        for end in (a, b):
            slope = np.maximum(slope, np.abs(np.einsum("ij,ij->i", normals[faces[:, end]], side)))
    faces = _cut(faces, slope > max_slope, len(p))
    if cut_opposite:
        n = oriented_normals(p)
        opposite = np.zeros(len(faces), dtype=bool)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            opposite |= np.einsum("ij,ij->i", n[faces[:, a]], n[faces[:, b]]) < 0.0
        faces = _cut(faces, opposite, len(p))
    if min_alignment is not None:
        t = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
        t /= np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
        tilted = np.zeros(len(faces), dtype=bool)
        for c in range(3):
            tilted |= np.abs(np.einsum("ij,ij->i", t, normals[faces[:, c]])) < min_alignment
        faces = _cut(faces, tilted, len(p))
    return faces


def _cut(faces, drop, n):
    """``faces`` without the rows ``drop``, unless that splits a connected part of the union: then
    the split-off points' dropped triangles come back, or, if that is not enough, all of them."""
    if not drop.any():
        return faces
    before = _components(faces, n)
    after = _components(faces[~drop], n)
    split = _split_off(before, after)
    if split.any():  # give the split-off points their triangles back, once
        drop = drop & ~split[faces].any(axis=1)
        if _split_off(before, _components(faces[~drop], n)).any():
            return faces
    return faces[~drop]


def oriented_normals(points: npt.ArrayLike, *, n_neighbors: int = ORIENT_NORMAL_NEIGHBORS,
                     graph_neighbors: int = ORIENT_GRAPH_NEIGHBORS,
                     slope_weight: float = ORIENT_SLOPE_WEIGHT) -> npt.NDArray[np.float64]:
    """Unit normals of a cloud with consistent signs (Hoppe et al. 1992's propagation).

    The normals of :func:`meshgeo.point_cloud_normals` (``n_neighbors``) are flipped along a
    minimum spanning tree of the ``graph_neighbors``-nearest-neighbour graph, each point taking
    its parent's side (``n_child · n_parent ≥ 0``), from point 0 (whose sign is kept). An edge
    costs ``1 − |n_i · n_j| + slope_weight × slope`` (the slope: the larger sine of the edge's
    angle to the two tangent planes), so the tree follows flat, short steps along a sheet and
    avoids steep steps across a gap between two sheets, where the two normals, unsigned, agree.

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > graph_neighbors``.
    n_neighbors, graph_neighbors : int, optional
        Neighbourhoods of the normals and of the tree.
    slope_weight : float, optional
        Weight of the slope in an edge's cost.

    Returns
    -------
    normals : (n, 3) float64 array
        Unit; one sign for each connected part of the graph (point 0's part follows point 0).

    Notes
    -----
    A tree edge that crosses between two sheets (or a sharp crease) flips the whole subtree
    behind it: FAUST's vertices come out 90–95 % consistent with the mesh's outward normals.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.random.default_rng(1).standard_normal((500, 3))
    >>> p /= np.linalg.norm(p, axis=1)[:, None]  # the unit sphere: normals ±p
    >>> s = np.einsum("ij,ij->i", oriented_normals(p), p)
    >>> bool((s > 0.9).all() or (s < -0.9).all())
    True
    """
    p, k = as_point_cloud(points, graph_neighbors)
    n = point_cloud_normals(p, n_neighbors)
    neigh = point_cloud_neighbors(p, k)
    i = np.repeat(np.arange(len(p)), k)
    j = neigh.ravel()
    d = p[j] - p[i]
    d /= np.linalg.norm(d, axis=1)[:, None]
    slope = np.maximum(np.abs(np.einsum("ij,ij->i", n[i], d)),
                       np.abs(np.einsum("ij,ij->i", n[j], d)))
    cost = 1.0 - np.abs(np.einsum("ij,ij->i", n[i], n[j])) + slope_weight * slope + 1e-9
    graph = sp.csr_matrix((cost, (i, j)), shape=(len(p), len(p)))
    tree = csgraph.minimum_spanning_tree(graph.maximum(graph.T))
    tree = tree + tree.T
    labels = csgraph.connected_components(tree, directed=False)[1]
    for root in np.unique(labels, return_index=True)[1]:
        order, parent = csgraph.breadth_first_order(tree, int(root), directed=False)
        for v in order[1:]:
            if n[v] @ n[parent[v]] < 0.0:
                n[v] = -n[v]
    return n


def _components(faces, n):
    """Component label of every point in the graph of the faces' sides (a point in no face is
    its own component)."""
    edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    graph = sp.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return csgraph.connected_components(graph, directed=False)[1]


def _split_off(before, after):
    """Points whose component after is not the largest piece of their component before."""
    pairs = before.astype(np.int64) * (after.max() + 1) + after
    counts = np.bincount(pairs)
    size = counts[pairs]
    biggest = np.zeros(before.max() + 1, dtype=np.int64)
    np.maximum.at(biggest, before, size)
    return size < biggest[before]


class PointCloudMarcher:
    """Fast-marching geodesic distance on a point cloud, precomputed once.

    The cloud is triangulated as :func:`spectral.point_cloud_laplacian` triangulates it (each
    point's ``n_neighbors`` nearest others projected on its tangent plane, the Delaunay triangles
    there that touch it), the union of those triangles is taken once each, and
    :class:`fmm.MeshMarcher` marches on that non-manifold mesh (point-source updates, edge
    updates where a triangle gives none), after the triangles that bridge two sheets of the
    surface are cut (steep sides against small-neighbourhood normals, corners of opposite
    oriented normals, and triangles tilted against a corner's tangent plane, see
    :func:`cloud_triangles`).

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > n_neighbors``.
    n_neighbors : int, optional
        Neighbourhood size of the local triangulations (default ``MARCH_NEIGHBORS = 20``; the
        Laplacian's 30 bridges more).
    max_slope : float or None, optional
        Cut the fan triangles that look like bridges between two sheets (:func:`cloud_triangles`,
        default ``BRIDGE_SLOPE = 0.9``); ``None`` keeps them all.
    cut_opposite : bool, optional
        Also cut the fan triangles between points whose consistently oriented normals
        (:func:`oriented_normals`) are opposite: two sheets facing each other across a gap
        (default ``True``). Needs ``max_slope``; ignored without it.
    min_alignment : float or None, optional
        Cut, last, the fan triangles tilted from the tangent plane at a corner by more than
        ``arccos(min_alignment)`` (:func:`cloud_triangles`; default ``FACE_ALIGNMENT = 0.55``,
        57°): the shortcuts between parts that touch. Needs ``max_slope``; ``None``: not.

    Raises
    ------
    ValueError, TypeError
        As :func:`spectral.point_cloud_laplacian` (NaN, duplicates, too few points, a single
        point, points on a line, a bad ``n_neighbors``), and for ``max_slope`` or
        ``min_alignment`` outside (0, 1].

    Notes
    -----
    Accuracy: first order in the sample spacing where the cloud samples one sheet; where two
    parts of the surface come closer than about the spacing (a hand on a thigh), the fans bridge
    them and distances take the shortcut (potpourri3d's heat method too); the slope cut removes
    part of those bridges. FAUST's 6890 vertices as a cloud: ``docs/library/robust.md``. A point
    in no triangle is unreachable (``inf``) unless it is a source.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> p = rng.standard_normal((2000, 3))
    >>> p /= np.linalg.norm(p, axis=1)[:, None]  # the unit sphere
    >>> d = PointCloudMarcher(p).distance(0)
    >>> exact = np.arccos(np.clip(p @ p[0], -1, 1))
    >>> bool(np.abs(d - exact)[1:].mean() < 0.03)
    True
    """

    def __init__(self, points: npt.ArrayLike, *, n_neighbors: int = MARCH_NEIGHBORS,
                 max_slope: float | None = BRIDGE_SLOPE, cut_opposite: bool = True,
                 min_alignment: float | None = FACE_ALIGNMENT) -> None:
        p, k = as_point_cloud(points, n_neighbors)
        if not isinstance(cut_opposite, (bool, np.bool_)):
            raise TypeError(f"`cut_opposite` must be a bool; got {type(cut_opposite).__name__}")
        faces = cloud_triangles(p, k, max_slope=max_slope, cut_opposite=bool(cut_opposite),
                                min_alignment=min_alignment)
        with warnings.catch_warnings():  # degenerate fans propagate along their edges only
            warnings.simplefilter("ignore", MeshWarning)
            self._marcher = MeshMarcher(p, faces, stencil=STENCIL)
        self.n_points = len(p)
        self.n_neighbors = k
        self.faces = faces

    def distance(self, sources: npt.ArrayLike, *, max_distance: float = np.inf
                 ) -> npt.NDArray[np.float64]:
        """Geodesic distance from the nearest source to every point.

        Parameters
        ----------
        sources : int or (k,) int array
            Source points.
        max_distance : float, optional
            Stop the march there; points beyond get ``inf``.

        Returns
        -------
        distance : (n,) float64 array
            0 at the sources, ``inf`` where unreached.
        """
        return self._marcher.distance(sources, max_distance=max_distance)

    def distances(self, sources: npt.ArrayLike | None = None, *, symmetric: bool = True,
                  n_jobs: int | None = None, progress: bool = False,
                  callback: Callable[[int, int], object] | None = None
                  ) -> npt.NDArray[np.float64]:
        """Geodesic distances from each source to every point, one march a source.

        Parameters
        ----------
        sources : (k,) int array, optional
            Rows of the result; default every point.
        symmetric : bool, optional
            Average with the transpose where both are known (:meth:`fmm.MeshMarcher.distances`).
        n_jobs : int, optional
            Threads; ``None`` or ``-1``: all cores.
        progress : bool, optional
            Show a progress bar.
        callback : callable, optional
            ``callback(done, total)`` as rows are done.

        Returns
        -------
        distances : (k, n) float64 array
        """
        return np.asarray(self._marcher.distances(sources, symmetric=symmetric, n_jobs=n_jobs,
                                                  progress=progress, callback=callback),
                          dtype=np.float64)

    def farthest_points(self, n: int, *, first: int = 0, return_radius: bool = False
                        ) -> Any:
        """Greedy farthest point sampling (:meth:`fmm.MeshMarcher.farthest_points`).

        Parameters
        ----------
        n : int
            Number of points.
        first : int, optional
            The first point.
        return_radius : bool, optional
            Also return the covering radius at each step.

        Returns
        -------
        points : (n,) int64 array
        radius : (n,) float64 array
            Only with ``return_radius``.
        """
        return self._marcher.farthest_points(n, first=first, return_radius=return_radius)
