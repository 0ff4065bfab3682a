"""Private numba kernels of :mod:`meshgeo.intrinsic`: tufted cover, intrinsic Delaunay flips, the
cotan Laplacian and lumped mass of the cover (:func:`spectral.robust_laplacian`'s matrices), and
the local tangent-plane Delaunay triangulations of a point cloud.

No checks here (``error_model="numpy"``: a division by zero gives inf or NaN, which the wrapper
checks for, instead of raising). ``v`` is C-contiguous (n, 3) float64, ``f`` C-contiguous
(m, 3) int64 whose rows hold three distinct vertices. The cover is a halfedge structure on
``2 m`` faces: face ``F`` owns halfedge slots ``3F, 3F + 1, 3F + 2`` (``next`` is the following
slot of the face, cyclic); ``vert[h]`` is the tail of ``h``, ``twin[h]`` the halfedge glued to
it, ``edge[h]`` its edge, ``edge_he[e]`` one halfedge of edge ``e`` and ``length[e]`` its
intrinsic length. A flip moves halfedge contents between the six slots of its two faces, so
faces stay triples of slots.
"""

import numpy as np
from numba import njit

from .tolerances import FAN_COLLINEAR_ATOL, FAN_OUTSIDE_RTOL, FAN_PERTURB_RTOL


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


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _before(a, b, key):
    """The sort's comparison: ``a`` goes before ``b`` (decreasing key; NaN compares false)."""
    return key[a] > key[b]


@njit(cache=True, nogil=True, error_model="numpy")
def _linear_insert(seq, i, key):
    val = seq[i]
    while _before(val, seq[i - 1], key):
        seq[i] = seq[i - 1]
        i -= 1
    seq[i] = val


@njit(cache=True, nogil=True, error_model="numpy")
def _insertion_sort(seq, lo, hi, key):
    for i in range(lo + 1, hi):
        if _before(seq[i], seq[lo], key):
            val = seq[i]
            for j in range(i, lo, -1):
                seq[j] = seq[j - 1]
            seq[lo] = val
        else:
            _linear_insert(seq, i, key)


@njit(cache=True, nogil=True, error_model="numpy")
def _adjust_heap(seq, lo, hole, n, val, key):
    top = hole
    child = hole
    while child < (n - 1) // 2:
        child = 2 * (child + 1)
        if _before(seq[lo + child], seq[lo + child - 1], key):
            child -= 1
        seq[lo + hole] = seq[lo + child]
        hole = child
    if n % 2 == 0 and child == (n - 2) // 2:
        child = 2 * (child + 1)
        seq[lo + hole] = seq[lo + child - 1]
        hole = child - 1
    parent = (hole - 1) // 2
    while hole > top and _before(seq[lo + parent], val, key):
        seq[lo + hole] = seq[lo + parent]
        hole = parent
        parent = (hole - 1) // 2
    seq[lo + hole] = val


@njit(cache=True, nogil=True, error_model="numpy")
def _heap_sort(seq, lo, hi, key):
    n = hi - lo
    if n >= 2:
        parent = (n - 2) // 2
        while True:
            _adjust_heap(seq, lo, parent, n, seq[lo + parent], key)
            if parent == 0:
                break
            parent -= 1
    while hi - lo > 1:
        hi -= 1
        val = seq[hi]
        seq[hi] = seq[lo]
        _adjust_heap(seq, lo, 0, hi - lo, val, key)


@njit(cache=True, nogil=True, error_model="numpy")
def _std_sort(seq, key):
    """Sort ``seq`` (indices into ``key``) by decreasing key with libstdc++'s ``std::sort``
    algorithm (introsort: median-of-three quicksort down to 16 elements, heapsort past depth
    ``2 log2 n``, a final insertion sort), step for step, so that ties fall where they fall
    in robust-laplacian's Linux build. In place."""
    n = seq.shape[0]
    if n < 2:
        return
    depth0 = 0
    while (1 << (depth0 + 1)) <= n:
        depth0 += 1
    stack = np.empty((2 * depth0 + 2, 3), dtype=np.int64)
    top = 0
    stack[0, 0] = 0
    stack[0, 1] = n
    stack[0, 2] = 2 * depth0
    top = 1
    while top > 0:  # disjoint ranges: the order they are done in does not matter
        top -= 1
        lo = stack[top, 0]
        hi = stack[top, 1]
        depth = stack[top, 2]
        while hi - lo > 16:
            if depth == 0:
                _heap_sort(seq, lo, hi, key)
                break
            depth -= 1
            a = lo + 1
            b = lo + (hi - lo) // 2
            c = hi - 1
            if _before(seq[a], seq[b], key):
                if _before(seq[b], seq[c], key):
                    m = b
                elif _before(seq[a], seq[c], key):
                    m = c
                else:
                    m = a
            elif _before(seq[a], seq[c], key):
                m = a
            elif _before(seq[b], seq[c], key):
                m = c
            else:
                m = b
            t = seq[lo]
            seq[lo] = seq[m]
            seq[m] = t
            first = lo + 1
            last = hi
            while True:
                while _before(seq[first], seq[lo], key):
                    first += 1
                last -= 1
                while _before(seq[lo], seq[last], key):
                    last -= 1
                if not first < last:
                    break
                t = seq[first]
                seq[first] = seq[last]
                seq[last] = t
                first += 1
            stack[top, 0] = first
            stack[top, 1] = hi
            stack[top, 2] = depth
            top += 1
            hi = first
    if n > 16:
        _insertion_sort(seq, 0, 16, key)
        for i in range(16, n):
            _linear_insert(seq, i, key)
    else:
        _insertion_sort(seq, 0, n, key)


@njit(cache=True, nogil=True, error_model="numpy")
def tufted_cover(v, f, mollify_factor):
    """Connectivity and mollified lengths of the tufted cover of ``(v, f)``.

    Front face ``k`` is ``f[k]``, back face ``m + k`` is ``(f[k, 1], f[k, 0], f[k, 2])``. Around
    each input edge, ``u -> w`` the direction of its halfedge in its lowest-numbered face, the
    faces are sorted by the angle of their third vertex about ``u -> w`` (right-hand rule),
    decreasing (:func:`_std_sort`), and face ``i``'s halfedge ``w -> u`` is glued to face
    ``i + 1``'s ``u -> w`` (cyclically). Lengths are the input's plus the intrinsic
    mollification ``eps`` (0 when ``mollify_factor <= 0``).
    Returns ``(vert, twin, edge, edge_he, length, eps, delta)``.
    """
    n = v.shape[0]
    m = f.shape[0]
    n_front = 3 * m
    keys = np.empty(n_front, dtype=np.int64)
    lo = np.empty(n_front, dtype=np.int64)
    hi = np.empty(n_front, dtype=np.int64)
    for h in range(n_front):
        a = f[h // 3, h % 3]
        b = f[h // 3, (h % 3 + 1) % 3]
        lo[h] = min(a, b)
        hi[h] = max(a, b)
        keys[h] = lo[h] * n + hi[h]
    order = _pair_order(lo, hi, n)  # = np.argsort(keys, kind="mergesort"), faster

    # unique input edges: their lengths, and the first position of each group in `order`
    starts = np.empty(n_front + 1, dtype=np.int64)
    n_unique = 0
    for s in range(n_front):
        if s == 0 or keys[order[s]] != keys[order[s - 1]]:
            starts[n_unique] = s
            n_unique += 1
    starts[n_unique] = n_front
    unique_len = np.empty(n_unique, dtype=np.float64)
    front_edge = np.empty(n_front, dtype=np.int64)
    total = 0.0
    for g in range(n_unique):
        h0 = order[starts[g]]
        a = f[h0 // 3, h0 % 3]
        b = f[h0 // 3, (h0 % 3 + 1) % 3]
        dx = v[b, 0] - v[a, 0]
        dy = v[b, 1] - v[a, 1]
        dz = v[b, 2] - v[a, 2]
        unique_len[g] = np.sqrt(dx * dx + dy * dy + dz * dz)
        total += unique_len[g]
        for s in range(starts[g], starts[g + 1]):
            front_edge[order[s]] = g

    # intrinsic mollification: the smallest eps making every triangle inequality hold by delta
    eps = 0.0
    delta = 0.0
    if mollify_factor > 0.0:
        delta = mollify_factor * (total / n_unique)
        for h in range(n_front):
            la = unique_len[front_edge[h]]
            lb = unique_len[front_edge[_next(h)]]
            lc = unique_len[front_edge[_next(_next(h))]]
            eps = max(eps, lc - la - lb + delta)
        for g in range(n_unique):
            unique_len[g] += eps

    n_he = 2 * n_front
    vert = np.empty(n_he, dtype=np.int64)
    for k in range(m):
        for i in range(3):
            vert[3 * k + i] = f[k, i]
        vert[n_front + 3 * k] = f[k, 1]
        vert[n_front + 3 * k + 1] = f[k, 0]
        vert[n_front + 3 * k + 2] = f[k, 2]

    twin = np.full(n_he, -1, dtype=np.int64)
    edge = np.full(n_he, -1, dtype=np.int64)
    edge_he = np.full(n_front, -1, dtype=np.int64)
    length = np.full(n_front, np.nan)
    fwd = np.empty(n_front, dtype=np.int64)  # per face at the edge: its halfedge u -> w
    bwd = np.empty(n_front, dtype=np.int64)  # and w -> u
    theta = np.empty(n_front, dtype=np.float64)
    n_edges = 0
    for g in range(n_unique):
        s0 = starts[g]
        k = starts[g + 1] - s0
        h0 = order[s0]
        a0 = f[h0 // 3, h0 % 3]
        b0 = f[h0 // 3, (h0 % 3 + 1) % 3]
        u = a0  # direction of the edge's first halfedge (geometry-central's e.halfedge())
        w = b0
        for r in range(k):
            h = order[s0 + r]
            back = n_front + h - h % 3 + (3 - h % 3) % 3  # the back sheet's halfedge on this edge
            if vert[h] == u:
                fwd[r] = h
                bwd[r] = back
            else:
                fwd[r] = back
                bwd[r] = h
        if k >= 3:
            # the angle of each face's third vertex about the edge, computed operation for
            # operation as geometry-central's buildIntrinsicTuftedCover does (its tangent basis,
            # normalization by a reciprocal), so that equal angles and the comparisons of its
            # sort come out the same; coincident endpoints give NaN there and here alike
            ex = v[w, 0] - v[u, 0]
            ey = v[w, 1] - v[u, 1]
            ez = v[w, 2] - v[u, 2]
            r_e = 1.0 / np.sqrt(ex * ex + ey * ey + ez * ez)
            ex *= r_e
            ey *= r_e
            ez *= r_e
            tx, ty = 1.0, 0.0
            if abs(tx * ex + ty * ey + 0.0 * ez) > 0.9:
                tx, ty = 0.0, 1.0
            bx = ty * ez - 0.0 * ey  # basis x = test x e
            by_ = 0.0 * ex - tx * ez
            bz = tx * ey - ty * ex
            r_b = 1.0 / np.sqrt(bx * bx + by_ * by_ + bz * bz)
            bx *= r_b
            by_ *= r_b
            bz *= r_b
            cx = ey * bz - ez * by_  # basis y = e x basis x
            cy = ez * bx - ex * bz
            cz = ex * by_ - ey * bx
            r_c = 1.0 / np.sqrt(cx * cx + cy * cy + cz * cz)
            cx *= r_c
            cy *= r_c
            cz *= r_c
            for r in range(k):
                h = order[s0 + r]
                o = f[h // 3, (h % 3 + 2) % 3]
                ox = v[o, 0] - v[u, 0]
                oy = v[o, 1] - v[u, 1]
                oz = v[o, 2] - v[u, 2]
                r_o = 1.0 / np.sqrt(ox * ox + oy * oy + oz * oz)
                ox *= r_o
                oy *= r_o
                oz *= r_o
                theta[r] = np.arctan2(cx * ox + cy * oy + cz * oz, bx * ox + by_ * oy + bz * oz)
            # sorted by decreasing angle as robust-laplacian sorts them: libstdc++'s std::sort
            # on geometry-central's sibling order (the first face, then the others from the last
            # to the second), which decides exact ties (duplicated faces) the same way
            seq = np.empty(k, dtype=np.int64)
            seq[0] = 0
            for r in range(1, k):
                seq[r] = k - r
            _std_sort(seq, theta)
            sf = fwd[:k].copy()
            sb = bwd[:k].copy()
            for r in range(k):
                fwd[r] = sf[seq[r]]
                bwd[r] = sb[seq[r]]
        for r in range(k):
            p = bwd[r]
            q = fwd[(r + 1) % k]
            twin[p] = q
            twin[q] = p
            edge[p] = n_edges
            edge[q] = n_edges
            edge_he[n_edges] = p
            length[n_edges] = unique_len[g]
            n_edges += 1
    return vert, twin, edge, edge_he, length, eps, delta


@njit(cache=True, nogil=True, error_model="numpy")
def _flipped_length(h, t, edge, length):
    """Length of the other diagonal of the quad made of the faces of ``h`` and ``t = twin[h]``.

    With ``h = a -> b`` at a = (0, 0), b = (e, 0), the face of ``h`` puts ``c`` above the axis and
    that of ``t`` puts ``d`` below; the heights are twice the faces' areas over ``e``.
    """
    e = length[edge[h]]
    x1 = length[edge[_next(h)]]  # |bc|
    x2 = length[edge[_next(_next(h))]]  # |ca|
    y1 = length[edge[_next(t)]]  # |ad|
    y2 = length[edge[_next(_next(t))]]  # |db|
    cx = (e * e + x2 * x2 - x1 * x1) / (2.0 * e)
    cy = 2.0 * _heron(e, x1, x2) / e
    dx = (e * e + y1 * y1 - y2 * y2) / (2.0 * e)
    dy = -2.0 * _heron(e, y1, y2) / e
    return np.sqrt((cx - dx) * (cx - dx) + (cy - dy) * (cy - dy))


@njit(cache=True, nogil=True, error_model="numpy")
def flip_to_delaunay(vert, twin, edge, edge_he, length, atol, max_flips):
    """Flip edges (FIFO queue, all edges first) until each has cotan weight
    ``w = w_h + w_t >= -atol``; updates every array in place.

    Returns ``(n_flips, n_refused)``: ``n_flips = -1`` when ``max_flips`` was reached; refused
    flips are those of a non-Delaunay edge whose two sides lie in one face or whose new length is
    not finite.
    """
    n_edges = length.shape[0]
    queue = np.empty(n_edges, dtype=np.int64)
    in_queue = np.ones(n_edges, dtype=np.bool_)
    for e in range(n_edges):
        queue[e] = e
    head = 0
    size = n_edges
    n_flips = 0
    n_refused = 0
    moved = np.empty(4, dtype=np.int64)
    dest = np.empty(4, dtype=np.int64)
    old_twin = np.empty(4, dtype=np.int64)
    old_vert = np.empty(4, dtype=np.int64)
    old_edge = np.empty(4, dtype=np.int64)
    while size > 0:
        e = queue[head]
        head = (head + 1) % n_edges
        size -= 1
        in_queue[e] = False
        h = edge_he[e]
        t = twin[h]
        wh = _half_cotan(h, edge, length)
        wt = _half_cotan(t, edge, length)
        if not wh + wt < -atol:
            continue
        if h // 3 == t // 3:
            n_refused += 1
            continue
        new_len = _flipped_length(h, t, edge, length)
        if not np.isfinite(new_len):
            n_refused += 1
            continue
        if n_flips == max_flips:
            return -1, n_refused
        n_flips += 1
        h1 = _next(h)
        h2 = _next(h1)
        t1 = _next(t)
        t2 = _next(t1)
        c = vert[h2]
        d = vert[t2]
        # contents move: t2 -> h1, h1 -> h2, h2 -> t1, t1 -> t2
        moved[0] = t2
        dest[0] = h1
        moved[1] = h1
        dest[1] = h2
        moved[2] = h2
        dest[2] = t1
        moved[3] = t1
        dest[3] = t2
        for i in range(4):
            old_twin[i] = twin[moved[i]]
            old_vert[i] = vert[moved[i]]
            old_edge[i] = edge[moved[i]]
        for i in range(4):
            s = dest[i]
            o = old_twin[i]
            for j in range(4):
                if moved[j] == o:
                    o = dest[j]
                    break
            twin[s] = o
            twin[o] = s
            vert[s] = old_vert[i]
            edge[s] = old_edge[i]
            edge_he[old_edge[i]] = s
        vert[h] = c
        vert[t] = d
        length[e] = new_len
        for i in range(4):
            ne = old_edge[i]
            if not in_queue[ne]:
                queue[(head + size) % n_edges] = ne
                size += 1
                in_queue[ne] = True
    return n_flips, n_refused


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


# --- point clouds: local tangent-plane Delaunay triangulations --------------------------------
# robust-laplacian's construction (``point_cloud_utilities.cpp``), step for step in its order of
# operations, so that its rounding decisions (which triangles pass the empty-circle test) are
# reproduced: ``neigh[i]`` the ``k`` nearest other points of ``i`` by increasing distance.

# the walk's thresholds: meshgeo/tolerances.py (FAN_*)
PERTURB_RTOL = FAN_PERTURB_RTOL
COLLINEAR_ATOL = FAN_COLLINEAR_ATOL
OUTSIDE_RTOL = FAN_OUTSIDE_RTOL


@njit(cache=True, nogil=True, error_model="numpy")
def drop_self(idx):
    """``(n, k + 1)`` k-d tree query of every point (itself included) -> ``(n, k)`` neighbours:
    ``i`` removed from row ``i`` where it is, else the row's last (farthest) entry dropped."""
    n, k1 = idx.shape
    out = np.empty((n, k1 - 1), dtype=np.int64)
    for i in range(n):
        c = 0
        seen = False
        for j in range(k1):
            if not seen and idx[i, j] == i:
                seen = True
                continue
            if c < k1 - 1:
                out[i, c] = idx[i, j]
                c += 1
    return out


DBL_MIN = 2.2250738585072014e-308
DBL_EPS = 2.220446049250313e-16


@njit(cache=True, nogil=True, error_model="numpy")
def _col_norm(a, col, first):
    s = 0.0
    for r in range(first, a.shape[0]):
        s += a[r, col] * a[r, col]
    return np.sqrt(s)


@njit(cache=True, nogil=True, error_model="numpy")
def _rotate_rows(w, p, q, c, s):
    for j in range(3):
        x = w[p, j]
        y = w[q, j]
        w[p, j] = c * x + s * y
        w[q, j] = -s * x + c * y


@njit(cache=True, nogil=True, error_model="numpy")
def _rotate_cols(w, p, q, c, s):
    for i in range(3):
        x = w[i, p]
        y = w[i, q]
        w[i, p] = c * x + s * y
        w[i, q] = -s * x + c * y


@njit(cache=True, nogil=True, error_model="numpy")
def _least_left_singular_vector(a, out):
    """``out`` (3,): the left singular vector of the least singular value of the ``3 × k``
    matrix whose transpose is ``a`` (``(k, 3)``, overwritten), with the sign Eigen's
    ``JacobiSVD`` gives it (column-pivoting Householder QR of ``a``, then two-sided Jacobi
    sweeps on ``R^T``, diagonal made positive through ``U``, values sorted decreasing): the
    normal's sign orients the local triangulations and, through near-ties of the empty-circle
    test, decides some of their triangles."""
    rows = a.shape[0]
    scale = 0.0
    for r in range(rows):
        for c in range(3):
            scale = max(scale, abs(a[r, c]))
    if scale == 0.0:
        scale = 1.0
    for r in range(rows):
        for c in range(3):
            a[r, c] = a[r, c] / scale
    direct = np.empty(3)
    updated = np.empty(3)
    for c in range(3):
        direct[c] = _col_norm(a, c, 0)
        updated[c] = direct[c]
    perm = np.arange(3)
    tmp = np.empty(3)
    downdate = np.sqrt(DBL_EPS)
    for kk in range(3):
        big = kk
        for c in range(kk + 1, 3):
            if updated[c] > updated[big]:
                big = c
        if big != kk:
            for r in range(rows):
                t = a[r, kk]
                a[r, kk] = a[r, big]
                a[r, big] = t
            updated[kk], updated[big] = updated[big], updated[kk]
            direct[kk], direct[big] = direct[big], direct[kk]
            perm[kk], perm[big] = perm[big], perm[kk]
        c0 = a[kk, kk]
        tail = 0.0
        for r in range(kk + 1, rows):
            tail += a[r, kk] * a[r, kk]
        if tail <= DBL_MIN:
            tau = 0.0
            beta = c0
            for r in range(kk + 1, rows):
                a[r, kk] = 0.0
        else:
            beta = np.sqrt(c0 * c0 + tail)
            if c0 >= 0.0:
                beta = -beta
            for r in range(kk + 1, rows):
                a[r, kk] = a[r, kk] / (c0 - beta)
            tau = (beta - c0) / beta
        a[kk, kk] = beta
        if tau != 0.0:
            for j in range(kk + 1, 3):
                t = 0.0
                for r in range(kk + 1, rows):
                    t += a[r, kk] * a[r, j]
                tmp[j] = t + a[kk, j]
            for j in range(kk + 1, 3):
                a[kk, j] -= tau * tmp[j]
            for j in range(kk + 1, 3):
                for r in range(kk + 1, rows):
                    a[r, j] -= tau * a[r, kk] * tmp[j]
        for j in range(kk + 1, 3):
            if updated[j] != 0.0:
                t = abs(a[kk, j]) / updated[j]
                t = (1.0 + t) * (1.0 - t)
                if t < 0.0:
                    t = 0.0
                ratio = updated[j] / direct[j]
                if t * (ratio * ratio) <= downdate:
                    direct[j] = _col_norm(a, j, kk + 1)
                    updated[j] = direct[j]
                else:
                    updated[j] *= np.sqrt(t)
    w = np.zeros((3, 3))  # R^T
    for i in range(3):
        for j in range(i, 3):
            w[j, i] = a[i, j]
    u = np.zeros((3, 3))  # the column permutation: column i has its 1 in row perm[i]
    for i in range(3):
        u[perm[i], i] = 1.0
    precision = 2.0 * DBL_EPS
    max_diag = max(abs(w[0, 0]), abs(w[1, 1]), abs(w[2, 2]))
    finished = False
    while not finished:
        finished = True
        for p in range(1, 3):
            for q in range(p):
                threshold = max(DBL_MIN, precision * max_diag)
                if abs(w[p, q]) > threshold or abs(w[q, p]) > threshold:
                    finished = False
                    m00, m01, m10, m11 = w[p, p], w[p, q], w[q, p], w[q, q]
                    t = m00 + m11
                    d = m10 - m01
                    if abs(d) < DBL_MIN:
                        s1, c1 = 0.0, 1.0
                    else:
                        uu = t / d
                        root = np.sqrt(1.0 + uu * uu)
                        s1 = 1.0 / root
                        c1 = uu / root
                    n00 = c1 * m00 + s1 * m10
                    n01 = c1 * m01 + s1 * m11
                    n11 = -s1 * m01 + c1 * m11
                    deno = 2.0 * abs(n01)
                    if deno < DBL_MIN:
                        cr, sr = 1.0, 0.0
                    else:
                        tau = (n00 - n11) / deno
                        ww = np.sqrt(tau * tau + 1.0)
                        if tau > 0.0:
                            tt = 1.0 / (tau + ww)
                        else:
                            tt = 1.0 / (tau - ww)
                        sign_t = 1.0 if tt > 0.0 else -1.0
                        nn = 1.0 / np.sqrt(tt * tt + 1.0)
                        sr = -sign_t * (n01 / abs(n01)) * abs(tt) * nn
                        cr = nn
                    cl = c1 * cr - s1 * (-sr)
                    sl = c1 * (-sr) + s1 * cr
                    if not (cl == 1.0 and sl == 0.0):
                        _rotate_rows(w, p, q, cl, sl)
                        _rotate_cols(u, p, q, cl, sl)
                    if not (cr == 1.0 and sr == 0.0):
                        _rotate_cols(w, p, q, cr, -sr)
                    max_diag = max(max_diag, max(abs(w[p, p]), abs(w[q, q])))
    sv = np.empty(3)
    for i in range(3):
        sv[i] = abs(w[i, i])
        if w[i, i] < 0.0:
            for r in range(3):
                u[r, i] = -u[r, i]
    for i in range(3):
        pos = i
        for j in range(i + 1, 3):
            if sv[j] > sv[pos]:
                pos = j
        if sv[pos] == 0.0:
            break
        if pos != i:
            sv[i], sv[pos] = sv[pos], sv[i]
            for r in range(3):
                t = u[r, i]
                u[r, i] = u[r, pos]
                u[r, pos] = t
    for r in range(3):
        out[r] = u[r, 2]


@njit(cache=True, nogil=True, error_model="numpy")
def _normal(points, neigh, i, normal, work, centred):
    """``normal`` ``(3,)`` (in place): the unit least principal direction of the neighbours of
    ``i`` about a centre, with Eigen's sign; ``work`` a ``(k, 3)`` buffer. The centre is the sum
    of the neighbours over ``k + 1`` (robust-laplacian's: the point itself left out of the sum,
    which pulls the centre towards the origin by ``1 / (k + 1)`` of its distance), or with
    ``centred`` the true centroid of the point and its neighbours."""
    k = neigh.shape[1]
    c = np.zeros(3)
    if centred:
        for d in range(3):
            c[d] = points[i, d]
    for j in range(k):
        for d in range(3):
            c[d] += points[neigh[i, j], d]
    for d in range(3):
        c[d] /= k + 1
    for j in range(k):
        for d in range(3):
            work[j, d] = points[neigh[i, j], d] - c[d]
    _least_left_singular_vector(work, normal)
    nx, ny, nz = normal[0], normal[1], normal[2]
    r = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
    normal[0] = nx * r
    normal[1] = ny * r
    normal[2] = nz * r


@njit(cache=True, nogil=True, error_model="numpy")
def point_cloud_normals(points, neigh, centred):
    """``(n, 3)`` unit normals of every point (:func:`_normal`)."""
    n = points.shape[0]
    normals = np.empty((n, 3))
    work = np.empty((neigh.shape[1], 3))
    for i in range(n):
        _normal(points, neigh, i, normals[i], work, centred)
    return normals


@njit(cache=True, nogil=True, error_model="numpy")
def _tangent_coords(points, neigh, i, normal, coords):
    """Project the neighbours of ``i`` on the plane of unit ``normal``: ``coords`` ``(k, 2)`` in
    place, in the tangent basis geometry-central builds from the normal (the first
    ``coords.shape[0]`` neighbours)."""
    k = coords.shape[0]
    nx, ny, nz = normal[0], normal[1], normal[2]
    # geometry-central's Vector3::buildTangentBasis: x = test × n, y = n × x, each normalized
    r = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
    ux, uy, uz = nx * r, ny * r, nz * r
    tx, ty = 1.0, 0.0
    if abs(tx * ux + ty * uy + 0.0 * uz) > 0.9:
        tx, ty = 0.0, 1.0
    bx = ty * uz - 0.0 * uy
    by = 0.0 * ux - tx * uz
    bz = tx * uy - ty * ux
    r = 1.0 / np.sqrt(bx * bx + by * by + bz * bz)
    bx *= r
    by *= r
    bz *= r
    cx = uy * bz - uz * by
    cy = uz * bx - ux * bz
    cz = ux * by - uy * bx
    r = 1.0 / np.sqrt(cx * cx + cy * cy + cz * cz)
    cx *= r
    cy *= r
    cz *= r
    for j in range(k):
        p = neigh[i, j]
        vx = points[p, 0] - points[i, 0]
        vy = points[p, 1] - points[i, 1]
        vz = points[p, 2] - points[i, 2]
        dn = nx * vx + ny * vy + nz * vz
        vx = vx - nx * dn
        vy = vy - ny * dn
        vz = vz - nz * dn
        coords[j, 0] = bx * vx + by * vy + bz * vz
        coords[j, 1] = cx * vx + cy * vy + cz * vz


@njit(cache=True, nogil=True, error_model="numpy")
def _local_delaunay(coords, out, angle, order):
    """Triangles ``(centre, out[t, 0], out[t, 1])`` (local indices, counter-clockwise) of the
    planar Delaunay triangulation of ``coords`` ``(k, 2)`` about the origin that touch it, found by
    walking around the neighbours in angular order; ``coords`` is perturbed in place. Returns the
    number of triangles (at most ``k``)."""
    k = coords.shape[0]
    scale = np.sqrt(coords[k - 1, 0] * coords[k - 1, 0] + coords[k - 1, 1] * coords[k - 1, 1])
    if not (np.isfinite(scale) and scale > 0.0):
        return 0
    for j in range(k):
        x = coords[j, 0]
        y = coords[j, 1]
        dist = np.sqrt(x * x + y * y)
        if dist < scale * PERTURB_RTOL:
            r = 1.0 / np.sqrt(x * x + y * y)
            dx = x * r
            dy = y * r
            if not (np.isfinite(dx) and np.isfinite(dy)):
                theta = (2.0 * np.pi * j) / k
                dx = np.cos(theta)
                dy = np.sin(theta)
            ln = (1.0 + j / k) * scale * PERTURB_RTOL * 10.0
            coords[j, 0] = ln * dx
            coords[j, 1] = ln * dy
    closest = 0
    best = np.inf
    for j in range(k):
        d = np.sqrt(coords[j, 0] * coords[j, 0] + coords[j, 1] * coords[j, 1])
        if d < best:
            best = d
            closest = j
    for j in range(k):
        angle[j] = -np.arctan2(coords[j, 1], coords[j, 0])  # decreasing -angle: increasing angle
        order[j] = j
    _std_sort(order, angle)
    gap_best = -1.0
    gap_end = 0
    for a in range(k):
        b = (a + 1) % k
        ta = -angle[order[a]]
        tb = -angle[order[b]]
        gap = tb - (ta + 2.0 * np.pi) if a + 1 == k else tb - ta
        if gap > gap_best:
            gap_best = gap
            gap_end = b
    boundary = gap_best > np.pi - COLLINEAR_ATOL
    first = gap_end
    if not boundary:
        for a in range(k):
            if order[a] == closest:
                first = a
                break
    rotated = np.empty(k, dtype=np.int64)
    for a in range(k):
        rotated[a] = order[(a + first) % k]
    search_end = k if boundary else k + 1
    n_tri = 0
    start = 0
    while start < k:
        i_s = rotated[start]
        sx = coords[i_s, 0]
        sy = coords[i_s, 1]
        found = False
        for end in range(start + 1, search_end):
            i_e = rotated[end % k]
            ex = coords[i_e, 0]
            ey = coords[i_e, 1]
            r = 1.0 / np.sqrt(sx * sx + sy * sy)
            udx = sx * r
            udy = sy * r
            r = 1.0 / np.sqrt(ex * ex + ey * ey)
            vdx = ex * r
            vdy = ey * r
            if abs(udx * vdy - udy * vdx) < COLLINEAR_ATOL:
                continue
            # circumcentre: the bisector of the start leg met by that of the end leg
            d1x, d1y = -udy, udx  # start direction turned by 90°
            d2x, d2y = vdy, -vdx  # end direction turned by -90°
            v1x = 0.5 * sx - 0.5 * ex
            v1y = 0.5 * sy - 0.5 * ey
            v3x, v3y = -d1y, d1x
            t1 = (d2x * v1y - d2y * v1x) / (d2x * v3x + d2y * v3y)
            ccx = 0.5 * sx + t1 * d1x
            ccy = 0.5 * sy + t1 * d1y
            radius = np.sqrt(ccx * ccx + ccy * ccy)
            nearest = np.inf
            inner = radius - scale * OUTSIDE_RTOL
            inner *= inner
            for t in range(k):
                if t == i_s or t == i_e:
                    continue
                qx = ccx - coords[t, 0]
                qy = ccy - coords[t, 1]
                d2 = qx * qx + qy * qy
                if d2 < nearest:
                    nearest = d2
                if nearest < inner:
                    break
            if np.sqrt(nearest) + scale * OUTSIDE_RTOL > radius:
                out[n_tri, 0] = i_s
                out[n_tri, 1] = i_e
                n_tri += 1
                start = end
                found = True
                break
        if not found:
            start += 1
    return n_tri


@njit(cache=True, nogil=True, error_model="numpy")
def point_cloud_faces(points, neigh, normals):
    """The union, point by point, of the triangles of each point's local Delaunay triangulation
    that touch it: rows ``(i, neigh[i, a], neigh[i, b])`` counter-clockwise about the point's
    ``normals[i]``, in the order of robust-laplacian."""
    n, k = neigh.shape
    tri = np.empty((n, k, 2), dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    coords = np.empty((k, 2))
    angle = np.empty(k)
    order = np.empty(k, dtype=np.int64)
    out = np.empty((k, 2), dtype=np.int64)
    for i in range(n):
        _tangent_coords(points, neigh, i, normals[i], coords)
        m = _local_delaunay(coords, out, angle, order)
        for t in range(m):
            tri[i, t, 0] = out[t, 0]
            tri[i, t, 1] = out[t, 1]
        count[i] = m
    faces = np.empty((count.sum(), 3), dtype=np.int64)
    row = 0
    for i in range(n):
        for t in range(count[i]):
            faces[row, 0] = i
            faces[row, 1] = neigh[i, tri[i, t, 0]]
            faces[row, 2] = neigh[i, tri[i, t, 1]]
            row += 1
    return faces

