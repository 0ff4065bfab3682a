"""The robust Laplacian of a point cloud: the tufted cover of its local tangent triangulations.

robust-laplacian's ``point_cloud_laplacian`` (Sharp & Crane, SGP 2020, section 5.7), written
anew; measurements in ``docs/library/robust.md``.
"""

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from meshgeo import as_cache_dir
from meshgeo.intrinsic import N_NEIGHBORS, as_point_cloud, point_cloud_faces
from meshgeo.tolerances import MOLLIFY_FACTOR

from ._typing import FloatArray
from .eigen import _robust_token, _spectrum_of
from .operators import _unit_scaled
from .robust import _check_factor, _tufted_matrices

#: The union of the local triangulations covers a well-sampled surface about this many times
#: (each triangle once from each of its corners), so ``L`` and ``M`` are divided by it.
COVER_MULTIPLICITY = 3.0


def point_cloud_laplacian(points: npt.ArrayLike, *, n_neighbors: int = N_NEIGHBORS,
                          mollify_factor: float = MOLLIFY_FACTOR, n_jobs: int = 1
                          ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Robust Laplacian and lumped mass of a point cloud.

    Each point's ``n_neighbors`` nearest others (scipy's ``cKDTree``) are projected on its
    tangent plane (normal: the least principal direction of their scatter), the triangles of
    their planar Delaunay triangulation that touch the point are kept, and the union of all
    those triangles (about three copies of each) is taken as a non-manifold mesh, whose
    :func:`spectral.robust_laplacian` divided by 3 is returned.

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, pairwise distinct, not all on one line, ``n > n_neighbors``.
    n_neighbors : int, optional
        Neighbourhood size, at least 2 (default 30, as robust-laplacian).
    mollify_factor : float, optional
        Intrinsic mollification, relative to the mean edge length (default ``1e-5``).
    n_jobs : int, optional
        Threads of the neighbour query (default 1).

    Returns
    -------
    L : (n, n) scipy.sparse.csr_matrix of float64
        Symmetric positive semi-definite, off-diagonals ``≤ 0``, ``L @ 1 = 0`` except at points in
        no triangle (``L_ii = 1`` there).
    M : (n, n) scipy.sparse.csr_matrix of float64
        Diagonal, positive: a third of the barycentric areas of the intrinsic Delaunay cover,
        halved (about the area each point stands for); a point in no triangle gets ``1e-3`` of
        the smallest other entry.

    Raises
    ------
    ValueError
        For a wrong shape, NaN or inf, a single point, ``n <= n_neighbors``, ``n_neighbors < 2``,
        duplicated points, points all on one line, or a ``mollify_factor`` negative or not
        finite; for a cloud none of whose neighbourhoods gives a triangle.
    TypeError
        For non-real ``points``, a non-integer ``n_neighbors`` or a non-real
        ``mollify_factor``.

    Notes
    -----
    The local triangulations follow robust-laplacian's construction and its numerical
    thresholds, so on a generic cloud the faces are the same, and ``L`` and ``M`` agree with its
    matrices to rounding wherever the normals' signs (which orient the faces and order the
    copies of a triangle around an edge) agree; see ``docs/library/robust.md`` for the measured
    agreement of the spectra. ``L`` and ``M`` are invariant under rigid motions up to rounding;
    scaling the cloud by ``s`` leaves ``L`` and scales ``M`` by ``s²``.

    References
    ----------
    N. Sharp and K. Crane, "A Laplacian for Nonmanifold Triangle Meshes", Computer Graphics
    Forum 39(5) (SGP 2020), section 5.7.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> p = rng.standard_normal((400, 3))
    >>> p /= np.linalg.norm(p, axis=1)[:, None]  # 400 points on the unit sphere
    >>> L, M = point_cloud_laplacian(p)
    >>> bool(abs(L @ np.ones(400)).max() < 1e-10), round(float(M.diagonal().sum()), 1)  # 4π
    (True, 12.6)
    """
    p, k = as_point_cloud(points, n_neighbors)
    factor = _check_factor(mollify_factor)
    unit, _exponent = _unit_scaled(p)
    faces = point_cloud_faces(unit, k, n_jobs=n_jobs)
    if len(faces) == 0:
        raise ValueError(
            f"`points`: no neighbourhood of the {len(p)} points gives a triangle (n_neighbors="
            f"{k}); the cloud does not sample a surface"
        )
    return _tufted_matrices(p, faces, factor, COVER_MULTIPLICITY, stacklevel=3)


def point_cloud_spectrum(points: npt.ArrayLike, k: int, *, n_neighbors: int = N_NEIGHBORS,
                         mollify_factor: float = MOLLIFY_FACTOR, method: str = "auto",
                         tol: float = 1e-10,
                         n_jobs: int | None = None, progress: bool = False,
                         callback: Callable[[int, int], object] | None = None,
                         cache_dir: str | os.PathLike[str] | None = None,
                         return_info: bool = False
                         ) -> (tuple[FloatArray, FloatArray]
                               | tuple[FloatArray, FloatArray, dict[str, Any]]):
    """First ``k`` eigenpairs of ``L φ = λ M φ`` for the robust Laplacian of a point cloud.

    :func:`point_cloud_laplacian` solved as :func:`spectral.laplacian_spectrum` solves a mesh's
    (same solver, sign rule, rounding and cache), so that :func:`spectral.shape_dna` (with
    ``area = M.sum()``, see ``return_info``), :func:`spectral.heat_kernel_signature` and
    :func:`spectral.global_point_signature` apply to a scan as to a mesh.

    Parameters
    ----------
    points : (n, 3) float64 array
        Finite, distinct, not all on a line, ``n > n_neighbors``.
    k : int
        Number of eigenpairs, ``1 <= k < n``.
    n_neighbors, mollify_factor
        See :func:`point_cloud_laplacian`.
    method, tol, n_jobs, progress, callback, cache_dir
        See :func:`spectral.laplacian_spectrum`; the cache key hashes the points, both options
        and this code.
    return_info : bool
        Also return the solver's statistics, with ``area`` (``M.sum()``, for ShapeDNA).

    Returns
    -------
    evals : (k,) float64 array
        Ascending, ``≥ 0``; 0 first on a cloud that samples one connected surface.
    evecs : (n, k) float64 array
        ``M``-orthonormal, oriented and rounded as :func:`spectral.laplacian_spectrum`'s.

    Raises
    ------
    ValueError
        As :func:`point_cloud_laplacian`, and for ``k`` outside ``1..n-1``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> p = rng.standard_normal((2000, 3))
    >>> p /= np.linalg.norm(p, axis=1)[:, None]  # the unit sphere: 0, then 2 three times
    >>> evals, evecs = point_cloud_spectrum(p, 4)
    >>> np.round(evals, 1)  # random sampling: 5 % low
    array([0. , 1.9, 1.9, 1.9])
    """
    L, M = point_cloud_laplacian(points, n_neighbors=n_neighbors, mollify_factor=mollify_factor)
    p = np.asarray(points, dtype=np.float64)
    token = _robust_token("point_cloud", int(n_neighbors), float(mollify_factor))
    out = _spectrum_of(L, M, k, (p, np.zeros((0, 3), np.int64), "point_cloud", token),
                       method=method, tol=tol, n_jobs=n_jobs, progress=progress,
                       callback=callback, cache_dir=as_cache_dir(cache_dir),
                       return_info=return_info)
    if return_info:
        out[2]["area"] = float(M.sum())
    return out
