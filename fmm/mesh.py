"""Geodesic distances on triangle meshes by fast marching (Kimmel and Sethian 1998).

:class:`MeshMarcher` does the per-mesh precomputation once (edge lengths, vertex-to-face
adjacency, the unfolding of obtuse corners and the update table) and owns everything done on
its mesh: single marches (:meth:`~MeshMarcher.distance`), distance matrices
(:meth:`~MeshMarcher.distances`), farthest point sampling (:meth:`~MeshMarcher.farthest_points`)
and shortest paths down a distance field (:meth:`~MeshMarcher.trace_path`).
:func:`geodesic_distance`, :func:`geodesic_matrix`, :func:`farthest_point_sampling` and
:func:`trace_mesh_path` are the one-off forms: each builds a marcher and calls it once.
"""

import functools
import numbers
import os
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import cast

import numpy as np
import numpy.typing as npt

from meshgeo import (
    MeshWarning,
    Progress,
    as_cache_dir,
    as_mesh,
    as_vertex_field,
    as_vertex_indices,
    code_key,
    content_key,
    load_arrays,
    resolve_n_jobs,
    save_arrays,
)
from meshgeo.tolerances import ZERO_AREA_RTOL

from . import _matrix_journal, _mesh_kernels, _mesh_matrix, _mesh_path_kernels, _mesh_table
from ._march_state import NO_INDEX as _NO_INDEX
from ._march_state import NO_VALUE as _NO_VALUE
from ._march_state import MarchState, checked_max_distance
from .exact import ExactGeodesics

# Stencil name -> split the acute corners whose cosine is below this (see _mesh_table).
STENCILS = {"compact": 0.0, "wide": 2.0}
# What `distance` and `distances` compute: fast marching, or the exact polyhedral distance.
METHODS = ("fmm", "exact")
_CACHE_PREFIX = "geodesic_matrix-"
# Vertices below all their neighbours that trace_path leaves along an edge before it calls the
# field's minimum a local one (see MeshMarcher.trace_path, Notes).
_MAX_EDGE_STEPS = 64
# What farthest point sampling returns: the points, and their radii with `return_radius`.
_Samples = npt.NDArray[np.int64] | tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]


@functools.cache
def _kernel_identity():
    """Content key of the code that computes a distance matrix: a cache key part that changes
    whenever that code does (no hand-bumped version). This module and every ``fmm`` module it
    imports, followed by :func:`meshgeo.code_key`, so a new kernel module cannot be left out."""
    return code_key(__name__, extra=(ZERO_AREA_RTOL,))


def _max_steps(n_vertices, n_faces):
    """Bound on the steps of a path descent (a descent never revisits a face crossing)."""
    return 4 * (n_vertices + n_faces) + 16


def _length_scale(v, used):
    """The largest extent of the vertices used by faces: the unit the marcher computes in."""
    lo, hi = _mesh_table.vertex_bounds(v, used)  # one pass (numpy's ptp of v[used]: 0.8 ms
    # at FAUST's 6890 vertices, 8 % of the construction)
    with np.errstate(over="ignore"):
        extent = float(np.max(hi - lo))
    if not np.isfinite(extent):
        raise ValueError("`vertices` span more than the float64 range (their extent overflows); "
                         "rescale the mesh")
    return extent if extent > 0.0 else 1.0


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
    progress : bool, optional
        Show a progress bar over the construction's steps (about 3 s of CPU at 1.3 million faces).
    callback : callable, optional
        ``callback(done, total)`` after each step of the construction (``total`` steps, each under
        a second of CPU at 1.3 million faces); an exception it raises stops the construction, as
        Ctrl-C does between two steps.

    Raises
    ------
    TypeError, ValueError
        Invalid mesh (see :func:`meshgeo.as_mesh`), unknown ``stencil``, vertices whose extent
        overflows float64.

    Warns
    -----
    MeshWarning
        When some faces are degenerate (a repeated index, or zero area:
        ``2 * area <= meshgeo.tolerances.ZERO_AREA_RTOL * longest_edge**2``): they only propagate
        along their edges.

    Notes
    -----
    The triangle update is the point-source update: the source is placed at the intersection of
    the circles of radius ``T_a`` around ``a`` and ``T_b`` around ``b`` in the plane of the
    (possibly unfolded) triangle, and ``T_q = |S - q|`` when the segment ``S q`` crosses the edge
    ``ab`` (causality); else the edge (Dijkstra) updates ``T_a + |aq|``, ``T_b + |bq|`` are used.
    This is exact on a flat unfolding given exact ``T_a``, ``T_b``, so the 1-ring and 2-ring of a
    source are exact; it tends to the planar-wave update of Kimmel and Sethian far from the source.

    Accuracy: first order in the edge length (icospheres against the great circle distance);
    ``"wide"`` has about half the error of ``"compact"`` against the exact polyhedral distance
    (tvb-gdist) on FAUST and the assignment meshes (the README has the figures). Exact on flat
    convex meshes up to the float32 rounding of the stored lengths and layouts (relative 1e-6;
    every update computes in float64). Never below the straight 3-D distance to the source: every
    value is the length of a surface path (edge updates, virtual edges inside an unfolded strip)
    or a point-source update on a real face or a one-step unfolding, which is monotone in its
    inputs and bounded below by the chord (split triangles across several unfolded faces are not
    used for that reason).

    Scale: the marcher works on the mesh divided by its largest extent and multiplies the
    results back, so distances scale with the mesh over the whole float64 range: ``s * v`` gives
    ``s`` times the distances up to the rounding of that division (4e-16 relative on FAUST for
    ``s`` from 1e-50 to 1e40; a stored float32 length that rounds the other way can add 1e-7).

    Several sources: a triangle update combines two bases only if both were reached from the same
    source; across a bisector the edge updates take over (real paths, at most one edge longer).

    Cost: O(n log n) a march, the precomputation O(m). One marcher may serve several threads.
    Memory: the marcher holds about 398 bytes a vertex with ``"wide"`` (the update table 388, the
    relabelling, one thread's work array and its heap, which holds the front: a few kB; see
    :attr:`nbytes`) and 206 with ``"compact"``; its construction peaks at about 1.0 kB a vertex
    (``docs/library/mesh.md``, Big meshes and Session 11).

    Non-manifold edges, boundaries and degenerate faces stop the unfolding there (the corner keeps
    its own triangle); vertices in no face get ``inf`` unless they are sources themselves.

    Examples
    --------
    >>> import meshgeo
    >>> v, f = meshgeo.icosphere(3)
    >>> marcher = MeshMarcher(v, f)
    >>> d = marcher.distance(0)
    >>> bool(abs(d.max() - np.pi) < 0.05)
    True
    """

    def __init__(self, vertices: npt.ArrayLike, faces: npt.ArrayLike, *,
                 stencil: str = "wide", progress: bool = False,
                 callback: Callable[[int, int], object] | None = None) -> None:
        v, f = as_mesh(vertices, faces)
        if not isinstance(stencil, str) or stencil not in STENCILS:
            raise ValueError(f"`stencil` must be one of {tuple(STENCILS)}; got {stencil!r}")
        with Progress(_mesh_table.BUILD_STEPS + 1, progress=bool(progress), callback=callback,
                      desc="marcher") as bar:
            self._build(v, f, stencil, lambda: bar.advance(1))

    def _build(self, v: npt.NDArray[np.float64], f: npt.NDArray[np.int64], stencil: str,
               step: Callable[[], object]) -> None:
        used = np.zeros(len(v), np.bool_)
        used[f.ravel()] = True
        scale = _length_scale(v, used)
        unit_v = v / scale
        n_degenerate = _mesh_table.count_degenerate_faces(unit_v, f, ZERO_AREA_RTOL)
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
        self._vertices, self._faces, self._used = v, f, used
        self._scale = scale
        step()
        # the inverse relabelling (`order`) is not kept: 4 B a vertex (see _slowness)
        table, self.n_split, _, self._rank = _mesh_table.build_update_table(
            unit_v, f, STENCILS[stencil], ZERO_AREA_RTOL, step
        )
        # the table, the relabelling and unit, each thread's heap (shared with IntrinsicMarcher)
        self._march = MarchState(table, self._rank, scale)
        self._face_csr = None  # faces around each vertex, built by the first trace_path
        self._unit_vertices = None  # vertices / scale, kept from the first trace_path on
        self._exact: ExactGeodesics | None = None  # built by the first method="exact" call

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays the marcher holds: the update table, the relabelling, the used-vertex
        flags and the calling thread's heap and work arrays (allocated here if this thread has not
        marched yet; each marching thread has its own; the heap holds the front, a few thousand
        items, as large as this thread's widest front so far). The mesh's arrays are the
        caller's when they were float64 and int64 already, and are not counted."""
        return self._march.nbytes(self._used)

    # ----------------------------------------------------------------------------- checks
    def _sources(self, sources, name="sources"):
        return as_vertex_indices(sources, self.n_vertices, name)

    def _slowness(self, cost):
        """The slowness in the table's vertex labels, and whether there is one."""
        if cost is None:
            return _NO_VALUE, False  # never written: the kernels read it only when weighted
        slowness = np.empty(self.n_vertices)  # a scatter by `rank`: no inverse relabelling kept
        slowness[self._rank] = as_vertex_field(cost, self.n_vertices, "cost", positive=True)
        return slowness, True

    @property
    def _table(self):
        """The update table (the march state's: on huge pages from the second march on)."""
        return self._march.table

    # ----------------------------------------------------------------------------- marching
    def distance(self, sources: npt.ArrayLike, *, cost: npt.ArrayLike | None = None,
                 max_distance: float = np.inf, stop_at: npt.ArrayLike | None = None,
                 method: str = "fmm") -> npt.NDArray[np.float64]:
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
        method : {"fmm", "exact"}, optional
            ``"fmm"`` (default): fast marching. ``"exact"``: the exact polyhedral geodesic
            distance by window propagation (:class:`fmm.exact.ExactGeodesics`, built at the first
            such call and kept); no ``cost``, a manifold mesh.

        Returns
        -------
        distance : (n,) float64 array
            ``inf`` at vertices not reached: in another connected component, in no face, beyond
            ``max_distance``, or left when the march stopped at ``stop_at``.

        Raises
        ------
        TypeError, ValueError
            Sources or ``stop_at`` not integer indices in ``0 .. n-1``, ``cost`` of the wrong
            shape, not positive and finite, ``max_distance`` negative or NaN, an unknown
            ``method``; with ``method="exact"``: a ``cost``, non-manifold ``faces``.

        Examples
        --------
        >>> import meshgeo
        >>> v, f = meshgeo.grid_mesh(11)
        >>> d = MeshMarcher(v, f).distance(0)
        >>> bool(np.allclose(d, np.linalg.norm(v - v[0], axis=1)))
        True
        """
        if method != "fmm":
            return self._exact_solver(method, cost).distance(sources, max_distance=max_distance,
                                                             stop_at=stop_at)
        rows = self._march.source_rows(sources, self.n_vertices)
        slowness, weighted = self._slowness(cost)
        if max_distance is not np.inf:
            max_distance = checked_max_distance(max_distance)
        stop_at = (_NO_INDEX if stop_at is None
                   else self._rank[self._sources(stop_at, "stop_at")])
        return self._march.march(rows, max_distance, slowness, weighted, stop_at)

    def distances(self, sources: npt.ArrayLike | None = None, *, cost: npt.ArrayLike | None = None,
                  symmetric: bool = True, n_jobs: int | None = None, progress: bool = False,
                  callback: Callable[[int, int], object] | None = None,
                  cache_dir: str | os.PathLike | None = None, out: str | os.PathLike | None = None,
                  dtype: npt.DTypeLike = np.float64, mask: npt.ArrayLike | None = None,
                  method: str = "fmm") -> npt.NDArray[np.floating]:
        """Geodesic distances from each source to every vertex, one full march a source.

        Parameters
        ----------
        sources : (k,) int array, optional
            Source vertices (rows of the result); default all ``n`` vertices (all not excluded
            by ``mask``).
        cost : (n,) float array, optional
            Per-vertex slowness, as in :meth:`distance`.
        symmetric : bool, optional
            Average the matrix with its transpose where both are known: on all pairs the result
            is ``(D + D.T) / 2``; with given sources the ``(k, k)`` block of the source columns
            is averaged with its transpose. Fast marching is not exactly symmetric (``D[i, j]``
            and ``D[j, i]`` differ by the discretisation error).
        n_jobs : int, optional
            Threads (each runs ``nogil`` marches on its own buffers); ``None`` or ``-1``: all
            cores.
        progress : bool, optional
            Show a progress bar (updated once per block of sources).
        callback : callable, optional
            ``callback(done, total)`` with the number of rows done (of the rows left to do, when
            resuming ``out``); an exception it raises stops the work.
        cache_dir : str or os.PathLike, optional
            Directory of an on-disk cache. The file name is a hash of the mesh, the stencil,
            ``cost``, ``sources``, ``symmetric``, ``dtype``, ``mask`` and the marching code
            itself; the file is written atomically with a checksum, and one that fails to load
            or check is reported with a ``MeshWarning`` and recomputed. Not with ``out``.
        out : str or os.PathLike, optional
            A ``.npy`` file to stream the matrix to, block of rows after block of rows, for
            matrices larger than memory: memory use besides the file is a few blocks of rows.
            ``PATH`` is a complete, verified matrix or does not exist: the rows are written (with
            ordinary writes, fsynced) to ``PATH.partial`` beside a journal ``PATH.journal`` of the
            finished row blocks and their SHA-256, so a run that was interrupted (Ctrl-C, a kill,
            a full disk) resumes where it stopped with the same arguments; the finished file gets
            the checksum record ``PATH.sha256.json`` and is renamed to ``PATH``. A finished file is
            verified (every block) and returned; one whose blocks fail their checksums
            (truncated, changed) has those blocks recomputed, with a ``MeshWarning``. An existing
            file that is not a result of this computation is refused. See
            :func:`fmm.verify_matrix`.
        dtype : {numpy.float64, numpy.float32}, optional
            Of the result; float32 halves the memory (or file) and keeps 7 digits, more than the
            accuracy of the march.
        mask : (n,) bool array, optional
            ``True`` at vertices excluded as sources and targets (e.g. a medial wall): their rows
            and columns are left out. Paths may still cross them; remove their faces to forbid
            that.
        method : {"fmm", "exact"}, optional
            As in :meth:`distance`; ``"exact"`` rows are exact (``D`` symmetric up to rounding).

        Returns
        -------
        D : (k, c) array of ``dtype``
            ``D[r, j]`` the distance from ``sources[r]`` to the ``j``-th vertex not excluded by
            ``mask`` (every vertex: ``c = n``); ``inf`` where unreachable. With ``out``, the file
            opened read-only (``np.load(out, mmap_mode="r")``).

        Raises
        ------
        TypeError, ValueError
            Invalid sources (or sources excluded by ``mask``), ``cost``, ``n_jobs``,
            ``callback``, ``cache_dir``, ``out``, ``dtype`` or ``mask``; a matrix larger than the
            available memory (the message gives both sizes).
        OSError
            With ``out``: a matrix larger than the free disk, or a write that fails (a disk that
            fills up); the message names the file and the bytes needed. The rows written so far
            stay in ``PATH.partial`` for the next call.
        KeyboardInterrupt
            On Ctrl-C, after the marches under way (one a thread) end.

        Notes
        -----
        Cost: ``k`` marches spread over ``n_jobs`` threads, and ``k c`` items of memory (380 MB of
        float64 for all pairs of a 6890-vertex mesh) unless streamed to ``out``. The memory check
        reads ``MemAvailable`` of ``/proc/meminfo`` (none where that is missing).

        Examples
        --------
        >>> import meshgeo
        >>> v, f = meshgeo.icosphere(1)
        >>> D = MeshMarcher(v, f).distances(n_jobs=1)
        >>> D.shape, bool(np.array_equal(D, D.T))
        ((42, 42), True)
        """
        n = self.n_vertices
        keep = excluded = None
        if mask is not None:
            excluded = np.asarray(mask)
            if excluded.dtype != np.bool_:
                raise TypeError("`mask` must be a bool array (True = excluded); got dtype "
                                f"{excluded.dtype}")
            if excluded.shape != (n,):
                raise ValueError(f"`mask` must have shape ({n},), one flag a vertex; got "
                                 f"{excluded.shape}")
            keep = np.flatnonzero(~excluded)
            if keep.size == 0:
                raise ValueError("`mask` excludes every vertex")
        exact = None if method == "fmm" else self._exact_solver(method, cost)
        given = sources is not None
        if given:
            rows = self._sources(sources)
            if excluded is not None and excluded[rows].any():
                raise ValueError(f"`sources` include vertices excluded by `mask`: "
                                 f"{rows[excluded[rows]][:5].tolist()}")
        else:
            rows = np.arange(n, dtype=np.int64) if keep is None else keep
        slowness, weighted = self._slowness(cost)
        if not isinstance(symmetric, (bool, np.bool_)):
            raise TypeError(f"`symmetric` must be a bool; got {type(symmetric).__name__}")
        symmetric = bool(symmetric)
        try:
            value_type: np.dtype | None = np.dtype(dtype)
        except TypeError:
            value_type = None
        if value_type is None or value_type not in (np.float64, np.float32):
            raise ValueError("`dtype` must be numpy.float64 or numpy.float32")
        dtype = value_type
        workers = resolve_n_jobs(n_jobs)
        directory = as_cache_dir(cache_dir)
        if out is not None and directory is not None:
            raise ValueError("give `cache_dir` or `out`, not both (`out` keeps its own progress "
                             "record)")
        shape = (len(rows), n if keep is None else len(keep))
        key = content_key(_kernel_identity(), self._vertices, self._faces,
                          self.stencil if exact is None else "exact",
                          "uniform" if cost is None else slowness, rows if given else "all",
                          symmetric, value_type.str, "all" if keep is None else keep)
        todo = np.arange(len(rows))
        stream = chunk = None
        if out is not None:
            stream = _matrix_journal.StreamedMatrix(out, shape, dtype, key)
            if stream.complete:
                return stream.result()
            try:
                todo = stream.todo()
                chunk = stream.layout.rows
                self._march_rows(rows, stream, todo, keep, slowness, weighted, workers, progress,
                                 callback, stream.block_done, chunk=chunk, exact=exact)
                if symmetric:
                    matrix = stream.open_for_update()
                    final = stream.final_rows
                    if final.any():  # a finished file's damaged blocks, recomputed
                        columns, first = np.arange(len(rows)), np.arange(len(rows))
                        if given:
                            columns = rows if keep is None else np.searchsorted(keep, rows)
                            unique, first = np.unique(rows, return_index=True)
                            first = first[np.searchsorted(unique, rows)]
                        _matrix_journal.repair_symmetric(matrix, columns, first, final)
                    elif given:
                        self._symmetrize_columns(matrix, rows, keep)
                    else:
                        _symmetrize(np.asarray(matrix), workers)
                    matrix.flush()
                    del matrix
                return stream.finish()
            finally:
                stream.close()
        else:
            _mesh_matrix.check_memory(shape, dtype)
            path = None
            if directory is not None:
                path = directory / f"{_CACHE_PREFIX}{key}.npz"
                cached = load_arrays(path, key, expect={"distance": (shape, dtype)})
                if cached is not None:
                    return cached["distance"]
            # Every row is written by a march before the matrix is returned (an interrupted run
            # raises): no fill, whose page faults and 380 MB of writes on FAUST would come
            # before any march starts; the pages are touched by the marching threads instead.
            matrix = np.empty(shape, dtype)
        self._march_rows(rows, matrix, todo, keep, slowness, weighted, workers, progress, callback,
                         None, exact=exact)
        if symmetric:
            if given:
                self._symmetrize_columns(matrix, rows, keep)
            else:
                _symmetrize(np.asarray(matrix), workers)
        if path is not None and directory is not None:
            directory.mkdir(parents=True, exist_ok=True)
            save_arrays(path, key, distance=matrix)
        return matrix

    @staticmethod
    def _symmetrize_columns(matrix, rows, keep):
        """Average the block of the source columns of ``matrix`` with its transpose, in place."""
        columns = rows if keep is None else np.searchsorted(keep, rows)
        unique, first = np.unique(rows, return_index=True)
        _mesh_kernels.symmetrize_columns_in_place(np.asarray(matrix), columns,
                                                  first[np.searchsorted(unique, rows)])

    def _exact_solver(self, method, cost):
        """The marcher's exact solver (built at the first call), for ``method="exact"``."""
        if not isinstance(method, str) or method not in METHODS:
            raise ValueError(f"`method` must be one of {METHODS}; got {method!r}")
        if cost is not None:
            raise ValueError("`cost` is not supported with method=\"exact\" (exact geodesics "
                             "are unweighted); use method=\"fmm\"")
        if self._exact is None:
            self._exact = ExactGeodesics(self._vertices, self._faces)
        return self._exact

    def _march_rows(self, rows, matrix, todo, keep, slowness, weighted, workers, progress, callback,
                    mark_done, chunk=None, exact=None):
        """Fill ``matrix[i]`` with the march from ``rows[i]`` for each ``i`` in ``todo``, its
        columns the vertices ``keep`` (all: None), on ``workers`` threads, ``chunk`` rows a block
        (default: chosen by ``run_rows``)."""
        march, table = self._march, self._march.marching_table(len(todo))
        direct = (keep is None and isinstance(matrix, np.ndarray)
                  and not isinstance(matrix, np.memmap) and len(todo) == len(rows))

        def march_block(a, b, stop):
            if exact is not None:  # one exact solve a row (each releases the GIL)
                index = todo[a:b]
                block = np.empty((b - a, self.n_vertices))
                for r, i in enumerate(index):
                    if stop[0]:
                        return  # an interrupted block is not written
                    block[r] = exact.distance(rows[i])
                matrix[index] = block if keep is None else block[:, keep]
                return
            if direct:  # straight into the result
                march.march_rows(table, rows[a:b], matrix[a:b], stop, slowness, weighted)
                return
            index = todo[a:b]
            buffer = np.empty((b - a, self.n_vertices))
            done = march.march_rows(table, rows[index], buffer, stop, slowness, weighted)
            if done == b - a:  # an interrupted block is not written
                matrix[index] = buffer if keep is None else buffer[:, keep]

        on_done = None if mark_done is None else (lambda a, b: mark_done(todo[a:b]))
        _mesh_matrix.run_rows(march_block, len(todo), workers, progress=progress, callback=callback,
                              desc="geodesic matrix", on_done=on_done, chunk=chunk)

    def farthest_points(self, n: int, *, first: int = 0, cost: npt.ArrayLike | None = None,
                        return_radius: bool = False, progress: bool = False,
                        callback: Callable[[int, int], object] | None = None,
                        ) -> _Samples:
        """Greedy farthest point sampling: each point is the vertex farthest from all earlier ones.

        ``points[j + 1] = argmax_i min_{l <= j} d(points[l], i)``, ``d`` the fast-marching
        geodesic distance (or weighted travel time with ``cost``).

        Parameters
        ----------
        n : int
            Number of points, ``1 <= n <=`` the number of vertices used by some face.
        first : int, optional
            The first point.
        cost : (n_vertices,) float array, optional
            Per-vertex slowness ``> 0``, as in :meth:`distance`.
        return_radius : bool, optional
            Also return ``radius[j]``, the distance from ``points[j]`` to the earlier points when
            it was chosen (the covering radius of the first ``j`` points; ``inf`` for ``j = 0``).
        progress : bool, optional
            Show a progress bar (counting points).
        callback : callable, optional
            ``callback(done, total)`` with the number of points done; an exception it raises
            stops the work.

        Returns
        -------
        points : (n,) int64 array
            Distinct vertex indices, ``points[0] == first``.
        radius : (n,) float64 array
            Only with ``return_radius``; non-increasing within one connected component.

        Raises
        ------
        TypeError, ValueError
            Invalid ``cost`` or ``callback``, ``n`` not an integer in range, ``first`` not a
            vertex used by a face.

        Notes
        -----
        Each new point updates the running minimum distance with one march from that point only,
        stopped early: a vertex is not expanded when its distance is not below the running
        minimum there (what lies beyond is closer to an earlier point); it is still accepted, as
        a base for the triangle updates of its neighbours. The total work is about that of a few
        full marches. Near that boundary a vertex can still lack a base and take an edge update,
        a little above the distance a full march would give it (by less than one edge length),
        which can only change the choice between nearly equally far candidates.

        Vertices used by no face are never chosen. On a mesh with several connected components
        the other components are infinitely far, so each gets a point as soon as possible.

        Examples
        --------
        >>> import meshgeo
        >>> v, f = meshgeo.icosphere(3)
        >>> points = MeshMarcher(v, f).farthest_points(2)
        >>> bool(v[points[0]] @ v[points[1]] < -0.95)
        True
        """
        eligible = self._used
        n_eligible = int(eligible.sum())
        if isinstance(n, bool) or not isinstance(n, numbers.Integral):
            raise TypeError(f"`n` must be an integer; got {type(n).__name__}")
        if not 1 <= n <= n_eligible:
            raise ValueError(f"`n` must be in 1..{n_eligible} (the vertices used by faces); "
                             f"got {n}")
        if isinstance(first, bool) or not isinstance(first, numbers.Integral):
            raise TypeError(f"`first` must be an integer vertex index; got {type(first).__name__}")
        if not 0 <= first < self.n_vertices:
            raise ValueError(f"`first` must be in 0..{self.n_vertices - 1}; got {first}")
        if not eligible[first]:
            raise ValueError(f"`first` = {first} is a vertex used by no face; pick a mesh vertex")
        slowness, weighted = self._slowness(cost)
        n = int(n)
        points = np.empty(n, np.int64)
        radius = np.empty(n)
        points[0] = first
        radius[0] = np.inf
        limit = np.full(self.n_vertices, np.inf)
        chosen = np.zeros(self.n_vertices, np.bool_)
        reporting = progress or callback is not None
        # One kernel call for all points, or about a hundred blocks when someone is watching.
        block = max(1, n // 100) if reporting else n
        with Progress(n, progress=progress, callback=callback, desc="farthest points") as bar:
            table = self._march.marching_table(n)
            for begin in range(0, n, block):
                end = min(begin + block, n)
                self._march.farthest_points(table, eligible, points, radius, limit, chosen,
                                            begin, end, slowness, weighted)
                bar.advance(end - begin)
        radius *= self._scale
        if return_radius:
            return points, radius
        return points

    # ----------------------------------------------------------------------------- paths
    def trace_path(self, distance: npt.ArrayLike, start: int, *,
                   method: str = "fmm") -> npt.NDArray[np.float64]:
        """Polyline on the surface from vertex ``start`` down ``-grad distance`` to a source.

        Parameters
        ----------
        distance : (n,) float array
            A distance field, typically from :meth:`distance`; ``inf`` marks unreachable
            vertices (faces touching them are not used), NaN is refused.
        start : int
            Vertex to start from; ``distance[start]`` must be finite.
        method : {"fmm", "exact"}, optional
            ``"fmm"`` (default): descend ``distance``. ``"exact"``: the exact shortest path to
            the nearest of the field's sources (the vertices where ``distance <= 0``), read from
            the windows of the exact solver (:meth:`fmm.ExactGeodesics.trace_path`), not by
            descending the field; its length equals the exact distance to rounding.

        Returns
        -------
        path : (p, 3) float64 array
            ``path[0] = vertices[start]``; then the points where the path crosses edges and the
            vertices it passes through; the last point is a vertex with ``distance <= 0`` (a
            source).

        Raises
        ------
        TypeError, ValueError
            Invalid ``distance``, ``start`` not a vertex index or unreachable; a descent that
            ends at a local minimum with ``distance > 0`` (a field that is not a distance from
            its zero set; the message names the vertex and its value) or runs out of steps.

        Notes
        -----
        In each face the field is linear; the path follows its negative gradient straight across
        the face and continues in the face on the other side of the edge it crosses. Where the
        gradient points out of the face (at a vertex, or back across the edge it came through: a
        valley along an edge), it follows the steepest descending edge instead. The interpolated
        distance decreases strictly along the path, so it cannot cycle; the steps are bounded by
        ``4 (n + m) + 16`` all the same. Faces with ``2 * area <= ZERO_AREA_RTOL * longest**2``
        are not entered. Cost: O(path length) face visits.

        A march can leave a vertex below all its neighbours: its value comes from a triangle update
        whose virtual source lies across the opposite edge, a descent the linear interpolant does
        not show. The path leaves such a vertex ``v`` along the edge to the neighbour ``u`` that
        minimises ``distance[u] + |u - v|`` (for the descent only, ``distance[v]`` is raised to
        that value); only after 64 such vertices is a minimum reported as an error.

        Examples
        --------
        >>> import meshgeo
        >>> v, f = meshgeo.grid_mesh(11)
        >>> marcher = MeshMarcher(v, f)
        >>> path = marcher.trace_path(marcher.distance(0), 120)
        >>> bool(np.array_equal(path[0], v[120]) and np.array_equal(path[-1], v[0]))
        True
        """
        n = self.n_vertices
        array = np.asarray(distance)
        if array.dtype.kind == "f" and np.isposinf(array).any():
            as_vertex_field(np.where(np.isposinf(array), 0.0, array), n, "distance")
            dist = np.ascontiguousarray(array, dtype=np.float64)
        else:
            dist = as_vertex_field(array, n, "distance")
        if np.isneginf(dist).any():
            raise ValueError("`distance` must not contain -inf")
        if isinstance(start, bool) or not isinstance(start, numbers.Integral):
            raise TypeError(f"`start` must be an integer vertex index; got {type(start).__name__}")
        if not 0 <= start < n:
            raise ValueError(f"`start` must be in 0..{n - 1}; got {start}")
        if not np.isfinite(dist[start]):
            raise ValueError(f"`start` = {start} is unreachable: distance[{start}] is "
                             f"{dist[start]}")
        if method != "fmm":
            sources = np.flatnonzero(dist <= 0)
            if len(sources) == 0:
                raise ValueError("`distance` has no source (no vertex with distance <= 0) for "
                                 "method=\"exact\"")
            return self._exact_solver(method, None).trace_path(int(start), sources)
        if self._face_csr is None:  # the vertices first: another thread tests the faces
            self._unit_vertices = self._vertices / self._scale
            self._face_csr = _mesh_table.vertex_face_csr(self._faces, n)
        unit_v = cast(npt.NDArray[np.float64], self._unit_vertices)
        ptr, face_of = self._face_csr
        max_steps = _max_steps(n, self.n_faces)
        unit_dist = dist / self._scale  # a copy: raised at stuck vertices below
        first_stuck = None
        for _ in range(_MAX_EDGE_STEPS + 1):
            path, status = _mesh_path_kernels.trace_path(
                unit_v, self._faces, unit_dist, int(start), ptr, face_of, max_steps,
                ZERO_AREA_RTOL, self._vertices,
            )
            if status != _mesh_path_kernels.LOCAL_MINIMUM:
                break
            end = int(np.argmin(np.sum((self._vertices - path[-1]) ** 2, axis=1)))
            first_stuck = end if first_stuck is None else first_stuck
            # A vertex below all its neighbours: a triangle update of the march can give one (its
            # value comes from a virtual source across the opposite edge, which the linear
            # interpolant does not see). Leave it along the edge of the shortest edge path.
            neighbours = np.unique(self._faces[face_of[ptr[end]:ptr[end + 1]]])
            lengths = np.linalg.norm(unit_v[neighbours] - unit_v[end], axis=1)
            usable = (lengths > 0) & np.isfinite(unit_dist[neighbours])
            if not usable.any():
                break
            unit_dist[end] = np.min(unit_dist[neighbours[usable]] + lengths[usable])
        if status == _mesh_path_kernels.LOCAL_MINIMUM:
            end = first_stuck
            raise ValueError(f"`distance` has a local minimum distance = {dist[end]:.6g} at "
                             f"vertex {end} that is not a source (distance <= 0); is it a "
                             "distance field?")
        if status == _mesh_path_kernels.STEP_LIMIT:
            raise ValueError(f"the descent of `distance` did not reach a source in {max_steps} "
                             "steps; is it a distance field?")
        return path


# --------------------------------------------------------------------------------- one-off forms
def _symmetrize(matrix, workers):
    """``matrix <- (matrix + matrix.T) / 2`` in place, on ``workers`` threads: block rows split
    so that each thread averages about as many pairs (block row ``b`` of ``k`` holds ``k - b``
    blocks of the upper triangle)."""
    blocks = -(-matrix.shape[0] // _mesh_kernels.SYMMETRIZE_BLOCK)
    parts = max(1, min(workers, blocks // 4))
    # the first b block rows hold a share 1 - (1 - b / blocks)**2 of the triangle
    bounds = ([0] + [int(round(blocks * (1.0 - np.sqrt(1.0 - i / parts))))
                     for i in range(1, parts)] + [blocks])
    if parts == 1:
        _mesh_kernels.symmetrize_in_place(matrix, 0, blocks)
        return
    with ThreadPoolExecutor(max_workers=parts) as pool:
        for future in [pool.submit(_mesh_kernels.symmetrize_in_place, matrix, a, b)
                       for a, b in zip(bounds[:-1], bounds[1:])]:
            future.result()


def geodesic_distance(vertices: npt.ArrayLike, faces: npt.ArrayLike, sources: npt.ArrayLike, *,
                      stencil: str = "wide", cost: npt.ArrayLike | None = None,
                      max_distance: float = np.inf,
                      stop_at: npt.ArrayLike | None = None) -> npt.NDArray[np.float64]:
    """Geodesic distance from the nearest source to every vertex of a triangle mesh.

    One-off form of ``MeshMarcher(vertices, faces, stencil=stencil).distance(sources, ...)``;
    build a :class:`MeshMarcher` to march several times on one mesh.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    sources : int or (k,) int array
    stencil
        See :class:`MeshMarcher`.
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
    return MeshMarcher(vertices, faces, stencil=stencil).distance(
        sources, cost=cost, max_distance=max_distance, stop_at=stop_at
    )


def geodesic_matrix(vertices: npt.ArrayLike, faces: npt.ArrayLike,
                    sources: npt.ArrayLike | None = None, *, stencil: str = "wide",
                    cost: npt.ArrayLike | None = None, symmetric: bool = True,
                    n_jobs: int | None = None, progress: bool = False,
                    callback: Callable[[int, int], object] | None = None,
                    cache_dir: str | os.PathLike | None = None,
                    out: str | os.PathLike | None = None, dtype: npt.DTypeLike = np.float64,
                    mask: npt.ArrayLike | None = None,
                    method: str = "fmm") -> npt.NDArray[np.floating]:
    """Geodesic distances from each source to every vertex, one fast march a source.

    One-off form of ``MeshMarcher(vertices, faces, stencil=stencil).distances(sources, ...)``.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    sources : (k,) int array, optional
        Source vertices (rows of the result); default all ``n`` vertices.
    stencil
        See :class:`MeshMarcher`.
    cost, symmetric, n_jobs, progress, callback, cache_dir, out, dtype, mask, method
        See :meth:`MeshMarcher.distances` (``method="exact"``: exact rows).

    Returns
    -------
    D : (k, n) array of ``dtype``
        ``D[r, j]`` the distance from ``sources[r]`` to vertex ``j``; ``inf`` where unreachable
        (columns of the vertices not excluded by ``mask``; the file opened read-only with ``out``).

    Examples
    --------
    >>> import meshgeo
    >>> v, f = meshgeo.icosphere(2)
    >>> D = geodesic_matrix(v, f, [0, 5], n_jobs=1)
    >>> D.shape, float(D[0, 0])
    ((2, 162), 0.0)
    """
    return MeshMarcher(vertices, faces, stencil=stencil).distances(
        sources, cost=cost, symmetric=symmetric, n_jobs=n_jobs, progress=progress,
        callback=callback, cache_dir=cache_dir, out=out, dtype=dtype, mask=mask, method=method,
    )


def farthest_point_sampling(vertices: npt.ArrayLike, faces: npt.ArrayLike, n: int, *,
                            stencil: str = "wide", first: int = 0,
                            cost: npt.ArrayLike | None = None, return_radius: bool = False,
                            progress: bool = False,
                            callback: Callable[[int, int], object] | None = None,
                            ) -> _Samples:
    """Greedy farthest point sampling of mesh vertices by geodesic distance.

    One-off form of ``MeshMarcher(vertices, faces, stencil=stencil).farthest_points(n, ...)``.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (m, 3) int array
    n : int
        Number of points.
    stencil
        See :class:`MeshMarcher`.
    first, cost, return_radius, progress, callback
        See :meth:`MeshMarcher.farthest_points`.

    Returns
    -------
    points : (n,) int64 array
    radius : (n,) float64 array
        Only with ``return_radius``.

    Examples
    --------
    >>> import meshgeo
    >>> v, f = meshgeo.grid_mesh(5)
    >>> farthest_point_sampling(v, f, 2).tolist()
    [0, 24]
    """
    return MeshMarcher(vertices, faces, stencil=stencil).farthest_points(
        n, first=first, cost=cost, return_radius=return_radius, progress=progress, callback=callback
    )


def trace_mesh_path(vertices: npt.ArrayLike, faces: npt.ArrayLike, distance: npt.ArrayLike,
                    start: int) -> npt.NDArray[np.float64]:
    """Polyline on the surface from vertex ``start`` down ``-grad distance`` to a source.

    One-off form of ``MeshMarcher(vertices, faces).trace_path(distance, start)``.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    distance : (n,) float array
    start : int
        See :meth:`MeshMarcher.trace_path`.

    Returns
    -------
    path : (p, 3) float64 array

    Examples
    --------
    >>> import meshgeo
    >>> v, f = meshgeo.grid_mesh(11)
    >>> path = trace_mesh_path(v, f, geodesic_distance(v, f, 0), 120)
    >>> bool(np.allclose(path[:, 0], path[:, 1]))
    True
    """
    return MeshMarcher(vertices, faces).trace_path(distance, start)
