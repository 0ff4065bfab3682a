"""The update table of :class:`fmm.MeshMarcher` built on an intrinsic triangulation (private).

:func:`meshgeo.tufted_delaunay` gives the intrinsic Delaunay triangulation of a mesh's tufted cover
as faces, per-side lengths and a gluing (``twin``). MeshMarcher's table needs only per-face edge
lengths and the faces across the edges (``fmm._mesh_table``: the corner triangles, the virtual
splits of obtuse corners by unfolding, the wide stencil), so the same table and the same march
kernel run on the cover. The corner triangles are found here by a halfedge version of
``_mesh_table._fill_corner_triangles``: the unfolding crosses an edge into the face glued there
and finds its corners by the gluing, never by vertex labels, because in the cover labels do not
name corners (the two sheets and every face of a non-manifold edge share them, and the flips make
faces with a repeated label: a loop edge around an obtuse corner at a boundary, 170 of the 28152
faces on FAUST with 300 fins). The grouping into the table is ``_mesh_table``'s; the vertices are
put in locality order by their input positions.

Both sheets of a manifold part of the cover give the same corner triangles; each distinct one is
kept once (:func:`_distinct_triangles`), and an input edge's bare edge is left out where the
table has that edge already, no longer (:func:`_covered_mask`), so the table of a closed
manifold mesh whose cover needs no flip is MeshMarcher's own, bitwise.
"""

import numpy as np
from numba import njit
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from . import _mesh_table as _mt
from ._mesh_table import MAX_UNFOLD_STEPS, _put, _unfold_vertex


def cover_lengths(side_lengths):
    """``lengths[k, c]``, the side of face ``k`` opposite corner ``c`` (``_mesh_table``'s
    convention), from ``side_lengths[k, i]``, the side from corner ``i`` to ``i + 1``
    (:attr:`meshgeo.IntrinsicTriangulation.face_lengths`)."""
    return np.ascontiguousarray(side_lengths[:, [1, 2, 0]])


@njit(cache=True, nogil=True)
def _split_vertex(faces, lengths, twin, k, c, ax, ay, bx, by, seen_vertex, seen_pos):
    """``_mesh_table._split_vertex`` on halfedges: unfold across the side opposite the obtuse
    corner ``c`` of face ``k`` (at the origin, its other corners at A, B), each step into the
    face glued across the side crossed (halfedge ``3 f + i`` runs from corner ``i`` to
    ``i + 1``; a glued pair runs in opposite directions), until a vertex falls in the acute cone.
    Same returns: ``(vertex, dx, dy, n_seen, steps)``."""
    q = faces[k, c]
    ux, uy, wx, wy = ax, ay, bx, by
    px, py = 0.0, 0.0
    lx, ly, hx, hy = ax, ay, bx, by
    h = 3 * k + (c + 1) % 3  # from u (at A) to w (at B)
    n_seen = 0
    for step in range(1, MAX_UNFOLD_STEPS + 1):
        g = twin[h]  # w -> u in the next face
        nxt = g // 3
        cw = g % 3
        cu = (cw + 1) % 3
        cx = (cw + 2) % 3
        x = faces[nxt, cx]
        if x == q:
            break
        xx, xy = _unfold_vertex(ux, uy, wx, wy, lengths[nxt, cw], lengths[nxt, cu], px, py)
        if not (xx == xx):
            break
        dot_a = xx * ax + xy * ay
        dot_b = xx * bx + xy * by
        if dot_a >= 0.0 and dot_b >= 0.0:
            return x, xx, xy, n_seen, step
        if lx * xy - ly * xx >= 0.0 and xx * hy - xy * hx >= 0.0:
            seen_vertex[n_seen] = x
            seen_pos[n_seen, 0] = xx
            seen_pos[n_seen, 1] = xy
            n_seen += 1
        if dot_b < 0.0:
            # X on A's side: cross the side x -> w (opposite u)
            px, py = ux, uy
            ux, uy = xx, xy
            h = 3 * nxt + cx
            if lx * xy - ly * xx > 0.0:
                lx, ly = xx, xy
        else:
            # X on B's side: cross the side u -> x (opposite w)
            px, py = wx, wy
            wx, wy = xx, xy
            h = 3 * nxt + cu
            if xx * hy - xy * hx > 0.0:
                hx, hy = xx, xy
    return -1, np.nan, np.nan, n_seen, MAX_UNFOLD_STEPS


@njit(cache=True, nogil=True)
def _across_vertex(faces, lengths, twin, k, c, ax, ay, bx, by):
    """``_mesh_table._across_vertex`` on halfedges: the vertex of the face glued across the side
    opposite corner ``c`` and its unfolded position, if strictly inside the corner's wedge."""
    g = twin[3 * k + (c + 1) % 3]
    nxt = g // 3
    cw = g % 3
    cu = (cw + 1) % 3
    x = faces[nxt, (cw + 2) % 3]
    if x == faces[k, c]:
        return -1, np.nan, np.nan
    xx, xy = _unfold_vertex(ax, ay, bx, by, lengths[nxt, cw], lengths[nxt, cu], 0.0, 0.0)
    if not (xx == xx):
        return -1, np.nan, np.nan
    if ax * xy - ay * xx > 0.0 and xx * by - xy * bx > 0.0:
        return x, xx, xy
    return -1, np.nan, np.nan


@njit(cache=True, nogil=True)
def _fill_corner_triangles(faces, lengths, twin, corners, wide_below, tq, tu, tw, pos):
    """``_mesh_table._fill_corner_triangles`` on a cover, corner after corner in the order of
    ``corners`` (indices ``3 k + c``, grouped by vertex): the same triangles (own face, the
    split of an obtuse corner or of a wide acute one, virtual edges to the unfolded vertices
    seen), with the unfolding on halfedges. A corner whose other two corners carry its own label
    or one label gives bare edges (triangles ``(q; x, x)``) to the distinct others instead of a
    face; a split vertex with the label of a side's end gives a virtual edge beside the corner's
    own face. Returns ``(n_tri, n_split)``, or ``(-1, 0)`` when the arrays are too small."""
    capacity = tq.shape[0]
    seen_vertex = np.empty(MAX_UNFOLD_STEPS, np.int64)
    seen_pos = np.empty((MAX_UNFOLD_STEPS, 2))
    n_tri = np.int64(0)
    n_split = 0
    for jj in range(corners.shape[0]):
        k = corners[jj] // 3
        c = corners[jj] % 3
        if n_tri + MAX_UNFOLD_STEPS + 3 > capacity:
            return -1, 0
        q = faces[k, c]
        a = faces[k, (c + 1) % 3]
        b = faces[k, (c + 2) % 3]
        la = lengths[k, (c + 2) % 3]
        lb = lengths[k, (c + 1) % 3]
        lab = lengths[k, c]
        if a == q or b == q:  # a side from q to itself: bare edges to the others
            if a != q:
                _put(tq, tu, tw, pos, n_tri, q, a, a, la, 0.0, la, 0.0)
                n_tri += 1
            if b != q:
                _put(tq, tu, tw, pos, n_tri, q, b, b, lb, 0.0, lb, 0.0)
                n_tri += 1
            continue
        ax, ay = la, 0.0
        bx, by = lb, 0.0
        split = -1
        steps = 1
        dx, dy = 0.0, 0.0
        if la > 0.0 and lb > 0.0:
            cos_q = ((la - lab) * (la + lab) + lb * lb) / (2.0 * la * lb)
            cos_q = min(1.0, max(-1.0, cos_q))
            bx = lb * cos_q
            by = lb * np.sqrt(max(0.0, 1.0 - cos_q * cos_q))
            if by > 0.0 and cos_q < 0.0:
                split, dx, dy, n_seen, steps = _split_vertex(faces, lengths, twin, k, c, ax, ay,
                                                             bx, by, seen_vertex, seen_pos)
                for i in range(n_seen):
                    x = seen_vertex[i]
                    _put(tq, tu, tw, pos, n_tri, q, x, x, seen_pos[i, 0], seen_pos[i, 1],
                         seen_pos[i, 0], seen_pos[i, 1])
                    n_tri += 1
            elif by > 0.0 and cos_q < wide_below:
                split, dx, dy = _across_vertex(faces, lengths, twin, k, c, ax, ay, bx, by)
        if split >= 0 and (steps > 1 or split == a or split == b):
            # as in _mesh_table: a split vertex several faces away gives a virtual edge only; so
            # does one with the label of a, b (its two triangles would have one base twice)
            _put(tq, tu, tw, pos, n_tri, q, split, split, dx, dy, dx, dy)
            n_tri += 1
            split = -1
        if split >= 0:
            n_split += 1
            _put(tq, tu, tw, pos, n_tri, q, a, split, ax, ay, dx, dy)
            _put(tq, tu, tw, pos, n_tri + 1, q, split, b, dx, dy, bx, by)
            n_tri += 2
        elif a == b:  # both ends of the opposite side at one vertex (a loop): two bare edges
            _put(tq, tu, tw, pos, n_tri, q, a, a, ax, ay, ax, ay)
            _put(tq, tu, tw, pos, n_tri + 1, q, b, b, bx, by, bx, by)
            n_tri += 2
        else:
            _put(tq, tu, tw, pos, n_tri, q, a, b, ax, ay, bx, by)
            n_tri += 1
    return n_tri, n_split


def _corner_triangles(faces, lengths, twin, corners, wide_below):
    """:func:`_fill_corner_triangles` in arrays doubled until they fit (``6 F + 64`` first)."""
    capacity = 6 * faces.shape[0] + 64
    while True:
        tq, tu, tw = (np.empty(capacity, np.int32) for _ in range(3))
        pos = np.empty((capacity, 4))
        n_tri, n_split = _fill_corner_triangles(faces, lengths, twin, corners, wide_below,
                                                tq, tu, tw, pos)
        if n_tri >= 0:
            return tq[:n_tri], tu[:n_tri], tw[:n_tri], pos[:n_tri], n_split
        capacity *= 2


@njit(cache=True, nogil=True)
def _distinct_mask(tq, tu, tw, pos):
    """``keep[t]``: triangle ``t`` is the first of its kind within its run of equal targets (the
    same unordered bases and the same three side lengths in float32, the table's precision).
    The triangles of a target come in one run (a corner's, vertex after vertex), some 20-40
    long, so the pairwise test is a few hundred comparisons a vertex (numpy's unique of
    structured keys took 0.27 s on FAUST, 80 % of the construction)."""
    n_tri = tq.shape[0]
    keep = np.empty(n_tri, np.bool_)
    key = np.empty((n_tri, 5), np.float64)  # a, b, |qa|, |qb|, |ab| (float32 values)
    for t in range(n_tri):
        ux, uy, wx, wy = pos[t, 0], pos[t, 1], pos[t, 2], pos[t, 3]
        lu = np.float64(np.float32(np.sqrt(ux * ux + uy * uy)))
        lw = np.float64(np.float32(np.sqrt(wx * wx + wy * wy)))
        base = np.float64(np.float32(np.sqrt((wx - ux) * (wx - ux) + (wy - uy) * (wy - uy))))
        if tu[t] <= tw[t]:
            key[t, 0], key[t, 1], key[t, 2], key[t, 3] = tu[t], tw[t], lu, lw
        else:
            key[t, 0], key[t, 1], key[t, 2], key[t, 3] = tw[t], tu[t], lw, lu
        key[t, 4] = base
    start = 0
    for t in range(n_tri):
        if t > 0 and tq[t] != tq[t - 1]:
            start = t
        keep[t] = True
        for r in range(start, t):
            if keep[r] and (key[r, 0] == key[t, 0] and key[r, 1] == key[t, 1]
                            and key[r, 2] == key[t, 2] and key[r, 3] == key[t, 3]
                            and key[r, 4] == key[t, 4]):
                keep[t] = False
                break
    return keep


def _distinct_triangles(tq, tu, tw, pos, bare=None):
    """The corner triangles without the repeats of one (:func:`_distinct_mask`; both sheets of a
    manifold part give each twice) and, with ``bare`` ((n_tri,) bool, the bare edges
    ``(q; x, x)`` of the input's edges), without those bare edges the table already has
    (:func:`_covered_mask`), in their order."""
    keep = _distinct_mask(tq, tu, tw, pos)
    if bare is not None:
        keep = _covered_mask(tq, tu, tw, pos, bare, keep)
    return tq[keep], tu[keep], tw[keep], pos[keep]


@njit(cache=True, nogil=True)
def _covered_mask(tq, tu, tw, pos, bare, distinct):
    """``distinct`` (:func:`_distinct_mask`) and False for each bare edge ``(q; x, x)`` flagged
    in ``bare`` that another distinct triangle of q's run gives already at a length no greater
    (float32, the table's precision): one with ``x`` as a base at a side ``|qx|`` no longer, or
    another flagged bare edge to ``x`` shorter (equal lengths: the first is kept).

    Each triangle with ``x`` as a base gives ``x``'s block a record of target ``q`` whose edge
    update is at most that side (``_mesh_table._layout_table``), and a bare edge's record does
    nothing but its edge update (its other base is never accepted): a covered one never lowers
    a distance, it only made the march read one more pair. On a mesh whose cover needs no flip
    every input edge is a side of the cover's faces, so each was such a pair both ways (the
    bumpy icosphere(4): 46 081 pairs against :class:`fmm.MeshMarcher`'s 30 721, 1.17 times its
    time a source; docs/library/robust.md, Session 12: the time a source). The triangles of a
    target come in one run, as for :func:`_distinct_mask`."""
    n_tri = tq.shape[0]
    keep = np.empty(n_tri, np.bool_)
    side_u = np.empty(n_tri, np.float32)  # |qu|, |qw| as the table stores them (_layout_of)
    side_w = np.empty(n_tri, np.float32)
    for t in range(n_tri):
        keep[t] = distinct[t]
        side_u[t] = np.sqrt(pos[t, 0] * pos[t, 0] + pos[t, 1] * pos[t, 1])
        side_w[t] = np.sqrt(pos[t, 2] * pos[t, 2] + pos[t, 3] * pos[t, 3])
    start = 0
    while start < n_tri:
        end = start + 1
        while end < n_tri and tq[end] == tq[start]:
            end += 1
        for t in range(start, end):
            if not (bare[t] and keep[t]):
                continue
            x = tu[t]
            r = side_u[t]
            for s in range(start, end):
                if s == t or not distinct[s]:
                    continue
                if bare[s]:  # (length, index) order: the least one is kept
                    covered = tu[s] == x and (side_u[s] < r or (side_u[s] == r and s < t))
                else:
                    covered = ((tu[s] == x and side_u[s] <= r)
                               or (tw[s] == x and side_w[s] <= r))
                if covered:
                    keep[t] = False
                    break
        start = end
    return keep


def face_triangles(faces, lengths):
    """The update triangles ``(tq, tu, tw, pos)`` of every corner of ``faces`` in their own
    plane: corner ``c`` of face ``k`` at the origin, its next corner at ``(|qa|, 0)``, the other
    above (``lengths[k, c]`` the side opposite corner ``c``); a face with a zero or negative
    area (by its lengths) gives none."""
    m = faces.shape[0]
    tq, tu, tw = (np.empty(3 * m, np.int32) for _ in range(3))
    pos = np.zeros((3 * m, 4))
    for c in range(3):
        rows = slice(c * m, (c + 1) * m)
        la, lb, lab = lengths[:, (c + 2) % 3], lengths[:, (c + 1) % 3], lengths[:, c]
        tq[rows], tu[rows], tw[rows] = faces[:, c], faces[:, (c + 1) % 3], faces[:, (c + 2) % 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            cos_q = np.clip(((la - lab) * (la + lab) + lb * lb) / (2.0 * la * lb), -1.0, 1.0)
        pos[rows, 0] = la
        pos[rows, 2] = lb * cos_q
        pos[rows, 3] = lb * np.sqrt(np.maximum(0.0, 1.0 - cos_q * cos_q))
    good = np.isfinite(pos).all(axis=1) & (pos[:, 3] > 0.0)
    return tq[good], tu[good], tw[good], pos[good]


def straight_bases(v, tq, tu, tw, pos, add, rtol):
    """The point-source triangles ``(q; u, w)`` (``u != w``) whose base is longer than the
    straight segment between its ends (``|v[u] - v[w]| + add``, ``add`` the mollification) by
    more than ``rtol`` of it, with that base: ``w`` turned about ``q`` (its distance to ``q``
    kept) until ``|u - w|`` is the segment's length; where no triangle has those sides
    (``| |qu| - |qw| |`` above it), the triangle is made the bare edges ``(q; u, u)`` and
    ``(q; w, w)`` of its layout lengths (each a path on the surface). Returns ``(tw, pos,
    second)``, ``second`` the ``(tq, tu, tw, pos)`` of the second bare edges.

    Why: :class:`fmm.MeshMarcher`'s update is bounded below by the straight distance to the
    source because every base is a real edge, the straight segment between its ends: the
    candidate sources at distances ``(T_u, T_w)`` from them lie on a circle about that segment.
    A flipped edge of the cover is a geodesic bent over a fold (a boundary edge glued front to
    back, a sharp dihedral angle of a soup) and longer than the segment; laid out straight, it
    opens the angle at ``q`` and places the virtual source nearer ``q`` than any real candidate:
    the open tetrahedron of ``tests/fmm/test_intrinsic.py`` had a distance 0.973 of the input edge
    joining source and target, random soups down to 0.62 of the chord
    (``docs/library/robust.md``)."""
    ux, uy, wx, wy = pos[:, 0], pos[:, 1], pos[:, 2], pos[:, 3]
    a_len, b_len = np.hypot(ux, uy), np.hypot(wx, wy)
    base = np.hypot(wx - ux, wy - uy)
    straight = np.linalg.norm(v[tu] - v[tw], axis=1) + add
    bent = (tu != tw) & (base > straight * (1.0 + rtol))
    with np.errstate(divide="ignore", invalid="ignore"):
        cos0 = (a_len * a_len + b_len * b_len - straight * straight) / (2.0 * a_len * b_len)
    turn = bent & (np.abs(cos0) <= 1.0)
    bare = bent & ~turn
    pos = pos.copy()
    c, side = cos0[turn], np.sign(ux * wy - uy * wx)[turn]
    sn = np.sqrt(np.maximum(0.0, 1.0 - c * c)) * side
    ex, ey = ux[turn] / a_len[turn], uy[turn] / a_len[turn]
    pos[turn, 2] = b_len[turn] * (ex * c - ey * sn)
    pos[turn, 3] = b_len[turn] * (ey * c + ex * sn)
    second = (tq[bare], tw[bare], tw[bare],
              np.column_stack([wx[bare], wy[bare], wx[bare], wy[bare]]))
    pos[bare, 2:] = pos[bare, :2]
    return np.where(bare, tu, tw), pos, second


def build_cover_table(v, faces, lengths, twin, wide_below, rtol, edges=None, edge_lengths=None,
                      extra=None, straight_rtol=None, straight_add=0.0):
    """``(table, n_split, order, rank)`` as :func:`fmm._mesh_table.build_update_table`, on a
    cover: ``faces`` (F, 3) vertex labels of ``v``, ``lengths`` (F, 3) (:func:`cover_lengths`),
    ``twin`` (3 F,) its gluing; ``v`` (n, 3) only orders the vertices
    (:func:`fmm._mesh_table.locality_order`). ``edges`` ((k, 2) labels) with ``edge_lengths``
    ((k,)), optional: paths on the surface added as edges both ways (the input mesh's edges,
    some flipped away in the cover), each left out where the table has it already, no longer
    (:func:`_covered_mask`). ``extra``, optional: more update triangles
    ``(tq, tu, tw, pos)`` in ``v``'s labels (:func:`face_triangles` of the input's faces).
    ``straight_rtol``, optional: the cover's triangles get straight bases
    (:func:`straight_bases` with ``straight_add``; ``v`` then the vertex positions in the
    lengths' unit)."""
    n = v.shape[0]
    order, rank = _mt.locality_order(v)
    faces = np.ascontiguousarray(rank[faces])
    corners = np.argsort(faces.ravel(), kind="stable")  # corner after corner, vertex after vertex
    tq, tu, tw, pos, n_split = _corner_triangles(faces, np.ascontiguousarray(lengths),
                                                 np.ascontiguousarray(twin, dtype=np.int64),
                                                 corners, float(wide_below))
    more = [] if extra is None else [(rank[extra[0]], rank[extra[1]], rank[extra[2]], extra[3])]
    if straight_rtol is not None:  # the cover's bases made straight (see straight_bases)
        tw, pos, second = straight_bases(v[order], tq, tu, tw, pos, straight_add, straight_rtol)
        more.append(second)
    n_edges, bare = 0, None
    if edges is not None and len(edges):
        n_edges = 2 * len(edges)
        e = rank[np.asarray(edges)]
        r = np.concatenate([edge_lengths, edge_lengths])
        zero = np.zeros_like(r)
        more.append((np.concatenate([e[:, 0], e[:, 1]]), np.concatenate([e[:, 1], e[:, 0]]),
                     np.concatenate([e[:, 1], e[:, 0]]), np.column_stack([r, zero, r, zero])))
    if more:
        # after each target's own triangles (a stable sort): those keep their order in
        # _pair_table, the extra ones come last for their target
        tq = np.concatenate([tq] + [m[0] for m in more]).astype(np.int32)
        at = np.argsort(tq, kind="stable")
        tq = tq[at]
        tu = np.concatenate([tu] + [m[1] for m in more]).astype(np.int32)[at]
        tw = np.concatenate([tw] + [m[2] for m in more]).astype(np.int32)[at]
        pos = np.concatenate([pos] + [m[3] for m in more])[at]
        if n_edges:  # the bare edges of `edges` (the last of `more`)
            bare = np.zeros(len(tq), np.bool_)
            bare[len(tq) - n_edges:] = True
            bare = bare[at]
    tq, tu, tw, pos = _distinct_triangles(tq, tu, tw, pos, bare)
    table = _mt._pair_table(n, tq, tu, tw, pos, float(rtol))
    return table, n_split, order.astype(np.int32), rank.astype(np.int32)


@njit(cache=True, nogil=True)
def _greedy_pairs(order, c):
    """``mate[i]``: the face paired with face ``i`` of an edge's ``c`` faces (-1: none), taking
    the pairs ``(i, j) = divmod(order[t], c)`` in the order given (flattest first) while both are
    free; the diagonal (``i == j``, sorted last as inf) is never taken."""
    mate = np.full(c, -1, np.int64)
    n_free = c
    for t in range(order.shape[0]):
        if n_free < 2:
            break
        i = order[t] // c
        j = order[t] % c
        if i != j and mate[i] < 0 and mate[j] < 0:
            mate[i] = j
            mate[j] = i
            n_free -= 2
    return mate


def cut_non_manifold(v, f):
    """``(v_cut, f_cut, original, loose)``: the mesh cut along its non-manifold edges for geodesics.

    At an edge of ``k >= 3`` faces, the faces are paired greedily by the angle between them
    through the edge, the flattest pair first (a surface continuing straight across), and stay
    glued in pairs there; every face left unpaired (a fin, an odd sheet) is cut off along it.
    Then each vertex gets one copy per fan of corners still joined across the glued edges (a
    non-manifold vertex, two cones touching, gets several). ``f_cut`` names the copies,
    ``v_cut = v[original]``; the first copy of vertex ``i`` keeps label ``i``, the others come
    after ``len(v)``. The tufted cover of the cut mesh glues a fin to the two faces beside it in
    angular order, so its flips joined the fin's triangles to the surface's (the fin's tip and
    the surface vertices across the edge), making paths across the edge go round the fin: on a
    bumpy sphere with 102 fins, 7 % more error than without flips. Cut, the surface is flipped on
    its own and a fin is reached from the ends of its edge, as in :class:`fmm.MeshMarcher`.
    ``loose`` ((m,) bool): the faces cut off somewhere, or at an edge of several pairs, which a
    path may still enter across that edge from a face it is not glued to (the caller adds their
    own update triangles).
    """
    m = len(f)
    n = len(v)
    side_a = f.ravel()
    side_b = f[:, [1, 2, 0]].ravel()
    lo = np.minimum(side_a, side_b)
    hi = np.maximum(side_a, side_b)
    order = np.lexsort((hi, lo))
    key_lo, key_hi = lo[order], hi[order]
    new_edge = np.r_[True, (key_lo[1:] != key_lo[:-1]) | (key_hi[1:] != key_hi[:-1])]
    starts = np.flatnonzero(new_edge)
    counts = np.diff(np.r_[starts, len(order)])
    partner = np.full(3 * m, -1, dtype=np.int64)  # side glued to side
    two = starts[counts == 2]
    partner[order[two]] = order[two + 1]
    partner[order[two + 1]] = order[two]
    for s, c in zip(starts[counts > 2], counts[counts > 2]):
        sides = order[s:s + c]
        a, b = v[lo[sides[0]]], v[hi[sides[0]]]
        axis = (b - a) / max(np.linalg.norm(b - a), 1e-300)
        third = v[f[sides // 3, (sides % 3 + 2) % 3]] - a
        out = third - np.outer(third @ axis, axis)
        out /= np.maximum(np.linalg.norm(out, axis=1), 1e-300)[:, None]
        cos = out @ out.T  # -1: flat continuation
        np.fill_diagonal(cos, np.inf)
        mate = _greedy_pairs(np.argsort(cos, axis=None), c)
        paired = mate >= 0
        partner[sides[paired]] = sides[mate[paired]]
    # corners 3 k + i joined across the glued sides: side h runs from corner h to h + 1 of its
    # face, its partner g between the same two vertices, either way round
    h = np.flatnonzero(partner > np.arange(3 * m))
    g = partner[h]
    h_next = 3 * (h // 3) + (h % 3 + 1) % 3
    g_next = 3 * (g // 3) + (g % 3 + 1) % 3
    same = side_a[h] == side_a[g]
    rows = np.r_[h, h_next]
    cols = np.r_[np.where(same, g, g_next), np.where(same, g_next, g)]
    graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(3 * m, 3 * m))
    _, roots = connected_components(graph, directed=False)
    vertex = f.ravel()
    # one label per (vertex, root): the first root of each vertex keeps the vertex's label
    unique_roots, first_corner, inverse = np.unique(roots, return_index=True, return_inverse=True)
    root_vertex = vertex[first_corner]
    by_vertex = np.lexsort((first_corner, root_vertex))
    is_first = np.r_[True, root_vertex[by_vertex][1:] != root_vertex[by_vertex][:-1]]
    label = np.empty(len(unique_roots), dtype=np.int64)
    label[by_vertex[is_first]] = root_vertex[by_vertex[is_first]]
    extra = by_vertex[~is_first]
    label[extra] = n + np.arange(len(extra))
    original = np.r_[np.arange(n), root_vertex[extra]]
    # faces that a path may leave across an edge of k >= 3 faces for a face it is not glued to
    # there: the unpaired ones, and every face of an edge with several pairs
    loose = np.zeros(3 * m, dtype=bool)
    many = np.repeat(counts > 2, counts)
    loose[order[many]] = (partner[order[many]] < 0) | np.repeat(counts > 3, counts)[many]
    return v[original], label[inverse].reshape(m, 3), original, loose.reshape(m, 3).any(axis=1)
