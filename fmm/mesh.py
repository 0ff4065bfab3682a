"""Geodesic distances on triangle meshes by fast marching (Kimmel and Sethian 1998).

``MeshMarcher(v, f)`` does the per-mesh precomputation once (numba: edge lengths, the
vertex-to-face adjacency, the unfolding of obtuse corners and the update table) and
``.distance(sources)`` marches from it; ``geodesic_distance(v, f, sources)`` is the one-off call
that builds a marcher and uses it once.
"""

import numbers
import threading
import warnings

import numpy as np

from meshgeo import MeshWarning, as_mesh, as_vertex_field, as_vertex_indices

from ._mesh_kernels import build_update_table, count_degenerate_faces, heap_capacity, march

# Stencil name -> split the acute corners whose cosine is below this (see _mesh_kernels).
STENCILS = {"compact": 0.0, "wide": 2.0}


def _max_distance(value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`max_distance` must be a real number; got {type(value).__name__}")
    value = float(value)
    if np.isnan(value) or value < 0:
        raise ValueError(f"`max_distance` must be >= 0 (inf for no limit); got {value}")
    return value


class MeshMarcher:
    """Fast-marching geodesic distance solver for one triangle mesh.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
        Any triangle soup: boundaries, several components, non-manifold edges, zero-area faces,
        repeated indices and unreferenced vertices are all accepted (see Notes).
    stencil : {"wide", "compact"}, optional
        ``"compact"``: the update triangles of Kimmel and Sethian: every corner is updated through
        its own face, an obtuse corner through the two acute triangles of its virtual split (found
        by unfolding across the opposite edge until a vertex falls in the acute cone, at most
        ``MAX_UNFOLD_STEPS`` faces), plus virtual edges to the unfolded vertices seen from the
        corner. ``"wide"`` (default): an acute corner is split too, through the vertex across its
        opposite edge when that vertex lies inside the corner's wedge; about 1.5 times the work
        of a march for half the error (see Notes).

    Raises
    ------
    TypeError, ValueError
        Invalid mesh (see :func:`meshgeo.as_mesh`), unknown ``stencil``.

    Warns
    -----
    MeshWarning
        When some faces are degenerate (zero area or a repeated index): they only propagate along
        their edges.

    Notes
    -----
    The triangle update is the point-source update: the source is placed at the intersection of
    the circles of radius ``T_a`` around ``a`` and ``T_b`` around ``b`` in the plane of the
    (possibly unfolded) triangle, and ``T_q = |S - q|`` when the segment ``S q`` crosses the edge
    ``ab`` (causality); else the edge (Dijkstra) updates ``T_a + |aq|``, ``T_b + |bq|`` are used.
    This is exact on a flat unfolding given exact ``T_a``, ``T_b``, so the 1-ring and 2-ring of a
    source are exact; it tends to the planar-wave update of Kimmel and Sethian far from the source.

    Accuracy, mean relative error against the exact polyhedral distance of tvb-gdist (random
    sources): FAUST (6890 vertices, five meshes) 0.23% with ``"wide"``, 0.47% with ``"compact"``;
    the coarse, messy assignment meshes man1 / man2 (493 vertices, cleaned) 0.85% / 0.66%
    (``"compact"``: 1.4% / 1.0%). First order in the edge length (icospheres against the great
    circle distance). Exact on flat meshes (convex: the 1-ring is exact and each update is then
    exact), to the float32 rounding of the stored lengths and layouts (relative 1e-6; every update
    computes in float64). Never below the straight 3-D distance to the source: every value is the length of a
    surface path (edge updates, virtual edges inside an unfolded strip) or a point-source update
    on a real face or a one-step unfolding, which is monotone in its inputs and bounded below by
    the chord (split triangles across several unfolded faces are not used for that reason).

    Several sources: a triangle update combines two bases only if both were reached from the same
    source; across a bisector the edge updates take over (real paths, at most one edge longer).

    Cost: O(n log n) a march, the precomputation O(m).

    Non-manifold edges, boundaries and degenerate faces stop the unfolding there (the corner keeps
    its own triangle); vertices in no face get ``inf`` unless they are sources themselves.
    """

    def __init__(self, vertices, faces, *, stencil="wide"):
        v, f = as_mesh(vertices, faces)
        if not isinstance(stencil, str) or stencil not in STENCILS:
            raise ValueError(f"`stencil` must be one of {tuple(STENCILS)}; got {stencil!r}")
        n_degenerate = count_degenerate_faces(v, f)
        if n_degenerate:
            warnings.warn(
                f"{n_degenerate} of {len(f)} faces are degenerate (zero area or a repeated index); "
                "they propagate distances along their edges only",
                MeshWarning,
                stacklevel=2,
            )
        self.n_vertices = len(v)
        self.n_faces = len(f)
        self.stencil = stencil
        self._table, self.n_split, self._order, self._rank = build_update_table(v, f, STENCILS[stencil])
        self._heaps = threading.local()  # heap storage reused by each thread's marches

    def _check_sources(self, sources, name="sources"):
        return as_vertex_indices(sources, self.n_vertices, name)

    def _check_cost(self, cost):
        """The slowness in the table's vertex labels, and whether there is one."""
        if cost is None:
            return np.empty(0), False
        return as_vertex_field(cost, self.n_vertices, "cost", positive=True)[self._order], True

    def distance(self, sources, *, cost=None, max_distance=np.inf, stop_at=None):
        """Geodesic distance (or weighted travel time) from the nearest source to every vertex.

        Parameters
        ----------
        sources : int or (k,) int array
            Source vertices, distance 0.
        cost : (n,) float array, optional
            Per-vertex slowness ``F > 0``: the result is the least ``integral of F ds`` along a
            path. Triangle updates use the mean of their three vertices' values, edge updates the
            mean of their two. Default: 1 everywhere (geodesic distance).
        max_distance : float, optional
            Stop the march once the front passes this value.
        stop_at : int or (s,) int array, optional
            Stop the march once all these vertices are reached.

        Returns
        -------
        distance : (n,) float64 array
            ``inf`` at vertices not reached: in another connected component, in no face, beyond
            ``max_distance``, or left when the march stopped at ``stop_at``.

        Raises
        ------
        TypeError, ValueError
            Sources or ``stop_at`` not integer indices in ``0 .. n-1``, ``cost`` of the wrong
            shape, not positive and finite, ``max_distance`` negative or NaN.
        """
        n = self.n_vertices
        sources = self._check_sources(sources)
        cost, weighted = self._check_cost(cost)
        max_distance = _max_distance(max_distance)
        stop_at = np.empty(0, np.int64) if stop_at is None else self._check_sources(stop_at, "stop_at")
        dist = np.full(n, np.inf)
        rank = self._rank
        keys, nodes = self._heap()
        march(self._table, cost, weighted, rank[sources], max_distance, rank[stop_at], np.empty(0), dist,
              keys, nodes)
        return dist[rank]

    def _heap(self):
        heap = getattr(self._heaps, "arrays", None)
        if heap is None:
            capacity = heap_capacity(self._table)
            heap = self._heaps.arrays = (np.empty(capacity), np.empty(capacity, np.int64))
        return heap


def geodesic_distance(vertices, faces, sources, *, cost=None, max_distance=np.inf, stop_at=None):
    """Geodesic distance from the nearest source to every vertex of a triangle mesh.

    One-off form of ``MeshMarcher(vertices, faces).distance(sources, ...)``; build a
    :class:`MeshMarcher` to march several times on one mesh.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    sources : int or (k,) int array
    cost, max_distance, stop_at
        See :meth:`MeshMarcher.distance`.

    Returns
    -------
    distance : (n,) float64 array
        ``inf`` where not reached.

    Examples
    --------
    >>> import meshgeo
    >>> v, f = meshgeo.icosphere(4)
    >>> d = geodesic_distance(v, f, 0)
    >>> bool(abs(d.max() - np.pi) < 0.02)
    True
    """
    return MeshMarcher(vertices, faces).distance(
        sources, cost=cost, max_distance=max_distance, stop_at=stop_at
    )
