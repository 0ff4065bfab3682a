"""Private numba kernels assembling the Laplacian and mass matrices straight into CSR arrays.

No checks here: ``v`` is C-contiguous (n, 3) float64, ``f`` C-contiguous (m, 3) int64 indexing
``0 .. n - 1``. One helper, :func:`_face_geometry`, gives every kernel a face's squared edge
lengths and doubled area (the cross product's norm, the area meshgeo's zero-area rule uses).
Cotangents are libigl's ``cotmatrix_entries`` formula ``(b² + c² − a²) / (4 A)``; they agree with
libigl's (which takes A from the side lengths by Kahan's formula) to rounding, and stay accurate
on slivers, where an area from rounded side lengths loses ``ε / θ²`` of its digits.
"""

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def _double_area(v, f, k):
    """Twice the area of face ``k``: the norm of the cross product of the edges from corner 0, as
    :func:`meshgeo.zero_area_faces` computes it, so that both count the same faces as zero-area."""
    a = f[k, 0]
    b = f[k, 1]
    c = f[k, 2]
    ux = v[b, 0] - v[a, 0]
    uy = v[b, 1] - v[a, 1]
    uz = v[b, 2] - v[a, 2]
    wx = v[c, 0] - v[a, 0]
    wy = v[c, 1] - v[a, 1]
    wz = v[c, 2] - v[a, 2]
    cx = uy * wz - uz * wy
    cy = uz * wx - ux * wz
    cz = ux * wy - uy * wx
    return np.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True, nogil=True, inline="always")
def _face_geometry(v, f, k, sq):
    """Twice the area of face ``k`` (:func:`_double_area`); fills ``sq[c]``, the squared length of
    the edge opposite its corner ``c``."""
    for c in range(3):
        i = f[k, (c + 1) % 3]
        j = f[k, (c + 2) % 3]
        dx = v[i, 0] - v[j, 0]
        dy = v[i, 1] - v[j, 1]
        dz = v[i, 2] - v[j, 2]
        sq[c] = dx * dx + dy * dy + dz * dz
    return _double_area(v, f, k)


@njit(cache=True, nogil=True)
def half_cotangents(v, f, degenerate_ratio):
    """Half cotangent of each corner angle, (m, 3), and the number of degenerate faces.

    ``out[k, c] = ½ cot(angle at corner c)``, the weight of the edge opposite corner c. Faces whose
    doubled area is at most ``degenerate_ratio`` times their longest squared edge get zero weights.
    """
    m = f.shape[0]
    out = np.empty((m, 3))  # np.empty and loops here: np.zeros and copies compile more array code
    n_degenerate = 0
    sq = np.empty(3)
    for k in range(m):
        dbl = _face_geometry(v, f, k, sq)
        longest = max(sq[0], max(sq[1], sq[2]))
        for c in range(3):
            out[k, c] = 0.0
        if not dbl > degenerate_ratio * longest:
            n_degenerate += 1
            continue
        for c in range(3):
            out[k, c] = (sq[(c + 1) % 3] + sq[(c + 2) % 3] - sq[c]) / dbl / 4.0
    return out, n_degenerate


@njit(cache=True, nogil=True)
def assemble_csr(f, n, corner_weights, with_diagonal, uniform):
    """CSR arrays of the symmetric matrix with the face-corner weights on the opposite edges.

    Off-diagonal ``(i, j)`` is ``sign * sum`` of the weights of the corners opposite edge ij
    (``uniform``: 1 for every edge). With ``with_diagonal`` the result is ``L = D - W``:
    off-diagonals ``-W_ij`` and a stored diagonal ``sum_j W_ij``; otherwise ``W`` with no diagonal
    entries. Columns are sorted within each row.
    """
    m = f.shape[0]
    extra = 1 if with_diagonal else 0
    counts = np.empty(n + 1, dtype=np.int64)
    for i in range(n + 1):
        counts[i] = 0
    for k in range(m):
        for c in range(3):
            counts[f[k, c] + 1] += 2
    for i in range(n):
        counts[i + 1] += counts[i]
    raw_ptr = counts  # raw_ptr[i] .. raw_ptr[i+1]: unmerged entries of row i
    fill = np.empty(n, dtype=np.int64)
    for i in range(n):
        fill[i] = raw_ptr[i]
    raw_col = np.empty(raw_ptr[n], dtype=np.int64)
    raw_val = np.empty(raw_ptr[n])
    for k in range(m):
        for c in range(3):
            i = f[k, (c + 1) % 3]
            j = f[k, (c + 2) % 3]
            w = 1.0 if uniform else corner_weights[k, c]
            raw_col[fill[i]] = j
            raw_val[fill[i]] = w
            fill[i] += 1
            raw_col[fill[j]] = i
            raw_val[fill[j]] = w
            fill[j] += 1
    sign = -1.0 if with_diagonal else 1.0
    indptr = np.empty(n + 1, dtype=np.int64)
    indptr[0] = 0  # the other entries are written row by row
    indices = np.empty(raw_ptr[n] + extra * n, dtype=np.int64)
    data = np.empty(raw_ptr[n] + extra * n)
    pos = 0
    for i in range(n):
        lo = raw_ptr[i]
        hi = raw_ptr[i + 1]
        # insertion sort of the (few) raw entries of row i by column
        for a in range(lo + 1, hi):
            col = raw_col[a]
            val = raw_val[a]
            b = a - 1
            while b >= lo and raw_col[b] > col:
                raw_col[b + 1] = raw_col[b]
                raw_val[b + 1] = raw_val[b]
                b -= 1
            raw_col[b + 1] = col
            raw_val[b + 1] = val
        row_sum = 0.0
        diag_pos = -1
        diag_written = not with_diagonal
        a = lo
        while a < hi:
            col = raw_col[a]
            val = raw_val[a]
            a += 1
            while a < hi and raw_col[a] == col:
                if not uniform:
                    val += raw_val[a]
                a += 1
            if col == i:  # a face repeating vertex i: no self-edge
                continue
            if not diag_written and col > i:
                indices[pos] = i
                diag_pos = pos
                pos += 1
                diag_written = True
            indices[pos] = col
            data[pos] = sign * val
            row_sum += val
            pos += 1
        if not diag_written:
            indices[pos] = i
            diag_pos = pos
            pos += 1
        if with_diagonal:
            data[diag_pos] = row_sum
        indptr[i + 1] = pos
    out_indices = np.empty(pos, dtype=np.int64)
    out_data = np.empty(pos)
    for a in range(pos):
        out_indices[a] = indices[a]
        out_data[a] = data[a]
    return indptr, out_indices, out_data


@njit(cache=True, nogil=True)
def barycentric_areas(v, f, n):
    """One third of the area of the faces around each vertex, (n,), and how many faces are zero."""
    areas = np.empty(n)
    for i in range(n):
        areas[i] = 0.0
    n_zero = 0
    for k in range(f.shape[0]):
        third = _double_area(v, f, k) / 6.0
        if third == 0.0:
            n_zero += 1
        for c in range(3):
            areas[f[k, c]] += third
    return areas, n_zero


@njit(cache=True, nogil=True)
def mixed_voronoi_areas(v, f, n):
    """Meyer et al.'s mixed Voronoi area of each vertex, (n,), and the number of zero faces.

    Non-obtuse faces give each corner its Voronoi region, ``(|PR|² cot Q + |PQ|² cot R) / 8``; an
    obtuse face gives half its area to the obtuse corner and a quarter to each other corner.
    """
    areas = np.empty(n)
    for i in range(n):
        areas[i] = 0.0
    n_zero = 0
    sq = np.empty(3)
    for k in range(f.shape[0]):
        dbl = _face_geometry(v, f, k, sq)
        if dbl == 0.0:
            n_zero += 1
            continue
        obtuse = -1
        for c in range(3):
            if sq[c] > sq[(c + 1) % 3] + sq[(c + 2) % 3]:
                obtuse = c
        if obtuse >= 0:
            for c in range(3):
                areas[f[k, c]] += dbl / 4.0 if c == obtuse else dbl / 8.0
            continue
        for c in range(3):
            c1 = (c + 1) % 3
            c2 = (c + 2) % 3
            cot1 = (sq[c2] + sq[c] - sq[c1]) / (2.0 * dbl)
            cot2 = (sq[c] + sq[c1] - sq[c2]) / (2.0 * dbl)
            areas[f[k, c]] += (sq[c1] * cot1 + sq[c2] * cot2) / 8.0
    return areas, n_zero
