"""Sparse LDLᵀ of the shifted pencil ``L − σ M`` with its Sylvester inertia (private).

One :class:`ShiftedPencil` per pencil: it fixes the fill-reducing ordering and the symbolic
factorization once, then :meth:`ShiftedPencil.factor` costs one numeric pass per shift.
"""

import threading
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from meshgeo import content_key

from . import _ldl_kernels as _k
from ._ordering import nested_dissection_ordering


def minimum_degree_ordering(pattern):
    """Fill-reducing symmetric ordering: SuperLU's minimum degree on ``A + Aᵀ``.

    ``pattern`` is a structurally symmetric sparse matrix whose values make it non-singular; only
    the ordering of the factorization is kept. Returns ``perm`` (n,) int64 with the factored
    matrix ``A[perm][:, perm]``.
    """
    lu = sla.splu(
        sp.csc_matrix(pattern),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    # SuperLU's perm_c maps old column j to new position perm_c[j]; invert it.
    perm = np.empty(pattern.shape[0], dtype=np.int64)
    perm[lu.perm_c] = np.arange(pattern.shape[0])
    return perm


_STRUCTURES: dict = {}  # pattern digest -> symbolic analysis; FAUST's 100 poses share one pattern
_STRUCTURES_KEPT = 8
_STRUCTURES_LOCK = threading.Lock()
_BUILDING: dict = {}  # pattern digest -> the lock held while its analysis is made
#: From this many unknowns the pencil is ordered by nested dissection (:mod:`spectral._ordering`)
#: and factored by the multifrontal kernel; below, SuperLU's minimum degree and the up-looking
#: kernel, whose results the meshes of the assignment (FAUST: 6890 vertices) keep to the bit.
SUPERNODAL_FROM = 20_000
#: Relaxed supernodes (merged with a few explicit zeros, :func:`_ldl_kernels._relaxed`).
RELAX = True


class _Structure:
    """The symbolic analysis of one pattern: ordering, permuted pattern, elimination tree, and
    for the supernodal path the supernodes and their row structures."""

    def __init__(self, union):
        started = time.perf_counter()
        n = union.shape[0]
        self.n = n
        self.supernodal = n >= SUPERNODAL_FROM
        # carry each entry's index through the permutation to gather values without sparse ops
        index = sp.csr_matrix((np.arange(1, union.nnz + 1, dtype=np.float64), union.indices,
                               union.indptr), shape=(n, n))
        if self.supernodal:
            perm = nested_dissection_ordering(union)
            upper = _permuted_triangle(index, perm, upper=True)
            parent, _ = _k.ldl_symbolic(n, upper.indptr.astype(np.int64),
                                        upper.indices.astype(np.int64))
            # a postorder of the elimination tree (same fill): supernodes are then contiguous
            # and the update matrices a stack
            perm = perm[_k.etree_postorder(n, parent)]
        else:
            # a positive definite stand-in with the same pattern fixes the ordering
            spd = sp.csr_matrix((abs(union.data), union.indices, union.indptr), shape=(n, n))
            spd = spd + sp.identity(n, format="csr") * (abs(spd).sum(axis=1).max() + 1.0)
            perm = minimum_degree_ordering(spd)
        self.perm = perm
        upper = _permuted_triangle(index, perm, upper=True)
        self.col_ptr = upper.indptr.astype(np.int64)
        self.row_idx = upper.indices.astype(np.int64)
        self.parent, self.l_ptr = _k.ldl_symbolic(n, self.col_ptr, self.row_idx)
        self.exact_nnz = int(self.l_ptr[-1])  # nnz of the strict lower factor, no explicit zero
        self.ordering = "nested_dissection" if self.supernodal else "MMD_AT_PLUS_A"
        if self.supernodal:
            lower = _permuted_triangle(index, perm, upper=False)
            self.col_ptr = lower.indptr.astype(np.int64)
            self.row_idx = lower.indices.astype(np.int64)
            self.source = lower.data.astype(np.int64) - 1
            (self.sup_ptr, self.below_ptr, self.below, self.children, self.l_ptr,
             self.stack_size, self.front_size) = _k.supernodal_symbolic(
                n, self.parent, self.l_ptr, self.col_ptr, self.row_idx, RELAX)
            # the factor's row indices, shared by every factorization of this pattern
            self.l_idx = np.empty(int(self.l_ptr[-1]), dtype=_index_dtype(n))
            _k.supernodal_row_indices(self.sup_ptr, self.below_ptr, self.below, self.l_ptr,
                                      self.l_idx)
        else:
            self.source = upper.data.astype(np.int64) - 1
        self.seconds = time.perf_counter() - started

    def numeric(self, values, l_idx, l_val, d):
        """Factor the permuted values (in the order of ``source``) into ``l_idx``, ``l_val``,
        ``d``; ``(negative, zero)`` pivots. The supernodal path writes no ``l_idx``: its row
        indices are the structure's (``self.l_idx``, the one to pass)."""
        if self.supernodal:
            return _k.multifrontal_ldl(self.n, self.sup_ptr, self.below_ptr, self.below,
                                       self.children, self.col_ptr, self.row_idx, values,
                                       self.l_ptr, l_val, d, self.stack_size, self.front_size)
        return _k.ldl_numeric(self.n, self.col_ptr, self.row_idx, values, self.parent,
                              self.l_ptr, l_idx, l_val, d)


def _index_dtype(n):
    """Row indices of a factor: 4-byte ones, less memory traffic per solve (measured 1.47 ->
    1.27 ms, cold cache)."""
    return np.int32 if n < 2**31 else np.int64


def _permuted_triangle(index, perm, *, upper):
    """The upper (or lower) triangle of ``index[perm][:, perm]`` in CSC form, rows sorted."""
    permuted = index[perm][:, perm]
    triangle = (sp.triu(permuted) if upper else sp.tril(permuted)).tocsc()
    triangle.sort_indices()
    return triangle


def _symbolic(union):
    """The :class:`_Structure` of a pattern, cached by its digest.

    Thread-safe: pencils of one pattern built at once on several threads (the spectral part's
    two Laplacians side by side) wait for one analysis and share it (its ordering, 2.3 s, and
    its memory) instead of each making its own; different patterns are analysed in parallel.
    """
    key = content_key(union.shape[0], union.indptr.astype(np.int64),
                      union.indices.astype(np.int64))
    with _STRUCTURES_LOCK:
        building = _BUILDING.setdefault(key, threading.Lock())
    with building:
        with _STRUCTURES_LOCK:
            if key in _STRUCTURES:
                return _STRUCTURES[key]
        structure = _Structure(union)
        with _STRUCTURES_LOCK:
            if len(_STRUCTURES) >= _STRUCTURES_KEPT:
                _STRUCTURES.pop(next(iter(_STRUCTURES)))
            _STRUCTURES[key] = structure
            _BUILDING.pop(key, None)
    return structure


class ShiftedPencil:
    """Factorizations ``P (L − σ M) Pᵀ = X D Xᵀ`` (X unit lower triangular) for many shifts σ.

    Parameters
    ----------
    stiffness, mass : (n, n) sparse symmetric matrices
        ``L`` and ``M``; their union pattern is factored.
    """

    def __init__(self, stiffness, mass):
        n = stiffness.shape[0]
        self.n = n
        union = (sp.csr_matrix(stiffness, dtype=np.complex128) + 1j * sp.csr_matrix(mass)).tocsr()
        union.sum_duplicates()
        union.sort_indices()
        self.structure = structure = _symbolic(union)
        self.perm, self.l_ptr = structure.perm, structure.l_ptr
        self.stiffness_values = np.ascontiguousarray(union.data.real[structure.source])
        self.mass_values = np.ascontiguousarray(union.data.imag[structure.source])
        self.factor_nnz = int(self.l_ptr[-1])
        self.factor_seconds = 0.0  # summed over the factorizations

    def factor(self, shift):
        """Numeric LDLᵀ of ``L − shift M``; a :class:`ShiftedFactor`."""
        values = self.stiffness_values - shift * self.mass_values
        structure = self.structure
        l_idx = (structure.l_idx if structure.supernodal
                 else np.empty(self.factor_nnz, dtype=_index_dtype(self.n)))
        l_val = np.empty(self.factor_nnz)
        d = np.zeros(self.n)
        started = time.perf_counter()
        negative, zero = self.structure.numeric(values, l_idx, l_val, d)
        self.factor_seconds += time.perf_counter() - started
        return ShiftedFactor(self, shift, l_idx, l_val, d, negative, zero)


class ShiftedFactor:
    """One factorization: ``negative`` counts the eigenvalues of ``L x = λ M x`` below ``shift``.

    By Sylvester's law of inertia, ``L − σM`` congruent to ``D`` has as many negative eigenvalues as
    ``D`` has negative entries, and ``L − σM`` has exactly one negative eigenvalue per ``λ < σ``
    (``M`` positive definite). ``singular`` is true when a zero pivot was met (σ an eigenvalue, or
    a breakdown of the pivot-free elimination): the count is then not valid and no solve is
    possible.
    """

    def __init__(self, pencil, shift, l_idx, l_val, d, negative, zero):
        self.pencil = pencil
        self.shift = float(shift)
        self.l_idx, self.l_val, self.d = l_idx, l_val, d
        self.negative = int(negative)
        self.singular = bool(zero)

    def solve(self, rhs, *, overwrite=False):
        """``(L − σ M)⁻¹ rhs`` for an (n,) or (n, b) array; with ``overwrite`` a C-contiguous
        float64 ``rhs`` is solved in place (and returned), saving an (n, b) array (0.37 GB for
        the 70 columns of a Ritz block at 655k vertices)."""
        rhs = np.asarray(rhs, dtype=np.float64)
        # any width: the kernel zero-fills the lanes of a last, partial group of eight itself
        block = np.ascontiguousarray(rhs.reshape(self.pencil.n, -1))
        in_place = overwrite and np.shares_memory(block, rhs)
        out = block if in_place else np.empty_like(block)
        p = self.pencil
        _k.ldl_solve(p.n, p.perm, p.l_ptr, self.l_idx, self.l_val, self.d, block, out)
        return out.reshape(rhs.shape)
