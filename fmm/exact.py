"""Exact polyhedral geodesic distances and shortest paths by window propagation (MMP / Chen-Han).

:class:`ExactGeodesics` does the per-mesh precomputation once (face frames, adjacency across
edges, the vertices geodesics may pass through, their fans in angular order) and computes the
exact distance on the piecewise-flat surface from vertex sources and points inside faces, and
the exact shortest path from a vertex (:meth:`ExactGeodesics.trace_path`).
:meth:`fmm.MeshMarcher.distance` with ``method="exact"`` uses one owned by the marcher.
"""

import threading

import numpy as np
import numpy.typing as npt

from meshgeo import as_mesh, as_vertex_indices, non_manifold_vertices
from meshgeo.tolerances import ZERO_AREA_RTOL

from . import _exact_kernels

#: A vertex whose face angles sum to at least ``2 pi - SADDLE_ATOL`` is treated as a saddle: a
#: pseudo-source (one more pseudo-source never changes a distance, one fewer can).
SADDLE_ATOL = 1e-9
#: Windows are merged only on meshes with a vertex this close to flat (angle sum within it of
#: 2 pi) or a vertex whose fan does not close: elsewhere two unfoldings of one source differ by
#: more than the merge tolerance.
MERGE_FLAT = 1e-8
#: A point source whose largest barycentric coordinate is at least ``1 - VERTEX_BARY_ATOL`` is
#: taken as that vertex.
VERTEX_BARY_ATOL = 1e-12
_NO_INDEX = np.empty(0, np.int64)
_NO_BARY = np.empty((0, 3))


def _checked_max_distance(value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"`max_distance` must be a real number; got {type(value).__name__}")
    value = float(value)
    if np.isnan(value) or value < 0:
        raise ValueError(f"`max_distance` must be >= 0 (inf for no limit); got {value}")
    return value


def _aligned_pool(capacity):
    """An empty window pool of ``capacity`` rows, each on a 64-byte boundary (one cache line a
    window)."""
    columns = _exact_kernels.POOL_COLUMNS
    raw = np.empty(capacity * columns + 8)
    skip = (-raw.ctypes.data % 64) // 8
    return raw[skip:skip + capacity * columns].reshape(capacity, columns)


class ExactGeodesics:
    """Exact geodesic distances on a triangle mesh (the polyhedral metric), from vertices.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
        A manifold triangle mesh, possibly with boundaries and several components; faces need not
        be consistently oriented. Zero-area faces (``2 * area <= ZERO_AREA_RTOL * longest**2``)
        and faces with a repeated index carry distances along their edges only.

    Raises
    ------
    TypeError, ValueError
        Invalid mesh (see :func:`meshgeo.as_mesh`); ``faces`` with an edge shared by three or
        more faces (non-manifold, duplicated faces included): clean it first
        (``meshgeo.clean_mesh(v, f, make_manifold=True)``).

    Notes
    -----
    Window propagation in the family of Mitchell, Mount and Papadimitriou (1987) and Chen and Han
    (1990): each *window* is an interval of an edge lit by one (pseudo-)source through a sequence
    of unfolded faces; windows are queued in lists by the vertex they face (after Qin et al.'s
    VTP, 2016), the lists taken from a priority queue by their windows' least distance and their
    windows propagated across the next face, splitting at its opposite vertex. Every window
    stays on its edge: a new one is trimmed at its ends where one already there (either way) is
    at most as far (MMP's overlap resolution, one-sided). Saddle vertices (angle sum
    ``> 2 pi``), boundary vertices, pinch vertices and vertices of degenerate faces are
    pseudo-sources; a saddle lights only its shadow (the directions at least ``pi`` from the
    incoming geodesic on both sides).
    The distances equal tvb-gdist's to rounding (see ``docs/library/exact.md`` for the measured
    agreement and speed). Worst case ``O(n^2 log n)``; on FAUST about ten windows a face.

    The mesh is divided by its largest extent for the computation and the distances multiplied
    back.

    Examples
    --------
    >>> import meshgeo
    >>> v, f = meshgeo.grid_mesh(5)
    >>> d = ExactGeodesics(v, f).distance(0)
    >>> bool(np.allclose(d, np.linalg.norm(v - v[0], axis=1)))
    True
    """

    def __init__(self, vertices: npt.ArrayLike, faces: npt.ArrayLike) -> None:
        v, f = as_mesh(vertices, faces)
        n, m = len(v), len(f)
        used = np.zeros(n, np.bool_)
        used[f.ravel()] = True
        with np.errstate(over="ignore"):
            extent = float(np.max(np.ptp(v[used], axis=0))) if m else 1.0
        if not np.isfinite(extent):
            raise ValueError("`vertices` span more than the float64 range (their extent "
                             "overflows); rescale the mesh")
        self._scale = extent if extent > 0.0 else 1.0
        u = v / self._scale
        self._unit_vertices = np.ascontiguousarray(u)
        self.n_vertices, self.n_faces = n, m

        # half-edges: local edge j of face f runs from f[j] to f[j + 1]
        start = f
        end = np.roll(f, -1, axis=1)
        vec = u[end] - u[start]  # (m, 3, 3)
        length = np.sqrt(np.einsum("ijk,ijk->ij", vec, vec))
        longest = length.max(axis=1) if m else np.zeros(0)
        cross = np.cross(vec[:, 0], -vec[:, 2])  # (b - a) x (c - a)
        double_area = np.sqrt(np.einsum("ij,ij->i", cross, cross))
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        degenerate = repeated | (double_area <= ZERO_AREA_RTOL * longest**2)
        self.n_degenerate = int(degenerate.sum())
        self._degenerate = degenerate
        safe = np.where(degenerate[:, None], 1.0, length)
        # the third vertex in each edge's frame: x by a dot product, y = 2 area / length
        to_apex = u[np.roll(f, -2, axis=1)] - u[start]
        apex_x = np.einsum("ijk,ijk->ij", to_apex, vec) / safe
        apex_y = double_area[:, None] / safe

        # adjacency across edges (proper edges of every face, degenerate ones included in the
        # manifold check)
        key_lo = np.minimum(start, end).ravel()
        key_hi = np.maximum(start, end).ravel()
        proper = key_lo != key_hi
        keys = key_lo * np.int64(n) + key_hi
        half = np.flatnonzero(proper)
        order = half[np.argsort(keys[half], kind="stable")]
        sorted_keys = keys[order]
        unique_keys, first, counts = np.unique(sorted_keys, return_index=True,
                                               return_counts=True)
        if (counts > 2).any():
            bad = unique_keys[counts > 2]
            shown = [(int(k // n), int(k % n)) for k in bad[:5]]
            raise ValueError(
                f"`faces` has {len(bad)} non-manifold edges (shared by three or more faces, "
                f"duplicated faces included), e.g. {shown}; exact geodesics need a manifold "
                "mesh: clean it first with meshgeo.clean_mesh(v, f, make_manifold=True)")
        # the undirected edge of each half-edge (-1: a repeated index)
        flat_id = np.full(3 * m, -1, np.int64)
        flat_id[order] = np.searchsorted(unique_keys, sorted_keys)
        edge_id = flat_id.reshape(m, 3)
        flat_neighbour = np.full(3 * m, -1, np.int64)
        flat_edge = np.full(3 * m, -1, np.int64)
        pairs = first[counts == 2]
        h0, h1 = order[pairs], order[pairs + 1]
        flat_neighbour[h0], flat_edge[h0] = h1 // 3, h1 % 3
        flat_neighbour[h1], flat_edge[h1] = h0 // 3, h0 % 3
        neighbour = flat_neighbour.reshape(m, 3)
        neighbour_edge = flat_edge.reshape(m, 3)
        # no window enters or leaves a degenerate face
        across = neighbour >= 0
        into_degenerate = np.zeros((m, 3), np.bool_)
        into_degenerate[across] = degenerate[neighbour[across]]
        neighbour[into_degenerate | degenerate[:, None]] = -1

        # pseudo-sources: saddles, boundary vertices, pinch points, vertices of degenerate faces
        good = ~degenerate
        corner_cos = np.einsum("ijk,ijk->ij", vec, -np.roll(vec, 1, axis=1))
        corner_cos /= safe * np.roll(safe, 1, axis=1)
        angle = np.arccos(np.clip(corner_cos, -1.0, 1.0))  # corner j of face f, at f[j]
        angle_sum = np.bincount(f[good].ravel(), angle[good].ravel(), minlength=n)
        pseudo = angle_sum >= 2.0 * np.pi - SADDLE_ATOL
        boundary = (neighbour < 0) & good[:, None]
        pseudo[start[boundary]] = True
        pseudo[end[boundary]] = True
        pseudo[f[degenerate].ravel()] = True
        if m:
            pseudo[non_manifold_vertices(f)] = True
        self.n_pseudo = int(pseudo[used].sum())

        # faces around each vertex (non-degenerate only), with the vertex's corner
        corner_vertex = f[good].ravel()
        corner_face = np.repeat(np.flatnonzero(good), 3)
        corner_index = np.tile(np.arange(3), int(good.sum()))
        by_vertex = np.argsort(corner_vertex, kind="stable")
        vf_start = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(corner_vertex, minlength=n), out=vf_start[1:])
        # edges around each vertex (every proper edge, once each way)
        edge_lo = unique_keys // n
        edge_hi = unique_keys % n
        edge_len = length.ravel()[order[first]]
        tails = np.r_[edge_lo, edge_hi]
        heads = np.r_[edge_hi, edge_lo]
        by_tail = np.argsort(tails, kind="stable")
        vv_start = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(tails, minlength=n), out=vv_start[1:])

        # the fans of closed manifold vertices in angular order: a saddle reached from one
        # direction lights only its shadow; the others emit over their whole fan
        emit_all = np.zeros(n, np.bool_)
        emit_all[start[boundary]] = True
        emit_all[end[boundary]] = True
        emit_all[f[degenerate].ravel()] = True
        if m:
            emit_all[non_manifold_vertices(f)] = True
        slots = len(corner_vertex)
        fan_face = np.empty(slots, np.int64)
        fan_corner = np.empty(slots, np.int64)
        fan_flip = np.zeros(slots, np.bool_)
        fan_theta = np.zeros(slots)
        fan_start = np.empty(slots, np.int64)
        corner_entry = np.zeros((m, 3), np.int64)
        total = np.zeros(n)
        _exact_kernels.build_fans(
            np.ascontiguousarray(f), neighbour, vf_start,
            np.ascontiguousarray(corner_face[by_vertex]),
            np.ascontiguousarray(corner_index[by_vertex]), np.ascontiguousarray(angle),
            emit_all, fan_face, fan_corner, fan_flip, fan_theta, fan_start, corner_entry, total)
        # for the edge v -> u of each vertex v: the fan angle at u of the direction u -> v
        owner = np.repeat(np.arange(n), np.diff(vf_start))
        fan_keys = owner * np.int64(n) + fan_start
        fan_order = np.argsort(fan_keys, kind="stable")
        vv_tail = tails[by_tail]
        vv_head = heads[by_tail]
        back_keys = vv_head * np.int64(n) + vv_tail
        at = np.searchsorted(fan_keys[fan_order], back_keys)
        at = np.minimum(at, max(slots - 1, 0))
        found = (fan_keys[fan_order][at] == back_keys) if slots else np.zeros(0, np.bool_)
        vv_back_angle = np.where(found, fan_theta[fan_order][at] if slots else 0.0, 0.0)
        bad = ~found & ~emit_all[vv_head]
        emit_all[vv_head[bad]] = True
        self.n_emit_all = int((emit_all & pseudo & used).sum())
        # windows merge (same source, same face) only beyond a ray through a flat vertex, or
        # around a vertex whose fan does not close; on a mesh with neither (FAUST: the least
        # |2 pi - angle sum| is 2.4e-6) the merge test of every edge-list entry is skipped
        # (4% of the time; the distances are the same, merging being exact either way)
        self._merge = bool(np.any(np.abs(angle_sum[used] - 2.0 * np.pi) <= MERGE_FLAT)
                           or np.any(emit_all[used]))

        self._arrays = (
            np.ascontiguousarray(f), np.ascontiguousarray(length),
            np.ascontiguousarray(apex_x), np.ascontiguousarray(apex_y),
            np.ascontiguousarray(neighbour), np.ascontiguousarray(neighbour_edge),
            np.ascontiguousarray(pseudo),
            vf_start, fan_face, fan_corner,
            vv_start, np.ascontiguousarray(heads[by_tail]),
            np.ascontiguousarray(np.r_[edge_len, edge_len][by_tail]),
            np.ascontiguousarray(angle), emit_all, fan_flip, fan_theta, corner_entry, total,
            np.ascontiguousarray(vv_back_angle, np.float64),
            edge_id, len(unique_keys),
        )
        self.last_stats: dict[str, int] = {}
        self._local = threading.local()

    def distance(self, sources: npt.ArrayLike | None = None, *,
                 face: npt.ArrayLike | None = None, bary: npt.ArrayLike | None = None,
                 max_distance: float = np.inf,
                 stop_at: npt.ArrayLike | None = None) -> npt.NDArray[np.float64]:
        """Exact geodesic distance from the nearest source to every vertex.

        Parameters
        ----------
        sources : int or (k,) int array, optional
            Source vertices, distance 0.
        face : int or (p,) int array, optional
            Sources at points inside faces (with ``bary``; with or without ``sources``): the
            faces holding them. :class:`fmm.MeshMarcher`'s fast marching takes vertex sources
            only; these are for the exact solver.
        bary : (3,) or (p, 3) float array, optional
            Barycentric coordinates of each point in its face, in the order of the face's
            vertices: non-negative, summing to 1 (to 1e-9; renormalised). A point on an edge is
            allowed; one within ``1e-12`` (barycentric) of a vertex is that vertex.
        max_distance : float, optional
            Stop once every distance up to this value is final.
        stop_at : int or (s,) int array, optional
            Stop once these vertices' distances are final.

        Returns
        -------
        distance : (n,) float64 array
            ``inf`` at vertices not reached: in another component, in no face, beyond
            ``max_distance``, or not final when the computation stopped at ``stop_at``.

        Raises
        ------
        TypeError, ValueError
            Sources or ``stop_at`` not integer indices in ``0 .. n-1``; no source at all;
            ``face`` without ``bary`` or the reverse, ``face`` not face indices, a zero-area
            face, ``bary`` of the wrong shape, negative, not finite or not summing to 1;
            ``max_distance`` negative or NaN.

        Examples
        --------
        >>> import meshgeo
        >>> v, f = meshgeo.grid_mesh(5)
        >>> d = ExactGeodesics(v, f).distance(face=0, bary=[1 / 3, 1 / 3, 1 / 3])
        >>> bool(np.allclose(d, np.linalg.norm(v - v[f[0]].mean(axis=0), axis=1)))
        True
        """
        rows = (_NO_INDEX if sources is None
                else as_vertex_indices(sources, self.n_vertices, "sources"))
        point_face, point_bary = self._points(face, bary)
        # a point at a vertex (to 1e-12 of the face) is that vertex: the windows of a point
        # emit over its own face's edges only, which a vertex's fan does not fit into
        at_vertex = point_bary.max(axis=1) >= 1.0 - VERTEX_BARY_ATOL
        if at_vertex.any():
            corner = point_bary[at_vertex].argmax(axis=1)
            rows = np.r_[rows, self._arrays[0][point_face[at_vertex], corner]]
            point_face, point_bary = point_face[~at_vertex], point_bary[~at_vertex]
        if len(rows) == 0 and len(point_face) == 0:
            raise ValueError("give at least one source: `sources` (vertices) or `face` with "
                             "`bary` (points inside faces)")
        limit = _checked_max_distance(max_distance) / self._scale
        targets = (_NO_INDEX if stop_at is None
                   else as_vertex_indices(stop_at, self.n_vertices, "stop_at"))
        return self._run(rows, limit, targets, point_face, point_bary)

    def trace_path(self, start: int, sources: npt.ArrayLike | None = None, *,
                   face: npt.ArrayLike | None = None,
                   bary: npt.ArrayLike | None = None) -> npt.NDArray[np.float64]:
        """The exact shortest path from vertex ``start`` to the nearest source, as a polyline.

        Parameters
        ----------
        start : int
            The vertex the path starts from.
        sources, face, bary
            The sources, as in :meth:`distance`.

        Returns
        -------
        path : (p, 3) float64 array
            ``path[0] = vertices[start]``, then the points where the path crosses edges and the
            vertices (saddles, boundary vertices) it bends around, in order; the last point is
            the nearest source (a vertex or a point inside a face). Its length
            (:func:`fmm.path_length`) equals the exact distance to rounding.

        Raises
        ------
        TypeError, ValueError
            As :meth:`distance`; ``start`` not a vertex index, or not reachable from the
            sources.

        Notes
        -----
        Solved with ``stop_at=start``, keeping the windows: the path is read back from them, not
        by descending the field. From ``start``, the window whose ray lit it gives the straight
        line to its pseudo-source in the unfolding of the faces it crossed; each window's parent
        gives the previous edge crossing, down to the pseudo-source, a vertex whose own
        distance came the same way (or along an edge), down to a source.

        Examples
        --------
        >>> import meshgeo
        >>> v, f = meshgeo.grid_mesh(5)
        >>> path = ExactGeodesics(v, f).trace_path(24, 0)
        >>> bool(np.allclose(path[:, 0], path[:, 1]))  # the diagonal, a straight line
        True
        """
        target = int(as_vertex_indices(start, self.n_vertices, "start")[0])
        if np.ndim(start) != 0:
            raise ValueError(f"`start` must be one vertex index; got shape {np.shape(start)}")
        rows = (_NO_INDEX if sources is None
                else as_vertex_indices(sources, self.n_vertices, "sources"))
        point_face, point_bary = self._points(face, bary)
        if len(rows) == 0 and len(point_face) == 0:
            raise ValueError("give at least one source: `sources` (vertices) or `face` with "
                             "`bary` (points inside faces)")
        # no merging: a merged window's parents are those of one of its parts only
        dist, (lit, pool, parent) = self._solve(rows, np.inf, np.array([target]), point_face,
                                                point_bary, False)
        if not np.isfinite(dist[target]):
            raise ValueError(f"`start` {target} is not reachable from the sources")
        path = _exact_kernels.trace_windows(self._arrays[0], self._arrays[1], self._arrays[2],
                                            self._arrays[3], self._unit_vertices, lit, pool,
                                            parent, point_face, point_bary, target)
        return path * self._scale

    def _points(self, face, bary):
        """Checked ``(face, bary)`` of sources inside faces: ``(p,)`` int64, ``(p, 3)`` float."""
        if face is None and bary is None:
            return _NO_INDEX, _NO_BARY
        if face is None or bary is None:
            given = "face" if bary is None else "bary"
            raise ValueError("`face` and `bary` go together (a point inside a face: its face "
                             f"and barycentric coordinates); got only `{given}`")
        faces = np.atleast_1d(np.asarray(face))
        if faces.dtype == bool or not np.issubdtype(faces.dtype, np.integer):
            raise TypeError(f"`face` must be integer face indices; got dtype {faces.dtype}")
        if faces.ndim != 1 or faces.size == 0:
            raise ValueError(f"`face` must be a face index or a 1-D array of them; got shape "
                             f"{faces.shape}")
        if faces.min() < 0 or faces.max() >= self.n_faces:
            raise ValueError(f"`face` must be in 0..{self.n_faces - 1}; found indices in "
                             f"[{faces.min()}, {faces.max()}]")
        weights = np.asarray(bary, dtype=np.float64)
        if weights.ndim == 1:
            weights = weights[None]
        if weights.shape != (len(faces), 3):
            raise ValueError(f"`bary` must have shape ({len(faces)}, 3) (or (3,) for one point); "
                             f"got {np.shape(bary)}")
        if not np.isfinite(weights).all() or (weights < 0).any():
            raise ValueError("`bary` must be finite and non-negative")
        total = weights.sum(axis=1)
        if (np.abs(total - 1.0) > 1e-9).any():
            raise ValueError(f"`bary` rows must sum to 1; found sums in [{total.min()}, "
                             f"{total.max()}]")
        zero = self._degenerate[faces]
        if zero.any():
            raise ValueError(f"`face` {int(faces[zero][0])} has zero area: a point source needs "
                             "a face of positive area")
        return (np.ascontiguousarray(faces, np.int64),
                np.ascontiguousarray(weights / total[:, None]))

    def _run(self, rows, limit, targets, point_face=_NO_INDEX, point_bary=_NO_BARY):
        """The distances (in the mesh's units) from the checked sources."""
        return self._solve(rows, limit, targets, point_face, point_bary, self._merge)[0]

    def __getstate__(self):
        state = self.__dict__.copy()
        del state["_local"]  # the threads' buffers: made again where it is unpickled
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._local = threading.local()

    def _workspace(self):
        """This thread's buffers of the kernel (pool, origins, queue, edge heads, angles), made at
        its first solve and reused: a solve allocates nothing (rows of a matrix run on threads,
        one workspace each)."""
        work = getattr(self._local, "work", None)
        if work is None:
            # measured rows of the pool an edge (a block at least, for each edge a window
            # reached): FAUST 8.9 (blocks of 4) and 11.3 (of 8, as there), split once 5.9,
            # twice 4.6 (of 4, as there: windows merge)
            n_edges = self._arrays[-1]
            block = (_exact_kernels.EDGE_BLOCK_MERGING if self._merge
                     else _exact_kernels.EDGE_BLOCK)
            capacity = block * (n_edges + 256) + 6 * min(n_edges, 100_000)
            work = [_aligned_pool(capacity), np.empty(capacity, np.int64), np.empty(4096),
                    np.empty(4096, np.int64), np.empty(n_edges, np.int64),
                    np.empty(n_edges, np.int64), np.empty(self.n_vertices),
                    np.empty(capacity, np.int64), np.empty(self.n_vertices, np.int64),
                    np.empty(self.n_vertices), np.empty(self.n_vertices, np.int64)]
            self._local.work = work
        return work

    def _solve(self, rows, limit, targets, point_face, point_bary, merge):
        """The distances and what tracing needs: ``(dist, (lit, pool, parent))``."""
        dist = np.full(self.n_vertices, np.inf)
        lit = np.full(self.n_vertices, -1, np.int64)
        stats = np.zeros(8, np.int64)
        work = self._workspace()
        while True:
            _exact_kernels.exact_distance(*self._arrays, rows, point_face, point_bary, limit,
                                          targets, merge, dist, lit, stats, *work)
            if stats[6] == 0:
                break
            # the pool (1) or the queue (2) filled: double it, solve again (rare: the buffers
            # are kept for the thread's next solves)
            if stats[6] == 1:
                work[0] = _aligned_pool(2 * len(work[0]))
                work[1] = np.empty(2 * len(work[1]), np.int64)
                work[7] = np.empty(len(work[0]), np.int64)
            else:
                work[2] = np.empty(2 * len(work[2]))
                work[3] = np.empty(2 * len(work[3]), np.int64)
            dist.fill(np.inf)
            lit.fill(-1)
            stats.fill(0)
        used = int(stats[3])
        pool, parent = work[0][:used], work[1][:used]
        self.last_stats = {"windows_created": int(stats[0]), "windows_propagated": int(stats[1]),
                           "pseudo_source_events": int(stats[2]), "window_pool": int(stats[3]),
                           "children_trimmed_away": int(stats[4]),
                           "children_merged": int(stats[5]),
                           "queue_pops": int(stats[7])}
        dist *= self._scale
        return dist, (lit, pool, parent)
