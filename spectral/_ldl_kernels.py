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


@njit(cache=True, nogil=True)
def ldl_solve(n, perm, l_ptr, l_idx, l_val, d, rhs, out):
    """``out = A⁻¹ rhs`` for (n, b) C-contiguous blocks, ``A[perm][:, perm] = L D Lᵀ``."""
    b = rhs.shape[1]
    x = np.empty((n, b))
    for i in range(n):
        src = perm[i]
        for c in range(b):
            x[i, c] = rhs[src, c]
    for j in range(n):  # L y = x
        for p in range(l_ptr[j], l_ptr[j + 1]):
            i = l_idx[p]
            lv = l_val[p]
            for c in range(b):
                x[i, c] -= lv * x[j, c]
    for j in range(n):
        inv = 1.0 / d[j]
        for c in range(b):
            x[j, c] *= inv
    for j in range(n - 1, -1, -1):  # Lᵀ z = y
        for p in range(l_ptr[j], l_ptr[j + 1]):
            i = l_idx[p]
            lv = l_val[p]
            for c in range(b):
                x[j, c] -= lv * x[i, c]
    for i in range(n):
        dst = perm[i]
        for c in range(b):
            out[dst, c] = x[i, c]
