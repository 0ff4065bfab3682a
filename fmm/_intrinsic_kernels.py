"""Private numba kernel of :class:`fmm.IntrinsicMarcher`: fast marching on edge lengths alone.

``faces`` (F, 3) int64 corners, ``flen`` (F, 3) float64 with ``flen[f, i]`` the length of the side
from corner ``i`` to corner ``i + 1``; ``vf_ptr``/``vf_idx`` the faces of each vertex (CSR). No
checks (``error_model="numpy"``); ``inf`` is the "not reached" sentinel, so no fastmath.
"""

import heapq

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _side(flen, f, i, j):
    """Length of the side between corners ``i`` and ``j`` of face ``f``."""
    if (i + 1) % 3 == j:
        return flen[f, i]
    return flen[f, j]


@njit(cache=True, nogil=True, error_model="numpy")
def _two_point(tu, tw, l_uw, l_uc, l_wc):
    """Distance at corner ``c`` from a virtual point source seen at distances ``tu``, ``tw`` from
    the side ``uw`` (planar layout of the triangle; ``inf`` unless the straight ray from the source
    to ``c`` crosses ``uw``)."""
    cx = (l_uw * l_uw + l_uc * l_uc - l_wc * l_wc) / (2.0 * l_uw)
    cy2 = l_uc * l_uc - cx * cx
    if not cy2 > 0.0:
        return np.inf
    cy = np.sqrt(cy2)
    sx = (l_uw * l_uw + tu * tu - tw * tw) / (2.0 * l_uw)
    sy2 = tu * tu - sx * sx
    if not sy2 >= 0.0:
        return np.inf
    sy = -np.sqrt(sy2)
    x = sx + (cx - sx) * (-sy) / (cy - sy)
    if x < 0.0 or x > l_uw:
        return np.inf
    return np.sqrt((cx - sx) * (cx - sx) + (cy - sy) * (cy - sy))


@njit(cache=True, nogil=True, error_model="numpy")
def _unfolded(faces, flen, twin, f, iu, iw, ic, l_uw, l_uc, l_wc):
    """The vertex ``z`` across side ``uw`` of face ``f`` (from the face glued there) and its
    distances to ``u``, ``w`` and (planar, unfolded) ``c`` when the segment ``c z`` of the
    unfolded pair of triangles crosses ``uw`` strictly inside; ``(-1, 0, 0, 0)`` otherwise."""
    h = 3 * f + iu if (iu + 1) % 3 == iw else 3 * f + iw
    g = twin[h]
    f2 = g // 3
    j = g % 3
    tail = faces[f2, j]
    head = faces[f2, (j + 1) % 3]
    z = faces[f2, (j + 2) % 3]
    u = faces[f, iu]
    w = faces[f, iw]
    if f2 == f or z == u or z == w or z == faces[f, ic]:
        return -1, 0.0, 0.0, 0.0
    if tail == u and head == w:
        l_uz = flen[f2, (j + 2) % 3]
        l_wz = flen[f2, (j + 1) % 3]
    elif tail == w and head == u:
        l_uz = flen[f2, (j + 1) % 3]
        l_wz = flen[f2, (j + 2) % 3]
    else:
        return -1, 0.0, 0.0, 0.0
    cx = (l_uw * l_uw + l_uc * l_uc - l_wc * l_wc) / (2.0 * l_uw)
    cy2 = l_uc * l_uc - cx * cx
    zx = (l_uw * l_uw + l_uz * l_uz - l_wz * l_wz) / (2.0 * l_uw)
    zy2 = l_uz * l_uz - zx * zx
    if not (cy2 > 0.0 and zy2 > 0.0):
        return -1, 0.0, 0.0, 0.0
    cy = np.sqrt(cy2)
    zy = -np.sqrt(zy2)
    x = cx + (zx - cx) * cy / (cy - zy)
    if not (0.0 < x < l_uw):
        return -1, 0.0, 0.0, 0.0
    return z, l_uz, l_wz, np.sqrt((cx - zx) * (cx - zx) + (cy - zy) * (cy - zy))


@njit(cache=True, nogil=True, error_model="numpy")
def march(faces, flen, twin, vf_ptr, vf_idx, sources, max_distance):
    """Distances from the nearest of ``sources`` (int64 array) to every vertex: Dijkstra order on
    trial values, each accepted vertex updating the corners of its faces by the one-point
    (``T_u + l``) and the two-point (virtual source) updates; ``inf`` past ``max_distance``."""
    n = vf_ptr.shape[0] - 1
    t = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    heap = [(0.0, np.int64(0))]
    heap.pop()
    for s in sources:
        t[s] = 0.0
        heap.append((0.0, np.int64(s)))
    heapq.heapify(heap)
    while len(heap) > 0:
        tv, u = heapq.heappop(heap)
        if done[u] or tv > t[u]:
            continue
        if tv > max_distance:
            break
        done[u] = True
        for q in range(vf_ptr[u], vf_ptr[u + 1]):
            f = vf_idx[q]
            iu = 0
            while faces[f, iu] != u:
                iu += 1
            for k in (1, 2):
                ic = (iu + k) % 3
                iw = (iu + 3 - k) % 3
                c = faces[f, ic]
                if done[c]:
                    continue
                w = faces[f, iw]
                l_uc = _side(flen, f, iu, ic)
                best = tv + l_uc
                if done[w] and w != u and w != c:
                    l_uw = _side(flen, f, iu, iw)
                    l_wc = _side(flen, f, iw, ic)
                    cand = _two_point(tv, t[w], l_uw, l_uc, l_wc)
                    if cand < best:
                        best = cand
                if w != u and w != c:  # the wide stencil: unfold across uw to z
                    l_uw = _side(flen, f, iu, iw)
                    l_wc = _side(flen, f, iw, ic)
                    z, l_uz, _l_wz, l_zc = _unfolded(faces, flen, twin, f, iu, iw, ic, l_uw,
                                                     l_uc, l_wc)
                    if z >= 0 and done[z]:
                        cand = _two_point(tv, t[z], l_uz, l_uc, l_zc)
                        if cand < best:
                            best = cand
                if best < t[c]:
                    t[c] = best
                    heapq.heappush(heap, (best, np.int64(c)))
            # the wide stencil seen from u's side: the vertex z across the side opposite u, from
            # u and an accepted end of that side, in the unfolded pair of triangles
            i1 = (iu + 1) % 3
            i2 = (iu + 2) % 3
            a = faces[f, i1]
            b = faces[f, i2]
            if a == b or a == u or b == u:
                continue
            l_ab = _side(flen, f, i1, i2)
            l_ua = _side(flen, f, iu, i1)
            l_ub = _side(flen, f, iu, i2)
            z, l_az, l_bz, l_uz = _unfolded(faces, flen, twin, f, i1, i2, iu, l_ab, l_ua, l_ub)
            if z < 0 or done[z]:
                continue
            best = np.inf
            if done[a]:
                best = _two_point(tv, t[a], l_ua, l_uz, l_az)
            if done[b]:
                cand = _two_point(tv, t[b], l_ub, l_uz, l_bz)
                if cand < best:
                    best = cand
            if best < t[z]:
                t[z] = best
                heapq.heappush(heap, (best, np.int64(z)))
    for i in range(n):
        if t[i] > max_distance:
            t[i] = np.inf
    return t

