"""Multidimensional scaling: embed a distance matrix in R^k or on a sphere.

``classical_mds`` is Torgerson's method (double centring, top eigenpairs), exact for Euclidean
distances. ``spherical_mds`` places points on a sphere so that great-circle distances match the
given distances (for example geodesic distances on a closed surface) in the least-squares sense.
"""

import numbers
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.sparse.linalg

from . import _mds_kernels
from ._checks import MeshWarning
from ._typing import FloatArray
from .work import resolve_n_jobs

SYMMETRY_RTOL = 0.05
"""Default tolerance on ``max |D - D^T| / max D`` and ``max |diag D| / max D``.

Fast-marching all-pairs matrices are symmetric only to their discretisation error (about 1 % of
an entry, much less of ``max D``); 5 % accepts those and still catches a wrong matrix (such as a
non-square block or coordinates passed by mistake). The matrix is then symmetrised.
"""

_DENSE_EIGH_LIMIT = 1500  # above this size, Lanczos (eigsh) for a few eigenpairs is faster


def _as_distance_matrix(D: npt.ArrayLike, name: str = "D", symmetry_rtol: float = SYMMETRY_RTOL
                        ) -> FloatArray:
    array = np.asarray(D)
    if array.dtype == object or not (
        np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
    ) or array.dtype == bool:
        raise TypeError(f"`{name}` must be a real array; got dtype {array.dtype}")
    if array.ndim != 2 or array.shape[0] != array.shape[1]:
        raise ValueError(f"`{name}` must be a square (n, n) matrix; got shape {array.shape}")
    if array.shape[0] < 2:
        raise ValueError(f"`{name}` must describe at least 2 points; got shape {array.shape}")
    # a copy of our own, symmetrised in place below: never the caller's array, and no (n, n)
    # temporaries beyond it
    array = np.array(array, dtype=np.float64, order="C")
    if not np.isfinite(array).all():
        raise ValueError(
            f"`{name}` must be finite; found {int((~np.isfinite(array)).sum())} NaN or inf entries "
            "(unreachable pairs? embed each connected component separately)"
        )
    if array.min() < 0:
        raise ValueError(f"`{name}` must be non-negative; found min {array.min()}")
    scale = array.max()
    if scale == 0:
        raise ValueError(f"`{name}` is all zeros; the points coincide and have no embedding")
    asymmetry = _largest_asymmetry(array) / scale
    if asymmetry > symmetry_rtol:
        raise ValueError(
            f"`{name}` must be symmetric: max |D - D^T| / max D = {asymmetry:.3g} exceeds "
            f"{symmetry_rtol:.3g}"
        )
    diagonal = np.abs(np.diag(array)).max() / scale
    if diagonal > symmetry_rtol:
        raise ValueError(
            f"`{name}` must have a zero diagonal: max |D_ii| / max D = {diagonal:.3g} exceeds "
            f"{symmetry_rtol:.3g}"
        )
    _symmetrise(array)
    np.fill_diagonal(array, 0.0)
    return array


#: rows of a block in the blocked passes over a matrix and its transpose
_BLOCK = 256


def _largest_asymmetry(array):
    """``max |A - Aᵀ|``, a block of rows at a time (no ``(n, n)`` temporary)."""
    largest = 0.0
    for start in range(0, len(array), _BLOCK):
        rows = slice(start, start + _BLOCK)
        largest = max(largest, float(np.abs(array[rows] - array[:, rows].T).max()))
    return largest


def _symmetrise(array):
    """``A <- (A + Aᵀ) / 2`` in place, a block of the upper triangle at a time."""
    n = len(array)
    for start in range(0, n, _BLOCK):
        rows = slice(start, start + _BLOCK)
        upper = array[rows, start:]
        mean = 0.5 * (upper + array[start:, rows].T)
        array[rows, start:] = mean
        array[start:, rows] = mean.T


def _top_eigenpairs(matrix, k):
    """Largest ``k`` eigenpairs of a symmetric matrix, descending, with a deterministic sign."""
    n = len(matrix)
    if n <= _DENSE_EIGH_LIMIT or k >= n - 1:
        values, vectors = scipy.linalg.eigh(matrix, subset_by_index=[n - k, n - 1])
    else:
        start = np.random.default_rng(0).standard_normal(n)  # not 1: it may lie in the null space
        values, vectors = scipy.sparse.linalg.eigsh(matrix, k=k, which="LA", v0=start)
    order = np.argsort(values)[::-1]
    values, vectors = values[order], vectors[:, order]
    # Sign: the component of largest magnitude is positive, so results do not flip between runs.
    flip = np.sign(vectors[np.abs(vectors).argmax(axis=0), np.arange(k)])
    return values, vectors * np.where(flip == 0, 1.0, flip)


def _dimension(dim, n):
    if isinstance(dim, bool) or not isinstance(dim, numbers.Integral):
        raise TypeError(f"`dim` must be an integer; got {type(dim).__name__}")
    if not 1 <= dim <= n:
        raise ValueError(f"`dim` must be in 1..{n} (the number of points); got {dim}")
    return int(dim)


def classical_mds(D: npt.ArrayLike, dim: int = 3, *, symmetry_rtol: float = SYMMETRY_RTOL,
                  return_eigenvalues: bool = False
                  ) -> FloatArray | tuple[FloatArray, FloatArray]:
    """Classical (Torgerson) multidimensional scaling of a distance matrix.

    ``B = -1/2 J D² J`` with ``J = I - 11ᵀ/n``; ``X = U_k sqrt(max(λ_k, 0))`` from the ``k = dim``
    largest eigenpairs of ``B``.

    Parameters
    ----------
    D : (n, n) array_like of float
        Distances: finite, non-negative, symmetric and zero on the diagonal within
        ``symmetry_rtol`` relative to ``max D`` (then symmetrised).
    dim : int, optional
        Embedding dimension, ``1 <= dim <= n``.
    symmetry_rtol : float, optional
        See :data:`SYMMETRY_RTOL`.
    return_eigenvalues : bool, optional
        Also return the ``dim`` largest eigenvalues of ``B`` (before clipping).

    Returns
    -------
    X : (n, dim) float64 array
        Centred at the origin, axes along the principal directions in decreasing order of spread.
    eigenvalues : (dim,) float64 array
        Only with ``return_eigenvalues``.

    Warns
    -----
    MeshWarning
        When a kept eigenvalue is negative below ``-1e-9 * λ_max``: ``D`` is not Euclidean in
        ``dim`` dimensions and that axis is set to 0 (negative eigenvalues are clipped to 0).

    Notes
    -----
    For Euclidean distances of points in ``R^dim`` the result reproduces the points exactly up to
    a rigid motion (rotation, reflection, translation). Otherwise it minimises the strain
    ``||B - X Xᵀ||_F`` over rank-``dim`` configurations. Cost: ``O(n³)`` dense eigensolver up to
    ``n = 1500``, Lanczos (``eigsh``) for larger ``n``; memory ``O(n²)``.

    Examples
    --------
    >>> points = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    >>> D = np.linalg.norm(points[:, None] - points[None], axis=-1)
    >>> X = classical_mds(D, dim=2)
    >>> bool(np.allclose(np.linalg.norm(X[:, None] - X[None], axis=-1), D))
    True
    """
    D = _as_distance_matrix(D, symmetry_rtol=symmetry_rtol)
    n = len(D)
    dim = _dimension(dim, n)
    B = np.square(D, out=D)  # D is our own copy: B is formed in place, no (n, n) temporaries
    row_mean = B.mean(axis=1)
    total_mean = B.mean()
    B -= row_mean[:, None]
    B -= row_mean[None, :]
    B += total_mean
    B *= -0.5
    values, vectors = _top_eigenpairs(B, dim)
    if values.min() < -1e-9 * max(values.max(), 0.0):
        warnings.warn(
            f"classical_mds: {int((values < 0).sum())} of the {dim} largest eigenvalues "
            f"are negative (min {values.min():.3g}); D is not Euclidean in {dim}-D, "
            "those axes are set to 0",
            MeshWarning,
            stacklevel=2,
        )
    X = vectors * np.sqrt(np.clip(values, 0.0, None))
    if return_eigenvalues:
        return X, values
    return X


class _Rows:
    """Runs a row kernel ``kernel(start, stop)`` over the rows ``0:n`` in ``n_jobs`` threads
    (the kernels release the GIL), one block of rows a thread, in a pool kept for its life."""

    def __init__(self, n: int, n_jobs: int | None):
        self.workers = resolve_n_jobs(n_jobs, tasks=max(1, n // 64))
        bounds = np.linspace(0, n, self.workers + 1).astype(np.int64)
        self.blocks = list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))
        self.pool = ThreadPoolExecutor(self.workers) if self.workers > 1 else None

    def __call__(self, kernel: Callable[[int, int], None]) -> None:
        if self.pool is None:
            kernel(0, self.blocks[-1][1])
            return
        for done in [self.pool.submit(kernel, a, b) for a, b in self.blocks]:
            done.result()

    def __enter__(self) -> "_Rows":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.pool is not None:
            self.pool.shutdown()


def great_circle_distances(X: npt.ArrayLike, *, n_jobs: int | None = None) -> FloatArray:
    """Great-circle distances between points on a sphere centred at the origin, ``(n, n)``.

    The radius is the mean norm of the rows; ``d_ij = R * arccos(<x_i, x_j> / (|x_i| |x_j|))``,
    computed with ``atan2(|x_i × x_j|, <x_i, x_j>)`` to stay accurate for near and far pairs.
    ``n_jobs`` threads share the rows (None: every available core).
    """
    X = np.ascontiguousarray(X, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"`X` must have shape (n, 3); got shape {X.shape}")
    radius = float(np.linalg.norm(X, axis=1).mean())
    out = np.empty((len(X), len(X)))
    with _Rows(len(X), n_jobs) as rows:
        rows(lambda start, stop: _mds_kernels.great_circle(X, radius, start, stop, out))
    return out


_ERROR_ROWS = 256  # rows of the two matrices compared at a time


def embedding_error(D: npt.ArrayLike, D_hat: npt.ArrayLike) -> float:
    """Frobenius norm of the difference of two distance matrices, ``||D - D_hat||_F``.

    Parameters
    ----------
    D, D_hat : (n, n) array_like of float
        Same shape, finite. To compare points, pass their distances, for example
        ``scipy.spatial.distance.cdist(X, X)`` or :func:`great_circle_distances`.

    Returns
    -------
    error : float
        Counts each pair twice (both triangles of the matrix). Divide by ``||D||_F`` for a
        relative error. Read a block of rows at a time, so ``D`` and ``D_hat`` may be memory
        maps larger than the memory left.
    """
    arrays = []
    for name, value in (("D", D), ("D_hat", D_hat)):
        array = np.asarray(value)
        if (array.dtype == object or array.dtype == bool
                or not np.issubdtype(array.dtype, np.number)):
            raise TypeError(f"`{name}` must be a real array; got dtype {array.dtype}")
        if array.ndim != 2 or array.shape[0] != array.shape[1]:
            raise ValueError(f"`{name}` must be a square (n, n) matrix; got shape {array.shape}")
        arrays.append(array)
    if arrays[0].shape != arrays[1].shape:
        raise ValueError(
            f"`D` and `D_hat` must have the same shape; got {arrays[0].shape} and {arrays[1].shape}"
        )
    # a block of rows at a time: no (n, n) difference or float64 copy of a float32 memmap
    squares = 0.0
    for start in range(0, len(arrays[0]), _ERROR_ROWS):
        blocks = []
        for name, array in zip(("D", "D_hat"), arrays):
            block = np.asarray(array[start:start + _ERROR_ROWS], dtype=np.float64)
            if not np.isfinite(block).all():
                raise ValueError(f"`{name}` must be finite; found NaN or inf entries")
            blocks.append(block)
        difference = blocks[0] - blocks[1]
        squares += float(np.einsum("ij,ij->", difference, difference))
    return float(np.sqrt(squares))


_FLAT_LIMIT = 100.0  # a fitted radius beyond 100 max(D)/π means the data look flat, not spherical


def _stress_and_gradient(x, D, radius, rows=None):
    """Stress of the points ``x / |x|`` (flattened (n, 3)) and its gradient in ``x``.

    With ``radius=None`` the radius is the stress minimiser for the current angles (variable
    projection; by the envelope theorem the gradient is the partial one). Returns
    ``(stress, gradient, radius)``. The pairs are visited a row at a time
    (`meshgeo._mds_kernels`, shared by the threads of ``rows``, a `_Rows`; one thread without):
    no ``(n, n)`` temporary.
    """
    X = x.reshape(-1, 3)
    norm = np.linalg.norm(X, axis=1, keepdims=True)
    U = np.ascontiguousarray(X / norm)
    n = len(U)
    if rows is None:
        rows = _Rows(n, 1)
    if radius is None:
        cross, square = np.empty(n), np.empty(n)
        rows(lambda start, stop: _mds_kernels.radius_sums(U, D, start, stop, cross, square))
        radius = float(cross.sum() / max(square.sum(), np.finfo(float).tiny))
    row_stress, gradient_u = np.empty(n), np.empty_like(U)
    rows(lambda start, stop: _mds_kernels.stress_and_gradient(U, D, float(radius), start, stop,
                                                              row_stress, gradient_u))
    stress = 0.5 * row_stress.sum()
    # u_i is in the terms (i, j) and (j, i) of S = 1/2 Σ_{i≠j} r²: dS/du_i = 2 Σ_j r_ij R dθ_ij/du_i
    # (the kernel sums Σ_j once; until session 12 the factor 2 was missing, a gradient of half
    # the stress's, found by a finite-difference test); then the tangent part (the rest cancels)
    gradient_u *= 2.0
    gradient_u -= np.sum(gradient_u * U, axis=1, keepdims=True) * U
    return float(stress), (gradient_u / norm).ravel(), radius


def spherical_mds(
    D: npt.ArrayLike, *, radius: float | str | None = None, max_iter: int = 1000,
    tol: float = 1e-12, symmetry_rtol: float = SYMMETRY_RTOL, return_info: bool = False,
    n_jobs: int | None = None
) -> FloatArray | tuple[FloatArray, dict[str, Any]]:
    """Embed a distance matrix on a sphere: great-circle distances fit ``D`` in least squares.

    Minimises the stress ``S = 1/2 Σ_{i≠j} (R arccos(<u_i, u_j>) - D_ij)²`` over unit vectors
    ``u_i``; the points are ``x_i = R u_i``.

    Parameters
    ----------
    D : (n, n) array_like of float
        Distances, for example geodesic distances on a closed surface (checked as in
        :func:`classical_mds`); ``n >= 3``.
    radius : None, float or "fit", optional
        The sphere radius ``R``. ``None`` (default): ``R = max(D) / π``, so the largest distance
        becomes half a great circle. A number: that radius. ``"fit"``: ``R`` optimised jointly
        with the points (see Notes).
    max_iter : int, optional
        Maximum number of L-BFGS iterations.
    tol : float, optional
        Stop when an iteration lowers the stress by less than ``tol`` relatively.
    symmetry_rtol : float, optional
        See :data:`SYMMETRY_RTOL`.
    return_info : bool, optional
        Also return a dict: ``radius``, ``stress`` (final ``S``), ``relative_stress``
        (``sqrt(2 S) / ||D||_F``), ``n_iter``, ``converged``, ``message``.
    n_jobs : int or None, optional
        Threads that share the pairs of each stress evaluation (None: every available core; the
        result does not depend on it).

    Returns
    -------
    X : (n, 3) float64 array
        Points on the sphere of radius ``R`` centred at the origin (``|x_i| = R`` to rounding).
    info : dict
        Only with ``return_info``.

    Warns
    -----
    MeshWarning
        With ``radius="fit"``, when the fitted radius exceeds ``100 max(D) / π``: the stress keeps
        falling as the sphere flattens, so ``D`` is closer to Euclidean than spherical (the
        configuration then approaches a small cap, much like :func:`classical_mds`).

    Notes
    -----
    *Radius rule.* The default ``R = max(D) / π`` is exact for data from a whole sphere with an
    antipodal pair, and gives every input a well-spread spherical canonical form. With ``"fit"``,
    ``R`` is at every step the stress minimiser for the current angles, ``R = <θ, D> / <θ, θ>``
    (closed form), so the result is stationary in ``R`` and the points together; it recovers the
    radius of spherical data without antipodal pairs, but diverges for data that are flatter than
    a sphere (see Warns).

    *Initialisation.* On a sphere of radius ``R``, ``<x_i, x_j> = R² cos(D_ij / R)``: the three
    leading eigenvectors of that Gram matrix (``R`` as above, ``max(D) / π`` for ``"fit"``; no
    centring, the centre is the origin) give the start, projected on the sphere. It is exact for
    exact data and the right ``R``.

    *Iterations.* L-BFGS (scipy) on unnormalised coordinates ``x_i``, with ``u_i = x_i / |x_i|``
    and the tangent gradient ``-(u_j - cos θ_ij u_i) / sin θ_ij`` of each angle, which has unit
    norm, so coincident or antipodal pairs cause no blow-up. Each evaluation costs ``O(n²)`` time
    and ``O(n)`` memory beside ``D`` (a numba pass over the pairs, a row at a time); a local
    minimum is found, as with every stress-based MDS.

    Examples
    --------
    >>> X = np.array([[1.0, 0, 0], [0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    >>> D = great_circle_distances(X)
    >>> Y = spherical_mds(D)
    >>> bool(np.allclose(great_circle_distances(Y), D, atol=1e-6))
    True
    """
    # scipy.optimize costs about 0.3 s to import and only this function needs it; meshgeo is
    # imported by the eikgeo command at start-up, which should not pay for it
    from scipy.optimize import minimize

    D = _as_distance_matrix(D, symmetry_rtol=symmetry_rtol)
    n = len(D)
    if n < 3:
        raise ValueError(f"`D` must describe at least 3 points for a spherical embedding; got {n}")
    fit = isinstance(radius, str) and radius == "fit"
    if radius is None or fit:
        start_radius = D.max() / np.pi
    elif isinstance(radius, bool) or not isinstance(radius, numbers.Real):
        raise TypeError(f"`radius` must be None, a real number or 'fit'; got {radius!r}")
    else:
        start_radius = float(radius)
        if not (np.isfinite(start_radius) and start_radius > 0):
            raise ValueError(f"`radius` must be > 0 and finite; got {start_radius}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) or max_iter < 0:
        raise ValueError(f"`max_iter` must be an integer >= 0; got {max_iter!r}")
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not tol >= 0:
        raise ValueError(f"`tol` must be a real number >= 0; got {tol!r}")
    resolve_n_jobs(n_jobs)  # checked before any work

    gram = np.divide(D, start_radius)  # formed in place: one (n, n) array beside D
    np.minimum(gram, np.pi, out=gram)
    np.cos(gram, out=gram)
    values, vectors = _top_eigenpairs(gram, 3)
    U = vectors * np.sqrt(np.clip(values, 1e-12 * max(values[0], 1e-300), None))
    U /= np.linalg.norm(U, axis=1, keepdims=True)

    fixed = None if fit else start_radius
    with _Rows(n, n_jobs) as rows:
        result = minimize(
            lambda x: _stress_and_gradient(x, D, fixed, rows)[:2],
            U.ravel(),
            jac=True,
            method="L-BFGS-B",
            options={"maxiter": int(max_iter), "ftol": float(tol), "gtol": 0.0},
        )
        U = result.x.reshape(n, 3)
        U /= np.linalg.norm(U, axis=1, keepdims=True)
        stress, _, final_radius = _stress_and_gradient(U.ravel(), D, fixed, rows)
    final_radius = float(final_radius)
    if fit and final_radius > _FLAT_LIMIT * start_radius:
        warnings.warn(
            f"spherical_mds: the fitted radius {final_radius:.4g} exceeds "
            f"{_FLAT_LIMIT:g} max(D)/π; "
            "the stress falls as the sphere flattens, so D is closer to flat than spherical",
            MeshWarning,
            stacklevel=2,
        )
    X = final_radius * U
    if return_info:
        info = {
            "radius": final_radius,
            "stress": float(stress),
            "relative_stress": float(np.sqrt(2 * stress) / np.linalg.norm(D)),
            "n_iter": int(result.nit),
            "converged": bool(result.success),
            "message": str(result.message),
        }
        return X, info
    return X
