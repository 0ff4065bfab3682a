"""The robust Laplacian of any triangle mesh: intrinsic Delaunay on the tufted cover.

Sharp & Crane's construction ("A Laplacian for Nonmanifold Triangle Meshes", SGP 2020), with the
conventions of ``robust_laplacian.mesh_laplacian``; measurements in ``docs/library/robust.md``.
"""

import warnings

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from meshgeo import MeshWarning, as_mesh
from meshgeo.intrinsic import cover_matrices, tufted_delaunay
from meshgeo.tolerances import (
    DELAUNAY_ATOL,
    MAX_FLIPS_PER_EDGE,
    MOLLIFY_FACTOR,
    UNREFERENCED_MASS_FACTOR,
)

from .operators import _scaled_areas, _unit_scaled

__all__ = ["DELAUNAY_ATOL", "MAX_FLIPS_PER_EDGE", "UNREFERENCED_MASS_FACTOR", "robust_laplacian"]

# DELAUNAY_ATOL, MAX_FLIPS_PER_EDGE, UNREFERENCED_MASS_FACTOR: meshgeo/tolerances.py (why each).


def robust_laplacian(vertices: npt.ArrayLike, faces: npt.ArrayLike, *,
                     mollify_factor: float = MOLLIFY_FACTOR) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Intrinsic Delaunay cotan Laplacian and lumped mass of the tufted cover of any mesh.

    ``L = ½ L_cover``, ``M = ½ M_cover``: the cover holds every face twice (two sheets glued
    around each edge in the faces' angular order), so halving gives back the mesh's area.
    ``L φ = λ M φ`` has ``λ ≥ 0``, and ``L`` satisfies a maximum principle (all off-diagonal
    entries ``≤ 0``) on every input.

    Parameters
    ----------
    vertices : (n, 3) float64 array
        Vertex positions, finite.
    faces : (m, 3) int array
        Triangles indexing ``vertices``; non-manifold edges and vertices, boundaries, duplicated,
        zero-area faces and several components are all accepted.
    mollify_factor : float, optional
        Intrinsic mollification, relative to the mean edge length (default ``1e-5``, as
        robust-laplacian); ``0`` turns it off, which requires every face to be a strict triangle.

    Returns
    -------
    L : (n, n) scipy.sparse.csr_matrix of float64
        Positive semi-definite, symmetric, off-diagonals ``≤ 0``, sorted indices, the diagonal
        stored for every vertex; ``L @ 1 = 0`` except at unreferenced vertices, which get
        ``L_ii = 1`` (robust-laplacian's rule).
    M : (n, n) scipy.sparse.csr_matrix of float64
        Diagonal and positive: a third of the (mollified, intrinsic) area of the vertex's faces
        in the Delaunay cover, halved; an unreferenced vertex gets ``1e-3`` times the smallest
        other entry.

    Raises
    ------
    ValueError
        For malformed ``vertices`` or ``faces`` (shape, NaN or inf, indices out of range), a
        ``mollify_factor`` that is negative or not finite, a mesh all of whose faces repeat a
        vertex or all of whose vertices coincide, degenerate faces with ``mollify_factor=0`` (or
        a factor so small that rounding undoes it), or coordinates whose areas leave the float64
        range.
    TypeError
        For non-real ``vertices``, non-integer ``faces`` or a non-real ``mollify_factor``.
    RuntimeError
        If the flip queue does not empty within ``1000`` flips per cover edge (never seen).

    Warns
    -----
    MeshWarning
        When faces repeating a vertex (``[i, i, j]``) are dropped, and if a non-Delaunay edge could
        not be flipped (its weight is then set to 0).

    Notes
    -----
    Steps, all on edge lengths (so rigid motions change nothing): (1) lengths of the input's
    unique edges; (2) mollification: ``δ = mollify_factor × mean edge length`` and every length
    gains ``ε = max(0, max_f (l_c − l_a − l_b + δ))``, so each triangle inequality holds with
    margin ``δ``; (3) tufted cover: faces ``f⁺ = (a, b, c)`` and ``f⁻ = (b, a, c)``; around
    each edge the faces are ordered by the angle of their third vertex, and the side of each
    facing the next is glued to it; (4) intrinsic Delaunay flips with a FIFO queue (the new
    length from the planar layout of the two triangles); (5) cotangents ``(b² + c² − a²) / 4A``
    with Heron's ``A``, barycentric lumped mass. Edges are flipped below ``w = -1e-6``, as
    robust-laplacian flips them, so ``M`` is its mass to rounding; the weights it leaves in
    ``[-1e-6, 0)`` (near-cocircular quads) are set to 0 here, so ``L`` is its ``L`` with those
    positive off-diagonals (at most ``5e-7``) zeroed, and equal to it to rounding on meshes
    without such near-ties. Exact ties in the angular order (coincident faces) are broken as
    robust-laplacian's Linux build breaks them (libstdc++'s ``std::sort``, emulated). Faces
    repeating a vertex are dropped (robust-laplacian keeps them as slivers with a loop edge).
    Cost ``O(m log m)`` plus the flips.

    References
    ----------
    N. Sharp and K. Crane, "A Laplacian for Nonmanifold Triangle Meshes", Computer Graphics
    Forum 39(5) (SGP 2020).

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> f = np.array([[0, 1, 2], [0, 1, 3], [1, 0, 2]])  # a fin on edge 0-1, a duplicated face
    >>> L, M = robust_laplacian(v, f)
    >>> bool(abs(L @ np.ones(4)).max() < 1e-12), bool((L - L.T).nnz == 0)
    (True, True)
    >>> bool(L.tocoo().data[L.tocoo().row != L.tocoo().col].max() <= 0)
    True
    """
    v, f = as_mesh(vertices, faces)
    factor = _check_factor(mollify_factor)
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if repeated.any():
        if repeated.all():
            raise ValueError(
                f"`faces`: all {len(f)} faces repeat a vertex (rows like [i, i, j]); "
                "a Laplacian needs at least one triangle of three distinct vertices"
            )
        warnings.warn(
            f"{int(repeated.sum())} of {len(f)} faces repeat a vertex (rows like [i, i, j]) "
            "and are dropped",
            MeshWarning,
            stacklevel=2,
        )
        f = np.ascontiguousarray(f[~repeated])
    return _tufted_matrices(v, f, factor, 1.0, stacklevel=3)


def _tufted_matrices(v, f, factor, divisor, *, stacklevel):
    """``(L, M)`` of the tufted cover of ``(v, f)`` (checked, faces of distinct vertices), both
    divided by ``divisor`` before the unreferenced vertices get their rows."""
    n = len(v)
    used = np.zeros(n, dtype=bool)
    used[f.ravel()] = True
    all_used = bool(used.all())
    if not all_used:  # the kernels see the referenced vertices only
        new_index = np.cumsum(used) - 1
        f = np.ascontiguousarray(new_index[f])
        v = np.ascontiguousarray(v[used])
    unit, exponent = _unit_scaled(v)
    t = tufted_delaunay(unit, f, mollify_factor=factor, delaunay_atol=DELAUNAY_ATOL,
                        max_flips_per_edge=MAX_FLIPS_PER_EDGE)
    if t.n_refused:
        warnings.warn(
            f"{t.n_refused} non-Delaunay edges of the tufted cover could not be flipped; their "
            "weights are set to 0",
            MeshWarning,
            stacklevel=stacklevel,
        )
    n_used = len(v)
    indptr, indices, data, mass, _n_clamped = cover_matrices(t)
    if not (np.isfinite(data).all() and np.isfinite(mass).all() and (mass > 0).all()):
        raise ValueError(
            f"`mollify_factor={factor:g}` is too small for float64 on this mesh: a degenerate "
            "face is still degenerate after rounding (use the default, 1e-5)"
        )
    mass = _scaled_areas(mass, exponent, "robust", "vertices")
    if divisor != 1.0:
        data /= divisor
        mass /= divisor
    L = sp.csr_matrix((data, indices, indptr), shape=(n_used, n_used))
    if not all_used:  # unreferenced vertices: L_ii = 1, M_ii = 1e-3 of the smallest mass
        old = np.flatnonzero(used)
        spread = sp.csr_matrix((np.ones(n_used), (old, np.arange(n_used))), shape=(n, n_used))
        L = sp.csr_matrix(spread @ L @ spread.T + sp.diags((~used).astype(np.float64)))
        L.sort_indices()
        full = np.full(n, UNREFERENCED_MASS_FACTOR * mass.min())
        full[old] = mass
        mass = full
    idx = np.arange(n + 1, dtype=np.int64)
    M = sp.csr_matrix((mass, idx[:-1].copy(), idx), shape=(n, n))
    return L, M


def _check_factor(mollify_factor):
    real = (int, float, np.integer, np.floating)
    if isinstance(mollify_factor, (bool, np.bool_)) or not isinstance(mollify_factor, real):
        raise TypeError(
            f"`mollify_factor` must be a real number; got {type(mollify_factor).__name__}"
        )
    factor = float(mollify_factor)
    if not np.isfinite(factor) or factor < 0:
        raise ValueError(
            f"`mollify_factor` must be finite and >= 0 (a fraction of the mean edge length, "
            f"default 1e-5); got {factor}"
        )
    return factor
