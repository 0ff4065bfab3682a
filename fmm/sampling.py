"""Farthest point sampling of mesh vertices by geodesic distance."""

import numbers

import numpy as np

from meshgeo import as_mesh

from ._mesh_kernels import farthest_points
from .mesh import MeshMarcher


def farthest_point_sampling(vertices, faces, n, *, first=0, cost=None, return_radius=False):
    """Greedy farthest point sampling: each point is the vertex farthest from all earlier ones.

    ``points[j + 1] = argmax_i min_{l <= j} d(points[l], i)``, ``d`` the fast-marching geodesic
    distance (or weighted travel time with ``cost``).

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (m, 3) int array
    n : int
        Number of points, ``1 <= n <=`` the number of vertices used by some face.
    first : int, optional
        The first point.
    cost : (n_vertices,) float array, optional
        Per-vertex slowness ``> 0``, as in :meth:`fmm.MeshMarcher.distance`.
    return_radius : bool, optional
        Also return ``radius[j]``, the distance from ``points[j]`` to the earlier points when it
        was chosen (the covering radius of the first ``j`` points; ``inf`` for ``j = 0``).

    Returns
    -------
    points : (n,) int64 array
        Distinct vertex indices, ``points[0] == first``.
    radius : (n,) float64 array
        Only with ``return_radius``; non-increasing within one connected component.

    Raises
    ------
    TypeError, ValueError
        Invalid mesh or ``cost``, ``n`` not an integer in range, ``first`` not a vertex used by
        a face.

    Notes
    -----
    Each new point updates the running minimum distance with one march from that point only,
    stopped early: a vertex is not expanded when its distance is not below the running minimum
    there (what lies beyond is closer to an earlier point); it is still accepted, as a base for
    the triangle updates of its neighbours. The total work is about that of a few full marches.
    Near that boundary a vertex can still lack a base and take an edge update, a little above the
    distance a full march would give it (by less than one edge length), which can only change
    the choice between nearly equally far candidates.

    Vertices used by no face are never chosen. On a mesh with several connected components the
    other components are infinitely far, so each gets a point as soon as possible.
    """
    v, f = as_mesh(vertices, faces)
    n_vertices = len(v)
    eligible = np.bincount(f.ravel(), minlength=n_vertices) > 0
    n_eligible = int(eligible.sum())
    if isinstance(n, bool) or not isinstance(n, numbers.Integral):
        raise TypeError(f"`n` must be an integer; got {type(n).__name__}")
    if not 1 <= n <= n_eligible:
        raise ValueError(f"`n` must be in 1..{n_eligible} (the vertices used by faces); got {n}")
    if isinstance(first, bool) or not isinstance(first, numbers.Integral):
        raise TypeError(f"`first` must be an integer vertex index; got {type(first).__name__}")
    if not 0 <= first < n_vertices:
        raise ValueError(f"`first` must be in 0..{n_vertices - 1}; got {first}")
    if not eligible[first]:
        raise ValueError(f"`first` = {first} is a vertex used by no face; pick a mesh vertex")
    marcher = MeshMarcher(v, f)
    cost, weighted = marcher._check_cost(cost)
    points, radius = farthest_points(marcher._table, marcher._rank, cost, weighted, int(first), int(n), eligible)
    if return_radius:
        return points, radius
    return points
