"""Geodesic distance on any triangle mesh through its intrinsic Delaunay triangulation.

The tufted cover of the mesh (:func:`meshgeo.tufted_delaunay`: non-manifold edges and vertices,
slivers, duplicated faces), flipped to intrinsic Delaunay, marched on its edge lengths; results at
the input vertices. Measurements against tvb-gdist and :class:`fmm.MeshMarcher` are in
``docs/library/robust.md``.
"""

import warnings
from typing import Any

import numpy as np
import numpy.typing as npt

from meshgeo import MeshWarning, as_mesh, tufted_delaunay
from meshgeo.tolerances import MOLLIFY_FACTOR

from . import _intrinsic_kernels as _k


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

    Attributes
    ----------
    n_vertices : int
    n_flips : int
        Edges of the cover flipped to make it Delaunay.

    Raises
    ------
    ValueError, TypeError
        For malformed input (as :func:`meshgeo.as_mesh`), a negative ``mollify_factor``, or a mesh
        all of whose faces repeat a vertex.

    Notes
    -----
    Each vertex, accepted in increasing order of distance (Dijkstra order), updates the corners of
    its faces in the cover from itself (``T + l``) and, with an accepted neighbour of the same
    face, from the virtual point source the two see (the triangle laid out in the plane from its
    three lengths). The intrinsic Delaunay triangulation has no angle sum above π opposite any
    edge, so slivers of the input become well-shaped triangles across it. Both sheets of the cover
    hold the same distances; a vertex in no face is unreachable (``inf``) unless a source.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]])
    >>> f = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])  # a fin on the diagonal 0-2
    >>> np.round(IntrinsicMarcher(v, f).distance(1), 3)
    array([1.   , 0.   , 1.   , 1.414, 1.707])
    """

    def __init__(self, vertices: npt.ArrayLike, faces: npt.ArrayLike, *,
                 mollify_factor: float = MOLLIFY_FACTOR) -> None:
        v, f = as_mesh(vertices, faces)
        if isinstance(mollify_factor, (bool, np.bool_)) or not isinstance(
                mollify_factor, (int, float, np.integer, np.floating)):
            raise TypeError(f"`mollify_factor` must be a real number; got "
                            f"{type(mollify_factor).__name__}")
        if not (np.isfinite(mollify_factor) and mollify_factor >= 0):
            raise ValueError(f"`mollify_factor` must be finite and >= 0; got {mollify_factor}")
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        if repeated.all():
            raise ValueError(f"`faces`: all {len(f)} faces repeat a vertex (rows like [i, i, j])")
        if repeated.any():
            warnings.warn(f"{int(repeated.sum())} of {len(f)} faces repeat a vertex and are "
                          "dropped", MeshWarning, stacklevel=2)
            f = f[~repeated]
        n = len(v)
        used = np.zeros(n, dtype=bool)
        used[f.ravel()] = True
        old = np.flatnonzero(used)
        new_index = np.cumsum(used) - 1
        t = tufted_delaunay(v[used], np.ascontiguousarray(new_index[f]),
                            mollify_factor=float(mollify_factor))
        self._faces = np.ascontiguousarray(old[t.faces])
        self._flen = np.ascontiguousarray(t.face_lengths)
        self._twin = t.twin
        corner = self._faces.ravel()
        order = np.argsort(corner, kind="stable")
        self._vf_idx = np.ascontiguousarray(order // 3)
        self._vf_ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(corner, minlength=n), out=self._vf_ptr[1:])
        self.n_vertices = n
        self.n_flips = t.n_flips

    def _sources(self, sources):
        s = np.atleast_1d(np.asarray(sources))
        if s.ndim != 1 or s.size == 0 or not np.issubdtype(s.dtype, np.integer):
            raise ValueError(f"`sources` must be a vertex index or a non-empty 1-D int array; "
                             f"got {sources!r}")
        if s.min() < 0 or s.max() >= self.n_vertices:
            raise ValueError(f"`sources` must lie in 0 .. {self.n_vertices - 1}; got "
                             f"{s.min()} .. {s.max()}")
        return np.ascontiguousarray(s, dtype=np.int64)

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
        """
        return _k.march(self._faces, self._flen, self._twin, self._vf_ptr, self._vf_idx,
                        self._sources(sources), float(max_distance))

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
        return np.stack([self.distance(int(i)) for i in s]) if len(s) else np.empty(
            (0, self.n_vertices))

    def farthest_points(self, n: int, *, first: int = 0, return_radius: bool = False) -> Any:
        """Greedy farthest point sampling.

        Parameters
        ----------
        n : int
            Number of points, ``1 .. n_vertices``.
        first : int, optional
        return_radius : bool, optional
            Also return the covering radius before each pick.

        Returns
        -------
        points : (n,) int64 array
        radius : (n,) float64 array
            Only with ``return_radius``.
        """
        if not 1 <= int(n) <= self.n_vertices:
            raise ValueError(f"`n` must lie in 1 .. {self.n_vertices}; got {n}")
        picks = [int(self._sources(first)[0])]
        d = self.distance(picks[0])
        radius = [np.inf]
        for _ in range(int(n) - 1):
            reach = np.where(np.isfinite(d), d, -1.0)
            nxt = int(np.argmax(reach))
            radius.append(float(d[nxt]))
            picks.append(nxt)
            d = np.minimum(d, self.distance(nxt))
        out = np.array(picks, dtype=np.int64)
        return (out, np.array(radius)) if return_radius else out
