"""Geodesic distance on any triangle mesh through its intrinsic Delaunay triangulation.

The tufted cover of the mesh (:func:`meshgeo.tufted_delaunay`: non-manifold edges and vertices,
slivers, duplicated faces), flipped to intrinsic Delaunay, marched by :class:`fmm.MeshMarcher`'s
kernel over the update table built from the cover's edge lengths and gluing; results at the input
vertices. Measurements against tvb-gdist and :class:`fmm.MeshMarcher` are in
``docs/library/robust.md``.
"""

import numbers
import warnings
from typing import Any

import numpy as np
import numpy.typing as npt

from meshgeo import MeshWarning, as_mesh, as_vertex_indices, tufted_delaunay
from meshgeo.tolerances import MOLLIFY_FACTOR, ZERO_AREA_RTOL

from . import _intrinsic_table
from ._march_state import MarchState, checked_max_distance

#: Stencil name -> split the acute corners whose cosine is below this (as MeshMarcher's).
STENCILS = {"compact": 0.0, "wide": 2.0}
#: A cover base longer than the straight segment between its ends (plus the mollification) by
#: more than this, relative, is made straight (``_intrinsic_table.straight_bases``): above the
#: rounding of the lengths, below any bend that matters (docs/library/robust.md).
STRAIGHT_BASE_RTOL = 1e-6


class IntrinsicMarcher:
    """Fast marching on the intrinsic Delaunay triangulation of a mesh's tufted cover.

    Parameters
    ----------
    vertices : (n, 3) float64 array
        Finite vertex positions.
    faces : (m, 3) int array
        Any triangles: non-manifold edges and vertices, boundaries, duplicated, sliver and
        zero-area faces, several components. Faces repeating a vertex are dropped (warning).
    mollify_factor : float, optional
        Intrinsic mollification (:func:`spectral.robust_laplacian`'s, default ``1e-5`` of the
        mean edge length): makes zero-area faces proper triangles.
    stencil : {"wide", "compact"}, optional
        :class:`fmm.MeshMarcher`'s stencils, on the cover (default ``"wide"``).
    input_edges : bool, optional
        Also update along the input's edges (default): each is a path on the surface, and the
        flips take some out of the triangulation. Off only to measure the difference.
    cut_non_manifold : bool, optional
        Cut the mesh along its non-manifold edges first (default; see Notes). Off only to
        measure the difference.
    loose_faces : bool, optional
        With the cut, also update the faces cut off at a non-manifold edge (or at one of
        several pairs) through their own plane from the edge's ends (default; see Notes).
    straight_bases : bool, optional
        Make the base of each update triangle the straight segment between its ends where the
        cover's edge there is longer (default; see Notes). Off only to measure the difference.

    Attributes
    ----------
    n_vertices : int
    n_flips : int
        Edges of the cover flipped to make it Delaunay.
    n_split : int
        Corners of the cover updated through a virtual split (both sheets counted).
    n_copies : int
        Vertex copies made by cutting along the non-manifold edges (see Notes).
    mollification : float
        The length ``ε`` added to every edge (0 unless some face is nearly degenerate).

    Raises
    ------
    ValueError, TypeError
        For malformed input (as :func:`meshgeo.as_mesh`), a negative ``mollify_factor``, an
        unknown ``stencil``, vertices whose extent overflows float64, or a mesh all of whose
        faces repeat a vertex.

    Notes
    -----
    The cover is :class:`fmm.MeshMarcher`'s mesh here: its update table (the corner triangles,
    the Kimmel-Sethian splits of obtuse corners by unfolding, virtual edges, the wide stencil) is
    built from the cover's intrinsic edge lengths, and the unfolding crosses an edge into the
    face glued there in the cover (halfedges: the two sheets share vertex labels).
    A sliver of the input becomes well-shaped triangles across it (the intrinsic Delaunay
    triangulation has no angle sum above π opposite any edge). Before the cover, the mesh is cut
    along its non-manifold edges: at each, the faces are paired flattest first (the surface
    continuing across) and stay glued in pairs, the others (fins) are cut off, each vertex
    getting a copy per fan of faces left joined, the copies joined by edges of length 0; a cut-off
    face is then reached from the ends of its edge, as in :class:`fmm.MeshMarcher` (the tufted
    cover glues a fin between the faces beside it, and its flips made paths across the edge go
    round the fin): such faces keep their own update triangle in their input plane beside the
    cover's. A flipped edge of the cover can be a geodesic bent over a fold (a boundary edge,
    whose two sides the cover glues, or a sharp dihedral angle), longer than the straight segment
    between its ends; as the base of an update triangle it placed the virtual source too near
    the target, below the straight distance (random soups: down to 0.62 of it). Such a base is
    made the straight segment (the triangle's other two sides kept), as every base of
    :class:`fmm.MeshMarcher` is a real edge; then no distance is below the straight 3-D distance
    to the source beyond the float32 rounding of the table (1000 random soups in space: none
    below ``1 - 1e-6`` of it; nearly flat soups, grazing updates: ``1.5e-5`` below at worst,
    :class:`fmm.MeshMarcher` ``3e-6``; ``docs/library/robust.md``). Both
    sheets of a manifold part give the same update triangles, kept once, and an input edge that
    is a side there adds nothing: on a mesh whose cover needs no flip (an icosphere) the table
    and the distances are :class:`fmm.MeshMarcher`'s, bitwise, and so is the time a source. A vertex
    in no face is unreachable (``inf``) unless a source.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]])
    >>> f = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])  # a fin on the diagonal 0-2
    >>> np.round(IntrinsicMarcher(v, f).distance(1), 3)
    array([1.   , 0.   , 1.   , 1.414, 1.707])
    """

    def __init__(self, vertices: npt.ArrayLike, faces: npt.ArrayLike, *,
                 mollify_factor: float = MOLLIFY_FACTOR, stencil: str = "wide",
                 input_edges: bool = True, cut_non_manifold: bool = True,
                 loose_faces: bool = True, straight_bases: bool = True) -> None:
        v, f = as_mesh(vertices, faces)
        if isinstance(mollify_factor, (bool, np.bool_)) or not isinstance(
                mollify_factor, (int, float, np.integer, np.floating)):
            raise TypeError(f"`mollify_factor` must be a real number; got "
                            f"{type(mollify_factor).__name__}")
        if not (np.isfinite(mollify_factor) and mollify_factor >= 0):
            raise ValueError(f"`mollify_factor` must be finite and >= 0; got {mollify_factor}")
        if not isinstance(stencil, str) or stencil not in STENCILS:
            raise ValueError(f"`stencil` must be one of {tuple(STENCILS)}; got {stencil!r}")
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        if repeated.all():
            raise ValueError(f"`faces`: all {len(f)} faces repeat a vertex (rows like [i, i, j])")
        if repeated.any():
            warnings.warn(f"{int(repeated.sum())} of {len(f)} faces repeat a vertex and are "
                          "dropped", MeshWarning, stacklevel=2)
            f = f[~repeated]
        n = len(v)
        if cut_non_manifold:
            v_cut, f, original, loose = _intrinsic_table.cut_non_manifold(v, f)
        else:
            v_cut, original, loose = v, np.arange(n), np.zeros(len(f), dtype=bool)
        n_cut = len(v_cut)
        used = np.zeros(n_cut, dtype=bool)
        used[f.ravel()] = True
        with np.errstate(over="ignore"):
            extent = float(np.max(np.ptp(v_cut[used], axis=0)))
        if not np.isfinite(extent):
            raise ValueError("`vertices` span more than the float64 range (their extent "
                             "overflows); rescale the mesh")
        scale = extent if extent > 0.0 else 1.0
        old = np.flatnonzero(used)
        new_index = np.cumsum(used) - 1
        # the cover of the mesh divided by its extent (the table stores float32 lengths)
        t = tufted_delaunay(v_cut[used] / scale, np.ascontiguousarray(new_index[f]),
                            mollify_factor=float(mollify_factor))
        # bare edges: the copies of a vertex to it (length 0) and, with input_edges, the input's
        # edges (paths on the surface, some flipped away in the cover)
        copies = np.arange(n, n_cut)
        edges = np.column_stack([copies, original[copies]])
        edge_lengths = np.zeros(len(copies))
        if input_edges:
            a, b = f.ravel(), f[:, [1, 2, 0]].ravel()
            key = np.unique(np.minimum(a, b) * n_cut + np.maximum(a, b))  # int64 keys: fast
            sides = np.column_stack([key // n_cut, key % n_cut])
            d = (v_cut[sides[:, 0]] - v_cut[sides[:, 1]]) / scale
            edges = np.vstack([edges, sides])
            edge_lengths = np.r_[edge_lengths, np.sqrt((d * d).sum(axis=1)) + t.mollification]
        extra = None
        if loose_faces and loose.any():
            # the soup lets a path cross a non-manifold edge between any two of its faces, the
            # cut mesh only within a pair: the faces cut off there also get their own update
            # triangle from the edge's ends (MeshMarcher's face update; the obtuse fan of 1000
            # faces on an edge had distances 4.5 times too long from a tip)
            fl = np.empty((len(f), 3))
            for c in range(3):
                d = (v_cut[f[:, (c + 1) % 3]] - v_cut[f[:, (c + 2) % 3]]) / scale
                fl[:, c] = np.sqrt((d * d).sum(axis=1)) + t.mollification
            extra = _intrinsic_table.face_triangles(f[loose], fl[loose])
        table, self.n_split, self._order, rank = _intrinsic_table.build_cover_table(
            v_cut / scale, old[t.faces], _intrinsic_table.cover_lengths(t.face_lengths), t.twin,
            STENCILS[stencil], ZERO_AREA_RTOL, edges, edge_lengths, extra,
            STRAIGHT_BASE_RTOL if straight_bases else None, float(t.mollification))
        self.n_copies = n_cut - n
        self.mollification = float(t.mollification) * scale
        # MeshMarcher's march state: the table, the relabelling and unit, each thread's heap
        self._march = MarchState(table, rank, scale)
        self._used = used
        self.n_vertices = n
        self.n_flips = t.n_flips
        self.stencil = stencil

    def _sources(self, sources, name="sources"):
        return as_vertex_indices(sources, self.n_vertices, name)

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays the marcher holds, as :attr:`fmm.MeshMarcher.nbytes` counts them:
        the update table of the cover, the relabelling, the used-vertex flags and the calling
        thread's heap and work arrays."""
        return self._march.nbytes(self._used)

    def distance(self, sources: npt.ArrayLike, *, max_distance: float = np.inf
                 ) -> npt.NDArray[np.float64]:
        """Geodesic distance from the nearest source to every vertex.

        Parameters
        ----------
        sources : int or (k,) int array
        max_distance : float, optional
            Stop there; vertices beyond get ``inf``.

        Returns
        -------
        distance : (n,) float64 array

        Raises
        ------
        ValueError, TypeError
            Sources not vertex indices; ``max_distance`` negative, NaN or not a number.
        """
        rows = self._march.source_rows(sources, self.n_vertices)
        if max_distance is not np.inf:  # as MeshMarcher: the default skips the check (1.5 us)
            max_distance = checked_max_distance(max_distance)
        out = self._march.march(rows, max_distance)
        return out[:self.n_vertices]

    def distances(self, sources: npt.ArrayLike | None = None) -> npt.NDArray[np.float64]:
        """One march a source.

        Parameters
        ----------
        sources : (k,) int array, optional
            Default every vertex.

        Returns
        -------
        distances : (k, n) float64 array
        """
        s = np.arange(self.n_vertices) if sources is None else self._sources(sources)
        out = np.empty((len(s), len(self._march.rank)))
        self._march.march_rows(self._march.marching_table(len(s)),
                               np.ascontiguousarray(s, dtype=np.int64), out, np.zeros(1, np.bool_))
        return np.ascontiguousarray(out[:, :self.n_vertices])

    def farthest_points(self, n: int, *, first: int = 0, return_radius: bool = False) -> Any:
        """Greedy farthest point sampling (:meth:`fmm.MeshMarcher.farthest_points`'s early-stopping
        marches, on the cover).

        Parameters
        ----------
        n : int
            Number of points, ``1 ..`` the number of vertices in some face.
        first : int, optional
            A vertex in some face.
        return_radius : bool, optional
            Also return the covering radius before each pick.

        Returns
        -------
        points : (n,) int64 array
        radius : (n,) float64 array
            Only with ``return_radius``; ``radius[0] = inf``.

        Raises
        ------
        ValueError, TypeError
            ``n`` or ``first`` not an integer in range, ``first`` in no face.
        """
        n_eligible = int(self._used[:self.n_vertices].sum())
        if isinstance(n, bool) or not isinstance(n, numbers.Integral):
            raise TypeError(f"`n` must be an integer; got {type(n).__name__}")
        if not 1 <= int(n) <= n_eligible:
            raise ValueError(f"`n` must lie in 1 .. {n_eligible} (the vertices in some face); "
                             f"got {n}")
        start = int(self._sources(first, "first")[0])
        if not self._used[start]:
            raise ValueError(f"`first` = {start} is a vertex in no face; pick a mesh vertex")
        points = np.empty(int(n), np.int64)
        radius = np.empty(int(n))
        points[0] = start
        radius[0] = np.inf
        eligible = self._used.copy()
        eligible[self.n_vertices:] = False  # the copies of cut vertices
        n_table = len(self._march.rank)
        self._march.farthest_points(self._march.marching_table(int(n)), eligible, points, radius,
                                    np.full(n_table, np.inf), np.zeros(n_table, np.bool_), 0,
                                    int(n))
        radius *= self._march.scale
        return (points, radius) if return_radius else points
