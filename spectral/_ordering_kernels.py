"""Private numba kernels of the nested-dissection ordering (:mod:`spectral._ordering`).

The graph is symmetric, in CSR form (``indptr``, ``indices``), without its diagonal. Every part
of the dissection is a contiguous range ``[a, b)`` of the ordering ``verts``; its vertices carry
the label ``a``, so that a breadth-first search stays inside its part without any copy.
"""

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _bfs(root, part, indptr, indices, label, level, queue):
    """Breadth-first search from ``root`` over the vertices labelled ``part``: fills ``queue``
    (visit order) and ``level``; returns ``(visited, height)`` with ``height`` the last level.
    The caller resets ``level`` of the visited vertices to -1."""
    queue[0] = root
    level[root] = 0
    head = 0
    tail = 1
    while head < tail:
        v = queue[head]
        head += 1
        lv = level[v] + 1
        for p in range(indptr[v], indptr[v + 1]):
            u = indices[p]
            if label[u] == part and level[u] < 0:
                level[u] = lv
                queue[tail] = u
                tail += 1
    return tail, level[queue[tail - 1]]


@njit(cache=True, nogil=True)
def _reset(queue, count, level):
    for t in range(count):
        level[queue[t]] = -1


@njit(cache=True, nogil=True)
def nested_dissection(n, indptr, indices, leaf, dense_degree):
    """Nested dissection by level structures: ``perm`` (n,) int64, ``perm[new] = old``.

    Vertices of more than ``dense_degree`` neighbours (hubs, as AMD's dense rows) are left out
    of the graph and numbered last.

    Each connected part larger than ``leaf`` is cut at the middle level of a breadth-first level
    structure rooted at a pseudo-peripheral vertex (George and Liu's automatic nested
    dissection); of that level only the vertices with a neighbour in the next level are kept in
    the separator, which is numbered after both halves. Parts of at most ``leaf`` vertices keep
    their breadth-first order.
    """
    verts = np.empty(n, dtype=np.int64)
    label = np.zeros(n, dtype=np.int64)
    n_sparse = 0
    for v in range(n):
        if indptr[v + 1] - indptr[v] <= dense_degree:
            verts[n_sparse] = v
            n_sparse += 1
    hub = n_sparse
    for v in range(n):
        if indptr[v + 1] - indptr[v] > dense_degree:
            verts[hub] = v
            label[v] = -1
            hub += 1
    level = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    scratch = np.empty(n, dtype=np.int64)
    counts = np.zeros(n + 1, dtype=np.int64)
    stack_a = np.empty(n + 1, dtype=np.int64)
    stack_b = np.empty(n + 1, dtype=np.int64)
    top = 0
    if n_sparse > 0:
        stack_a[0] = 0
        stack_b[0] = n_sparse
        top = 1
    while top > 0:
        top -= 1
        a = stack_a[top]
        b = stack_b[top]
        size = b - a
        # the component of the part's first vertex
        visited, height = _bfs(verts[a], a, indptr, indices, label, level, queue)
        if visited < size:
            # a disconnected part: its first component, then the rest, as two parts
            w = 0
            for t in range(a, b):
                v = verts[t]
                if level[v] < 0:
                    scratch[w] = v
                    w += 1
            for t in range(visited):
                verts[a + t] = queue[t]
            for t in range(w):
                v = scratch[t]
                verts[a + visited + t] = v
                label[v] = a + visited
            _reset(queue, visited, level)
            if visited > leaf:
                stack_a[top] = a
                stack_b[top] = a + visited
                top += 1
            if w > leaf:
                stack_a[top] = a + visited
                stack_b[top] = b
                top += 1
            else:  # a small remainder may still be disconnected: harmless for a leaf
                pass
            continue
        if size <= leaf or height < 2:
            for t in range(visited):
                verts[a + t] = queue[t]
            _reset(queue, visited, level)
            continue
        # pseudo-peripheral root: restart from a vertex of least degree in the last level while
        # the height grows
        for _ in range(6):
            best = -1
            best_degree = n + 1
            for t in range(visited - 1, -1, -1):
                v = queue[t]
                if level[v] != height:
                    break
                degree = indptr[v + 1] - indptr[v]
                if degree < best_degree:
                    best_degree = degree
                    best = v
            _reset(queue, visited, level)
            visited, new_height = _bfs(best, a, indptr, indices, label, level, queue)
            if new_height <= height:
                height = new_height
                break
            height = new_height
        # level sizes; the cut level holds the median vertex
        for h in range(height + 1):
            counts[h] = 0
        for t in range(visited):
            counts[level[queue[t]]] += 1
        below = 0
        cut = 1
        for h in range(height + 1):
            if below + counts[h] > size // 2:
                cut = h
                break
            below += counts[h]
        cut = min(max(cut, 1), height - 1)
        # lower: levels < cut and cut-level vertices without an upper neighbour; upper: > cut
        n_low = 0
        n_sep = 0
        for t in range(visited):
            v = queue[t]
            lv = level[v]
            if lv < cut:
                verts[a + n_low] = v
                n_low += 1
            elif lv == cut:
                upper_neighbour = False
                for p in range(indptr[v], indptr[v + 1]):
                    u = indices[p]
                    if label[u] == a and level[u] == cut + 1:
                        upper_neighbour = True
                        break
                if upper_neighbour:
                    scratch[n_sep] = v
                    n_sep += 1
                else:
                    verts[a + n_low] = v
                    n_low += 1
        n_up = 0
        for t in range(visited):
            v = queue[t]
            if level[v] > cut:
                verts[a + n_low + n_up] = v
                label[v] = a + n_low
                n_up += 1
        for t in range(n_sep):
            v = scratch[t]
            verts[b - n_sep + t] = v
            label[v] = -1
        _reset(queue, visited, level)
        if n_low > leaf:
            stack_a[top] = a
            stack_b[top] = a + n_low
            top += 1
        if n_up > leaf:
            stack_a[top] = a + n_low
            stack_b[top] = a + n_low + n_up
            top += 1
    return verts
