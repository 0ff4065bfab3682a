"""Exact polyhedral geodesics by window propagation (private numba kernels of ``fmm.exact``).

The algorithm (window propagation after MMP and Chen-Han, written from the papers) and its
measurements are in ``docs/library/exact.md``. Array conventions: local edge ``j`` of face ``f``
runs from ``faces[f, j]`` to ``faces[f, (j + 1) % 3]``; its *frame* puts the first vertex at the
origin, the second at ``(length[f, j], 0)`` and the third at ``(apex_x[f, j], apex_y[f, j])``,
``apex_y > 0``. A window lives on local edge ``k`` of the face ``f`` it is about to enter: the
interval ``[b0, b1]`` of that edge, its pseudo-source at ``(sx, sy)``, ``sy < 0``, in the frame,
and ``sigma``, the distance of the pseudo-source from the nearest source.
"""

import numpy as np
from numba import njit

INF = np.inf
#: Relative slack (of an edge's length) of the test "the ray through the opposite vertex lies in
#: the window": a ray through a vertex must light it from one of the two windows beside it.
VERTEX_SLACK = 1e-12
#: Windows narrower than this (relative to their edge) carry one ray, through a vertex: dropped
#: (the vertex is a pseudo-source if geodesics may pass through it).
MIN_WIDTH = 1e-13
#: Slack (radians) on each side of a saddle's shadow: directions this close to straight through
#: the vertex are lit from it too (a tie with the path beside it).
ANGLE_SLACK = 1e-9
#: A vertex whose angle sum exceeds 2 pi by at most this is flat (a point of a plane, a point on
#: a straight crease): the windows on either side of a ray through it meet on that ray, so it
#: emits none (its edges are still relaxed); rounding makes such sums 2 pi +- 1e-15.
FLAT_ANGLE = 1e-12
#: Two windows whose distances differ by at most this (the mesh scaled to extent 1) are tied.
TIE = 1e-15
# the window pool's columns: interval, pseudo-source, its distance, (in a block's first row) the
# edge's previous block (-1: none), the orientation, 3 * face entered + local edge (once the
# window is propagated: -1 - that, see `done_face_edge`)
B0, B1, SX, SY, SIG, NEXT, ORIENT, FACE_EDGE = 0, 1, 2, 3, 4, 5, 6, 7
POOL_COLUMNS = 8
#: The windows of an edge take the pool's rows in blocks of this many, side by side: the list of
#: an edge is read in a few sweeps of adjacent cache lines instead of a chain of scattered ones.
EDGE_BLOCK = 8
#: The block on a mesh where windows merge (near-flat vertices, as a subdivided mesh's edge
#: midpoints): few windows an edge there, and blocks of 8 are no faster, only bigger.
EDGE_BLOCK_MERGING = 4
# orientations: the edge running from its lower (1) or higher (-1) vertex index in the window's
# face; the product of two windows' is the sign of the map from one's x to the other's, exact
# (``a + s * x`` with ``a`` 0 or the edge's length): no branch a window of the edge lists
FORWARD, FLIPPED = 1.0, -1.0
#: Two windows through the same face whose sources and distances agree to this (the mesh scaled
#: to extent 1) are one source: beside or over each other on an edge they are merged.
MERGE_ATOL = 1e-12
#: Heap items from this up are sources inside faces (``POINT_BASE + p``); windows are pool slots
#: below it, vertex events ``-(v + 1)``.
POINT_BASE = 1 << 50


@njit(cache=True, nogil=True, inline="always")
def _norm(x, y):
    """``hypot`` without its overflow guard (the mesh is scaled to extent 1): twice as fast."""
    return np.sqrt(x * x + y * y)


@njit(cache=True, nogil=True, inline="always")
def _next3(k):
    """``(k + 1) % 3`` for ``k`` in 0..2, without the signed modulo's code."""
    return k + 1 - 3 * (k >> 1)


@njit(cache=True, nogil=True, inline="always")
def _prev3(k):
    """``(k + 2) % 3`` for ``k`` in 0..2."""
    return k + 2 - 3 * ((k + 1) >> 1)


@njit(cache=True, nogil=True)
def _segment_distance(sx, sy, x0, x1):
    """Distance from ``(sx, sy)`` to the segment ``[x0, x1]`` of the x-axis."""
    if sx < x0:
        return _norm(x0 - sx, sy)
    if sx > x1:
        return _norm(sx - x1, sy)
    return abs(sy)


@njit(cache=True, nogil=True)
def _gap(s1x, s1y, sig1, s2x, s2y, sig2, x):
    """``d1(x) - d2(x)`` at ``(x, 0)``: window 1's distance less window 2's."""
    return sig1 + _norm(x - s1x, s1y) - sig2 - _norm(x - s2x, s2y)


@njit(cache=True, nogil=True)
def _crossing(s1x, s1y, sig1, s2x, s2y, sig2, lo, hi, g_lo, g_hi):
    """The zero of ``_gap`` in ``[lo, hi]``, where it is monotone and changes sign (``g_lo`` at
    ``lo``, ``g_hi`` at ``hi``): the root of the quadratic the squared equation gives, polished
    by Newton steps on the gap itself, bisection when that fails. When both ends are within
    ``TIE`` of zero (two windows equal to rounding on a sliver, as beside a saddle's shadow) any
    point will do: the middle."""
    if abs(g_lo) <= TIE and abs(g_hi) <= TIE:
        return 0.5 * (lo + hi)
    delta = sig2 - sig1
    al = 2.0 * (s2x - s1x)
    be = s1x * s1x - s2x * s2x + s1y * s1y - s2y * s2y
    ga = be - delta * delta
    qa = al * al - 4.0 * delta * delta
    qb = 2.0 * al * ga + 8.0 * delta * delta * s2x
    qc = ga * ga - 4.0 * delta * delta * (s2x * s2x + s2y * s2y)
    width = hi - lo
    x = np.nan
    if delta == 0.0:  # equal distances at the sources: the perpendicular bisector
        if al != 0.0:
            x = -be / al
    elif abs(qa) > 1e-300:
        # a double root (a tangency) can come out slightly negative by rounding
        disc = max(qb * qb - 4.0 * qa * qc, 0.0)
        if True:
            sq = np.sqrt(disc)
            q = -0.5 * (qb + sq) if qb >= 0.0 else -0.5 * (qb - sq)
            r1 = q / qa
            r2 = qc / q if q != 0.0 else r1
            slack = 1e-9 * width
            if lo - slack <= r1 <= hi + slack:
                x = r1
            if lo - slack <= r2 <= hi + slack and (
                    x != x or abs(_gap(s1x, s1y, sig1, s2x, s2y, sig2, r2))
                    < abs(_gap(s1x, s1y, sig1, s2x, s2y, sig2, x))):
                x = r2
    elif qb != 0.0:
        x = -qc / qb
    if x == x:
        x = min(max(x, lo), hi)
        tol = 1e-14 * (sig1 + sig2 + 1.0)
        for _ in range(3):
            d1 = _norm(x - s1x, s1y)
            d2 = _norm(x - s2x, s2y)
            g = sig1 + d1 - sig2 - d2
            if abs(g) <= tol:
                return x
            slope = (x - s1x) / d1 - (x - s2x) / d2
            if slope == 0.0:
                break
            x = min(max(x - g / slope, lo), hi)
    # bisection on the sign change
    a = lo
    b = hi
    positive = g_lo >= 0.0
    for _ in range(60):
        mid = 0.5 * (a + b)
        if (_gap(s1x, s1y, sig1, s2x, s2y, sig2, mid) >= 0.0) == positive:
            a = mid
        else:
            b = mid
        if b - a <= 1e-15 * width:
            break
    return a if positive else b


@njit(cache=True, nogil=True)
def _beaten_ends(s1x, s1y, sig1, s2x, s2y, sig2, o0, o1, need_left, need_right):
    """Where window 2 beats window 1 (``d2 <= d1``) at the ends of ``[o0, o1]``: returns
    ``(left, right)`` with ``[o0, left]`` and ``[right, o1]`` the beaten parts touching the ends
    (``left = -inf`` / ``right = inf`` when the end itself is not beaten; ``left = o1`` when the
    whole interval is). The gap has one critical point on the axis (where the line through the
    two sources meets it), so it is monotone on the two pieces it makes. Only the ends asked for
    (``need_left``, ``need_right``) are resolved (the other comes back unbeaten unless the whole
    interval is): the caller trims the new window at its own ends only."""
    g0 = _gap(s1x, s1y, sig1, s2x, s2y, sig2, o0)
    g1 = _gap(s1x, s1y, sig1, s2x, s2y, sig2, o1)
    left = -INF
    right = INF
    if (g0 < 0.0 or not need_left) and (g1 < 0.0 or not need_right):
        return left, right  # no end asked for is beaten (a beaten middle is not split off)
    xs = o1
    gs = g1
    if s1y != s2y:
        t = s1x + (s2x - s1x) * (-s1y) / (s2y - s1y)
        if o0 < t < o1:
            xs = t
            gs = _gap(s1x, s1y, sig1, s2x, s2y, sig2, xs)
    if g0 >= 0.0:
        if gs < 0.0:
            if need_left:
                left = _crossing(s1x, s1y, sig1, s2x, s2y, sig2, o0, xs, g0, gs)
        elif g1 >= 0.0:
            return o1, o0  # beaten everywhere
        elif need_left:
            left = _crossing(s1x, s1y, sig1, s2x, s2y, sig2, xs, o1, gs, g1)
    if g1 >= 0.0 and need_right:
        if gs < 0.0:
            right = _crossing(s1x, s1y, sig1, s2x, s2y, sig2, xs, o1, gs, g1)
        elif g0 >= 0.0:
            return o1, o0
        else:
            right = _crossing(s1x, s1y, sig1, s2x, s2y, sig2, o0, xs, g0, gs)
    return left, right


@njit(cache=True, nogil=True)
def build_fans(faces, neighbour, vf_start, vf_face, vf_corner, angle, emit_all, fan_face,
               fan_corner, fan_flip, fan_theta, fan_start, corner_entry, total):
    """Order the faces around each vertex not in ``emit_all`` (closed manifold fans) by angle.

    Writes, in the CSR slots of ``vf_*``: the faces in fan order (``fan_face``, ``fan_corner``),
    ``fan_flip`` (the fan turns from ``f[corner + 2]`` to ``f[corner + 1]``, not the reverse),
    ``fan_theta`` (the fan angle where the face starts), ``fan_start`` (the vertex at that
    angle); ``corner_entry[f, i]`` is the slot of corner ``i`` of ``f`` and ``total[v]`` the angle
    sum. A fan that does not close is marked in ``emit_all`` (left unordered)."""
    n = vf_start.shape[0] - 1
    for v in range(n):
        lo = vf_start[v]
        hi = vf_start[v + 1]
        for e in range(lo, hi):
            fan_face[e] = vf_face[e]
            fan_corner[e] = vf_corner[e]
            fan_flip[e] = False
            fan_theta[e] = 0.0
            fan_start[e] = faces[vf_face[e], (vf_corner[e] + 1) % 3]
            corner_entry[vf_face[e], vf_corner[e]] = e
        if emit_all[v] or hi == lo:
            continue
        f0 = vf_face[lo]
        f = f0
        i = vf_corner[lo]
        flip = False
        theta = 0.0
        e = lo
        ok = True
        while True:
            if e == hi:
                ok = False
                break
            fan_face[e] = f
            fan_corner[e] = i
            fan_flip[e] = flip
            fan_theta[e] = theta
            fan_start[e] = faces[f, (i + 2) % 3] if flip else faces[f, (i + 1) % 3]
            theta += angle[f, i]
            e += 1
            # cross the edge from v to the fan's far vertex of f
            j = i if flip else (i + 2) % 3
            far = faces[f, (i + 1) % 3] if flip else faces[f, (i + 2) % 3]
            g = neighbour[f, j]
            if g < 0:
                ok = False
                break
            if g == f0:
                break
            c = 0
            while faces[g, c] != v:
                c += 1
            i = c
            flip = faces[g, (c + 2) % 3] == far
            f = g
        if not ok or e != hi:
            emit_all[v] = True
            for e in range(lo, hi):
                fan_face[e] = vf_face[e]
                fan_corner[e] = vf_corner[e]
                fan_flip[e] = False
                fan_theta[e] = 0.0
                fan_start[e] = faces[vf_face[e], (vf_corner[e] + 1) % 3]
            continue
        for e in range(lo, hi):
            corner_entry[fan_face[e], fan_corner[e]] = e
        total[v] = theta

@njit(cache=True, nogil=True)
def exact_distance(faces, length, apex_x, apex_y, neighbour, neighbour_edge, pseudo,
                   vf_start, vf_face, vf_corner, vv_start, vv_vertex, vv_length,
                   angle, emit_all, fan_flip, fan_theta, corner_entry, total, vv_back_angle,
                   edge_id, n_edges, sources, point_face, point_bary, max_distance, stop_at,
                   merge, dist, lit, stats, work_pool, work_parent, work_keys, work_items,
                   work_head, work_fill, work_angle, work_next, work_list_head, work_list_key,
                   work_heap_pos):
    """Exact distances from ``sources`` into ``dist`` (filled with ``inf`` by the caller; not
    reached stays ``inf``). ``neighbour[f, j]`` is the face across local edge ``j`` (``-1``: none
    or degenerate), ``neighbour_edge[f, j]`` its local index there; ``pseudo[v]``: geodesics may
    pass through ``v`` (saddle, boundary, next to a degenerate face). ``vf_*``: faces around each
    vertex (CSR, with the vertex's corner), ``vv_*``: edges around each vertex. ``stats`` gets
    windows created, windows propagated, pseudo-source events, the pool's size, the children
    trimmed away on their edge, those merged (``stats[0..5]``) and the queue's pops
    (``stats[7]``; ``stats[6]``: see below).
    ``lit[v]`` gets how ``dist[v]`` was reached: the window (pool slot) whose ray passes through
    it, ``-(u + 1)`` along the edge from ``u`` (``u == v``: a source), ``POINT_BASE + p`` straight
    from point source ``p``. ``work_*`` are the caller's buffers, kept from solve to solve (no
    allocation, no page faults a solve): the window pool
    (``(c, POOL_COLUMNS)``), each window's origin (``(c,)``: the window it is a child of, or
    its pseudo-source's event ``-(v + 1)`` / ``POINT_BASE + p``), the queue's keys and items
    (the heap holds up to four fewer entries: the keys past its end are inf),
    each edge's newest block and the windows in it (``(n_edges,)`` each) and the vertices'
    incoming angles (``(n,)``), the queued windows' links (``(c,)``, at least the pool's rows),
    the head and the key of each vertex's list of queued windows and the list's place in the heap
    (``(n,)`` each); the pool's rows are a multiple of the block (``EDGE_BLOCK``, or
    ``EDGE_BLOCK_MERGING`` with ``merge``).
    ``stats[3]`` rows of the pool are this solve's windows, for tracing paths. When the pool
    or the queue fills, the solve stops with ``stats[6]`` 1 (the pool) or 2 (the queue): the
    caller doubles that buffer and runs it again (no array is reassigned in the loop, which
    keeps numba's reference counting out of it)."""
    n = dist.shape[0]
    # the direction (fan angle) from which each vertex's current distance arrives; -1: none
    # (a source: it emits over its whole fan)
    in_angle = work_angle
    in_angle[:] = -1.0
    # the window pool, one 64-byte row a window (columns B0 .. FACE_EDGE), the window a window
    # came from (or its event), the queue: the caller's, kept from solve to solve
    pool = work_pool
    parent = work_parent
    heap_keys = work_keys
    heap_items = work_items  # a vertex's window list v, -(v + 1) its event, POINT_BASE + p
    # the windows on each edge (both ways) in blocks of `block` rows of the pool: the edge's
    # newest block, the windows in it; each block's first row's NEXT is the edge's previous
    # block (-1: none)
    edge_head = work_head
    edge_head[:] = -1
    block = EDGE_BLOCK_MERGING if merge else EDGE_BLOCK
    n_blocks = 0
    edge_fill = work_fill
    heap_keys[:] = INF  # past the heap's end: inf (four children read at every level)
    used = 0
    size = 0
    created = 0
    propagated = 0
    events = 0

    # The windows one step creates: a window's two children, or a vertex's fan.
    fan = 3
    degree = 3
    for v in range(n):
        fan = max(fan, vf_start[v + 1] - vf_start[v])
        degree = max(degree, vv_start[v + 1] - vv_start[v])
    cf = np.empty(fan, np.int64)
    ck = np.empty(fan, np.int64)
    cb0 = np.empty(fan)
    cb1 = np.empty(fan)
    csx = np.empty(fan)
    csy = np.empty(fan)
    # what one step queues (its vertices, its windows), put on the heap at the top of the loop:
    # one copy of the heap's code in the loop and no helper taking the heap's arrays (a helper,
    # even inlined, costs numba's reference counting on every call: a third of the time)
    room = fan + degree + sources.shape[0] + point_face.shape[0] + 8
    pend_key = np.empty(room)
    pend_item = np.empty(room, np.int64)
    n_pend = 0
    # the child frames of the last face-edge a window was propagated across (the windows of a
    # batch share them when they enter the same face): per side, the face across (-1: none),
    # its edge, and lg, px, py, ux, uy, nx, ny, xc_new
    frame_fk = -1
    frame_g = np.empty(2, np.int64)
    frame_kg = np.empty(2, np.int64)
    frame = np.empty((2, 8))
    for si in range(sources.shape[0]):
        s = sources[si]
        dist[s] = 0.0
        lit[s] = -(s + 1)
        pend_key[n_pend] = 0.0
        pend_item[n_pend] = -(s + 1)
        n_pend += 1
    for p in range(point_face.shape[0]):  # a point inside a face: its own event
        pend_key[n_pend] = 0.0
        pend_item[n_pend] = POINT_BASE + p
        n_pend += 1

    # the queued windows in lists by the vertex they face (the apex of the face they enter;
    # VTP's vertex-oriented grouping): linked through wnext, the list's head and the key of its
    # one heap entry, the least of its windows' keys. A popped list's windows are all
    # propagated, newest first, one after the other (a batch); lists are popped in key order, so
    # every window with a key below a vertex event's is propagated before it (still final)
    list_head = work_list_head
    list_head[:] = -1
    list_key = work_list_key
    list_key[:] = INF
    wnext = work_next
    # where each vertex's list entry is in the heap (-1: not queued): a list whose key drops is
    # sifted up in place (a second entry, stale, was half the pops)
    heap_pos = work_heap_pos
    heap_pos[:] = -1
    batch = -1
    pops = 0

    key = 0.0
    stopped = False
    full = False  # the pool is full
    heap_full = False
    while True:
        # the last step's queue entries onto the 4-ary heap (children of h: 4h + 1 .. 4h + 4)
        for q in range(n_pend):
            iq = pend_item[q]
            kq = pend_key[q]
            if iq >= 0 and iq < POINT_BASE and heap_pos[iq] >= 0:
                h = heap_pos[iq]  # a list already queued: its key decreased, sift it up
            else:
                if size >= heap_keys.shape[0] - 4:  # the last four: inf, past the end
                    heap_full = True
                    break
                h = size
                size += 1
            while h > 0:
                up = (h - 1) >> 2
                if heap_keys[up] <= kq:
                    break
                heap_keys[h] = heap_keys[up]
                moved = heap_items[up]
                heap_items[h] = moved
                if moved >= 0 and moved < POINT_BASE:
                    heap_pos[moved] = h
                h = up
            heap_keys[h] = kq
            heap_items[h] = iq
            if iq >= 0 and iq < POINT_BASE:
                heap_pos[iq] = h
        n_pend = 0
        if full or heap_full:
            break
        if batch >= 0:
            # the next window of the vertex's list being propagated (keys at least `key`)
            item = batch
            batch = wnext[item]
        else:
            if size == 0:
                break
            pops += 1
            # pop the least key: the last entry sifted down from the root (four children a
            # level, in one cache line: fewer moves than a binary heap)
            key = heap_keys[0]
            item = heap_items[0]
            if item >= 0 and item < POINT_BASE:
                heap_pos[item] = -1
            size -= 1
            if size > 0:
                kq = heap_keys[size]
                iq = heap_items[size]
                heap_keys[size] = INF
                h = 0
                while True:
                    first = 4 * h + 1
                    if first >= size:
                        break
                    # the least of the four children without branches (the slots past the end
                    # hold inf); the first of equal keys, as a loop with '<' takes
                    k0 = heap_keys[first]
                    k1 = heap_keys[first + 1]
                    k2 = heap_keys[first + 2]
                    k3 = heap_keys[first + 3]
                    m01 = min(k0, k1)
                    m23 = min(k2, k3)
                    i01 = first + np.int64(k1 < k0)
                    i23 = first + 2 + np.int64(k3 < k2)
                    right = np.int64(m23 < m01)
                    child = i01 + right * (i23 - i01)
                    best = min(m01, m23)
                    if best >= kq:
                        break
                    heap_keys[h] = best
                    moved = heap_items[child]
                    heap_items[h] = moved
                    if moved >= 0 and moved < POINT_BASE:
                        heap_pos[moved] = h
                    h = child
                heap_keys[h] = kq
                heap_items[h] = iq
                if iq >= 0 and iq < POINT_BASE:
                    heap_pos[iq] = h
            if key > max_distance:
                stopped = True
                break
            if stop_at.shape[0] > 0:
                done = True
                for ti in range(stop_at.shape[0]):
                    if dist[stop_at[ti]] > key:
                        done = False
                        break
                if done:
                    stopped = True
                    break
            if item >= 0 and item < POINT_BASE:
                # the list of the windows facing vertex `item`, at its least key: take them all
                apex = item
                list_key[apex] = INF
                item = list_head[apex]
                list_head[apex] = -1
                if item < 0:
                    continue
                batch = wnext[item]
        n_children = 0
        if item >= POINT_BASE:
            # ------------------------- a source inside face f: its vertices, windows on its edges
            p = item - POINT_BASE
            f = point_face[p]
            sigma = 0.0
            origin = item
            for j in range(3):
                # the point in the frame of local edge j (f[j] at the origin, f[j + 1] on the
                # x-axis, the third vertex above it)
                l1 = point_bary[p, (j + 1) % 3]
                l2 = point_bary[p, (j + 2) % 3]
                ln = length[f, j]
                cx = apex_x[f, j]
                cy = apex_y[f, j]
                px = l1 * ln + l2 * cx
                py = l2 * cy
                # the third vertex f[j + 2], reached in a straight line inside f
                c = faces[f, (j + 2) % 3]
                candidate = _norm(cx - px, cy - py)
                if candidate < dist[c]:
                    dist[c] = candidate
                    lit[c] = item
                    if pseudo[c] and not emit_all[c]:
                        ic = (j + 2) % 3
                        e = corner_entry[f, ic]
                        psi = np.arctan2(abs(cx * (py - cy) - cy * (px - cx)),
                                         -cx * (px - cx) - cy * (py - cy))
                        if fan_flip[e]:
                            psi = angle[f, ic] - psi
                        in_angle[c] = fan_theta[e] + psi
                    if pseudo[c]:
                        pend_key[n_pend] = candidate
                        pend_item[n_pend] = -(c + 1)
                        n_pend += 1
                g = neighbour[f, j]
                if g < 0:
                    continue
                kg = neighbour_edge[f, j]
                cf[n_children] = g
                ck[n_children] = kg
                cb0[n_children] = 0.0
                cb1[n_children] = length[g, kg]
                csx[n_children] = px if faces[g, kg] == faces[f, j] else length[g, kg] - px
                csy[n_children] = -py
                n_children += 1
        elif item < 0:
            # -------------------------------------------- a vertex emits windows (pseudo-source)
            v = -item - 1
            if key > dist[v]:
                continue  # stale: v was reached by a shorter path since
            events += 1
            sigma = key
            origin = item
            for e in range(vv_start[v], vv_start[v + 1]):
                u = vv_vertex[e]
                candidate = key + vv_length[e]
                if candidate < dist[u]:
                    dist[u] = candidate
                    lit[u] = item
                    in_angle[u] = vv_back_angle[e]
                    if pseudo[u]:
                        pend_key[n_pend] = candidate
                        pend_item[n_pend] = -(u + 1)
                        n_pend += 1
            # a shortest path through v leaves it at least pi from where it came on both sides:
            # only the shadow [alpha + pi, alpha + total - pi] (slack ANGLE_SLACK) is lit
            cone = not emit_all[v] and in_angle[v] >= 0.0
            shadow_lo = 0.0
            width = 0.0
            turn = total[v]
            if cone:
                if turn - 2.0 * np.pi <= FLAT_ANGLE:
                    continue  # flat (an edge's midpoint): geodesics pass straight by it
                shadow_lo = in_angle[v] + np.pi - ANGLE_SLACK
                width = turn - 2.0 * np.pi + 2.0 * ANGLE_SLACK
            for e in range(vf_start[v], vf_start[v + 1]):
                f = vf_face[e]
                i = vf_corner[e]
                j = (i + 1) % 3  # the edge opposite v
                g = neighbour[f, j]
                if g < 0:
                    continue
                kg = neighbour_edge[f, j]
                lg = length[g, kg]
                ax = apex_x[f, j]
                if faces[g, kg] != faces[f, j]:
                    ax = lg - ax
                ay = apex_y[f, j]
                x0 = 0.0
                x1 = lg
                if cone:
                    gamma = angle[f, i]
                    t = (shadow_lo - fan_theta[e]) % turn
                    p0 = max(0.0, t)
                    p1 = min(gamma, t + width)
                    q1 = min(gamma, t - turn + width)
                    if q1 >= 0.0:
                        if p0 > p1:
                            p0 = 0.0
                            p1 = q1
                        else:
                            p0 = 0.0
                    if p0 > p1:
                        continue
                    # directions p0, p1 from the ray v -> fan start vertex, traced to the edge
                    start = faces[f, (i + 2) % 3] if fan_flip[e] else faces[f, j]
                    xs = 0.0 if faces[g, kg] == start else lg
                    xo = lg - xs
                    d0x = xs - ax
                    d1x = xo - ax
                    sign = 1.0 if d0x * ay - ay * d1x > 0.0 else -1.0
                    for end in range(2):
                        phi = p0 if end == 0 else p1
                        if phi <= 0.0:
                            x = xs
                        elif phi >= gamma:
                            x = xo
                        else:
                            cp = np.cos(phi)
                            sp = sign * np.sin(phi)
                            dx = d0x * cp - ay * sp
                            dy = ay * cp + d0x * sp
                            x = ax + dx * ay / dy
                        if end == 0:
                            x0 = x
                        else:
                            x1 = x
                    if x0 > x1:
                        x0, x1 = x1, x0
                    x0 = min(max(x0, 0.0), lg)
                    x1 = min(max(x1, 0.0), lg)
                cf[n_children] = g
                ck[n_children] = kg
                cb0[n_children] = x0
                cb1[n_children] = x1
                csx[n_children] = ax
                csy[n_children] = -ay
                n_children += 1
        else:
            # ---------------------------------------------------------------- propagate a window
            slot = item
            fk = int(pool[slot, FACE_EDGE])
            if fk < 0:
                continue  # propagated already (a guard: a window is in one list, once)
            pool[slot, FACE_EDGE] = -1 - fk  # propagated: out of the merge test's reach
            origin = item
            b0 = pool[slot, B0]
            b1 = pool[slot, B1]
            sx = pool[slot, SX]
            sy = pool[slot, SY]
            sigma = pool[slot, SIG]
            f = np.int64(np.uint64(fk) // np.uint64(3))  # fk >= 0: no floor-division fixup
            k = fk - 3 * f
            c = faces[f, _prev3(k)]
            ln = length[f, k]
            cx = apex_x[f, k]
            cy = apex_y[f, k]
            propagated += 1
            # where the ray from S through the opposite vertex crosses the window's edge
            xc = sx + (cx - sx) * (-sy) / (cy - sy)
            slack = VERTEX_SLACK * ln
            if b0 - slack <= xc <= b1 + slack:
                candidate = sigma + _norm(cx - sx, cy - sy)
                if candidate < dist[c]:
                    dist[c] = candidate
                    lit[c] = slot
                    if pseudo[c] and not emit_all[c]:
                        # the fan angle of the direction c -> S: from the ray c -> a when the
                        # fan turns from a to b at c, else from the ray c -> b
                        ic = (k + 2) % 3
                        e = corner_entry[f, ic]
                        psi = np.arctan2(abs(cx * (sy - cy) - cy * (sx - cx)),
                                         -cx * (sx - cx) - cy * (sy - cy))
                        if fan_flip[e]:
                            psi = angle[f, ic] - psi
                        in_angle[c] = fan_theta[e] + psi
                    if pseudo[c]:
                        pend_key[n_pend] = candidate
                        pend_item[n_pend] = -(c + 1)
                        n_pend += 1
            if fk != frame_fk:
                frame_fk = fk
                for side in range(2):
                    j = _prev3(k) if side == 0 else _next3(k)
                    tx = ln if side == 0 else 0.0  # the vertex off the child's edge (b, a)
                    g = neighbour[f, j]
                    frame_g[side] = g
                    if g < 0:
                        continue
                    kg = neighbour_edge[f, j]
                    frame_kg[side] = kg
                    # the child's frame: origin at g's first vertex of the edge, x along it
                    end_x = 0.0 if side == 0 else ln  # the edge's end other than c
                    if faces[g, kg] == c:
                        px = cx
                        py = cy
                        qx = end_x
                        qy = 0.0
                    else:
                        px = end_x
                        py = 0.0
                        qx = cx
                        qy = cy
                    el = _norm(qx - px, qy - py)
                    ux = (qx - px) / el
                    uy = (qy - py) / el
                    nx = -uy
                    ny = ux
                    if (tx - px) * nx + (0.0 - py) * ny > 0.0:  # the parent face below the axis
                        nx = -nx
                        ny = -ny
                    frame[side, 0] = length[g, kg]
                    frame[side, 1] = px
                    frame[side, 2] = py
                    frame[side, 3] = ux
                    frame[side, 4] = uy
                    frame[side, 5] = nx
                    frame[side, 6] = ny
                    frame[side, 7] = (cx - px) * ux + (cy - py) * uy  # c on the child's edge
            # [b0, min(b1, xc)] lights edge a-c (local edge k+2 of f), [max(b0, xc), b1] edge
            # c-b (local edge k+1); in f's frame a is (0, 0), b (ln, 0), c (cx, cy)
            for side in range(2):
                if side == 0:
                    lo = b0
                    hi = min(b1, xc)
                else:
                    lo = max(b0, xc)
                    hi = b1
                if hi - lo <= MIN_WIDTH * ln:
                    continue
                g = frame_g[side]
                if g < 0:
                    continue
                kg = frame_kg[side]
                lg = frame[side, 0]
                px = frame[side, 1]
                py = frame[side, 2]
                ux = frame[side, 3]
                uy = frame[side, 4]
                nx = frame[side, 5]
                ny = frame[side, 6]
                xc_new = frame[side, 7]
                nsx = (sx - px) * ux + (sy - py) * uy
                nsy = (sx - px) * nx + (sy - py) * ny
                # the window's ends, traced from S onto the child's edge
                x0 = 0.0
                x1 = 0.0
                for end in range(2):
                    x = lo if end == 0 else hi
                    if x == xc:
                        xn = xc_new
                    else:
                        qnx = (x - px) * ux + (0.0 - py) * uy
                        qny = (x - px) * nx + (0.0 - py) * ny
                        if qny >= 0.0:
                            xn = qnx  # on the child's edge already (an end at a or b)
                        else:
                            xn = nsx + (qnx - nsx) * (-nsy) / (qny - nsy)
                    if end == 0:
                        x0 = xn
                    else:
                        x1 = xn
                if x0 > x1:
                    x0, x1 = x1, x0
                x0 = min(max(x0, 0.0), lg)
                x1 = min(max(x1, 0.0), lg)
                if x1 - x0 <= MIN_WIDTH * lg:
                    continue
                cf[n_children] = g
                ck[n_children] = kg
                cb0[n_children] = x0
                cb1[n_children] = x1
                csx[n_children] = nsx
                csy[n_children] = nsy
                n_children += 1

        # ---------------------------------------------------- filter the new windows, queue them
        for i in range(n_children):
            g = cf[i]
            kg = ck[i]
            lg = length[g, kg]
            x0 = cb0[i]
            x1 = cb1[i]
            nsx = csx[i]
            nsy = csy[i]
            # beaten, on a part at one of its ends or everywhere, by a window already on the
            # edge (either way: MMP's overlap resolution, one-sided): trim or drop it
            edge = edge_id[g, kg]
            flipped = faces[g, kg] > faces[g, _next3(kg)]
            orient = FLIPPED if flipped else FORWARD
            blk = edge_head[edge]
            top = edge_fill[edge] if blk >= 0 else 0
            merged = False
            beaten = False
            while blk >= 0 and not (merged or beaten):
                base = blk * block
                for r in range(top - 1, -1, -1):  # newest first
                    w = np.uint64(base + r)  # unsigned: no negative-index wraparound code
                    if (merge and pool[w, FACE_EDGE] == 3 * g + kg  # queued (not negative)
                            and abs(pool[w, SX] - nsx) <= MERGE_ATOL
                            and abs(pool[w, SY] - nsy) <= MERGE_ATOL
                            and abs(pool[w, SIG] - sigma) <= MERGE_ATOL
                            and pool[w, B0] <= x1 + MERGE_ATOL
                            and x0 <= pool[w, B1] + MERGE_ATOL):
                        # the same source through the same face (beside a flat vertex's ray),
                        # beside or over a queued window: widen that one
                        old_key = sigma + _segment_distance(nsx, nsy, pool[w, B0], pool[w, B1])
                        pool[w, B0] = min(pool[w, B0], x0)
                        pool[w, B1] = max(pool[w, B1], x1)
                        wkey = sigma + _segment_distance(nsx, nsy, pool[w, B0], pool[w, B1])
                        apex = faces[g, (kg + 2) % 3]  # w is in its list: requeue that
                        if wkey < old_key and wkey < list_key[apex]:
                            list_key[apex] = wkey
                            pend_key[n_pend] = wkey
                            pend_item[n_pend] = apex
                            n_pend += 1
                        merged = True
                        break
                    # the window w in this frame (the edge may run the other way in its face)
                    # (x -> lg - x when it does: the same bits as that subtraction)
                    sw = pool[w, ORIENT] * orient
                    aw = lg * (0.5 - 0.5 * sw)
                    p0 = aw + sw * pool[w, B0]
                    p1 = aw + sw * pool[w, B1]
                    ysx = aw + sw * pool[w, SX]
                    y0 = min(p0, p1)
                    y1 = max(p0, p1)
                    o0 = max(x0, y0)
                    o1 = min(x1, y1)
                    at_left = o0 <= x0
                    at_right = o1 >= x1
                    if o1 > o0 and (at_left or at_right):
                        left, right = _beaten_ends(nsx, nsy, sigma, ysx, pool[w, SY],
                                                   pool[w, SIG], o0, o1, at_left, at_right)
                        if at_left and left > -INF:
                            x0 = left
                        if at_right and right < INF:
                            x1 = right
                        if x1 - x0 <= MIN_WIDTH * lg:
                            beaten = True
                            break
                blk = int(pool[base, NEXT])  # the edge's previous block
                top = block
            if merged:
                stats[5] += 1
                continue
            if x1 - x0 <= MIN_WIDTH * lg:
                stats[4] += 1
                continue
            wkey = sigma + _segment_distance(nsx, nsy, x0, x1)
            # the slot: next in the edge's newest block, or the first of a new block (the
            # windows of an edge sit side by side in the pool, read in one sweep)
            blk = edge_head[edge]
            if blk >= 0 and edge_fill[edge] < block:
                slot = blk * block + edge_fill[edge]
                edge_fill[edge] += 1
            else:
                if used + block > pool.shape[0]:
                    full = True  # run again with a bigger pool
                    break
                slot = used
                used += block
                pool[slot, NEXT] = blk
                edge_head[edge] = n_blocks  # slot // block, without the division
                n_blocks += 1
                edge_fill[edge] = 1
            pool[slot, B0] = x0
            pool[slot, B1] = x1
            pool[slot, SX] = nsx
            pool[slot, SY] = nsy
            pool[slot, SIG] = sigma
            pool[slot, ORIENT] = orient
            pool[slot, FACE_EDGE] = 3 * g + kg
            parent[slot] = origin
            created += 1
            apex = faces[g, _prev3(kg)]  # into the list of the vertex it faces
            wnext[slot] = list_head[apex]
            list_head[apex] = slot
            if wkey < list_key[apex]:
                list_key[apex] = wkey
                pend_key[n_pend] = wkey
                pend_item[n_pend] = apex
                n_pend += 1

    if full or heap_full:
        # out of room: the caller runs the solve again with the buffer that filled doubled
        stats[6] = 1 if full else 2
        return
    # what is not final when the march stopped early is not reached
    for i in range(n):
        if dist[i] > max_distance or (stopped and dist[i] > key):
            dist[i] = INF
    stats[0] = created
    stats[1] = propagated
    stats[2] = events
    stats[3] = used
    stats[7] = pops


@njit(cache=True, nogil=True)
def done_face_edge(code):
    """``3 * face + edge`` from a pool row's ``FACE_EDGE`` (negative, ``-1 - that``, once the
    window is propagated)."""
    fk = int(code)
    return fk if fk >= 0 else -1 - fk


@njit(cache=True, nogil=True)
def _frame_position(faces, length, apex_x, apex_y, f, k, vertex):
    """The position of ``vertex`` (of face ``f``) in the frame of local edge ``k`` of ``f``."""
    if faces[f, k] == vertex:
        return 0.0, 0.0
    if faces[f, (k + 1) % 3] == vertex:
        return length[f, k], 0.0
    return apex_x[f, k], apex_y[f, k]


@njit(cache=True, nogil=True)
def _append(path, count, x, y, z):
    last = count - 1
    if count > 0 and path[last, 0] == x and path[last, 1] == y and path[last, 2] == z:
        return path, count
    if count == path.shape[0]:
        bigger = np.empty((2 * count, 3))
        bigger[:count] = path
        path = bigger
    path[count, 0] = x
    path[count, 1] = y
    path[count, 2] = z
    return path, count + 1


@njit(cache=True, nogil=True)
def trace_windows(faces, length, apex_x, apex_y, vertices, lit, pool, parent, point_face,
                  point_bary, target):
    """The shortest path from vertex ``target`` back to its source, from what
    :func:`exact_distance` left (``lit``, the pool and the windows' origins): ``(p, 3)``."""
    path = np.empty((64, 3))
    count = 0
    cur = target
    path, count = _append(path, count, vertices[cur, 0], vertices[cur, 1], vertices[cur, 2])
    steps = 0
    limit = 4 * (pool.shape[0] + vertices.shape[0]) + 16
    while steps < limit:
        steps += 1
        code = lit[cur]
        if code < 0:
            u = -code - 1
            if u == cur:
                break  # a source
            path, count = _append(path, count, vertices[u, 0], vertices[u, 1], vertices[u, 2])
            cur = u
            continue
        if code >= POINT_BASE:
            p = code - POINT_BASE
            f = point_face[p]
            x = 0.0
            y = 0.0
            z = 0.0
            for i in range(3):
                x += point_bary[p, i] * vertices[faces[f, i], 0]
                y += point_bary[p, i] * vertices[faces[f, i], 1]
                z += point_bary[p, i] * vertices[faces[f, i], 2]
            path, count = _append(path, count, x, y, z)
            break
        # lit by a window's ray: follow it back across the edges to the pseudo-source
        w = code
        fk = done_face_edge(pool[w, FACE_EDGE])
        f = fk // 3
        k = fk - 3 * f
        qx, qy = _frame_position(faces, length, apex_x, apex_y, f, k, cur)
        while steps < limit:
            steps += 1
            sx = pool[w, SX]
            sy = pool[w, SY]
            ln = length[f, k]
            x = qx if qy == sy else qx + (sx - qx) * qy / (qy - sy)
            x = min(max(x, 0.0), ln)
            t = x / ln
            a = faces[f, k]
            b = faces[f, (k + 1) % 3]
            path, count = _append(
                path, count, vertices[a, 0] + t * (vertices[b, 0] - vertices[a, 0]),
                vertices[a, 1] + t * (vertices[b, 1] - vertices[a, 1]),
                vertices[a, 2] + t * (vertices[b, 2] - vertices[a, 2]))
            origin = parent[w]
            if origin >= 0 and origin < POINT_BASE:
                fk = done_face_edge(pool[origin, FACE_EDGE])
                fp = fk // 3
                kp = fk - 3 * fp
                ax, ay = _frame_position(faces, length, apex_x, apex_y, fp, kp, a)
                bx, by = _frame_position(faces, length, apex_x, apex_y, fp, kp, b)
                qx = ax + t * (bx - ax)
                qy = ay + t * (by - ay)
                w = origin
                f = fp
                k = kp
                continue
            if origin >= POINT_BASE:
                cur = -1
                lit_point = origin
            else:
                cur = -origin - 1
                lit_point = -1
                path, count = _append(path, count, vertices[cur, 0], vertices[cur, 1],
                                      vertices[cur, 2])
            break
        if cur < 0:
            p = lit_point - POINT_BASE
            f = point_face[p]
            x = 0.0
            y = 0.0
            z = 0.0
            for i in range(3):
                x += point_bary[p, i] * vertices[faces[f, i], 0]
                y += point_bary[p, i] * vertices[faces[f, i], 1]
                z += point_bary[p, i] * vertices[faces[f, i], 2]
            path, count = _append(path, count, x, y, z)
            break
    return path[:count].copy()
