"""Private numba kernels of :func:`spectral.robust_laplacian`: the matrices of an intrinsic cover.

The cover (tufted, flipped to intrinsic Delaunay) is built by :mod:`meshgeo.intrinsic`, whose
kernels describe its arrays: ``vert[h]`` the tail of halfedge ``h``, ``twin[h]`` the halfedge glued
to it, ``edge[h]`` its edge, ``edge_he[e]`` one halfedge of edge ``e``, ``length[e]`` its length;
face ``F`` owns slots ``3F .. 3F + 2``. The three helpers below repeat meshgeo's (a private name
is not imported across packages), with the same operations, so the cotangents are bit for bit
those the flips used. No checks (``error_model="numpy"``).
"""

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _next(h):
    return h - h % 3 + (h % 3 + 1) % 3


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _heron(a, b, c):
    """Area from side lengths by Heron's formula, clamped at 0 (geometry-central's form)."""
    s = (a + b + c) / 2.0
    arg = s * (s - a) * (s - b) * (s - c)
    return np.sqrt(max(arg, 0.0))


@njit(cache=True, nogil=True, error_model="numpy")
def _half_cotan(h, edge, length):
    """Half the cotangent of the angle opposite halfedge ``h`` in its face."""
    h1 = _next(h)
    h2 = _next(h1)
    lij = length[edge[h]]
    ljk = length[edge[h1]]
    lki = length[edge[h2]]
    area = _heron(lij, ljk, lki)
    return (-lij * lij + ljk * ljk + lki * lki) / (4.0 * area) / 2.0


@njit(cache=True, nogil=True, error_model="numpy")
def _pair_order(lo, hi, n):
    """The stable order of the pairs ``(lo[i], hi[i])`` (``0 <= lo, hi < n``) sorted
    lexicographically: what a stable argsort of ``lo * n + hi`` gives, by a counting pass on
    ``lo`` and an insertion sort of each of its (short) groups on ``hi``."""
    m = lo.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(m):
        start[lo[i] + 1] += 1
    for b in range(n):
        start[b + 1] += start[b]
    fill = start[:n].copy()
    order = np.empty(m, dtype=np.int64)
    for i in range(m):
        order[fill[lo[i]]] = i
        fill[lo[i]] += 1
    for b in range(n):
        s = start[b]
        for i in range(s + 1, start[b + 1]):
            x = order[i]
            key = hi[x]
            j = i
            while j > s and hi[order[j - 1]] > key:
                order[j] = order[j - 1]
                j -= 1
            order[j] = x
    return order


@njit(cache=True, nogil=True, error_model="numpy")
def cover_matrices(vert, twin, edge, edge_he, length, n):
    """CSR arrays of the halved cotan Laplacian of the cover, and its halved barycentric areas.

    Each edge between distinct vertices adds ``w / 2`` (``w`` clamped at 0) to its vertex pair
    (loops cancel and are left out); a pair's sum is stored once for both directions, so ``L`` is
    exactly symmetric. Rows hold their columns in increasing order, the diagonal included.
    Returns ``(indptr, indices, data, mass, n_clamped)``, ``n_clamped`` the weights raised to 0.
    """
    n_edges = length.shape[0]
    keys = np.empty(n_edges, dtype=np.int64)
    weight = np.empty(n_edges, dtype=np.float64)
    k = 0
    n_clamped = 0
    for e in range(n_edges):
        h = edge_he[e]
        t = twin[h]
        i = vert[h]
        j = vert[t]
        if i == j:
            continue
        w = _half_cotan(h, edge, length) + _half_cotan(t, edge, length)
        if w < 0.0:
            w = 0.0
            n_clamped += 1
        keys[k] = min(i, j) * n + max(i, j)
        weight[k] = 0.5 * w
        k += 1
    lo = np.empty(k, dtype=np.int64)
    hi = np.empty(k, dtype=np.int64)
    for s in range(k):
        lo[s] = keys[s] // n
        hi[s] = keys[s] % n
    order = _pair_order(lo, hi, n)  # = np.argsort(keys[:k], kind="mergesort"), faster
    pair_i = np.empty(k, dtype=np.int64)
    pair_j = np.empty(k, dtype=np.int64)
    pair_x = np.zeros(k, dtype=np.float64)
    n_pairs = 0
    for s in range(k):
        key = keys[order[s]]
        if n_pairs == 0 or key != pair_i[n_pairs - 1] * n + pair_j[n_pairs - 1]:
            pair_i[n_pairs] = key // n
            pair_j[n_pairs] = key % n
            n_pairs += 1
        pair_x[n_pairs - 1] += weight[order[s]]
    lower = np.zeros(n, dtype=np.int64)  # entries left of the diagonal, per row
    upper = np.zeros(n, dtype=np.int64)
    diag = np.zeros(n, dtype=np.float64)
    for p in range(n_pairs):
        upper[pair_i[p]] += 1
        lower[pair_j[p]] += 1
        diag[pair_i[p]] += pair_x[p]
        diag[pair_j[p]] += pair_x[p]
    indptr = np.empty(n + 1, dtype=np.int64)
    indptr[0] = 0
    for r in range(n):
        indptr[r + 1] = indptr[r] + lower[r] + 1 + upper[r]
    indices = np.empty(indptr[n], dtype=np.int64)
    data = np.empty(indptr[n], dtype=np.float64)
    fill_lower = indptr[:n].copy()
    fill_upper = np.empty(n, dtype=np.int64)
    for r in range(n):
        d = indptr[r] + lower[r]
        indices[d] = r
        data[d] = diag[r]
        fill_upper[r] = d + 1
    for p in range(n_pairs):  # sorted by (i, j): columns arrive in increasing order in each row
        i = pair_i[p]
        j = pair_j[p]
        indices[fill_upper[i]] = j
        data[fill_upper[i]] = -pair_x[p]
        fill_upper[i] += 1
        indices[fill_lower[j]] = i
        data[fill_lower[j]] = -pair_x[p]
        fill_lower[j] += 1
    mass = np.zeros(n, dtype=np.float64)
    n_faces = vert.shape[0] // 3
    for face in range(n_faces):
        h = 3 * face
        a = _heron(length[edge[h]], length[edge[h + 1]], length[edge[h + 2]]) / 3.0
        for i in range(3):
            mass[vert[h + i]] += a
    for i in range(n):
        mass[i] *= 0.5
    return indptr, indices, data, mass, n_clamped
