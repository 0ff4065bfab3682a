"""numba kernels of the path tracing on travel-time grids (private; ``fmm.paths`` checks input).

Positions are (row, col) in index units (cell ``(i, j)`` is the point ``(i, j)``); gradients are
physical (divided by the spacing). A cell with ``T = inf`` is never interpolated from nor entered.
"""

import numpy as np
from numba import njit

INF = np.inf

#: status codes returned by :func:`trace`
REACHED, LOCAL_MINIMUM, OUT_OF_STEPS = 0, 1, 2


@njit(cache=True, nogil=True)
def _cell_gradient(T, i, j, h0, h1):
    """Finite-difference gradient of ``T`` at cell (i, j): central where both neighbours are
    finite, one-sided where one is (ignoring walls and the grid edge), 0 along an axis with none."""
    n_rows, n_cols = T.shape
    t = T[i, j]
    up = T[i - 1, j] if i > 0 else INF
    down = T[i + 1, j] if i < n_rows - 1 else INF
    left = T[i, j - 1] if j > 0 else INF
    right = T[i, j + 1] if j < n_cols - 1 else INF
    return _axis_difference(up, t, down, h0), _axis_difference(left, t, right, h1)


@njit(cache=True, nogil=True)
def _axis_difference(back, centre, front, h):
    """Derivative along one axis: central, one-sided beside an ``inf`` neighbour, 0 between two."""
    if back < INF and front < INF:
        return (front - back) / (2.0 * h)
    if front < INF:
        return (front - centre) / h
    if back < INF:
        return (centre - back) / h
    return 0.0


@njit(cache=True, nogil=True)
def _corners(T, r, c):
    """The 4 cells around position (r, c) and their bilinear weights (0 for an inf cell),
    renormalised over the finite ones; total weight 0 when all four are inf."""
    n_rows, n_cols = T.shape
    i0 = min(max(int(np.floor(r)), 0), n_rows - 1)
    j0 = min(max(int(np.floor(c)), 0), n_cols - 1)
    i1 = min(i0 + 1, n_rows - 1)
    j1 = min(j0 + 1, n_cols - 1)
    fr = min(max(r - i0, 0.0), 1.0)
    fc = min(max(c - j0, 0.0), 1.0)
    rows = (i0, i0, i1, i1)
    cols = (j0, j1, j0, j1)
    # a tuple, not an array: no allocation, and no array machinery to compile
    weights = (0.0 if T[i0, j0] == INF else (1 - fr) * (1 - fc),
               0.0 if T[i0, j1] == INF else (1 - fr) * fc,
               0.0 if T[i1, j0] == INF else fr * (1 - fc),
               0.0 if T[i1, j1] == INF else fr * fc)
    total = weights[0] + weights[1] + weights[2] + weights[3]
    return rows, cols, weights, total


@njit(cache=True, nogil=True)
def interpolate_time(T, r, c):
    """Bilinear ``T`` at (r, c) over the finite corner cells; inf if none is finite."""
    rows, cols, weights, total = _corners(T, r, c)
    if total <= 0.0:
        return INF
    value = 0.0
    for k in range(4):
        if weights[k] > 0.0:
            value += weights[k] * T[rows[k], cols[k]]
    return value / total


@njit(cache=True, nogil=True)
def _descent_direction(T, r, c, h0, h1):
    """Unit physical direction of ``-grad T`` at (r, c) (bilinear of cell gradients); ok flag."""
    rows, cols, weights, total = _corners(T, r, c)
    g0 = 0.0
    g1 = 0.0
    for k in range(4):
        if weights[k] > 0.0:
            a, b = _cell_gradient(T, rows[k], cols[k], h0, h1)
            g0 += weights[k] * a
            g1 += weights[k] * b
    squared = g0 * g0 + g1 * g1
    if not 1e-300 < squared < 1e300:
        # T of an extreme scale (beyond about 1e+-150 per cell): the squares would overflow or
        # underflow, so normalise first (the direction does not depend on the scale)
        scale = max(abs(g0), abs(g1))
        if scale > 0.0 and scale < INF:
            g0 /= scale
            g1 /= scale
            squared = g0 * g0 + g1 * g1
    norm = np.sqrt(squared)
    if total <= 0.0 or not norm > 0.0:
        return 0.0, 0.0, False
    return -g0 / norm, -g1 / norm, True


@njit(cache=True, nogil=True)
def _enterable(T, r, c):
    """Position inside the grid whose nearest cell is finite."""
    n_rows, n_cols = T.shape
    if not (0.0 <= r <= n_rows - 1 and 0.0 <= c <= n_cols - 1):
        return False
    return T[int(np.floor(r + 0.5)), int(np.floor(c + 0.5))] < INF


@njit(cache=True, nogil=True)
def _n_pieces(dr, dc):
    """Pieces of at most a quarter cell that :func:`path_cost` cuts a segment into."""
    return max(1, int(np.ceil(4.0 * max(abs(dr), abs(dc)))))


@njit(cache=True, nogil=True)
def _segment_clear(T, r0, c0, r1, c1):
    """The end point and every sample point :func:`path_cost` takes on the segment lie on
    finite cells inside the grid (so a traced path has a finite cost)."""
    if not _enterable(T, r1, c1):
        return False
    dr = r1 - r0
    dc = c1 - c0
    pieces = _n_pieces(dr, dc)
    for p in range(pieces):
        s = (p + 0.5) / pieces
        if not _enterable(T, r0 + s * dr, c0 + s * dc):
            return False
    return True


@njit(cache=True, nogil=True)
def _source_near(T, r, c):
    """A cell with ``T = 0`` within one cell (Chebyshev) of the nearest cell of (r, c), the
    nearest such; (-1, -1) if none."""
    n_rows, n_cols = T.shape
    i = int(np.floor(r + 0.5))
    j = int(np.floor(c + 0.5))
    best_i, best_j, best_d = -1, -1, INF
    for a in range(max(i - 1, 0), min(i + 2, n_rows)):
        for b in range(max(j - 1, 0), min(j + 2, n_cols)):
            if T[a, b] == 0.0:
                d = (a - r) ** 2 + (b - c) ** 2
                if d < best_d:
                    best_i, best_j, best_d = a, b, d
    return best_i, best_j


@njit(cache=True, nogil=True)
def _appended(path, m, r, c, cap):
    """``path`` (``m`` points used) with ``(r, c)`` at row ``m``, grown first if it is full:
    doubled, but to at most ``cap`` rows (the most a descent can use). Called with float
    positions and an int64 ``m`` everywhere: one compiled signature."""
    if m == path.shape[0]:
        grown = np.empty((max(min(2 * m, cap), m + 1), 2))
        for k in range(m):  # plain loops: a slice copy compiles numba's generic array machinery
            grown[k, 0] = path[k, 0]
            grown[k, 1] = path[k, 1]
        path = grown
    path[m, 0] = r
    path[m, 1] = c
    return path


@njit(cache=True, nogil=True)
def trace(T, start_r, start_c, h0, h1, step, max_steps):
    """Descend ``T`` from (start_r, start_c) to a cell with ``T = 0``.

    Heun (RK2) steps along the unit direction of ``-grad T``, of physical length
    ``step * min(h0, h1)``. A step is kept only if it lands on a finite cell and lowers the
    interpolated ``T`` and its segment stays on finite cells. A step blocked by a wall first tries
    to slide along it (one axis only); a step that fails is halved (3 times), and then the path
    jumps to the centre of the lowest cell around that it can reach in a straight line, lowering
    ``T`` strictly. Returns ``(path (m, 2), status)``, ``m <= max_steps + 1``.
    """
    cap = max_steps + 1
    path = np.empty((min(1024, cap), 2))  # rows from m on are never read
    path[0, 0] = start_r
    path[0, 1] = start_c
    m = np.int64(1)  # not the literal 1: _appended compiles for int64 only
    r = start_r
    c = start_c
    t_here = interpolate_time(T, r, c)
    length = step * min(h0, h1)
    status = OUT_OF_STEPS
    for _ in range(max_steps):
        si, sj = _source_near(T, r, c)
        if si >= 0:
            if si != r or sj != c:
                path = _appended(path, m, float(si), float(sj), cap)
                m += 1
            status = REACHED
            break
        moved = False
        d0, d1, ok = _descent_direction(T, r, c, h0, h1)
        scale = 1.0
        for _attempt in range(4 if ok else 0):
            s = length * scale
            mid_r = r + s * d0 / h0
            mid_c = c + s * d1 / h1
            e0, e1 = d0, d1
            if _enterable(T, mid_r, mid_c):
                e0, e1, ok2 = _descent_direction(T, mid_r, mid_c, h0, h1)
                if not ok2:
                    e0, e1 = d0, d1
            new_r = r + 0.5 * s * (d0 + e0) / h0
            new_c = c + 0.5 * s * (d1 + e1) / h1
            if _segment_clear(T, r, c, new_r, new_c):
                t_new = interpolate_time(T, new_r, new_c)
                if t_new < t_here:
                    r, c, t_here = new_r, new_c, t_new
                    moved = True
                    break
            elif _attempt == 0:
                # blocked by a wall: slide along it, moving along one axis only
                best_r, best_c, best_t = r, c, t_here
                for axis in range(2):
                    slide_r = r + (length * np.sign(d0) / h0 if axis == 0 else 0.0)
                    slide_c = c + (length * np.sign(d1) / h1 if axis == 1 else 0.0)
                    if (slide_r != r or slide_c != c) and _segment_clear(T, r, c, slide_r, slide_c):
                        t_slide = interpolate_time(T, slide_r, slide_c)
                        if t_slide < best_t:
                            best_r, best_c, best_t = slide_r, slide_c, t_slide
                if best_t < t_here:
                    r, c, t_here = best_r, best_c, best_t
                    moved = True
                    break
            scale *= 0.5
        if not moved:
            # discrete descent onto the centre of the lowest cell around, lowering T strictly
            n_rows, n_cols = T.shape
            i = int(np.floor(r + 0.5))
            j = int(np.floor(c + 0.5))
            best_i, best_j, best_t = -1, -1, t_here
            for a in range(max(i - 1, 0), min(i + 2, n_rows)):
                for b in range(max(j - 1, 0), min(j + 2, n_cols)):
                    if T[a, b] < best_t and _segment_clear(T, r, c, float(a), float(b)):
                        best_i, best_j, best_t = a, b, T[a, b]
            if best_i < 0:
                # no clear lower cell (a diagonal pinch between walls): the lowest 4-neighbour of
                # the nearest cell, always reachable along the axis, even if T rises a little
                best_i, best_j, best_t = i, j, T[i, j]
                for a, b in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
                    if 0 <= a < n_rows and 0 <= b < n_cols and T[a, b] < best_t:
                        best_i, best_j, best_t = a, b, T[a, b]
                if best_i == i and best_j == j:
                    status = LOCAL_MINIMUM
                    break
            r, c, t_here = float(best_i), float(best_j), best_t
        path = _appended(path, m, r, c, cap)
        m += 1
    out = np.empty((m, 2))
    for k in range(m):
        out[k, 0] = path[k, 0]
        out[k, 1] = path[k, 1]
    return out, status


@njit(cache=True, nogil=True)
def path_cost(path, cost, h0, h1):
    """``sum cost * ds`` along the polyline: each segment cut into pieces of at most 1/4 cell,
    midpoint rule with the cost of the nearest cell."""
    total = 0.0
    for k in range(path.shape[0] - 1):
        dr = path[k + 1, 0] - path[k, 0]
        dc = path[k + 1, 1] - path[k, 1]
        length = np.hypot(dr * h0, dc * h1)  # no overflow of the squares at extreme spacings
        if length == 0.0:
            continue
        pieces = _n_pieces(dr, dc)
        for p in range(pieces):
            s = (p + 0.5) / pieces
            i = int(np.floor(path[k, 0] + s * dr + 0.5))
            j = int(np.floor(path[k, 1] + s * dc + 0.5))
            total += cost[i, j] * length / pieces
    return total
