"""Synthetic triangle meshes for tests, examples and defaults.

Every function returns ``(v, f)``: ``v`` an (n, 3) float64 array and ``f`` an (m, 3) int64 array,
faces oriented counter-clockwise seen from outside (right-hand normals point outward), closed
shapes watertight and manifold, with no duplicated, degenerate or unreferenced elements.
"""

import numbers
from collections.abc import Sequence
from typing import cast

import numpy as np
import numpy.typing as npt

from ._checks import as_mesh
from ._typing import FloatArray, IntArray
from .topology import edges

_MAX_ICOSPHERE_LEVEL = 9  # 2.6 M vertices; beyond that memory, not geometry, is the limit
_MAX_SUBDIVISIONS = 6  # 4096 faces per face: a FAUST mesh becomes 56 M faces


def _positive_real(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a real number; got {type(value).__name__}")
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"`{name}` must be > 0 and finite; got {value}")
    return value


def _integer_at_least(value, name, low):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}` must be an integer; got {type(value).__name__}")
    value = int(value)
    if value < low:
        raise ValueError(f"`{name}` must be >= {low}; got {value}")
    return value


def _icosahedron():
    phi = (1.0 + np.sqrt(5.0)) / 2.0
    v = np.array(
        [
            [-1, phi, 0], [1, phi, 0], [-1, -phi, 0], [1, -phi, 0],
            [0, -1, phi], [0, 1, phi], [0, -1, -phi], [0, 1, -phi],
            [phi, 0, -1], [phi, 0, 1], [-phi, 0, -1], [-phi, 0, 1],
        ],
        dtype=np.float64,
    )
    f = np.array(
        [
            [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
            [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
            [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
            [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
        ],
        dtype=np.int64,
    )
    return v, f


def _subdivide(v, f):
    """Split every face into four at its edge midpoints (midpoints shared between faces)."""
    unique = edges(f)
    # Index of the midpoint of edge (a, b): len(v) + its row in ``unique``.
    sorted_pairs = np.sort(f[:, [[0, 1], [1, 2], [2, 0]]], axis=2).reshape(-1, 2)
    key = sorted_pairs[:, 0] * len(v) + sorted_pairs[:, 1]
    unique_key = unique[:, 0] * len(v) + unique[:, 1]
    mid = (len(v) + np.searchsorted(unique_key, key)).reshape(-1, 3)
    m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    new_f = np.concatenate(
        [
            np.stack([a, m01, m20], axis=1),
            np.stack([b, m12, m01], axis=1),
            np.stack([c, m20, m12], axis=1),
            np.stack([m01, m12, m20], axis=1),
        ]
    )
    new_v = np.concatenate([v, 0.5 * (v[unique[:, 0]] + v[unique[:, 1]])])
    return new_v, new_f


def subdivide(vertices: npt.ArrayLike, faces: npt.ArrayLike, times: int = 1
              ) -> tuple[FloatArray, IntArray]:
    """Split every face into four at its edge midpoints, ``times`` times over.

    The surface is unchanged (each new vertex lies on an old edge), so distances and spectra of a
    subdivided mesh converge to those of the original surface; it makes meshes of a chosen size
    from a real shape (FAUST's 6890 vertices become 27 554, 110 210, 440 834).

    Parameters
    ----------
    vertices : (n, 3) array_like of float
    faces : (m, 3) array_like of int
    times : int, optional
        Number of 1-to-4 splits, 0 to 6 (``4**6 m`` faces at most).

    Returns
    -------
    v : (n + n_edges + ..., 3) float64 array
        The old vertices first, in their order, then one vertex per edge midpoint.
    f : (4**times * m, 3) int64 array
        Faces with the orientation of the face they split.

    Examples
    --------
    >>> v, f = subdivide(*icosphere(0), times=2)
    >>> v.shape, f.shape
    ((162, 3), (320, 3))
    """
    v, f = as_mesh(vertices, faces)
    times = _integer_at_least(times, "times", 0)
    if times > _MAX_SUBDIVISIONS:
        raise ValueError(f"`times` must be <= {_MAX_SUBDIVISIONS}; got {times}")
    for _ in range(times):
        v, f = _subdivide(v, f)
    return np.ascontiguousarray(v), np.ascontiguousarray(f)


def icosphere(level: int, radius: float = 1.0) -> tuple[FloatArray, IntArray]:
    """Subdivided icosahedron projected on the sphere of the given radius, centred at the origin.

    Parameters
    ----------
    level : int
        Number of 1-to-4 subdivisions, 0 to 9. Level ``l`` has ``10 * 4**l + 2`` vertices and
        ``20 * 4**l`` faces (level 0 is the icosahedron: 12 vertices, 20 faces).
    radius : float, optional
        Sphere radius, > 0.

    Returns
    -------
    v : (10 * 4**level + 2, 3) float64 array
        Every vertex at distance ``radius`` from the origin (to rounding).
    f : (20 * 4**level, 3) int64 array
        Outward-oriented faces of a watertight, manifold genus-0 mesh.

    Notes
    -----
    Midpoints are projected on the sphere after each subdivision, so edge lengths vary by about
    ±20 % across the mesh at high levels; the mean edge length halves with each level.

    Examples
    --------
    >>> v, f = icosphere(2)
    >>> v.shape, f.shape
    ((162, 3), (320, 3))
    """
    level = _integer_at_least(level, "level", 0)
    if level > _MAX_ICOSPHERE_LEVEL:
        raise ValueError(f"`level` must be <= {_MAX_ICOSPHERE_LEVEL}; got {level}")
    radius = _positive_real(radius, "radius")
    v, f = _icosahedron()
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(level):
        v, f = _subdivide(v, f)
        v /= np.linalg.norm(v, axis=1, keepdims=True)
    return np.ascontiguousarray(v * radius), np.ascontiguousarray(f)


def grid_mesh(n_rows: int, n_cols: int | None = None, *,
              size: float | Sequence[float] = 1.0, jitter: float = 0.0,
              seed: int | np.random.Generator | None = None) -> tuple[FloatArray, IntArray]:
    """Flat triangulated rectangle ``[0, width] x [0, height]`` in the plane ``z = 0``.

    Parameters
    ----------
    n_rows : int
        Number of rows of vertices (along y), >= 2.
    n_cols : int, optional
        Number of columns of vertices (along x), >= 2; defaults to ``n_rows``.
    size : float or (float, float), optional
        ``width = height = size``, or ``(width, height)``; all > 0.
    jitter : float, optional
        In ``[0, 0.25)``. Each interior vertex moves independently and uniformly within
        ``[-jitter * dx, jitter * dx] x [-jitter * dy, jitter * dy]``, where ``dx, dy`` is the grid
        spacing; boundary vertices stay put, so the domain is exactly the rectangle.
    seed : int or numpy.random.Generator, optional
        Randomness of the jitter.

    Returns
    -------
    v : (n_rows * n_cols, 3) float64 array
        Vertex ``i * n_cols + j`` starts at ``(j * dx, i * dy, 0)``.
    f : (2 * (n_rows - 1) * (n_cols - 1), 3) int64 array
        Each cell split along its diagonal from ``(i, j)`` to ``(i + 1, j + 1)``; normals ``+z``.

    Notes
    -----
    Why ``jitter < 0.25`` never flips a triangle: in units of the spacing, twice the signed area
    of the triangle ``(0, 0), (1, 0), (0, 1)`` after moving each corner by at most ``δ`` per
    coordinate is at least ``(1 - 2δ)² - (2δ)² = 1 - 4δ``; the other triangle of a cell is the same
    up to symmetry, and an axis scaling preserves orientation. So every face keeps an area of at
    least ``(1 - 4 * jitter) * dx * dy / 2``.

    Examples
    --------
    >>> v, f = grid_mesh(3, 4, size=(3.0, 2.0))
    >>> v.shape, f.shape
    ((12, 3), (12, 3))
    """
    n_rows = _integer_at_least(n_rows, "n_rows", 2)
    n_cols = n_rows if n_cols is None else _integer_at_least(n_cols, "n_cols", 2)
    if np.ndim(size) == 0:
        width = height = _positive_real(size, "size")
    else:
        pair = cast("Sequence[float]", size)
        if len(pair) != 2:
            raise ValueError(f"`size` must be a number or (width, height); got {size!r}")
        width = _positive_real(pair[0], "size[0] (width)")
        height = _positive_real(pair[1], "size[1] (height)")
    if isinstance(jitter, bool) or not isinstance(jitter, numbers.Real):
        raise TypeError(f"`jitter` must be a real number; got {type(jitter).__name__}")
    jitter = float(jitter)
    if not 0.0 <= jitter < 0.25:
        raise ValueError(f"`jitter` must be in [0, 0.25) so no triangle flips; got {jitter}")

    dx, dy = width / (n_cols - 1), height / (n_rows - 1)
    rows, cols = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    v = np.zeros((n_rows * n_cols, 3))
    v[:, 0] = (cols * dx).ravel()
    v[:, 1] = (rows * dy).ravel()
    if jitter > 0:
        rng = np.random.default_rng(seed)
        interior = ((rows > 0) & (rows < n_rows - 1) & (cols > 0) & (cols < n_cols - 1)).ravel()
        shift = rng.uniform(-jitter, jitter, size=(int(interior.sum()), 2)) * (dx, dy)
        v[interior, :2] += shift
    # Exact boundary coordinates, independent of rounding in j * dx.
    v[cols.ravel() == n_cols - 1, 0] = width
    v[rows.ravel() == n_rows - 1, 1] = height

    corner = (rows[:-1, :-1] * n_cols + cols[:-1, :-1]).ravel()
    right, up, diagonal = corner + 1, corner + n_cols, corner + n_cols + 1
    f = np.concatenate(
        [np.stack([corner, right, diagonal], axis=1), np.stack([corner, diagonal, up], axis=1)]
    )
    return v, np.ascontiguousarray(f, dtype=np.int64)


def _revolve(profile, n_around):
    """Close surface of revolution about z from a profile ``(rho, z)`` ordered bottom to top.

    ``profile[0]`` and ``profile[-1]`` must lie on the axis (the poles); every other point has
    ``rho > 0`` and becomes a ring of ``n_around`` vertices.
    """
    rings = profile[1:-1]
    angle = 2.0 * np.pi * np.arange(n_around) / n_around
    ring_v = np.empty((len(rings), n_around, 3))
    ring_v[:, :, 0] = rings[:, :1] * np.cos(angle)
    ring_v[:, :, 1] = rings[:, :1] * np.sin(angle)
    ring_v[:, :, 2] = rings[:, 1:2]
    v = np.concatenate([[[0.0, 0.0, profile[0, 1]]], ring_v.reshape(-1, 3),
                        [[0.0, 0.0, profile[-1, 1]]]])

    bottom, top = 0, len(v) - 1
    j = np.arange(n_around)
    j_next = (j + 1) % n_around
    ring = lambda k, jj: 1 + k * n_around + jj  # noqa: E731 - index of ring k, position jj
    # Counter-clockwise seen from outside: e_phi x e_z points away from the axis.
    faces = [np.stack([np.full(n_around, bottom), ring(0, j_next), ring(0, j)], axis=1)]
    for k in range(len(rings) - 1):
        faces.append(np.stack([ring(k, j), ring(k, j_next), ring(k + 1, j_next)], axis=1))
        faces.append(np.stack([ring(k, j), ring(k + 1, j_next), ring(k + 1, j)], axis=1))
    last = len(rings) - 1
    faces.append(np.stack([ring(last, j), ring(last, j_next), np.full(n_around, top)], axis=1))
    return np.ascontiguousarray(v), np.ascontiguousarray(np.concatenate(faces), dtype=np.int64)


def capsule(radius: float, length: float, *, n_around: int = 32, n_along: int | None = None,
            n_cap: int | None = None) -> tuple[FloatArray, IntArray]:
    """Watertight spherocylinder: a cylinder along z capped by two hemispheres.

    The cylinder spans ``z in [-length / 2, length / 2]`` with the given radius; the caps reach
    ``z = ±(length / 2 + radius)``.

    Parameters
    ----------
    radius : float
        Radius of the cylinder and of the caps, > 0.
    length : float
        Length of the cylindrical part, > 0 (use :func:`icosphere` for a sphere).
    n_around : int, optional
        Vertices on each ring, >= 3.
    n_along : int, optional
        Bands of faces along the cylinder, >= 1; by default the cylinder cells are about square:
        ``max(1, round(length / (2 π radius / n_around)))``.
    n_cap : int, optional
        Bands of faces in each hemisphere from pole to equator, >= 2; default
        ``max(2, n_around // 4)`` (equal angular steps around and along a cap).

    Returns
    -------
    v : (2 + n_around * (2 * n_cap + n_along - 1), 3) float64 array
        Bottom pole first, then rings from bottom to top, then the top pole.
    f : (2 * n_around * (2 * n_cap + n_along - 1), 3) int64 array
        Outward-oriented faces of a watertight, manifold genus-0 mesh.

    Notes
    -----
    The surface area of the exact shape is ``4 π r² + 2 π r L``; the mesh is inscribed, so its
    area is smaller by ``O((2 π / n_around)²)`` relatively.

    Examples
    --------
    >>> v, f = capsule(1.0, 2.0, n_around=8, n_along=2, n_cap=2)
    >>> v.shape, f.shape
    ((42, 3), (80, 3))
    """
    radius = _positive_real(radius, "radius")
    length = _positive_real(length, "length")
    n_around = _integer_at_least(n_around, "n_around", 3)
    if n_along is None:
        n_along = max(1, int(round(length / (2 * np.pi * radius / n_around))))
    n_along = _integer_at_least(n_along, "n_along", 1)
    n_cap = max(2, n_around // 4) if n_cap is None else _integer_at_least(n_cap, "n_cap", 2)

    polar = np.linspace(0.0, np.pi / 2, n_cap + 1)  # from the pole (0) to the equator
    half = length / 2
    bottom_cap = np.stack([radius * np.sin(polar), -half - radius * np.cos(polar)], axis=1)
    top_cap = np.stack([radius * np.sin(polar[::-1]), half + radius * np.cos(polar[::-1])], axis=1)
    z_cylinder = np.linspace(-half, half, n_along + 1)[1:-1]
    cylinder = np.stack([np.full_like(z_cylinder, radius), z_cylinder], axis=1)
    profile = np.concatenate([bottom_cap, cylinder, top_cap])
    profile[0, 0] = profile[-1, 0] = 0.0  # the poles lie exactly on the axis
    return _revolve(profile, n_around)


def torus(major: float, minor: float, n_major: int = 48, n_minor: int = 24
          ) -> tuple[FloatArray, IntArray]:
    """Torus about the z axis: tube of radius ``minor`` around a circle of radius ``major``.

    Vertex ``i * n_minor + j`` is
    ``((R + r cos φ_j) cos θ_i, (R + r cos φ_j) sin θ_i, r sin φ_j)`` with
    ``θ_i = 2π i / n_major`` and ``φ_j = 2π j / n_minor``.

    Parameters
    ----------
    major : float
        Radius ``R`` of the centre circle, > ``minor``.
    minor : float
        Tube radius ``r``, > 0.
    n_major, n_minor : int, optional
        Vertices around the centre circle and around the tube, each >= 3.

    Returns
    -------
    v : (n_major * n_minor, 3) float64 array
    f : (2 * n_major * n_minor, 3) int64 array
        Outward-oriented faces of a watertight, manifold genus-1 mesh (Euler characteristic 0).

    Examples
    --------
    >>> v, f = torus(2.0, 0.5, 8, 6)
    >>> v.shape, f.shape
    ((48, 3), (96, 3))
    """
    major = _positive_real(major, "major")
    minor = _positive_real(minor, "minor")
    if minor >= major:
        raise ValueError(
            f"`minor` must be < `major` (a ring torus); got minor={minor}, major={major}"
        )
    n_major = _integer_at_least(n_major, "n_major", 3)
    n_minor = _integer_at_least(n_minor, "n_minor", 3)

    theta = 2.0 * np.pi * np.arange(n_major) / n_major
    phi = 2.0 * np.pi * np.arange(n_minor) / n_minor
    t, p = np.meshgrid(theta, phi, indexing="ij")
    rho = major + minor * np.cos(p)
    v = np.stack([rho * np.cos(t), rho * np.sin(t), minor * np.sin(p)], axis=-1).reshape(-1, 3)

    rows, cols = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    i, j = rows.ravel(), cols.ravel()
    i1, j1 = (i + 1) % n_major, (j + 1) % n_minor
    a, b, c, d = i * n_minor + j, i1 * n_minor + j, i1 * n_minor + j1, i * n_minor + j1
    # d_theta x d_phi is the outward normal (cos φ e_rho + sin φ e_z).
    f = np.concatenate([np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)])
    return np.ascontiguousarray(v), np.ascontiguousarray(f, dtype=np.int64)
