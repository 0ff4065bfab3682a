"""The fast march on a triangle mesh's update table, and the loops of many marches (private
numba kernels; the table is built by ``fmm._mesh_table``, the checked API is ``fmm.MeshMarcher``).

The triangle update is the point-source ("virtual source") update: the source is placed at the
intersection S of the circles of radius T_p around p and T_o around o on the far side of po, and
T_q = |S - q| when the segment S-q crosses the edge po (the causality condition), otherwise the
edge (Dijkstra) updates T_p + |pq| and T_o + |oq| are used. With exact T_p, T_o this is exact on
any flat unfolding, which is why the 1-ring and 2-ring of a source come out exact; the planar-wave
update of Kimmel and Sethian is its limit for a far source.
"""

import numpy as np
from numba import njit

from ._prefetch import prefetch as _prefetch


@njit(cache=True, nogil=True, inline="always")
def _prefetch_block(ptr, pairs, records, p):
    """Prefetch the table of vertex ``p``: the cache lines of its first 16 pairs and 15 layouts
    (5 and 3 cache lines; a vertex has 12 on average), a fixed count without a loop to
    mispredict.

    The march asks for a vertex's block of the update table when the front first reaches it,
    long before it is accepted: a table that starts cold in cache (another program ran in
    between) then streams in while other vertices are processed instead of stalling at each
    block; the front's blocks (a few hundred) fit in L2. The partners' layouts sit in the blocks
    of p's neighbours, prefetched with them. A prefetch past the end of an array is harmless
    (prefetches never fault).
    """
    r = ptr[p]
    _prefetch(pairs, r)
    _prefetch(pairs, r + 3)
    _prefetch(pairs, r + 6)
    _prefetch(pairs, r + 9)
    _prefetch(pairs, r + 12)
    _prefetch(records, r)
    _prefetch(records, r + 5)
    _prefetch(records, r + 10)


# A heap specialised for this kernel: a 4-ary indexed min-heap (``pos[node]`` its
# slot, -1 when not in the heap; a push inserts or decreases the key). Four children halve the
# tree depth of the binary heap, and the pop picks the least child by a branch-free tournament.
# Decrease-key instead of pushing copies: a lazy heap pops every stale copy too, this one pops
# each vertex once, and no popped vertex is ever accepted already. Capacity: the front (grown by
# the march when needed, see heap_capacity). Tested against heapq in tests/fmm/test_mesh_heap.py.
# Slots are unsigned (uint64): numba then emits no negative-index wraparound on the heap's loads
# and stores.
# The pop's sift-down works on the keys' int64 bit patterns (see ``_pop``; pushes store floats).
# Why not the grid's heap (fmm/_heap.py), measured: a vertex has no record to hold its slot (so a
# ``pos`` array), 4 children beat 8 here (8-ary 1.01-1.04x slower, docs/library/mesh.md), the
# tournament in unsigned slot arithmetic saves 2-6% of a march over the signed one of
# fmm/_heap.py, and this file is hashed by the matrix cache key (fmm.mesh._kernel_identity),
# which does not read fmm/_heap.py.


_ONE = np.uint64(1)
_TWO = np.uint64(2)
_THREE = np.uint64(3)
_FOUR = np.uint64(4)


@njit(cache=True, nogil=True)
def _push(keys, nodes, pos, size, node, key):
    """Insert ``node`` with ``key``, or lower its key if queued (never raise it); returns the
    size."""
    slot = np.uint64(pos[node])
    if pos[node] < 0:
        slot = np.uint64(size)
        size += 1
    while slot > 0:
        parent = (slot - _ONE) >> _TWO
        if keys[parent] <= key:
            break
        keys[slot] = keys[parent]
        moved = np.uint64(nodes[parent])
        nodes[slot] = moved
        pos[moved] = slot
        slot = parent
    keys[slot] = key
    nodes[slot] = node
    pos[node] = slot
    return size


@njit(cache=True, nogil=True, inline="always")
def _least_of_four(keys, first):
    """``(index, key)`` of the least of ``keys[first : first + 4]`` (``first`` unsigned), by a
    tournament of selects: whether one key beats another is unpredictable."""
    k0 = keys[first]
    k1 = keys[first + _ONE]
    k2 = keys[first + _TWO]
    k3 = keys[first + _THREE]
    low = first + _ONE if k1 < k0 else first
    low_key = min(k0, k1)
    high = first + _THREE if k3 < k2 else first + _TWO
    high_key = min(k2, k3)
    return (high, high_key) if high_key < low_key else (low, low_key)


@njit(cache=True, nogil=True, inline="always")
def _least_of_rest(keys, first, size):
    """``(index, key)`` of the least of ``keys[first:size]`` (a partial block, ``first < size``)."""
    best = first
    best_key = keys[first]
    for other in range(first + _ONE, size):
        if keys[other] < best_key:
            best_key = keys[other]
            best = other
    return best, best_key


@njit(cache=True, nogil=True)
def _pop(bits, nodes, pos, size):
    """Remove the root (the caller has read its node and key) from a heap of ``size > 0`` items;
    returns the new size.

    ``bits`` is the heap's keys viewed as int64 (``keys.view(np.int64)``): keys are distances
    >= 0, whose IEEE-754 bit patterns order as int64 exactly as the values do, so the sift-down
    compares and selects integers (one-cycle operations on its critical path; the same pops in
    the same order).
    """
    pos[np.uint64(nodes[0])] = -1
    size -= 1
    if size == 0:
        return size
    end = np.uint64(size)
    last_key = bits[end]
    last_node = np.uint64(nodes[end])
    slot = np.uint64(0)
    while True:
        child = _FOUR * slot + _ONE
        if child >= end:
            break
        if child + _THREE < end:
            best, best_key = _least_of_four(bits, child)
        else:
            best, best_key = _least_of_rest(bits, child, end)
        if best_key >= last_key:
            break
        bits[slot] = best_key
        moved = np.uint64(nodes[best])
        nodes[slot] = moved
        pos[moved] = slot
        slot = best
    bits[slot] = last_key
    nodes[slot] = last_node
    pos[last_node] = slot
    return size


@njit(cache=True, nogil=True, inline="always")
def _two_point(t_p, t_o, length, qx, qy):
    """Point-source update of the target q = (qx, qy), qy < 0, from the bases p = (0, 0) and
    o = (length, 0) at distances t_p, t_o; inf when acausal: no real source
    (|t_p - t_o| > l), or the segment from it to the target misses the base edge. ``t_o = inf``
    gives inf, never NaN. Branch-free: the causality outcome is unpredictable.
    """
    x = 0.5 * ((t_p - t_o) * (t_p + t_o) / length + length)
    y2 = (t_p - x) * (t_p + x)
    y = np.sqrt(max(y2, 0.0))
    # The segment meets the base line at x + (qx - x) y / (y - qy), y - qy > 0; it must lie in
    # [0, l]. Multiplied by (y - qy) to avoid the division.
    crossing = qx * y - x * qy
    through = np.sqrt((x - qx) * (x - qx) + (y - qy) * (y - qy))
    causal = (y2 >= 0.0) & (crossing >= 0.0) & (crossing <= length * (y - qy))
    return through if causal else np.inf


def heap_capacity(table):
    """The heap's first capacity (plain Python: the callers allocate the heap): the front of a
    one-source march, which is what the heap holds, not the mesh (a band a ring or two wide:
    at most 0.5-2 % of the vertices on the ladder's meshes, docs/library/mesh.md), so 8 sqrt(n)
    items, at least 256, at most n. A march whose front outgrows it grows it (:func:`_grown`)."""
    n = table[0].shape[0] - 1
    return int(min(n, max(256, 8 * int(np.sqrt(n)))))


@njit(cache=True, nogil=True)
def _grown(keys, nodes, size):
    """The heap's storage doubled, its first ``size`` items kept (loops, not slice copies: less
    array code to compile); returns ``(keys, bits, nodes)``, ``bits`` the keys viewed as int64."""
    capacity = max(2 * keys.shape[0], 16)
    new_keys = np.empty(capacity)
    new_nodes = np.empty(capacity, nodes.dtype)
    for i in range(size):
        new_keys[i] = keys[i]
        new_nodes[i] = nodes[i]
    return new_keys, new_keys.view(np.int64), new_nodes


#: How :func:`_front` ended: the heap empty, stopped (max_distance, stop_at), or the heap full.
_EMPTY, _STOPPED, _NO_ROOM = 0, 1, 2


@njit(cache=True, nogil=True)
def _front(table, cost, weighted, max_distance, limit, label, goal, goals_left, dist, keys, bits,
           nodes, state, size, n_accepted, most, candidate, open_pair, better, useful_slot):
    """The march's loop (see :func:`march`) until the heap is empty, the march stops, or the heap
    has less room than a vertex may need; returns ``(size, n_accepted, goals_left, how)``, ``how``
    one of ``_EMPTY``, ``_STOPPED``, ``_NO_ROOM`` (then :func:`march` grows the heap and calls
    again: the heap's arrays are never reassigned inside this loop, which keeps it as fast as
    with a fixed heap)."""
    ptr, pairs, records = table
    use_limit = limit.shape[0] > 0
    several = label.shape[0] > 0
    room = keys.shape[0] - most  # a vertex pushes at most one target a pair
    while size > 0:
        if size > room:
            return size, n_accepted, goals_left, _NO_ROOM
        p = np.uint64(nodes[0])  # unsigned: no wraparound on the indexing by p below
        t_p = keys[0]
        size = _pop(bits, nodes, state, size)
        # the next root's block asked for now, a vertex ahead (0.87-0.91x the march at 655k
        # vertices, FAUST 0.98-1.02x, docs/library/mesh.md Session 12): the block prefetched at
        # its push has fallen out of L2 when the front holds thousands of vertices
        if size > 0:
            _prefetch_block(ptr, pairs, records, np.uint64(nodes[0]))
        if t_p > max_distance:
            return size, n_accepted, goals_left, _STOPPED
        # accepted from source `label`: -2 - label (a base of the same source reads it as `mine`)
        mine = np.int32(-2) - label[p] if several else np.int32(-2)
        state[p] = mine
        n_accepted += 1
        if use_limit:
            if t_p >= limit[p]:
                continue
            limit[p] = t_p
        if goals_left > 0 and goal[p]:
            goals_left -= 1
            if goals_left == 0:
                return size, n_accepted, goals_left, _STOPPED
        # The pairs with an open target, and their records (2 r: record r, from p as its first
        # base; 2 r + 1: its partner, from p as its second) whose other base is accepted from the
        # same source; a pair's candidate sits at its offset in the vertex's block, so the list
        # needs no pair index beside it, and the candidates are reset to inf only where used.
        start = np.uint64(ptr[p])
        stop = np.uint64(ptr[p + _ONE])
        n_useful = np.uint64(0)
        n_open = np.uint64(0)
        for r in range(start, stop):
            pair = pairs[r]
            is_open = state[np.uint64(pair.target)] >= -1
            open_pair[n_open] = r
            ok0 = state[np.uint64(pair.first)] == mine
            ok1 = state[np.uint64(pair.second)] == mine
            slot = (r - start) << _ONE
            useful_slot[n_useful] = slot
            n_useful += np.uint64(is_open & ok0)
            useful_slot[n_useful] = slot | _ONE
            n_useful += np.uint64(is_open & ok1)
            n_open += np.uint64(is_open)
        for k in range(n_useful):
            code = np.uint64(useful_slot[k])
            side = code & _ONE
            own = start + (code >> _ONE)
            pair = pairs[own]
            # the layout (own or the partner's) and the other base by the side, by arithmetic,
            # not a branch (the sides alternate unpredictably), exact both ways
            partner = np.uint64(pair.partner)
            j = own + (partner - own) * side
            o = np.uint64(pair.first) + (np.uint64(pair.second) - np.uint64(pair.first)) * side
            flip = np.float64(side)
            record = records[j]
            base = np.float64(record.base)
            qx = np.float64(record.qx)
            qx = flip * base + (1.0 - 2.0 * flip) * qx
            qy = np.float64(record.qy)
            if weighted:
                q = np.uint64(pairs[start + (code >> _ONE)].target)
                slowness = (cost[p] + cost[o] + cost[q]) / 3.0
                through = slowness * _two_point(t_p / slowness, dist[o] / slowness, base, qx, qy)
            else:
                through = _two_point(t_p, dist[o], base, qx, qy)
            i = code >> _ONE
            candidate[i] = min(candidate[i], through)
        # Lower the targets branch-free, listing those improved, then push them: the test
        # "improved?" is unpredictable, a branch on it is often wrong. A target in two pairs
        # is pushed twice, the second time with its key unchanged (a no-op).
        n_better = np.uint64(0)
        for i in range(n_open):
            r = np.uint64(open_pair[i])
            pair = pairs[r]
            q = np.uint64(pair.target)
            edge = np.float64(pair.length)
            if weighted:
                edge *= 0.5 * (cost[p] + cost[q])
            value = min(t_p + edge, candidate[r - start])
            candidate[r - start] = np.inf
            before = dist[q]
            dist[q] = min(value, before)
            better[n_better] = q
            n_better += np.uint64(value < before)
        for k in range(n_better):
            q = np.uint64(better[k])
            _prefetch_block(ptr, pairs, records, q)  # needed soon if first reached (cheap if not)
            if several:
                label[q] = label[p]
            size = _push(keys, nodes, state, size, q, dist[q])
    return size, n_accepted, goals_left, _EMPTY


@njit(cache=True, nogil=True)
def march(table, cost, weighted, sources, max_distance, stop_at, limit, dist, keys, bits, nodes,
          state, rank, scale, out):
    """Fast marching from ``sources`` (distance 0); fills ``dist`` ((n,), any values on entry) in
    place.

    ``keys``, ``nodes`` are the heap's storage, any capacity (``heap_capacity(table)`` items at
    first; a march whose front outgrows them doubles them, see :func:`_grown`), and ``bits`` is
    ``keys.view(np.int64)`` (for the pop's sift-down, see :func:`_pop`). ``state`` ((n + 1,)
    int32) is a work array, any values on entry, reused by the callers (at 655k vertices a
    march's fresh arrays cost some 2,600 page faults): a vertex's heap slot while queued (the
    heap's ``pos``), -1 before it is reached, ``-2 - label`` once accepted, ``label`` the index
    of the source whose front reached it (0 with one source).

    ``cost`` is the per-vertex slowness, read only when ``weighted``. The march stops past
    ``max_distance`` or once every vertex of ``stop_at`` (may be empty) is accepted. With
    ``limit`` non-empty (farthest point sampling) an accepted vertex is expanded only when its
    value is below ``limit`` there, which it then lowers: the others stay bases for the triangle
    updates of their expanded neighbours, but the front stops there. Vertices not accepted end
    as inf. Returns ``(accepted, keys, bits, nodes)``: the number of accepted vertices and the
    heap's storage (the arrays passed, or their grown copies, for the caller to keep). With
    ``out`` non-empty ((n,) float64) the result is also written there in the mesh's labels,
    ``out[i] = scale * dist[rank[i]]`` (one pass here instead of numpy's gather and product in
    the caller).

    With several sources each vertex remembers the source whose front reached it, and triangle
    updates combine only bases of the same source: a point source fitted to distances from two
    different sources is meaningless (and undercuts the true distance near their bisector).

    Indices are unsigned in the loops (numba then emits no negative-index wraparound) and the
    weighted and unweighted updates are separate loops: the flags are tested once a vertex.
    """
    ptr = table[0]
    most = 0
    for p in range(ptr.shape[0] - 1):
        most = max(most, ptr[p + 1] - ptr[p])
    candidate = np.empty(most)  # inf between vertices: reset where used, below
    for i in range(most):
        candidate[i] = np.inf
    open_pair = np.empty(most, np.uint32)
    better = np.empty(most, np.uint32)
    useful_slot = np.empty(2 * most, np.uint32)  # 2 * (pair - start) + side
    n = dist.shape[0]
    for i in range(n):  # a loop: a slice assignment compiles numba's broadcasting code
        dist[i] = np.inf
    # state[i]: the heap slot while queued (>= 0), -1 before (and while just popped), -2 - label
    # once accepted; one more vertex, never reached: the other base of the edge-only pairs
    for i in range(n + 1):  # loops, not np.full / np.zeros: numba's fill code compiles per dtype
        state[i] = -1
    several = sources.shape[0] > 1
    label = np.empty(n + 1 if several else 0, np.int32)  # set at each push
    size = np.int64(0)
    for i in range(sources.shape[0]):
        s = sources[i]
        if dist[s] > 0.0:
            dist[s] = 0.0
            if several:
                label[s] = i
            if size == keys.shape[0]:
                keys, bits, nodes = _grown(keys, nodes, size)
            # uint64, as below: one compiled _push
            size = _push(keys, nodes, state, size, np.uint64(s), 0.0)
    goal = np.empty(n if stop_at.shape[0] > 0 else 0, np.bool_)
    for i in range(goal.shape[0]):
        goal[i] = False
    goals_left = 0
    for s in stop_at:
        if not goal[s]:
            goal[s] = True
            goals_left += 1
    n_accepted = 0
    while True:
        size, n_accepted, goals_left, how = _front(
            table, cost, weighted, max_distance, limit, label, goal, goals_left, dist, keys, bits,
            nodes, state, size, n_accepted, most, candidate, open_pair, better,
            useful_slot)
        if how != _NO_ROOM:
            break
        keys, bits, nodes = _grown(keys, nodes, size)
    stopped = how == _STOPPED
    # stopped by max_distance or stop_at: the vertices still queued (or just popped) are not reached
    if stopped:
        for i in range(n):
            if state[i] >= -1:
                dist[i] = np.inf
    if out.shape[0] > 0:
        for i in range(n):
            out[i] = dist[rank[i]] * scale
    return n_accepted, keys, bits, nodes


@njit(cache=True, nogil=True)
def march_rows(table, rank, cost, weighted, sources, out, scale, stop, keys, bits, nodes, state):
    """One full march per source: ``out[r, i]`` = ``scale`` times the distance from ``sources[r]``
    to vertex ``i``. Returns the number of rows filled: it stops early once ``stop[0]`` is set
    (by another thread: an interrupt), checked before each march.

    ``sources`` and ``out`` are in the mesh's labels, ``cost`` in the table's (see ``rank``);
    ``keys``, ``bits``, ``nodes``, ``state``: heap and work storage as for :func:`march` (a heap
    grown by a march is kept for the next rows of this call).
    """
    n = out.shape[1]
    dist = np.empty(n)
    one = np.empty(1, np.int64)
    none = np.empty(0, np.int64)
    no_limit = np.empty(0)
    for r in range(sources.shape[0]):
        if stop[0]:
            return r
        one[0] = rank[sources[r]]
        _, keys, bits, nodes = march(table, cost, weighted, one, np.inf, none, no_limit, dist,
                                     keys, bits, nodes, state, rank, 1.0, no_limit)
        for i in range(n):
            out[r, i] = dist[rank[i]] * scale
    return sources.shape[0]


@njit(cache=True, nogil=True)
def farthest_points(table, rank, cost, weighted, eligible, points, radius, limit, chosen, begin,
                    end, keys, bits, nodes, state):
    """Farthest point sampling, one early-stopping march a point, for points ``begin .. end - 1``.

    ``points[begin]`` is set on entry; the call marches from each point in turn, lowering the
    running minimum ``limit`` (in the table's labels, inf at first) and marking ``chosen``, and
    writes the next point ``points[j + 1]`` and ``radius[j + 1]``, its running minimum distance
    when chosen (the caller sets ``radius[0] = inf``; inf too for the first point of each further
    connected component). ``eligible`` ((n,) bool, the vertices that may be chosen) and the points
    are in the mesh's labels, ``cost`` in the table's (see ``rank``); ties go to the smallest
    vertex index. ``keys``, ``bits``, ``nodes``, ``state``: heap and work storage as for
    :func:`march`.
    """
    n = eligible.shape[0]
    n_points = points.shape[0]
    dist = np.empty(n)
    one = np.empty(1, np.int64)
    none = np.empty(0, np.int64)
    none_f = np.empty(0)
    for j in range(begin, end):
        p = points[j]
        chosen[p] = True
        one[0] = rank[p]
        _, keys, bits, nodes = march(table, cost, weighted, one, np.inf, none, limit, dist, keys,
                                     bits, nodes, state, rank, 1.0, none_f)
        if j + 1 == n_points:
            break
        best = -1.0
        nxt = -1
        for i in range(n):
            if eligible[i] and not chosen[i] and limit[rank[i]] > best:
                best = limit[rank[i]]
                nxt = i
        points[j + 1] = nxt
        radius[j + 1] = best


#: Rows and columns of the blocks :func:`symmetrize_in_place` averages at a time.
SYMMETRIZE_BLOCK = 64


@njit(cache=True, nogil=True)
def symmetrize_in_place(matrix, first, last):
    """``matrix <- (matrix + matrix.T) / 2`` for a square C-ordered array, in cache-sized blocks:
    the pairs ``(i, j)``, ``i < j``, of the block rows ``first .. last - 1`` (rows
    ``SYMMETRIZE_BLOCK * first`` on). Disjoint block-row ranges touch disjoint pairs, so several
    threads may each take one."""
    n = matrix.shape[0]
    block = SYMMETRIZE_BLOCK
    for i0 in range(block * first, min(block * last, n), block):
        i1 = min(i0 + block, n)
        for j0 in range(i0, n, block):
            j1 = min(j0 + block, n)
            for i in range(i0, i1):
                for j in range(max(j0, i + 1), j1):
                    mean = 0.5 * (matrix[i, j] + matrix[j, i])
                    matrix[i, j] = mean
                    matrix[j, i] = mean


@njit(cache=True, nogil=True)
def symmetrize_columns_in_place(matrix, columns, first):
    """Average the ``(k, k)`` block ``B = matrix[:, columns]`` with its transpose, in place.

    ``first[i]`` is the first row with the same column as row ``i`` (rows of one source are
    equal): pairs of distinct sources are averaged once, then repeated rows copy their first.
    Equal to ``matrix[:, columns] = 0.5 * (B + B.T)``, without the two ``(k, k)`` temporaries.
    """
    k = columns.shape[0]
    for i in range(k):
        if first[i] != i:
            continue
        for j in range(i + 1, k):
            if first[j] != j:
                continue
            mean = 0.5 * (matrix[i, columns[j]] + matrix[j, columns[i]])
            matrix[i, columns[j]] = mean
            matrix[j, columns[i]] = mean
    for i in range(k):
        if first[i] != i:
            for j in range(matrix.shape[1]):  # a loop, not a slice copy: no shape-check code
                matrix[i, j] = matrix[first[i], j]
