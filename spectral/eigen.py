"""The low end of the spectrum of ``L φ = λ M φ``: ascending eigenvalues, M-orthonormal vectors.

Conventions of every spectrum returned here:

- ``L`` is positive semi-definite (:func:`spectral.laplacian`), so ``λ ≥ 0``; on a connected mesh
  ``λ_0 = 0`` with a constant eigenvector ``±1/sqrt(total mass)``.
- Eigenvectors are ``M``-orthonormal: ``Φᵀ M Φ = I``.
- Sign rule: each eigenvector is oriented so that its mass-weighted third moment
  ``Σ_i m_i φ_i³`` is positive, where ``m`` are the row sums of ``M``. This moment is intrinsic (the
  same for isometric poses with the same triangulation), so the rule is consistent across poses.
  Where the moment vanishes to ``1e-6`` of ``Σ m_i |φ_i|³`` (odd functions of a symmetric shape,
  the constant eigenvector excepted), the entry of largest magnitude (lowest index on ties) is made
  positive instead. Within a repeated eigenvalue the basis is whatever the solver produced.
- Both arrays are rounded to 12 decimals in the unit of length of the problem, as the assignment
  asks (to safeguard against numerical inaccuracies), so that the rounding keeps the same relative
  precision whatever the unit of the coordinates. That unit is ``u = 10**q``, the largest power of
  ten not above ``sqrt(total mass)`` (the square root of the surface area for an area mass): an
  eigenvalue, of dimension 1/length², is ``round(λ u², 12) / u²`` and an eigenvector entry, of
  dimension 1/length, ``round(φ u, 12) / u``. Meshes whose area lies in ``[1, 100)`` (FAUST in
  metres, the unit sphere) have ``u = 1``: exactly 12 decimals. A mesh in micrometres keeps
  the same significant digits as in metres instead of rounding to zero. ``-0.0`` is cleared to
  ``0.0``; eigenvalues within ``1e-12 ‖L‖₁/‖M‖₁`` of 0 (rounding noise of the null space) are set
  to 0.
"""

import functools
import numbers
import os
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.linalg as sl
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from meshgeo import (
    MeshWarning,
    Progress,
    as_cache_dir,
    as_mesh,
    code_key,
    content_key,
    is_real_dtype,
)
from meshgeo.tolerances import (
    MASS_SYMMETRY_RTOL,
    NULL_EIGENVALUE_RTOL,
    SIGN_MOMENT_RTOL,
    SPECTRUM_DECIMALS,
)

from . import cache as _cache
from ._options import UNSET, resolve_jobs
from ._slicing import NotConvergedError, shift_invert_spectrum, slice_spectrum
from ._typing import FloatArray, Sparse
from .operators import (
    _check_cls,
    barycenter_vertex_mass_matrix,
    laplacian,
    scale_invariant_mass_matrix,
    voronoi_vertex_mass_matrix,
)

MASS_TYPES = ("barycentric", "voronoi", "scale_invariant")
METHODS = ("auto", "slicing", "dense")
# 'auto' uses dense LAPACK below this many vertices or when k is a large part of n
DENSE_BELOW = 200
# dense problems below this size run on one BLAS thread (threads only add overhead there)
DENSE_THREADED_FROM = 2000
# pencils whose |entries| sum beyond 4**±25 (about 1e±15) are solved scaled by a power of four
SAFE_EXPONENT4 = 25
# 'auto' falls back from slicing to dense LAPACK up to this size (~1 min, 0.6 GB), else to eigsh
DENSE_FALLBACK_MAX = 4000


def _check_k(k, n):
    if isinstance(k, bool) or not isinstance(k, numbers.Integral):
        raise TypeError(f"`k` must be an integer number of eigenpairs; got {type(k).__name__}")
    k = int(k)
    if not 1 <= k < n:
        raise ValueError(f"`k` must be in 1..{n - 1} (fewer than the {n} vertices); got {k}")
    return k


def _check_options(method, tol):
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {METHODS}; got {method!r}")
    if isinstance(tol, bool) or not (isinstance(tol, numbers.Real) and 1e-14 <= tol < 1e-2):
        raise ValueError(f"`tol` must be a real number in [1e-14, 1e-2); got {tol!r}")


def _check_mass_matrix(mass, n, name="mass"):
    if not sp.issparse(mass):
        raise TypeError(
            f"`{name}` must be 'barycentric', 'scale_invariant' or a scipy.sparse matrix; "
            f"got {type(mass).__name__}"
        )
    if mass.shape != (n, n):
        raise ValueError(f"`{name}` must have shape ({n}, {n}); got {mass.shape}")
    mass = sp.csr_matrix(mass, dtype=np.float64)
    if not np.isfinite(mass.data).all():
        raise ValueError(f"`{name}` has NaN or inf entries")
    asym = abs(mass - mass.T).max() if mass.nnz else 0.0
    if asym > MASS_SYMMETRY_RTOL * max(abs(mass).max(), 1e-300):
        raise ValueError(f"`{name}` must be symmetric; found |M - Mᵀ| up to {asym:.3g}")
    diagonal = mass.diagonal()
    if not (diagonal > 0).all():
        bad = np.flatnonzero(~(diagonal > 0))
        raise ValueError(
            f"`{name}` must have a positive diagonal; {len(bad)} vertices have mass <= 0 "
            f"(first: {bad[:5].tolist()})"
        )
    return mass


def _mass_matrix(v, f, mass):
    """The mass matrix and its cache token."""
    if isinstance(mass, str):
        if mass in ("barycentric", "voronoi"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", MeshWarning)  # an error follows instead
                build = barycenter_vertex_mass_matrix if mass == "barycentric" else (
                    voronoi_vertex_mass_matrix)
                matrix = build(v, f)
            zero = np.flatnonzero(matrix.diagonal() <= 0)
            if len(zero):
                raise ValueError(
                    f"{len(zero)} vertices have zero {mass} area (they lie only in zero-area "
                    f"faces; first: {zero[:5].tolist()}): M is singular; clean the mesh"
                )
            return matrix, mass
        if mass == "scale_invariant":
            return scale_invariant_mass_matrix(v, f), mass
        raise ValueError(f"`mass` must be one of {MASS_TYPES} or a sparse matrix; got {mass!r}")
    matrix = _check_mass_matrix(mass, len(v))
    return matrix, _cache.matrix_token(matrix)


def orient_eigenvectors(evecs: FloatArray, weights: npt.ArrayLike) -> FloatArray:
    """Apply the sign rule of this module to the columns of ``evecs``, in place; returns them.

    Column ``j`` is multiplied by the sign of its weighted third moment ``Σ_i w_i φ_ij³``, or,
    where that moment is below ``1e-6 Σ_i w_i |φ_ij|³``, by the sign of its entry of largest
    magnitude (lowest index on ties).

    Parameters
    ----------
    evecs : (n, k) float64 ndarray
        Eigenvectors as columns; modified in place (so it must be a writable float64 array).
    weights : (n,) array_like of float
        Finite, non-negative vertex weights: the row sums of ``M``.

    Returns
    -------
    evecs : (n, k) float64 ndarray
        The same array.

    Raises
    ------
    TypeError
        ``evecs`` is not a float64 ndarray, or ``weights`` not real.
    ValueError
        Wrong shapes, a read-only ``evecs``, NaN/inf entries or negative weights.

    Examples
    --------
    >>> import numpy as np
    >>> orient_eigenvectors(np.array([[-3.0], [1.0], [1.0], [1.0]]), np.ones(4)).ravel()
    array([ 3., -1., -1., -1.])
    """
    if not isinstance(evecs, np.ndarray) or evecs.dtype != np.float64:
        kind = evecs.dtype if isinstance(evecs, np.ndarray) else type(evecs).__name__
        raise TypeError(f"`evecs` must be a float64 numpy array (it is oriented in place); got "
                        f"{kind} (use np.asarray(evecs, dtype=float))")
    if evecs.ndim != 2:
        raise ValueError(f"`evecs` must have shape (n, k), one eigenvector a column; got shape "
                         f"{evecs.shape}")
    if not evecs.flags.writeable:
        raise ValueError("`evecs` is read-only; it is oriented in place (pass a copy)")
    if not np.isfinite(evecs).all():
        raise ValueError(f"`evecs` must be finite; found {int((~np.isfinite(evecs)).sum())} "
                         "NaN or inf entries")
    weights = np.asarray(weights)
    if not is_real_dtype(weights.dtype):
        raise TypeError(f"`weights` must be a real array; got dtype {weights.dtype}")
    if weights.shape != (evecs.shape[0],):
        raise ValueError(f"`weights` must have shape ({evecs.shape[0]},), one per row of "
                         f"`evecs`; got shape {weights.shape}")
    weights = weights.astype(np.float64, copy=False)
    if not (np.isfinite(weights).all() and (weights >= 0).all()):
        raise ValueError("`weights` must be finite and >= 0 (the row sums of the mass matrix)")
    return _orient(evecs, weights)


def _orient(evecs, weights, unit=1.0):
    """:func:`orient_eigenvectors` without the checks (the solvers' output is valid); the moments
    are those of ``evecs * unit`` (entries about 1, so that their cubes neither overflow nor
    underflow) with weights divided by their sum, which does not change the signs."""
    if unit == 1.0:
        work = evecs * evecs  # one (n, k) buffer, reused: large temporaries are slow to map
        work *= evecs
    else:  # a mesh of extreme size: an extra pass
        work = evecs * unit
        work *= work * (evecs * unit)
        weights = weights / weights.sum()
    moment = weights @ work
    np.abs(work, out=work)
    evecs *= _signs(moment, weights @ work, evecs)
    return evecs


def _signs(moment, scale, evecs):
    """(k,) signs making each column's third moment ``moment`` positive; where it is within
    ``SIGN_MOMENT_RTOL * scale`` (``scale`` the moment of the absolute values) of zero, the column's
    largest-magnitude entry is made positive instead."""
    sign = np.sign(moment)
    tie = ~(np.abs(moment) > SIGN_MOMENT_RTOL * scale)
    if tie.any():  # few columns
        columns = np.flatnonzero(tie)
        rows = np.abs(evecs[:, columns]).argmax(axis=0)
        sign[columns] = np.sign(evecs[rows, columns])
    sign[sign == 0] = 1.0
    return sign


def _unit_exponent(total_mass):
    """``q`` with ``10**q <= sqrt(total_mass) < 10**(q + 1)``: the problem's unit of length."""
    return int(np.floor(0.5 * np.log10(total_mass)))


def _round_in_place(x, decimals):
    """Round ``x`` to ``decimals`` decimal places in place (``-0.0`` cleared to ``0.0``)."""
    if abs(decimals) <= 300:
        np.round(x, decimals, out=x)
    else:  # 10**decimals would overflow: scale in two steps (only for areas beyond ~1e290)
        first = 10.0 ** (decimals // 2)
        second = 10.0 ** (decimals - decimals // 2)
        x *= first
        x *= second
        np.rint(x, out=x)
        x /= second
        x /= first
    x += 0.0
    return x


# rows of the eigenvector array handled at a time by _orient_and_round (about 2 MB at k = 1000)
FINISH_BLOCK_ENTRIES = 1 << 18


def _orient_and_round(evecs, weights, decimals, n_jobs):
    """:func:`_orient` and :func:`_round_in_place` of a C-ordered ``evecs`` (entries about 1) by
    blocks of rows on ``n_jobs`` threads: one pass sums the moments block by block (in a fixed
    order, so the signs do not depend on ``n_jobs``), a second applies the signs and rounds, each
    block while it is in cache."""
    n, k = evecs.shape
    rows = max(1, FINISH_BLOCK_ENTRIES // max(k, 1))
    starts = range(0, n, rows)

    def moments(start):
        block = evecs[start : start + rows]
        w = weights[start : start + rows]
        work = block * block
        work *= block
        moment = w @ work
        np.abs(work, out=work)
        return moment, w @ work

    def apply(start):
        block = evecs[start : start + rows]
        block *= sign
        _round_in_place(block, decimals)

    with threadpool_limits(limits=1), ThreadPoolExecutor(max(1, min(n_jobs, len(starts)))) as pool:
        parts = list(pool.map(moments, starts))
        moment = parts[0][0].copy()
        scale = parts[0][1].copy()
        for m, a in parts[1:]:
            moment += m
            scale += a
        sign = _signs(moment, scale, evecs)
        list(pool.map(apply, starts))
    return evecs


def _finish(evals, evecs, stiffness, mass, n_jobs=1):
    weights = np.asarray(mass.sum(axis=1)).ravel()
    # the solvers return fresh float64 arrays: orient and round them in place, no copies
    q = _unit_exponent(float(weights.sum()))
    evals = np.array(evals, dtype=np.float64)
    # numerical zeros (|λ| at rounding level of ‖L‖₁/‖M‖₁ ~ λ_max) are the exact zeros of L 1 = 0
    scale = abs(stiffness).sum(axis=0).max() / abs(mass).sum(axis=0).max()
    evals[np.abs(evals) <= NULL_EIGENVALUE_RTOL * scale] = 0.0
    # 12 decimals in the unit u = 10**q: round(λ u², 12) / u² is round(λ, 12 + 2q), and
    # round(φ u, 12) / u is round(φ, 12 + q)
    _round_in_place(evals, SPECTRUM_DECIMALS + 2 * q)
    evecs = np.asarray(evecs, dtype=np.float64)
    if abs(q) <= 30 and evecs.flags.c_contiguous and evecs.flags.writeable:
        evecs = _orient_and_round(evecs, weights, SPECTRUM_DECIMALS + q, n_jobs)
    else:  # a mesh of extreme size (φ u is about 1), or a solver's Fortran-ordered output
        evecs = _orient(evecs, weights, 1.0 if abs(q) <= 30 else 10.0**q)
        _round_in_place(evecs, SPECTRUM_DECIMALS + q)
    return evals, evecs


def _magnitude_exponent(matrix):
    """0 when the sum of ``|entries|`` is within ``4**±SAFE_EXPONENT4``, else ``p`` with ``4**p``
    about it (``|·|``: a Laplacian's entries sum to 0)."""
    total = float(np.abs(matrix.data).sum())
    if not total > 0 or 4.0**-SAFE_EXPONENT4 <= total <= 4.0**SAFE_EXPONENT4:
        return 0
    return int(np.floor(0.5 * np.log2(total)))


def _dense(stiffness, mass, k, n_jobs):
    n = stiffness.shape[0]
    with threadpool_limits(limits=1 if n < DENSE_THREADED_FROM else n_jobs):
        return sl.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, k - 1],
                       driver="gvx")


def _fallback(stiffness, mass, k, tol, n_jobs):
    """When slicing cannot certify a pencil: dense LAPACK if small, else certified eigsh."""
    if stiffness.shape[0] <= DENSE_FALLBACK_MAX:
        evals, evecs = _dense(stiffness, mass, k, n_jobs)
        return evals, evecs, {"method": "dense"}
    with threadpool_limits(limits=n_jobs):
        evals, evecs, info = shift_invert_spectrum(stiffness, mass, k, tol=tol)
    info["method"] = "shift_invert"
    return evals, evecs, info


def sparse_spectrum(stiffness: Sparse, mass: Sparse, k: int, *, method: str = "auto",
                    tol: float = 1e-10, n_jobs: int | None = None, progress: bool = False,
                    callback: Callable[[int, int], object] | None = None, workers: Any = UNSET
                    ) -> tuple[FloatArray, FloatArray, dict[str, Any]]:
    """First ``k`` eigenpairs of a symmetric pencil ``stiffness φ = λ mass φ`` (mass SPD).

    Parameters
    ----------
    stiffness : (n, n) sparse symmetric positive semi-definite matrix
    mass : (n, n) sparse symmetric positive definite matrix
    k : int
        ``1 <= k < n``.
    method : {'auto', 'slicing', 'dense'}
        ``'slicing'``: the certified spectrum-slicing solver; ``'dense'``: LAPACK on dense
        matrices (O(n³), for small n); ``'auto'``: dense below 200 vertices or for k > n/3,
        slicing otherwise; should slicing fail to certify a slice, dense LAPACK (n ≤ 4000) or
        ARPACK shift-invert ``eigsh`` under the same certificate (every pair's residual, and the
        inertia count in a gap above the k-th eigenvalue equal to the pairs found below it).
    tol : float
        Relative residual ``‖Lφ − λMφ‖ / ‖Lφ‖`` required of each pair (slicing, shift-invert); a
        pair whose ratio rounding keeps above ``tol`` (λ numerically 0, or ``‖Lφ‖`` tiny against
        ``‖L‖ ‖φ‖`` near a vertex of huge valence) passes with a normwise backward error ≤ 1e-13.
    n_jobs : int or None
        Threads: the slicing solver's thread pool (each thread with one BLAS thread), the BLAS
        threads of the dense and shift-invert solvers. ``None`` or ``-1``: every core.
    progress : bool
        Show a progress bar (tqdm): slices solved, or one unit for the dense solvers.
    callback : callable, optional
        ``callback(done, total)`` after each unit of :func:`meshgeo.Progress`; an exception it
        raises stops the solve.
    workers : int, optional
        Deprecated alias of ``n_jobs`` (a ``DeprecationWarning``); removed in the next release.

    Returns
    -------
    evals : (k,) float64 array
    evecs : (n, k) float64 array
    info : dict
        ``method`` (``'dense'``, ``'slicing'`` or ``'shift_invert'``), ``seconds``; for slicing,
        ``slices``, ``krylov`` (vectors built), ``factorizations``, ``splits``, ``refined``
        (pairs refined by inverse iteration at their own shift); for slicing and
        shift-invert, ``bounds`` and ``counts`` (the inertia certificate); after a fallback,
        ``fallback_from`` says why slicing gave up.

    Notes
    -----
    Returned as computed (no rounding, no sign rule); :func:`laplacian_spectrum` adds those.
    Matrices whose ``|entries|`` sum beyond ``4**±25`` are solved as ``(L 4**-a, M 4**-b)``
    (exact powers of four) and the pairs scaled back: any magnitude float64 holds is solved alike.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> path = sp.diags([-np.ones(4), 2 * np.ones(5), -np.ones(4)], [-1, 0, 1]).tocsr()
    >>> path[0, 0] = path[4, 4] = 1.0  # the path graph's Laplacian: λ_j = 2 - 2 cos(jπ/5)
    >>> evals, evecs, info = sparse_spectrum(path, sp.identity(5, format="csr"), 3)
    >>> np.round(evals[1:], 6), info["method"]  # evals[0] is 0 to rounding, unrounded here
    (array([0.381966, 1.381966]), 'dense')
    """
    if not sp.issparse(stiffness) or stiffness.shape[0] != stiffness.shape[1]:
        raise TypeError(
            "`stiffness` must be a square scipy.sparse matrix; got "
            f"{type(stiffness).__name__} of shape {getattr(stiffness, 'shape', None)}"
        )
    n = stiffness.shape[0]
    stiffness = sp.csr_matrix(stiffness, dtype=np.float64)
    mass = _check_mass_matrix(mass, n)
    k = _check_k(k, n)
    _check_options(method, tol)
    n_jobs = resolve_jobs(n_jobs, workers)
    automatic = method == "auto"
    if automatic:
        method = "dense" if n < DENSE_BELOW or 3 * k > n else "slicing"
    started = time.perf_counter()
    # a pencil of extreme magnitude (a mesh in units far from its size) is solved scaled by
    # powers of four, exactly: L' = L 4**-a, M' = M 4**-b, then λ = λ' 4**(a - b), φ = φ' 2**-b
    a, b = _magnitude_exponent(stiffness), _magnitude_exponent(mass)
    if a:
        stiffness = stiffness * 4.0**-a
    if b:
        mass = mass * 4.0**-b
    if method == "slicing":
        try:
            evals, evecs, info = slice_spectrum(stiffness, mass, k, tol=float(tol), n_jobs=n_jobs,
                                                progress=progress, callback=callback)
            info["method"] = "slicing"
        except NotConvergedError as error:
            if not automatic:
                raise
            with Progress(1, progress=progress, callback=callback, desc="spectrum") as bar:
                evals, evecs, info = _fallback(stiffness, mass, k, float(tol), n_jobs)
                bar.advance()
            info["fallback_from"] = f"slicing: {error}"
    else:
        with Progress(1, progress=progress, callback=callback, desc="spectrum") as bar:
            evals, evecs = _dense(stiffness, mass, k, n_jobs)
            bar.advance()
        info = {"method": "dense"}
    if a != b:
        evals = np.ldexp(evals, 2 * (a - b))
        if "bounds" in info:
            info["bounds"] = [float(np.ldexp(bound, 2 * (a - b))) for bound in info["bounds"]]
    if b:
        evecs = np.ldexp(evecs, -b)
    info["seconds"] = time.perf_counter() - started
    return evals, evecs, info


def laplacian_spectrum(v: npt.ArrayLike, f: npt.ArrayLike, k: int, cls: str = "half_cotangent", *,
                       mass: str | Sparse = "barycentric", method: str = "auto",
                       tol: float = 1e-10, n_jobs: int | None = None, progress: bool = False,
                       callback: Callable[[int, int], object] | None = None,
                       cache_dir: str | os.PathLike[str] | None = None, return_info: bool = False,
                       workers: Any = UNSET
                       ) -> (tuple[FloatArray, FloatArray]
                             | tuple[FloatArray, FloatArray, dict[str, Any]]):
    """First ``k`` eigenpairs of ``L φ = λ M φ`` on a triangle mesh.

    Parameters
    ----------
    v : (n, 3) float64 array
    f : (m, 3) int array
        Every vertex must be in some face.
    k : int
        Number of eigenpairs, ``1 <= k < n``.
    cls : {'half_cotangent', 'uniform', 'robust'}
        The Laplacian (:func:`spectral.laplacian`), or ``'robust'``:
        :func:`spectral.robust_laplacian` with its own mass (``mass='barycentric'`` or a matrix),
        for any triangle mesh (isolated vertices allowed: eigenvalue ``1 / M_ii``, far up).
    mass : {'barycentric', 'voronoi', 'scale_invariant'} or (n, n) sparse matrix
        ``M``: barycentric or mixed Voronoi vertex areas, the regularized angle defects of
        :func:`spectral.scale_invariant_mass_matrix`, or any symmetric positive definite matrix.
    method : {'auto', 'slicing', 'dense'}
        See :func:`sparse_spectrum`.
    tol : float
        Relative residual ``‖Lφ − λMφ‖ / ‖Lφ‖`` of each pair (slicing), default 1e-10.
    n_jobs : int or None
        Threads of the solver (:func:`sparse_spectrum`); ``None`` or ``-1``: every core.
    progress : bool
        Show a progress bar of the slices solved.
    callback : callable, optional
        ``callback(done, total)`` as slices are solved (:class:`meshgeo.Progress`).
    cache_dir : str or path, optional
        Directory of the on-disk cache (:mod:`spectral.cache`), created on first write; ``None``
        disables it. The key hashes the solver's source code, ``v``, ``f``, ``cls``, the mass,
        ``k``, ``tol`` and ``method``.
    return_info : bool
        Also return a dict of solver statistics (``cached`` says whether it came from disk).
    workers : int, optional
        Deprecated alias of ``n_jobs`` (a ``DeprecationWarning``); removed in the next release.

    Returns
    -------
    evals : (k,) float64 array
        Ascending, ``≥ 0`` up to rounding; 0 first on a connected mesh.
    evecs : (n, k) float64 array
        ``M``-orthonormal, signs by the rule in the module docstring. Both are rounded to 12
        decimals in the mesh's unit of length ``u`` (module docstring): ``round(λ u², 12) / u²``
        and ``round(φ u, 12) / u``, ``u = 1`` for areas in ``[1, 100)``; so scaling the mesh by
        ``s`` divides the eigenvalues by ``s²`` whatever ``s`` (to the rounding).

    Raises
    ------
    ValueError
        For ``k`` outside ``1..n-1``, vertices in no face (isolated), vertices of zero mass,
        an unknown ``cls``, ``mass`` or ``method``, or a mass matrix that is not symmetric with a
        positive diagonal.
    TypeError
        For a non-integer ``k`` or a ``mass`` of the wrong kind.
    SlicingError
        (:class:`spectral.SlicingError`, a ``RuntimeError``) when ``L − σM`` has negative
        eigenvalues for σ < 0 (``L`` not semi-definite), or with ``method='slicing'`` when a
        slice cannot be certified even after splitting (``'auto'`` then falls back, see
        :func:`sparse_spectrum`).

    Notes
    -----
    The slicing solver (used from 200 vertices) certifies completeness: the Sylvester inertia of
    ``L − βM`` at every slice boundary β counts the eigenvalues below β, and each slice must
    deliver exactly that many pairs; each pair's relative residual is at most ``tol`` (or its
    backward error at the rounding floor), so each eigenvalue is within about ``tol · λ`` of an
    exact one and no eigenvalue below the last is missed or repeated.

    Any scale: the operators are exact at any coordinate magnitude (powers-of-two scaling inside),
    the mass matrix holds areas from coordinates of magnitude about 1e-150 to 1e150 (beyond, a
    ``ValueError``), and the pencil is solved scaled by powers of four, so that the eigenvalues of
    ``s · v`` are those of ``v`` divided by ``s²`` to about 1e-15 relative throughout that range.

    Examples
    --------
    >>> import numpy as np
    >>> from meshgeo import icosphere
    >>> evals, evecs = laplacian_spectrum(*icosphere(3), 9)
    >>> np.round(evals, 1)  # the unit sphere's l(l+1): 0, then 2 three times, then 6 five times
    array([0., 2., 2., 2., 6., 6., 6., 6., 6.])
    """
    if isinstance(cls, str) and cls == "robust":  # any triangle mesh: see _robust_spectrum
        return _robust_spectrum(v, f, k, mass=mass, method=method, tol=tol,
                                n_jobs=resolve_jobs(n_jobs, workers), progress=progress,
                                callback=callback, cache_dir=cache_dir, return_info=return_info)
    v, f = as_mesh(v, f)
    n = len(v)
    k = _check_k(k, n)
    _check_cls(cls)
    _check_options(method, tol)
    n_jobs = resolve_jobs(n_jobs, workers)
    cache_dir = as_cache_dir(cache_dir)
    isolated = np.flatnonzero(np.bincount(f.ravel(), minlength=n) == 0)
    if len(isolated):
        raise ValueError(
            f"{len(isolated)} vertices are in no face (first: {isolated[:5].tolist()}); their "
            "mass is 0 and the spectrum undefined: remove them (e.g. meshgeo.clean_mesh)"
        )
    matrix, token = _mass_matrix(v, f, mass)
    key = None
    if cache_dir is not None:
        key = _cache.spectrum_key(v, f, cls, token, k, tol, method)
        hit = _cache.load_spectrum(cache_dir, key)
        if hit is not None:
            evals, evecs = hit
            return (evals, evecs, {"cached": True}) if return_info else (evals, evecs)
    stiffness = laplacian(v, f, cls)
    evals, evecs, info = sparse_spectrum(stiffness, matrix, k, method=method, tol=tol,
                                         n_jobs=n_jobs, progress=progress, callback=callback)
    evals, evecs = _finish(evals, evecs, stiffness, matrix, n_jobs)
    if key is not None and cache_dir is not None:
        _cache.save_spectrum(cache_dir, key, evals, evecs)
    info["cached"] = False
    return (evals, evecs, info) if return_info else (evals, evecs)


# --- the robust Laplacian (spectral.robust, spectral.point_cloud) -----------------------------

def _spectrum_of(L, M, k, key_parts, *, method, tol, n_jobs, progress, callback, cache_dir,
                 return_info):
    """The rounded, oriented spectrum of ``(L, M)`` as :func:`spectral.laplacian_spectrum`
    returns it, cached under ``key_parts`` (a tuple for :func:`spectral.cache.spectrum_key`)."""
    k = _check_k(k, L.shape[0])
    _check_options(method, tol)
    n_jobs = resolve_jobs(n_jobs)
    key = None
    if cache_dir is not None:
        v, f, cls, token = key_parts
        key = _cache.spectrum_key(v, f, cls, token, k, tol, method)
        hit = _cache.load_spectrum(cache_dir, key)
        if hit is not None:
            evals, evecs = hit
            return (evals, evecs, {"cached": True}) if return_info else (evals, evecs)
    evals, evecs, info = sparse_spectrum(L, M, k, method=method, tol=tol, n_jobs=n_jobs,
                                         progress=progress, callback=callback)
    evals, evecs = _finish(evals, evecs, L, M, n_jobs)
    if key is not None:
        _cache.save_spectrum(cache_dir, key, evals, evecs)
    info["cached"] = False
    return (evals, evecs, info) if return_info else (evals, evecs)


@functools.cache
def _robust_code():
    """The code key of the robust Laplacian's modules, hashed once per process (~0.9 s: every
    robust spectrum rehashed them)."""
    return code_key("spectral.robust", "spectral.point_cloud", "meshgeo.intrinsic")


def _robust_token(*parts):
    return "robust:" + content_key(_robust_code(), *parts)


def _robust_spectrum(vertices, faces, k, *, mass, method, tol, n_jobs, progress, callback,
                     cache_dir, return_info):
    """:func:`laplacian_spectrum` with ``cls='robust'`` (see there)."""
    from .robust import robust_laplacian

    v, f = as_mesh(vertices, faces)
    L, M = robust_laplacian(v, f)
    if isinstance(mass, str):
        if mass != "barycentric":
            raise ValueError(
                f"`mass` must be 'barycentric' (the robust Laplacian's own lumped mass) or a "
                f"sparse matrix with cls='robust'; got {mass!r}"
            )
        token = _robust_token("barycentric")
    else:
        M = _check_mass_matrix(mass, len(v))
        token = _robust_token(_cache.matrix_token(M))
    return _spectrum_of(L, M, k, (v, f, "robust", token), method=method, tol=tol,
                        n_jobs=n_jobs, progress=progress, callback=callback,
                        cache_dir=as_cache_dir(cache_dir), return_info=return_info)
