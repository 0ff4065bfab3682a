"""Private numba kernels: sparse LDLᵀ without pivoting (up-looking, after T. Davis's LDL), solves.

The matrix is given by its upper triangle in CSC form (``col_ptr``, ``row_idx``, ``values``; row
indices ``<= column``), already symmetrically permuted. The symbolic phase (elimination tree and
column counts) depends on the pattern only and is reused for every shift.
"""

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def ldl_symbolic(n, col_ptr, row_idx):
    """Elimination tree ``parent`` (n,) and column pointers ``l_ptr`` (n + 1,) of the factor L."""
    parent = np.full(n, -1, dtype=np.int64)
    flag = np.empty(n, dtype=np.int64)
    counts = np.zeros(n, dtype=np.int64)
    for k in range(n):
        flag[k] = k
        for p in range(col_ptr[k], col_ptr[k + 1]):
            i = row_idx[p]
            while i < k and flag[i] != k:
                if parent[i] == -1:
                    parent[i] = k
                counts[i] += 1
                flag[i] = k
                i = parent[i]
    l_ptr = np.zeros(n + 1, dtype=np.int64)
    for k in range(n):
        l_ptr[k + 1] = l_ptr[k] + counts[k]
    return parent, l_ptr


@njit(cache=True, nogil=True)
def ldl_numeric(n, col_ptr, row_idx, values, parent, l_ptr, l_idx, l_val, d):
    """Fill ``l_idx``, ``l_val`` (strictly lower L, CSC) and ``d`` in place; return the inertia.

    Returns ``(negative, zero)``: how many pivots ``d`` are < 0 and == 0. A zero pivot stops the
    factorization (the remaining entries are then meaningless).
    """
    y = np.zeros(n)
    pattern = np.empty(n, dtype=np.int64)
    flag = np.empty(n, dtype=np.int64)
    fill = np.zeros(n, dtype=np.int64)
    negative = 0
    for k in range(n):
        top = n
        flag[k] = k
        for p in range(col_ptr[k], col_ptr[k + 1]):
            i = row_idx[p]
            y[i] += values[p]
            length = 0
            while i < k and flag[i] != k:
                pattern[length] = i
                length += 1
                flag[i] = k
                i = parent[i]
            while length > 0:
                top -= 1
                length -= 1
                pattern[top] = pattern[length]
        dk = y[k]
        y[k] = 0.0
        for t in range(top, n):
            i = pattern[t]
            yi = y[i]
            y[i] = 0.0
            end = l_ptr[i] + fill[i]
            for p in range(l_ptr[i], end):
                y[l_idx[p]] -= l_val[p] * yi
            lki = yi / d[i]
            dk -= lki * yi
            l_idx[end] = k
            l_val[end] = lki
            fill[i] += 1
        d[k] = dk
        if dk < 0.0:
            negative += 1
        elif dk == 0.0:
            return negative, 1
    return negative, 0


#: Right-hand sides are solved in groups of this many columns (the kernel below is unrolled for it).
LANES = 8


@njit(cache=True, nogil=True)
def ldl_solve(n, perm, l_ptr, l_idx, l_val, d, rhs, out):
    """``out = A⁻¹ rhs`` for (n, b) C-contiguous blocks with ``b`` a multiple of 8,
    ``A[perm][:, perm] = L D Lᵀ``.

    Eight columns at a time, unrolled: each entry of L is loaded once per group and applied to a
    whole row of eight (the forward sweep scatters row j, the backward one gathers into row j).
    """
    x = np.empty((n, 8))
    for g in range(0, rhs.shape[1], 8):
        for i in range(n):
            src = perm[i]
            for c in range(8):
                x[i, c] = rhs[src, g + c]
        for j in range(n):  # L y = x
            r0, r1, r2, r3 = x[j, 0], x[j, 1], x[j, 2], x[j, 3]
            r4, r5, r6, r7 = x[j, 4], x[j, 5], x[j, 6], x[j, 7]
            for p in range(l_ptr[j], l_ptr[j + 1]):
                i = l_idx[p]
                lv = l_val[p]
                x[i, 0] -= lv * r0
                x[i, 1] -= lv * r1
                x[i, 2] -= lv * r2
                x[i, 3] -= lv * r3
                x[i, 4] -= lv * r4
                x[i, 5] -= lv * r5
                x[i, 6] -= lv * r6
                x[i, 7] -= lv * r7
        for j in range(n):
            inv = 1.0 / d[j]
            for c in range(8):
                x[j, c] *= inv
        for j in range(n - 1, -1, -1):  # Lᵀ z = y
            a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
            for p in range(l_ptr[j], l_ptr[j + 1]):
                i = l_idx[p]
                lv = l_val[p]
                a0 += lv * x[i, 0]
                a1 += lv * x[i, 1]
                a2 += lv * x[i, 2]
                a3 += lv * x[i, 3]
                a4 += lv * x[i, 4]
                a5 += lv * x[i, 5]
                a6 += lv * x[i, 6]
                a7 += lv * x[i, 7]
            x[j, 0] -= a0
            x[j, 1] -= a1
            x[j, 2] -= a2
            x[j, 3] -= a3
            x[j, 4] -= a4
            x[j, 5] -= a5
            x[j, 6] -= a6
            x[j, 7] -= a7
        for i in range(n):
            dst = perm[i]
            for c in range(8):
                out[dst, g + c] = x[i, c]


@njit(cache=True, nogil=True)
def pair_residuals(indptr, indices, data, scale, mass, y, evals):
    """Squared norms ``(‖Lφ − λMφ‖², ‖Lφ‖², ‖φ‖²)`` (each (k,)) of the pairs ``(λ_c, φ_c)``,
    ``φ = scale ⊙ y`` (``y`` (n, k) C-contiguous), ``L`` in CSR form (``indptr``, ``indices``,
    ``data``) and ``M = diag(mass)``: one pass over the rows, ``Lφ`` never stored.
    """
    n, k = y.shape
    acc = np.empty(k)
    res = np.zeros(k)
    stiff = np.zeros(k)
    norm = np.zeros(k)
    for i in range(n):
        acc[:] = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            a = data[p] * scale[j]
            for c in range(k):
                acc[c] += a * y[j, c]
        si = scale[i]
        mi = mass[i] * si
        for c in range(k):
            yc = y[i, c]
            r = acc[c] - evals[c] * (mi * yc)
            res[c] += r * r
            stiff[c] += acc[c] * acc[c]
            phi = si * yc
            norm[c] += phi * phi
    return res, stiff, norm
