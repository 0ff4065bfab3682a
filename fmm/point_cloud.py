"""Geodesic distance on a point cloud: fast marching over its local tangent triangulations.

Measurements (against the exact mesh geodesic and potpourri3d's heat method) and the methods
that were tried and not kept are in ``docs/library/robust.md``.
"""

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from meshgeo import MeshWarning
from meshgeo.intrinsic import N_NEIGHBORS, as_point_cloud, point_cloud_faces

from .mesh import MeshMarcher

#: The triangles are marched with MeshMarcher's compact stencil: the wide one splits acute
#: corners across manifold edges, which the union of local fans mostly lacks (same error on
#: FAUST's cloud, 1.8 times the time).
STENCIL = "compact"


def cloud_triangles(points: npt.ArrayLike, n_neighbors: int = N_NEIGHBORS) -> npt.NDArray[np.int64]:
    """The distinct triangles of the union of a cloud's local tangent Delaunay fans.

    :func:`meshgeo.intrinsic.point_cloud_faces` holds most triangles about three times (once
    from each corner, in either orientation); each is kept once here, as its sorted corners.

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > n_neighbors``.
    n_neighbors : int
        Neighbourhood size.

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
    faces = point_cloud_faces(points, n_neighbors)
    return np.unique(np.sort(faces, axis=1), axis=0)


class PointCloudMarcher:
    """Fast-marching geodesic distance on a point cloud, precomputed once.

    The cloud is triangulated as :func:`spectral.point_cloud_laplacian` triangulates it (each
    point's ``n_neighbors`` nearest others projected on its tangent plane, the Delaunay triangles
    there that touch it), the union of those triangles is taken once each, and
    :class:`fmm.MeshMarcher` marches on that non-manifold mesh (point-source updates, edge
    updates where a triangle gives none).

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > n_neighbors``.
    n_neighbors : int, optional
        Neighbourhood size of the local triangulations (default 30).

    Raises
    ------
    ValueError, TypeError
        As :func:`spectral.point_cloud_laplacian` (NaN, duplicates, too few points, a single
        point, points on a line, a bad ``n_neighbors``).

    Notes
    -----
    Accuracy: first order in the sample spacing where the cloud samples one sheet; where two
    parts of the surface come closer than about the spacing (a hand on a thigh), the fans bridge
    them and distances take the shortcut (any method on the cloud alone does; potpourri3d's heat
    method too). FAUST's 6890 vertices as a cloud: ``docs/library/robust.md``. A point in no
    triangle is unreachable (``inf``) unless it is a source.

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

    def __init__(self, points: npt.ArrayLike, *, n_neighbors: int = N_NEIGHBORS) -> None:
        p, k = as_point_cloud(points, n_neighbors)
        faces = cloud_triangles(p, k)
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
