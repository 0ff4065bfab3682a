"""Per-mesh precomputation of fast marching on triangle meshes (private numba kernels).

Conventions: ``faces`` (m, 3) int64, ``lengths[k, c]`` the length of the edge opposite corner ``c``
of face ``k``. The per-mesh precomputation turns the mesh into an *update table*, a tuple

    (ptr, pairs, records)

of records (:data:`PAIR`, :data:`RECORD`; see :func:`_pair_table`). Accepting vertex ``p`` scans
its *pairs* ``r`` in ``ptr[p] : ptr[p + 1]``: each names a ``target`` q, updated from ``p`` along
the (real or virtual) edge of ``length`` |pq| and through two triangles, real or virtual: (q; p,
``first``), laid out in ``records[r]``, and (q; ``second``, p), laid out in
``records[partner]`` in its first base's frame. A layout puts its first base at ``(0, 0)``, its
second at ``(base, 0)`` and ``q = (qx, qy)``, ``qy < 0``; seen from the second base it is
``(base - qx, qy)``. So each triangle is stored once for its two bases (32 bytes a pair, against
40 for the groups of two 16-byte entries before session 11, docs/library/mesh.md).

A triangle whose layout has ``2 * area <= rtol * longest**2`` (``rtol`` is
``meshgeo.tolerances.ZERO_AREA_RTOL``, passed in by the caller) gives no entry: its vertices are
joined by its edges only, the same rule that counts a face as degenerate.
"""

import numpy as np
from numba import njit

# Unfolding steps when searching a vertex in the acute cone of an obtuse corner. Kimmel and
# Sethian show the search ends after a few steps on reasonable meshes; a bound keeps slivers cheap.
MAX_UNFOLD_STEPS = 12
# Records of the update table (see the module doc). Lengths and layouts are stored in float32 and
# every update computes in float64: the table is half the size, and a march that starts with the
# table out of cache (another program ran in between) fetches half as much from memory. The
# rounding is 6e-8 relative per stored length, far below the discretisation error.
RECORD = np.dtype([("base", np.float32), ("qx", np.float32), ("qy", np.float32)])
PAIR = np.dtype([("target", np.int32), ("first", np.int32), ("second", np.int32),
                 ("length", np.float32), ("partner", np.int32)])


@njit(cache=True, nogil=True)
def face_edge_lengths(v, faces):
    """(m, 3) length of the edge opposite each corner, ``sqrt(dx*dx + dy*dy + dz*dz)`` (one pass:
    numpy's gathers made two (m, 3, 3) temporaries, 1.7 s and 94 MB at 1.31 million faces)."""
    m = faces.shape[0]
    out = np.empty((m, 3))
    for k in range(m):
        for c in range(3):
            a = faces[k, (c + 1) % 3]
            b = faces[k, (c + 2) % 3]
            dx = v[a, 0] - v[b, 0]
            dy = v[a, 1] - v[b, 1]
            dz = v[a, 2] - v[b, 2]
            out[k, c] = np.sqrt(dx * dx + dy * dy + dz * dz)
    return out


@njit(cache=True, nogil=True)
def has_repeated_index(faces, k):
    return faces[k, 0] == faces[k, 1] or faces[k, 1] == faces[k, 2] or faces[k, 0] == faces[k, 2]


@njit(cache=True, nogil=True)
def vertex_face_csr(faces, n_vertices):
    """Faces around each vertex: faces ``face_of[ptr[i]:ptr[i+1]]`` contain vertex ``i``."""
    m = faces.shape[0]
    ptr = np.empty(n_vertices + 1, np.int64)
    for i in range(n_vertices + 1):
        ptr[i] = 0
    for k in range(m):
        for c in range(3):
            ptr[faces[k, c] + 1] += 1
    for i in range(n_vertices):
        ptr[i + 1] += ptr[i]
    fill = np.empty(n_vertices, np.int64)  # loops, not a slice copy: less array code to compile
    for i in range(n_vertices):
        fill[i] = ptr[i]
    face_of = np.empty(3 * m, np.int64)
    for k in range(m):
        for c in range(3):
            i = faces[k, c]
            face_of[fill[i]] = k
            fill[i] += 1
    return ptr, face_of


@njit(cache=True, nogil=True)
def faces_by_first_vertex(faces, n_vertices):
    """``(sorted_faces, inverse)``: the faces in the order of their smallest vertex label (a
    stable counting sort; ``faces[perm]`` for that order, written here: numpy's gather of the rows
    took 0.06 s at 1.31 million faces); face ``k`` is at ``inverse[k]`` there."""
    m = faces.shape[0]
    start = np.empty(n_vertices + 1, np.int64)
    for i in range(n_vertices + 1):
        start[i] = 0
    for k in range(m):
        start[min(faces[k, 0], faces[k, 1], faces[k, 2]) + 1] += 1
    for i in range(n_vertices):
        start[i + 1] += start[i]
    sorted_faces = np.empty((m, 3), np.int64)
    inverse = np.empty(m, np.int64)
    for k in range(m):
        i = min(faces[k, 0], faces[k, 1], faces[k, 2])
        j = start[i]
        sorted_faces[j, 0] = faces[k, 0]
        sorted_faces[j, 1] = faces[k, 1]
        sorted_faces[j, 2] = faces[k, 2]
        inverse[k] = j
        start[i] += 1
    return sorted_faces, inverse


@njit(cache=True, nogil=True)
def face_neighbours(faces, ptr, face_of):
    """(m, 3) the face across the edge opposite each corner; -1 on boundary or non-manifold edges.

    Faces with a repeated vertex index neither have nor are neighbours.
    """
    m = faces.shape[0]
    repeated = np.empty(m, np.bool_)  # once a face, not at each of its ~18 visits below
    for k in range(m):
        repeated[k] = has_repeated_index(faces, k)
    neighbour = np.empty((m, 3), np.int64)
    for k in range(m):
        for c in range(3):
            neighbour[k, c] = -1
        if repeated[k]:
            continue
        for c in range(3):
            a = faces[k, (c + 1) % 3]
            b = faces[k, (c + 2) % 3]
            found = -1
            count = 0
            for j in range(ptr[a], ptr[a + 1]):
                other = face_of[j]
                if other == k or repeated[other]:
                    continue
                if faces[other, 0] == b or faces[other, 1] == b or faces[other, 2] == b:
                    count += 1
                    found = other
            if count == 1:
                neighbour[k, c] = found
    return neighbour


@njit(cache=True, nogil=True)
def corner_of(faces, k, vertex):
    for c in range(3):
        if faces[k, c] == vertex:
            return c
    return -1


@njit(cache=True, nogil=True)
def _unfold_vertex(ux, uy, wx, wy, r_u, r_w, px, py):
    """Apex X with |XU| = r_u, |XW| = r_w on the side of line UW away from P."""
    ex = wx - ux
    ey = wy - uy
    length = np.sqrt(ex * ex + ey * ey)
    if length <= 0.0:
        return np.nan, np.nan
    tx = ex / length
    ty = ey / length
    along = ((r_u - r_w) * (r_u + r_w) + length * length) / (2.0 * length)
    h2 = (r_u - along) * (r_u + along)
    height = np.sqrt(h2) if h2 > 0.0 else 0.0
    # Left normal (-ty, tx); put X on the side opposite to P.
    side = ex * (py - uy) - ey * (px - ux)
    sign = -1.0 if side > 0.0 else 1.0
    return ux + along * tx - sign * height * ty, uy + along * ty + sign * height * tx


@njit(cache=True, nogil=True)
def _split_vertex(faces, lengths, neighbour, k, c, ax, ay, bx, by, seen_vertex, seen_pos):
    """Unfold across the edge opposite the obtuse corner ``c`` of face ``k`` (at the origin, with
    its other corners at A, B) until a vertex falls in the acute cone ``{D : D.A >= 0, D.B >= 0}``.

    Returns ``(vertex, dx, dy, n_seen, steps)``: that vertex in the unfolded plane, or
    ``(-1, nan, nan)``; the number of faces unfolded; and in ``seen_vertex[:n_seen]``,
    ``seen_pos[:n_seen]`` the other unfolded vertices seen from the corner through every edge
    crossed so far: their straight segment to the corner lies in the unfolded strip, a path on
    the surface (a virtual edge). The cone stays inside every crossed edge's wedge, so the
    segment to the cone vertex lies in the strip too.
    """
    q = faces[k, c]
    u = faces[k, (c + 1) % 3]
    w = faces[k, (c + 2) % 3]
    ux, uy, wx, wy = ax, ay, bx, by
    px, py = 0.0, 0.0
    # The wedge seen through all crossed edges, between the rays (lx, ly) and (hx, hy).
    lx, ly, hx, hy = ax, ay, bx, by
    face = k
    edge_corner = c
    n_seen = 0
    for step in range(1, MAX_UNFOLD_STEPS + 1):
        nxt = neighbour[face, edge_corner]
        if nxt < 0:
            break
        cu = corner_of(faces, nxt, u)
        cw = corner_of(faces, nxt, w)
        cx = 3 - cu - cw
        x = faces[nxt, cx]
        if x == q:
            break
        # In face ``nxt``: |ux| is the edge opposite corner cw, |wx| the edge opposite cu.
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
            # X lies on A's side of the cone: the cone crosses edge (x, w), opposite u.
            px, py = ux, uy
            u = x
            ux, uy = xx, xy
            edge_corner = cu
            if lx * xy - ly * xx > 0.0:
                lx, ly = xx, xy
        else:
            # X lies on B's side: cross edge (u, x), opposite w.
            px, py = wx, wy
            w = x
            wx, wy = xx, xy
            edge_corner = cw
            if xx * hy - xy * hx > 0.0:
                hx, hy = xx, xy
        face = nxt
    return -1, np.nan, np.nan, n_seen, MAX_UNFOLD_STEPS


@njit(cache=True, nogil=True)
def _across_vertex(faces, lengths, neighbour, k, c, ax, ay, bx, by):
    """The vertex across the edge opposite corner ``c`` (at the origin, its other corners at A, B)
    and its unfolded position, if it lies strictly inside the wedge at the corner; else -1."""
    q = faces[k, c]
    u = faces[k, (c + 1) % 3]
    w = faces[k, (c + 2) % 3]
    nxt = neighbour[k, c]
    if nxt < 0:
        return -1, np.nan, np.nan
    cu = corner_of(faces, nxt, u)
    cw = corner_of(faces, nxt, w)
    x = faces[nxt, 3 - cu - cw]
    if x == q:
        return -1, np.nan, np.nan
    xx, xy = _unfold_vertex(ax, ay, bx, by, lengths[nxt, cw], lengths[nxt, cu], 0.0, 0.0)
    if not (xx == xx):
        return -1, np.nan, np.nan
    if ax * xy - ay * xx > 0.0 and xx * by - xy * bx > 0.0:
        return x, xx, xy
    return -1, np.nan, np.nan


def _corner_triangles(faces, lengths, neighbour, ptr, face_of, wide_below, rtol, capacity=None,
                      degenerate=None):
    """The update triangles of :func:`_fill_corner_triangles`, ``(tq, tu, tw, lay, proper,
    n_split)`` (their layouts, see :func:`_put_layout`),
    in arrays doubled here from ``capacity`` (default ``7 m + 64``) until they fit (plain Python:
    no growth code in the kernel to compile); only long strips of virtual edges need more.
    ``degenerate``: the faces with a repeated index in the order their bare edges are written
    (default: ascending)."""
    # 7 m: faust-441k needs 6.008 m with `wide` (6 m made it build twice); the room never
    # written is never touched, so costs no memory
    capacity = 7 * faces.shape[0] + 64 if capacity is None else capacity
    if degenerate is None:
        degenerate = np.flatnonzero((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
                                    | (faces[:, 0] == faces[:, 2]))
    while True:
        tq, tu, tw = (np.empty(capacity, np.int32) for _ in range(3))
        lay = np.empty((capacity, 5), np.float32)
        proper = np.empty(capacity, np.bool_)
        n_tri, n_split = _fill_corner_triangles(faces, lengths, neighbour, ptr, face_of, wide_below,
                                                rtol, tq, tu, tw, lay, proper, degenerate)
        if n_tri >= 0:
            return tq[:n_tri], tu[:n_tri], tw[:n_tri], lay[:n_tri], proper[:n_tri], n_split
        capacity *= 2


@njit(cache=True, nogil=True)
def _fill_corner_triangles(faces, lengths, neighbour, ptr, face_of, wide_below, rtol, tq, tu, tw,
                           lay, proper, degenerate):
    """Update triangles (q; u, w) of every corner, q at the origin, u at (ux, uy), w at (wx, wy).

    A corner (q; a, b) gives its own face, except that

    - an obtuse corner gives the two acute triangles (q; a, d), (q; d, b) of its Kimmel-Sethian
      virtual split when d is the vertex across ab (else its own face and a virtual edge to d),
      and virtual edges (triangles (q; x, x)) to the vertices x of the unfolded strip that are
      seen from q through every edge crossed (their segment to q is a surface path);
    - an acute corner with ``cos(angle) < wide_below`` whose vertex d across ab lies inside its
      wedge is split the same way (a wider stencil; ``wide_below = 0`` gives the Kimmel-Sethian
      table, ``> 1`` splits every such corner).

    A face with a repeated index (``degenerate``, in that order) gives bare edges between its
    distinct vertices, first. The corners
    are visited vertex after vertex (``ptr``, ``face_of``: the faces around each vertex), so that
    the triangles of neighbouring vertices come out together. They are written to ``tq``, ``tu``,
    ``tw`` ((capacity,) int32) and their layouts to ``lay`` and ``proper`` ((capacity, 5) float32
    and (capacity,) bool; :func:`_put_layout`); returns ``(n_tri, n_split)``, or ``(-1, 0)`` when
    the arrays are too small.
    """
    n = ptr.shape[0] - 1
    capacity = tq.shape[0]
    seen_vertex = np.empty(MAX_UNFOLD_STEPS, np.int64)
    seen_pos = np.empty((MAX_UNFOLD_STEPS, 2))
    n_tri = np.int64(0)  # not a literal: one signature for _put
    n_split = 0
    for kk in range(degenerate.shape[0]):
        k = degenerate[kk]
        for c in range(3):
            for s in range(1, 3):
                q = faces[k, c]
                x = faces[k, (c + s) % 3]
                if q != x:
                    if n_tri + 1 > capacity:
                        return -1, 0
                    r = lengths[k, (c + 3 - s) % 3]  # the edge opposite the third corner
                    _put_layout(tq, tu, tw, lay, proper, rtol, n_tri, q, x, x, r, 0.0, r, 0.0)
                    n_tri += 1
    for q in range(n):
        for jj in range(ptr[q], ptr[q + 1]):
            k = face_of[jj]
            if has_repeated_index(faces, k):
                continue
            c = corner_of(faces, k, q)
            if n_tri + MAX_UNFOLD_STEPS + 2 > capacity:  # long strips of virtual edges
                return -1, 0
            a = faces[k, (c + 1) % 3]
            b = faces[k, (c + 2) % 3]
            la = lengths[k, (c + 2) % 3]
            lb = lengths[k, (c + 1) % 3]
            lab = lengths[k, c]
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
                    split, dx, dy, n_seen, steps = _split_vertex(
                        faces, lengths, neighbour, k, c, ax, ay, bx, by, seen_vertex, seen_pos
                    )
                    for i in range(n_seen):
                        x = seen_vertex[i]
                        _put_layout(tq, tu, tw, lay, proper, rtol, n_tri, q, x, x, seen_pos[i, 0],
                                    seen_pos[i, 1], seen_pos[i, 0], seen_pos[i, 1])
                        n_tri += 1
                elif by > 0.0 and cos_q < wide_below:
                    split, dx, dy = _across_vertex(faces, lengths, neighbour, k, c, ax, ay, bx, by)
            if split >= 0 and steps > 1:
                # Split vertex several faces away: the unfolded bases a-d, d-b need not be surface
                # distances (triangles on them can undercut the straight 3-D distance, as seen on
                # rough meshes), so only the virtual edge q-d is kept, beside the corner's own face.
                _put_layout(tq, tu, tw, lay, proper, rtol, n_tri, q, split, split, dx, dy, dx, dy)
                n_tri += 1
                split = -1
            if split >= 0:
                n_split += 1
                _put_layout(tq, tu, tw, lay, proper, rtol, n_tri, q, a, split, ax, ay, dx, dy)
                _put_layout(tq, tu, tw, lay, proper, rtol, n_tri + 1, q, split, b, dx, dy, bx, by)
                n_tri += 2
            else:
                _put_layout(tq, tu, tw, lay, proper, rtol, n_tri, q, a, b, ax, ay, bx, by)
                n_tri += 1
    return n_tri, n_split


@njit(cache=True, nogil=True)
def _put_layout(tq, tu, tw, lay, proper, rtol, t, q, u, w, ux, uy, wx, wy):
    """Triangle ``t`` = (q; u, w), q at the origin, u at (ux, uy), w at (wx, wy), stored as its
    layout (:func:`_layout_of`): ``lay[t]`` = (|uq|, |wq|, base, qx, qy) in float32 (the table's
    precision: the same float32 values as rounding the layout when the table is written),
    ``proper[t]``. 21 bytes a triangle where the positions took 32 (in float64) and the table's
    passes computed the layout twice from them."""
    tq[t] = q
    tu[t] = u
    tw[t] = w
    _store_layout(lay, proper, t, ux, uy, wx, wy, u != w, rtol)


@njit(cache=True, nogil=True, inline="always")
def _store_layout(lay, proper, t, ux, uy, wx, wy, two_sided, rtol):
    """``lay[t]`` and ``proper[t]`` from :func:`_layout_of` of the triangle's positions."""
    is_proper, length_u, length_w, base, qx, qy = _layout_of(ux, uy, wx, wy, two_sided, rtol)
    proper[t] = is_proper
    lay[t, 0] = length_u
    lay[t, 1] = length_w
    lay[t, 2] = base
    lay[t, 3] = qx
    lay[t, 4] = qy


@njit(cache=True, nogil=True)
def _put(tq, tu, tw, pos, t, q, u, w, ux, uy, wx, wy):
    """Triangle ``t`` with its positions (``pos[t]`` = (ux, uy, wx, wy); the intrinsic cover's
    triangles, ``fmm._intrinsic_table``, whose table :func:`_pair_table` builds from them)."""
    tq[t] = q
    tu[t] = u
    tw[t] = w
    pos[t, 0] = ux
    pos[t, 1] = uy
    pos[t, 2] = wx
    pos[t, 3] = wy


#: Bits of each coordinate in :func:`locality_order`'s Morton code (3 x 21 = 63 bits).
MORTON_BITS = 21


@njit(cache=True, nogil=True)
def vertex_bounds(v, used):
    """``(lo, hi)``, the least and greatest coordinate an axis over the vertices with ``used``
    (all when ``used`` is empty; ``lo > hi`` when none is); finite ``v``. One pass: numpy's
    ``v.min(axis=0)`` and ``v.max(axis=0)`` on an (n, 3) array took 0.5 ms at FAUST's 6890
    vertices (5 % of its construction)."""
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = np.inf
        hi[k] = -np.inf
    every = used.shape[0] == 0
    for i in range(v.shape[0]):
        if every or used[i]:
            for k in range(3):
                lo[k] = min(lo[k], v[i, k])
                hi[k] = max(hi[k], v[i, k])
    return lo, hi


@njit(cache=True, nogil=True)
def _morton_codes(v, lo, factor, top):
    """The Morton code of each vertex: its cell ``clip(floor((v - lo) * factor), 0, top)`` an
    axis, the bits interleaved (x in bit 3 i, y in 3 i + 1, z in 3 i + 2)."""
    n = v.shape[0]
    code = np.empty(n, np.uint64)
    for i in range(n):
        c = np.uint64(0)
        for k in range(3):
            cell = min(max(np.floor((v[i, k] - lo[k]) * factor), 0.0), float(top))
            x = np.uint64(cell) & np.uint64(0x1FFFFF)
            x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
            x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
            x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
            x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
            x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
            c |= x << np.uint64(k)
        code[i] = c
    return code


def locality_order(v):
    """Vertices along a Morton (Z-order) curve through their bounding cube: ``(order, rank)``
    with ``order[internal] = vertex`` and ``rank[vertex] = internal`` (numpy; no kernel).

    The curve keeps every patch of the surface in a few runs of labels at every scale, so the
    front of a march reads its neighbours' table blocks from a few pages. Measured against the
    breadth-first order it replaced (docs/library/mesh.md): 0.66-0.73x the time a vertex at 655k
    vertices, equal on FAUST. Ties (equal codes) keep the vertices' order.
    """
    lo, hi = vertex_bounds(v, np.ones(0, np.bool_))
    span = float(np.max(hi - lo))
    top = (1 << MORTON_BITS) - 1
    # the codes in one kernel pass (numpy's cells, clip and five spreading steps an axis took 1.2 ms
    # of FAUST's 10 ms construction), the same float operations, so the same codes
    code = _morton_codes(v, lo, top / span if span > 0 else 0.0, top)
    order = np.argsort(code, kind="stable").astype(np.int64)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order), dtype=np.int64)
    return order, rank


#: Steps of :func:`build_update_table`, each reported to its ``step`` callable.
BUILD_STEPS = 5


def build_update_table(v, faces, wide_below, rtol, step=None):
    """Per-mesh precomputation: ``(table, n_split, order, rank)`` (``order``, ``rank`` int32).

    The update table (see the module doc) is built on the vertices relabelled by
    :func:`locality_order` (a Morton curve); marches run in those labels (``rank`` maps a vertex
    to its label, ``order`` back). ``wide_below`` selects the stencil (see
    ``_corner_triangles``); triangles with ``2 * area <= rtol * longest**2`` give no entry.
    ``n_split`` counts the corners replaced by two virtual triangles. ``step()`` is called after
    each of the :data:`BUILD_STEPS` steps (a progress bar's advance; Ctrl-C stops the build
    between two steps, each a kernel of under a second at 1.3 million faces).
    """
    step = _no_step if step is None else step
    # Plain Python around two kernels: a numba caller would link and re-optimise the whole
    # table builder once more when compiled (seconds on a cold cache), for a relabelling numpy
    # does in microseconds.
    order, rank = locality_order(v)
    step()
    table, n_split = _build_update_table(v[order], rank[faces], float(wide_below), float(rtol),
                                         step)
    # kept as int32 (labels fit: the table's targets are int32): 8 bytes a vertex less held by a
    # marcher than int64, the same marches (the kernels read them as indices only)
    return table, n_split, order.astype(np.int32), rank.astype(np.int32)


def _no_step():
    pass


def _build_update_table(v, faces, wide_below, rtol, step=_no_step):
    # Each step a kernel called from Python (not one kernel calling them): cheaper to compile.
    # Each step's inputs are dropped as soon as the next no longer needs them: the peak is the
    # corner triangles (528 bytes a vertex of the wide stencil) beside the pair table.
    n = v.shape[0]
    # The faces are put in the order of their first vertex on the curve, so that the faces
    # around a vertex sit together in memory (the file's order scatters them: at 441k vertices
    # the neighbour search took 4x as long); each vertex's list still names its faces in the
    # file's order, so the triangles come out as before and the table is bitwise the same.
    ptr, face_of = vertex_face_csr(faces, n)
    # the faces with a repeated index in the file's order, by their new places (read on the
    # file's faces: the same list as gathered through the permuted faces, 0.11 s less at 1.31
    # million faces)
    repeated = np.flatnonzero((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
                              | (faces[:, 0] == faces[:, 2]))
    faces, inverse = faces_by_first_vertex(faces, n)
    degenerate = inverse[repeated]
    face_of = inverse[face_of]
    del inverse, repeated
    lengths = face_edge_lengths(v, faces)
    del v
    neighbour = face_neighbours(faces, ptr, face_of)
    step()
    tq, tu, tw, lay, proper, n_split = _corner_triangles(faces, lengths, neighbour, ptr, face_of,
                                                         wide_below, rtol, degenerate=degenerate)
    del faces, lengths, neighbour, ptr, face_of, degenerate
    step()
    table = _layout_table(n, tq, tu, tw, lay, proper)
    del tq, tu, tw, lay, proper
    step()
    step()  # (two steps before session 11: the grouped table, then its two-entry form)
    return table, n_split


@njit(cache=True, nogil=True, inline="always")
def _layout_of(ux, uy, wx, wy, distinct, rtol):
    """Triangle ``t`` of :func:`_corner_triangles` with its target q at the origin:
    ``(proper, |uq|, |wq|, base, qx, qy)``, q = (qx, qy) in the frame of the base u-w; proper =
    distinct bases and not zero-area (``base``, ``qx``, ``qy`` are 0 otherwise). Computed where
    used, as a triangle is stored (:func:`_put_layout`; :func:`_layouts` for positions), instead
    of six (n_tri,) float64 arrays (576 bytes a vertex of the wide stencil)."""
    length_u = np.sqrt(ux * ux + uy * uy)
    length_w = np.sqrt(wx * wx + wy * wy)
    ex = wx - ux
    ey = wy - uy
    base = np.sqrt(ex * ex + ey * ey)
    twice_area = abs(ex * uy - ey * ux)
    longest = max(base, length_u, length_w)
    if distinct and twice_area > rtol * longest * longest:
        return True, length_u, length_w, base, (-ux * ex - uy * ey) / base, -twice_area / base
    return False, length_u, length_w, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True, inline="always")
def _put_record(records, pairs, r, q, o1, o2, length, base, qx, qy, partner):
    """Set pair ``r`` and its layout (the arguments are the fields, in the order of the dtypes)."""
    pairs[r].target = q
    pairs[r].first = o1
    pairs[r].second = o2
    pairs[r].length = length
    pairs[r].partner = partner
    records[r].base = base
    records[r].qx = qx
    records[r].qy = qy


@njit(cache=True, nogil=True)
def _layouts(tu, tw, pos, rtol):
    """``(lay, proper)`` of :func:`_put_layout` for triangles given by their positions ``pos``
    ((n_tri, 4): ux, uy, wx, wy)."""
    n_tri = tu.shape[0]
    lay = np.empty((n_tri, 5), np.float32)
    proper = np.empty(n_tri, np.bool_)
    for t in range(n_tri):
        _store_layout(lay, proper, t, pos[t, 0], pos[t, 1], pos[t, 2], pos[t, 3], tu[t] != tw[t],
                      rtol)
    return lay, proper


def _pair_table(n, tq, tu, tw, pos, rtol):
    """:func:`_layout_table` of the triangles ``(tq; tu, tw)`` given by their positions ``pos``
    ((n_tri, 4), as ``fmm._intrinsic_table`` builds them)."""
    return _layout_table(n, tq, tu, tw, *_layouts(tu, tw, pos, rtol))


def _layout_table(n, tq, tu, tw, lay, proper):
    """The march's table of the triangles ``(tq; tu, tw)`` on ``n`` vertices, with their layouts
    ``lay``, ``proper`` (:func:`_put_layout`): ``(ptr, pairs, records)`` (docs/library/mesh.md,
    Session 11: 32 bytes a pair against 40 for a group of two entries).

    Each proper triangle (q; u, w) is one :data:`RECORD` (base, qx, qy; u = (0, 0), w = (base,
    0)) at index ``r`` of u's block ``ptr[u] : ptr[u + 1]``, beside ``pairs[r]`` = (target q,
    first = w, second, length, partner). Its partner is a record of the same target in which u
    is the *second* base (found by target, each used once): ``records[partner]``, seen from u as
    (base - qx, qy), whose first base is ``second``. ``length`` is the least |uq| of the two
    (float32). An edge-only triangle gives an
    edge-only record (first = n, never accepted) under each distinct base; a proper triangle
    without partner under its second base w gets an edge-only record in w's block paired with
    it; a record without partner has second = n and the sentinel (the last record, never causal)
    as partner.

    Three kernels, the large arrays allocated between them by numpy: numpy asks for transparent
    huge pages on arrays of 4 MiB or more, numba's allocator does not, and first touching 4 KiB
    pages cost 0.75 ms a MB here (a 250 MB table 0.18 s; on numpy's pages 0.03-0.1 s).
    """
    own_ptr, ref_ptr = _visit_counts(n, tu, tw, proper)
    own_q = np.empty(own_ptr[n], np.int32)  # the visits' targets, vertex by vertex
    ref_q = np.empty(ref_ptr[n], np.int32)
    ref_record = np.empty(ref_ptr[n], np.int32)
    used = np.empty(ref_ptr[n], np.bool_)
    ptr = _pairing(n, tq, tu, tw, proper, own_ptr, ref_ptr, own_q, ref_q, ref_record, used)
    del own_q, ref_q
    total = int(ptr[n])
    records = np.empty(total + 1, RECORD)
    pairs = np.empty(total + 1, PAIR)
    _write_pairs(n, tq, tu, tw, lay, proper, own_ptr, ref_ptr, ptr, ref_record, used, records,
                 pairs)
    return ptr, pairs, records


@njit(cache=True, nogil=True)
def _visit_counts(n, tu, tw, proper):
    """:func:`_layout_table`'s first pass: ``(own_ptr, ref_ptr)``, the prefix sums of each
    vertex's own visits (the triangles with it as a base on a side, ``(t, side)``) and references
    (the proper triangles with it as second base)."""
    n_tri = tu.shape[0]
    # Counts first (own visits and references per vertex), then the visits in triangle order,
    # then the pairing vertex by vertex, then the table in triangle order again (its blocks are
    # written where the front of the pass is: a vertex's triangles come together). The fields a
    # pairing sets (second, partner, a minimum of the length) do not depend on which of the two
    # triangles of a pair comes first.
    # (np.empty and loops throughout: np.zeros, np.full, astype and slice copies would each
    # compile numba's generic array code for their dtype)
    own_ptr = np.empty(n + 1, np.int64)  # own visits: (t, side) with p the base on that side
    ref_ptr = np.empty(n + 1, np.int64)  # references: proper triangles with p as second base
    for i in range(n + 1):
        own_ptr[i] = 0
        ref_ptr[i] = 0
    for t in range(n_tri):
        own_ptr[tu[t] + 1] += 1
        if proper[t]:
            ref_ptr[tw[t] + 1] += 1
        elif tw[t] != tu[t]:
            own_ptr[tw[t] + 1] += 1
    for i in range(n):
        own_ptr[i + 1] += own_ptr[i]
        ref_ptr[i + 1] += ref_ptr[i]
    return own_ptr, ref_ptr


@njit(cache=True, nogil=True)
def _pairing(n, tq, tu, tw, proper, own_ptr, ref_ptr, own_q, ref_q, ref_record, used):
    """:func:`_layout_table`'s pairing: the visits' targets into ``own_q``, ``ref_q``, then
    ``ref_record`` and ``used`` (each reference's record, and whether it completes an own one);
    returns the table's block pointers ``ptr``."""
    n_tri = tq.shape[0]
    own_fill = np.empty(n, np.int64)
    ref_fill = np.empty(n, np.int64)
    for i in range(n):
        own_fill[i] = own_ptr[i]
        ref_fill[i] = ref_ptr[i]
    for t in range(n_tri):
        own_q[own_fill[tu[t]]] = tq[t]
        own_fill[tu[t]] += 1
        if proper[t]:
            ref_q[ref_fill[tw[t]]] = tq[t]
            ref_fill[tw[t]] += 1
        elif tw[t] != tu[t]:
            own_q[own_fill[tw[t]]] = tq[t]
            own_fill[tw[t]] += 1
    # Partners by target, each reference used once: ref_record[j] is the record that reference
    # j completes (an own record of the same target), or its own edge-only record after the own
    # ones when there is none.
    for j in range(ref_ptr[n]):
        used[j] = False
    ptr = np.empty(n + 1, np.int32)
    ptr[0] = 0
    for p in range(n):
        n_own = own_ptr[p + 1] - own_ptr[p]
        for i in range(own_ptr[p], own_ptr[p + 1]):
            for j in range(ref_ptr[p], ref_ptr[p + 1]):
                if not used[j] and ref_q[j] == own_q[i]:
                    used[j] = True
                    ref_record[j] = ptr[p] + (i - own_ptr[p])
                    break
        extra = 0
        for j in range(ref_ptr[p], ref_ptr[p + 1]):
            if not used[j]:
                ref_record[j] = ptr[p] + n_own + extra
                extra += 1
        ptr[p + 1] = ptr[p] + n_own + extra
    return ptr


@njit(cache=True, nogil=True)
def _write_pairs(n, tq, tu, tw, lay, proper, own_ptr, ref_ptr, ptr, ref_record, used, records,
                 pairs):
    """:func:`_layout_table`'s last pass: the table written into ``records``, ``pairs``, in
    triangle order."""
    n_tri = tq.shape[0]
    total = ptr[n]
    own_fill = np.empty(n, np.int64)
    ref_fill = np.empty(n, np.int64)
    for r in range(total + 1):
        pairs[r].second = n
        pairs[r].length = np.inf
        pairs[r].partner = total
    # the sentinel: the partner of the records without one (`total`), never causal
    _put_record(records, pairs, total, 0, n, n, np.inf, 1.0, 0.0, 3e38, total)
    for i in range(n):  # the same visits in the same order as the fill above
        own_fill[i] = own_ptr[i]
        ref_fill[i] = ref_ptr[i]
    for t in range(n_tri):
        is_proper = proper[t]
        length_u = lay[t, 0]
        length_w = lay[t, 1]
        u = tu[t]
        w = tw[t]
        r = ptr[u] + (own_fill[u] - own_ptr[u])
        own_fill[u] += 1
        if is_proper:
            _own_record(records, pairs, r, tq[t], w, length_u, lay[t, 2], lay[t, 3], lay[t, 4])
            j = ref_fill[w]
            ref_fill[w] += 1
            other = ref_record[j]
            if not used[j]:  # an edge-only record of its own under w
                _own_record(records, pairs, other, tq[t], n, np.inf, 1.0, 0.0, -1.0)
            _pair_with(pairs, other, u, r, length_w)
        else:  # edge-only: its other base n is never accepted
            _own_record(records, pairs, r, tq[t], n, length_u, 1.0, 0.0, -1.0)
            if w != u:
                r = ptr[w] + (own_fill[w] - own_ptr[w])
                own_fill[w] += 1
                _own_record(records, pairs, r, tq[t], n, length_w, 1.0, 0.0, -1.0)


@njit(cache=True, nogil=True, inline="always")
def _own_record(records, pairs, r, q, o1, length, base, qx, qy):
    """Set the fields of pair ``r`` that its own triangle gives, and its layout (the length a
    minimum with what a partner set)."""
    pairs[r].target = q
    pairs[r].first = o1
    pairs[r].length = min(np.float64(pairs[r].length), length)
    records[r].base = base
    records[r].qx = qx
    records[r].qy = qy


@njit(cache=True, nogil=True, inline="always")
def _pair_with(pairs, r, o2, ref, length):
    """Pair record ``r`` with ``ref`` (first base ``o2``), |pq| along it ``length`` (the length a
    minimum with what its own triangle set)."""
    pairs[r].second = o2
    pairs[r].length = min(np.float64(pairs[r].length), length)
    pairs[r].partner = ref




@njit(cache=True, nogil=True)
def count_degenerate_faces(v, faces, rtol):
    """Faces with a repeated index or zero area (``2 * area <= rtol * longest_edge**2``), in one
    pass (numpy's version made some twenty (m,) temporaries: 0.85 s at 1.31 million faces)."""
    count = 0
    for k in range(faces.shape[0]):
        i, j, h = faces[k, 0], faces[k, 1], faces[k, 2]
        if i == j or j == h or i == h:
            count += 1
            continue
        ax, ay, az = v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], v[j, 2] - v[i, 2]
        bx, by, bz = v[h, 0] - v[i, 0], v[h, 1] - v[i, 1], v[h, 2] - v[i, 2]
        cx, cy, cz = v[h, 0] - v[j, 0], v[h, 1] - v[j, 1], v[h, 2] - v[j, 2]
        nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        longest = max(max(ax * ax + ay * ay + az * az, bx * bx + by * by + bz * bz),
                      cx * cx + cy * cy + cz * cz)
        if np.sqrt(nx * nx + ny * ny + nz * nz) <= rtol * longest:
            count += 1
    return count
