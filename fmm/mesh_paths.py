"""Shortest paths on triangle meshes traced down a distance field."""

import numbers
import warnings

import numpy as np

from meshgeo import MeshWarning, as_mesh, as_vertex_field

from ._mesh_kernels import LOCAL_MINIMUM, STEP_LIMIT, trace_path, vertex_face_csr


def trace_mesh_path(vertices, faces, distance, start):
    """Polyline on the surface from vertex ``start`` down ``-grad distance`` to a source.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    distance : (n,) float array
        A distance field, typically :func:`fmm.geodesic_distance`; ``inf`` marks unreachable
        vertices (faces touching them are not used), NaN is refused.
    start : int
        Vertex to start from; ``distance[start]`` must be finite.

    Returns
    -------
    path : (p, 3) float64 array
        ``path[0] = vertices[start]``; then the points where the path crosses edges and the
        vertices it passes through; the last point is a vertex with ``distance <= 0`` (a source).

    Raises
    ------
    TypeError, ValueError
        Invalid mesh or ``distance``, ``start`` not a vertex index or unreachable.

    Warns
    -----
    MeshWarning
        When the descent ends at a local minimum with ``distance > 0`` (a field that is not a
        distance from its zero set), or after the step bound.

    Notes
    -----
    In each face the field is linear; the path follows its negative gradient straight across
    the face and continues in the face on the other side of the edge it crosses. Where the
    gradient points out of the face (at a vertex, or back across the edge it came through: a
    valley along an edge), it follows the steepest descending edge instead. The interpolated
    distance decreases strictly along the path, so it cannot cycle; the steps are bounded by
    ``4 (n + m) + 16`` all the same. Cost: O(path length) face visits.
    """
    v, f = as_mesh(vertices, faces)
    n = len(v)
    array = np.asarray(distance)
    if array.dtype.kind == "f" and np.isposinf(array).any():
        finite_part = np.where(np.isposinf(array), 0.0, array)
        as_vertex_field(finite_part, n, "distance")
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
        raise ValueError(f"`start` = {start} is unreachable: distance[{start}] is {dist[start]}")
    ptr, face_of = vertex_face_csr(f, n)
    max_steps = _max_steps(n, len(f))
    path, status = trace_path(v, f, dist, int(start), ptr, face_of, max_steps)
    if status == LOCAL_MINIMUM:
        end = _nearest(v, path[-1])
        warnings.warn(
            f"the descent stopped at vertex {end}, a local minimum of `distance` "
            f"({dist[end]:.6g} > 0), before reaching a source",
            MeshWarning,
            stacklevel=2,
        )
    elif status == STEP_LIMIT:
        warnings.warn(f"the descent stopped after the bound of {max_steps} steps", MeshWarning, stacklevel=2)
    return path


def _max_steps(n_vertices, n_faces):
    return 4 * (n_vertices + n_faces) + 16


def _nearest(v, point):
    return int(np.argmin(np.sum((v - point) ** 2, axis=1)))
