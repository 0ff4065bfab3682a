"""Weighted Eikonal equation ``|grad T| = cost`` and minimal paths on 3-D grids (volumes).

The 3-D counterparts of :func:`fmm.grid.travel_time` and :mod:`fmm.paths`, with the same
arguments, conventions and errors; ``fmm.travel_time`` and the path functions dispatch here for
3-D input.
"""

import numbers

import numpy as np

from meshgeo import is_real_dtype

from . import _path_kernels, _volume_kernels
from .grid import (FACTORED_MAX_COST_RATIO, FACTORED_RADIUS_FRACTION, FACTORED_RADIUS_MIN_CELLS,
                   _check_cost_values)

PAD = _volume_kernels.PAD

#: bytes of working memory per cell of the volume (padded records D: 16, output T: 8); with
#: several point sources at order 2 add 4 (int32 ball of each cell), with ``stop_at`` add 1
BYTES_PER_CELL = 24


# ------------------------------------------------------------------------------------- checks
def _as_cost_array(cost):
    """``cost`` as a 3-D float64 array; its values are checked by ``_check_cost_values``."""
    cost = np.asarray(cost)
    if not is_real_dtype(cost.dtype):
        raise TypeError(f"`cost` must be a real array; got dtype {cost.dtype} "
                        "(use cost.astype(float))")
    if cost.ndim != 3:
        raise ValueError(f"`cost` must be a 3-D array; got {cost.ndim} dimension(s), shape {cost.shape}")
    if cost.size == 0:
        raise ValueError(f"`cost` must not be empty; got shape {cost.shape}")
    return np.ascontiguousarray(cost, dtype=np.float64)


def _as_cost(cost):
    """``cost`` as a 3-D float64 array of values > 0 (``inf`` allowed), else a clear error."""
    cost = _as_cost_array(cost)
    nan = np.isnan(cost)
    _check_cost_values(int(nan.sum()), np.min(cost, where=~nan, initial=np.inf))
    return cost


def _as_spacing(spacing):
    """``spacing`` as three floats > 0 (a scalar is repeated)."""
    values = np.asarray(spacing)
    if not is_real_dtype(values.dtype):
        raise TypeError(f"`spacing` must be a real number or one value per axis (3); got {spacing!r}")
    if values.ndim == 0:
        values = np.repeat(values, 3)
    if values.shape != (3,):
        raise ValueError(f"`spacing` must be a scalar or one value per axis (3 for a volume); "
                         f"got shape {values.shape}")
    values = values.astype(np.float64)
    if not (np.isfinite(values).all() and (values > 0).all()):
        raise ValueError(f"`spacing` must be finite and > 0; got {tuple(values)}")
    return float(values[0]), float(values[1]), float(values[2])


def as_cells(cells, shape, name):
    """(k, 3) int64 array of distinct cells from a triple, a (k, 3) array or a boolean mask."""
    array = np.asarray(cells)
    if array.dtype == bool:
        if array.shape != tuple(shape):
            raise ValueError(f"`{name}` as a boolean mask must have the grid's shape {tuple(shape)}; "
                             f"got {array.shape}")
        return np.argwhere(array).astype(np.int64)
    if not np.issubdtype(array.dtype, np.integer):
        raise TypeError(f"`{name}` must be integer (i, j, k) indices or a boolean mask; "
                        f"got dtype {array.dtype}")
    if array.ndim == 1 and array.shape[0] == 3:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"`{name}` must be an (i, j, k) triple, a (k, 3) array or a boolean mask; "
                         f"got shape {array.shape}")
    array = array.astype(np.int64)
    outside = ((array < 0) | (array >= np.asarray(shape))).any(axis=1)
    if outside.any():
        bad = tuple(int(v) for v in array[np.argmax(outside)])
        raise ValueError(f"`{name}` must lie inside the grid of shape {tuple(shape)}; "
                         f"found cell {bad} ({int(outside.sum())} outside)")
    return np.unique(array, axis=0)


def _padded_index(cells, shape):
    """Raveled indices in the padded volume of (k, 3) cells."""
    w1 = shape[1] + 2 * PAD
    w2 = shape[2] + 2 * PAD
    return np.ascontiguousarray(((cells[:, 0] + PAD) * w1 + cells[:, 1] + PAD) * w2 + cells[:, 2] + PAD,
                                dtype=np.int64)


def _point_sources(source_cells):
    """Rows of ``source_cells`` with no other source among their 26 neighbours."""
    if len(source_cells) == 1:
        return source_cells
    low = source_cells.min(axis=0)
    local = source_cells - low + 1  # in a box around the sources, with a one-cell margin
    mask = np.zeros(tuple(local.max(axis=0) + 2), dtype=bool)
    mask[local[:, 0], local[:, 1], local[:, 2]] = True
    count = np.zeros(len(source_cells), dtype=np.int64)
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if da or db or dc:
                    count += mask[local[:, 0] + da, local[:, 1] + db, local[:, 2] + dc]
    return source_cells[count == 0]


# --------------------------------------------------------------------------------- travel time
def travel_time_volume(cost, sources, *, spacing=1.0, order=2, stop_at=None):
    """First-arrival travel time ``T`` with ``|grad T| = cost`` and ``T = 0`` on the sources, in 3-D.

    Parameters
    ----------
    cost : (n0, n1, n2) array_like of float
        Slowness (the reciprocal of the speed), > 0. ``np.inf`` marks walls: cells the front never
        enters.
    sources : (3,) int triple, (k, 3) int array, or (n0, n1, n2) bool array
        Source cells as (i, j, k) indices (numpy's order), or a mask. Not on walls.
    spacing : float or (3,) float, optional
        Grid spacing, or one spacing per axis. Default 1.
    order : {1, 2}, optional
        1: the standard first-order upwind scheme over the three axes. 2 (default): the
        one-sided second-order stencil along each axis that has two accepted upwind cells, first
        order otherwise, with a locally factored update around point sources (see Notes).
    stop_at : (3,) int triple, (k, 3) int array, or bool array, optional
        Cells at which to stop: the march ends as soon as all of them are accepted. Cells that the
        front never reaches do not stop it.

    Returns
    -------
    T : (n0, n1, n2) float64 array
        Travel times in the units of ``cost * spacing``. ``inf`` on walls, on cells that cannot be
        reached and, with ``stop_at``, on the cells not accepted when the march stopped.

    Raises
    ------
    TypeError
        ``cost`` is not real, ``sources``/``stop_at`` are not integer indices or a mask,
        ``spacing`` is not numeric, ``order`` is not an int.
    ValueError
        ``cost`` is not 3-D, empty, has NaN or values <= 0; a source lies outside the grid or on a
        wall, or there is none; ``spacing`` is not > 0 and finite or has the wrong length; ``order``
        is not 1 or 2.

    Notes
    -----
    Cells are points ``(i h0, j h1, k h2)``; the update of a cell uses its accepted
    6-neighbours only, so walls stay ``inf`` and block the front.

    ``order=1`` is the update of eikonalfm's ``fast_marching(1 / cost, source, spacing, 1)``: the
    quadratic over the axes with an accepted neighbour, dropping the axis of the largest
    neighbour value while the discriminant is negative (equal to eikonalfm to rounding; error
    ``O(h log 1/h)`` near a point source).

    ``order=2`` treats point sources as the 2-D :func:`fmm.grid.travel_time` does: inside a ball
    of a fixed physical radius (:data:`fmm.grid.FACTORED_RADIUS_FRACTION` of the smallest extent,
    at least :data:`fmm.grid.FACTORED_RADIUS_MIN_CELLS` cells) around each isolated point source
    ``s`` the unknown is ``u = T - cost[s] |x - s|``, with the exact gradient of the reference;
    the ball excludes walls, cells whose cost differs from ``cost[s]`` by more than
    :data:`fmm.grid.FACTORED_MAX_COST_RATIO`, and reaches at most half-way to another source. A
    source with another source among its 26 neighbours is not a point source. Where the factored
    quadratic has no causal root the plain update is used. The plain update takes the axes in
    increasing order of their upwind values while the root exceeds the next one (causal, never
    NaN). Where the two neighbours along an axis tie, the smaller value over both side choices is
    taken, so the result does not depend on the rounding of equal times. Order 2 is not monotone.

    Observed convergence (uniform cost, centre point source, ``[0, 1]^3`` at N = 50, 100, 200):
    mean error order 2.0 at order 2, 0.9 at order 1 (``tests/fmm/test_volume_oracles.py``).

    Memory: :data:`BYTES_PER_CELL` = 24 bytes per cell (a 16-byte record per padded cell and the
    float64 result), plus 4 per cell with several point sources at order 2 and 1 with
    ``stop_at``, plus the heap (the front only), plus a float64 copy of ``cost`` if it is not
    float64 C-contiguous. Measured: 25.0 bytes per cell on 200^3, 24.5 on 400^3 (1.5 GB).

    Cost: ``O(n log n)`` for ``n`` cells.

    Examples
    --------
    >>> import numpy as np
    >>> from fmm.volume import travel_time_volume
    >>> T = travel_time_volume(np.ones((5, 5, 5)), (2, 2, 2), order=1)
    >>> float(T[2, 2, 4])
    2.0
    """
    cost = _as_cost_array(cost)  # values are checked while the records are filled
    spacing = _as_spacing(spacing)
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise TypeError(f"`order` must be the int 1 or 2; got {order!r}")
    if order not in (1, 2):
        raise ValueError(f"`order` must be 1 or 2; got {order}")
    shape = cost.shape
    source_cells = as_cells(sources, shape, "sources")
    if source_cells.shape[0] == 0:
        raise ValueError("`sources` must hold at least one cell; got none")
    on_wall = np.isinf(cost[source_cells[:, 0], source_cells[:, 1], source_cells[:, 2]])
    if on_wall.any():
        bad = tuple(int(v) for v in source_cells[np.argmax(on_wall)])
        raise ValueError(f"`sources` must not lie on walls (cost inf); found source {bad} on a wall")
    padded_shape = tuple(n + 2 * PAD for n in shape)
    s1 = padded_shape[2]
    s0 = padded_shape[1] * s1
    n_padded = padded_shape[0] * s0
    n_stop = 0
    stop_flag = np.zeros(1, dtype=np.int8)
    if stop_at is not None:
        stop_cells = as_cells(stop_at, shape, "stop_at")
        if stop_cells.shape[0] == 0:
            raise ValueError("`stop_at` must hold at least one cell (or be None); got none")
        stop_cells = stop_cells[np.isfinite(cost[stop_cells[:, 0], stop_cells[:, 1], stop_cells[:, 2]])]
        n_stop = stop_cells.shape[0]
        stop_flag = np.zeros(n_padded, dtype=np.int8)
        stop_flag[_padded_index(stop_cells, shape)] = 1

    D = np.empty((n_padded, 2))
    n_nan, low = _volume_kernels.fill_records(D, cost)
    _check_cost_values(n_nan, low)
    ball_of = np.full(1, -1, dtype=np.int32)
    points = np.zeros((0, 3), dtype=np.int64)
    if order == 2:
        points = _point_sources(source_cells)
        if len(points) > 1:
            ball_of = np.full(n_padded, -1, dtype=np.int32)
        radius = max(FACTORED_RADIUS_FRACTION * min(n * h for n, h in zip(shape, spacing)),
                     FACTORED_RADIUS_MIN_CELLS * min(spacing))
        _volume_kernels.mark_balls(D, shape, s0, s1, source_cells, np.ascontiguousarray(points),
                                   radius, FACTORED_MAX_COST_RATIO, *spacing, ball_of)
    ball_c0 = np.abs(D[_padded_index(points, shape), _volume_kernels.COST])
    ball = [np.ascontiguousarray(points[:, axis] + PAD, dtype=np.float64) for axis in range(3)]
    _volume_kernels.MARCH[order](D, s0, s1, *spacing, _padded_index(source_cells, shape), ball_of,
                          ball[0], ball[1], ball[2], ball_c0, stop_flag, n_stop)
    del ball_of, stop_flag
    T = np.empty(shape)  # read_times writes inf on cells never accepted
    _volume_kernels.read_times(D, T)
    return T


# -------------------------------------------------------------------------------------- paths
def _as_times(T):
    T = np.asarray(T)
    if not is_real_dtype(T.dtype):
        raise TypeError(f"`T` must be a real array; got dtype {T.dtype}")
    if T.ndim != 3:
        raise ValueError(f"`T` must be a 3-D array; got {T.ndim} dimension(s), shape {T.shape}")
    T = np.ascontiguousarray(T, dtype=np.float64)
    if np.isnan(T).any():
        raise ValueError(f"`T` must not contain NaN; found {int(np.isnan(T).sum())} NaN cell(s)")
    if (T < 0).any():
        raise ValueError(f"`T` must be >= 0 (a travel-time map); found minimum {T.min()}")
    if not (T == 0).any():
        raise ValueError("`T` has no source cell (no cell with T == 0); pass a travel-time map")
    return T


def _as_path(path):
    path = np.asarray(path)
    if not is_real_dtype(path.dtype):
        raise TypeError(f"`path` must be a real (m, 3) array; got dtype {path.dtype}")
    if path.ndim != 2 or path.shape[1] != 3:
        raise ValueError(f"`path` must be an (m, 3) array of (i, j, k) positions; got shape {path.shape}")
    path = np.ascontiguousarray(path, dtype=np.float64)
    if not np.isfinite(path).all():
        raise ValueError("`path` must hold finite positions; found NaN or inf")
    return path


def trace_path_volume(T, start, *, spacing=1.0, step=0.5):
    """Minimal path from ``start`` down the 3-D travel-time map ``T`` to its source.

    Follows ``-grad T`` from ``start`` until within one cell of a cell with ``T = 0``, and ends on
    that cell.

    Parameters
    ----------
    T : (n0, n1, n2) array_like of float
        Travel times, e.g. from :func:`travel_time_volume`: >= 0, 0 on the sources, ``inf`` on
        walls and unreachable cells.
    start : (3,) array_like of float
        Start position (i, j, k) in index units; may lie between cells.
    spacing : float or (3,) float, optional
        The grid spacing ``T`` was computed with (it sets the direction of the gradient).
    step : float, optional
        Step length in units of the smallest spacing (cells, when isotropic). Default 0.5.

    Returns
    -------
    path : (m, 3) float64 array
        Positions (i, j, k) in INDEX units, from ``start`` to the source cell (integers there).
        ``T`` interpolated trilinearly decreases strictly along it, except at a diagonal pinch
        between walls (see Notes).

    Raises
    ------
    TypeError
        ``T``, ``start``, ``spacing`` or ``step`` are not real.
    ValueError
        ``T`` is not 3-D, has NaN or negative values or no zero; ``start`` is outside the grid or
        unreachable (its nearest cell has ``T = inf``); ``step`` is not in (0, 1]; the descent
        ends in a local minimum of ``T`` that is not a source or does not arrive (``T`` is then not
        a travel-time map).

    Notes
    -----
    The 2-D method (:func:`fmm.paths.trace_path`) one dimension up: cell gradients by central
    differences (one-sided beside ``inf``), interpolated trilinearly over the finite ones of the
    8 surrounding cells; Heun (RK2) steps along the unit descent direction, each kept only if
    its segment stays on finite cells and ``T`` decreases; a blocked step slides along one axis,
    a failing one is halved up to three times and then replaced by a jump to the lowest of the
    26 cells around, which strictly lowers ``T``; where no such cell can be reached in a straight
    line that stays off walls (a diagonal pinch between wall cells, more common in 3-D than in
    2-D) the path steps to the lowest 6-neighbour of its nearest cell, where ``T`` may rise once,
    by less than one cell's cost, and then descends strictly from cell centre to cell centre.
    The final snap onto the source (within one cell) is also taken only along a clear segment.
    At most ``2 * n_cells / step + 100`` steps, so
    the function always terminates.

    Examples
    --------
    >>> import numpy as np
    >>> from fmm.volume import travel_time_volume, trace_path_volume
    >>> T = travel_time_volume(np.ones((12, 12, 12)), (0, 0, 0))
    >>> trace_path_volume(T, (9, 9, 9))[-1].tolist()
    [0.0, 0.0, 0.0]
    """
    T = _as_times(T)
    h0, h1, h2 = _as_spacing(spacing)
    start = np.asarray(start)
    if not is_real_dtype(start.dtype):
        raise TypeError(f"`start` must be a real (i, j, k) triple; got {start!r}")
    if start.shape != (3,):
        raise ValueError(f"`start` must be an (i, j, k) triple; got shape {start.shape}")
    p = tuple(float(v) for v in start)
    n = T.shape
    if not all(0 <= v <= size - 1 for v, size in zip(p, n)):
        raise ValueError(f"`start` must lie inside the grid [0, {n[0] - 1}] x [0, {n[1] - 1}] x "
                         f"[0, {n[2] - 1}]; got {p}")
    nearest = tuple(int(np.floor(v + 0.5)) for v in p)
    if T[nearest] == np.inf:
        raise ValueError(f"`start` {p} is unreachable: T is inf at its cell {nearest}")
    if isinstance(step, bool) or not isinstance(step, numbers.Real):
        raise TypeError(f"`step` must be a real number; got {step!r}")
    if not 0 < step <= 1:
        raise ValueError(f"`step` must be in (0, 1] (cells); got {step}")
    max_steps = int(2 * T.size / step) + 100
    path, status = _path_kernels.trace(T, *p, h0, h1, h2, float(step), max_steps, True)
    if status == _path_kernels.LOCAL_MINIMUM:
        cell = tuple(int(np.floor(v + 0.5)) for v in path[-1])
        raise ValueError(f"`T` has a local minimum T = {T[cell]} at cell {cell} that is not a "
                         "source (T = 0); is T a travel-time map?")
    if status == _path_kernels.OUT_OF_STEPS:
        raise ValueError(f"the descent of `T` did not reach a source in {max_steps} steps; "
                         "is T a travel-time map?")
    return path


def path_length_volume(path, spacing=1.0):
    """Euclidean length of a polyline of (i, j, k) index positions.

    Parameters
    ----------
    path : (m, 3) array_like of float
        Positions in index units, as from :func:`trace_path_volume`.
    spacing : float or (3,) float, optional
        Grid spacing per axis.

    Returns
    -------
    length : float
        ``sum |p[k+1] - p[k]|`` in physical units; 0 for a single point.

    Examples
    --------
    >>> from fmm.volume import path_length_volume
    >>> path_length_volume([[0, 0, 0], [1, 2, 2]])
    3.0
    """
    path = _as_path(path)
    h = np.array(_as_spacing(spacing))
    steps = np.diff(path, axis=0) * h
    return float(np.sqrt((steps**2).sum(axis=1)).sum())


def path_cost_volume(path, cost, spacing=1.0):
    """Travel time ``∫ cost ds`` along a polyline of (i, j, k) index positions.

    Parameters
    ----------
    path : (m, 3) array_like of float
        Positions in index units, inside the grid of ``cost``.
    cost : (n0, n1, n2) array_like of float
        Slowness, > 0; ``inf`` on walls (a path through a wall costs ``inf``).
    spacing : float or (3,) float, optional
        Grid spacing per axis.

    Returns
    -------
    total : float
        The integral, with ``cost`` piecewise constant on cells (each position takes the cost of
        its nearest cell) and the midpoint rule on pieces of at most a quarter cell.

    Notes
    -----
    On a path from :func:`trace_path_volume` this approximates ``T[start]``; for a constant cost
    it is ``cost * path_length_volume(path)`` exactly.

    Examples
    --------
    >>> import numpy as np
    >>> from fmm.volume import path_cost_volume
    >>> path_cost_volume([[0, 0, 0], [0, 0, 2]], np.full((1, 1, 3), 2.0))
    4.0
    """
    path = _as_path(path)
    cost = _as_cost(cost)
    h0, h1, h2 = _as_spacing(spacing)
    if path.size:
        low = path.min(axis=0)
        high = path.max(axis=0)
        if not ((low >= -0.5).all() and (high < np.asarray(cost.shape) - 0.5).all()):
            raise ValueError(f"`path` must lie inside the grid of `cost` (shape {cost.shape}); "
                             f"found positions in [{low.tolist()}, {high.tolist()}]")
    return float(_path_kernels.path_cost(path, cost, h0, h1, h2))
