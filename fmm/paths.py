"""Minimal paths on travel-time grids: descent of ``T`` to its source, length and cost of paths."""

import numbers

import numpy as np

from meshgeo import is_real_dtype

from . import _path_kernels
from .grid import _as_cost, _as_spacing

#: Smallest ``step`` of :func:`trace_path`, in cells: shorter steps add nothing (the gradient is a
#: per-cell finite difference) and only multiply the points.
MIN_STEP = 1e-3
#: Most points a traced path may have (16 bytes each: 160 MB), so a descent always ends quickly.
MAX_PATH_POINTS = 10_000_000


def _as_times(T):
    T = np.asarray(T)
    if not is_real_dtype(T.dtype):
        raise TypeError(f"`T` must be a real array; got dtype {T.dtype}")
    if T.ndim != 2:
        raise ValueError(f"`T` must be a 2-D array (or a 3-D volume); got {T.ndim} dimension(s), "
                         f"shape {T.shape}")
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
        raise TypeError(f"`path` must be a real (m, 2) array; got dtype {path.dtype}")
    if path.ndim != 2 or path.shape[1] != 2:
        raise ValueError(f"`path` must be an (m, 2) array of (row, col) positions (or (m, 3) in a volume); "
                         f"got shape {path.shape}")
    path = np.ascontiguousarray(path, dtype=np.float64)
    if not np.isfinite(path).all():
        raise ValueError("`path` must hold finite positions; found NaN or inf")
    return path


def trace_path(T, start, *, spacing=1.0, step=0.5):
    """Minimal path from ``start`` down the travel-time map ``T`` to its source.

    Follows ``-grad T`` from ``start`` until within one cell of a cell with ``T = 0``, and ends on
    that cell.

    Parameters
    ----------
    T : (n_rows, n_cols) array_like of float
        Travel times, e.g. from :func:`fmm.travel_time`: >= 0, 0 on the sources, ``inf`` on walls
        and unreachable cells.
    start : (2,) array_like of float
        Start position (row, col) in index units; may lie between cells.
    spacing : float or (2,) float, optional
        The grid spacing ``T`` was computed with (it sets the direction of the gradient).
    step : float, optional
        Step length in units of the smaller spacing (cells, when isotropic), in
        ``[MIN_STEP, 1]`` (``MIN_STEP = 1e-3``). Default 0.5.

    Returns
    -------
    path : (m, 2) float64 array
        Positions (row, col) in INDEX units, from ``start`` to the source cell (integers there).
        ``T`` interpolated bilinearly decreases strictly along it, except out of a pinch at walls
        (see Notes), where it may rise once by less than a cell's cost.

    Raises
    ------
    TypeError
        ``T``, ``start``, ``spacing`` or ``step`` are not real.
    ValueError
        ``T`` is not 2-D, has NaN or negative values or no zero; ``start`` is outside the grid or
        unreachable (its nearest cell has ``T = inf``); ``step`` is not in ``[MIN_STEP, 1]``; the
        descent ends in a local minimum of ``T`` that is not a source or does not arrive (``T`` is
        then not a travel-time map); the path would need more than ``MAX_PATH_POINTS`` (10**7)
        points (the step is too small for the grid).

    Notes
    -----
    The gradient of each cell is a finite difference: central where both neighbours along an axis
    are finite, one-sided where only one is (so walls, ``inf``, never enter it), 0 along an axis
    with none. The gradient at a position is the bilinear interpolation of the gradients of its
    four surrounding cells, over the finite ones only. Each step is a Heun (RK2) step along the
    unit descent direction; a step that would land on an ``inf`` cell or not lower ``T`` is halved,
    up to three times, and then replaced by a jump to the centre of the lowest of the cells around
    that is reached in a straight line off walls, which strictly lowers ``T``. Where there is none
    (at a wall corner, where the interpolated ``T`` can be below every reachable cell centre) the
    path steps onto the lowest axis neighbour of its nearest cell, and ``T`` may rise there by
    less than that cell's cost; from a cell centre the descent continues strictly. The number
    of steps is bounded by ``min(2 * n_cells / step + 100, MAX_PATH_POINTS)``, so the function
    always terminates, within seconds. Near a source, within one cell, the path snaps onto the
    source cell.

    Examples
    --------
    >>> import numpy as np
    >>> from fmm import travel_time, trace_path
    >>> T = travel_time(np.ones((20, 20)), (0, 0))
    >>> path = trace_path(T, (15, 15))
    >>> path[-1].tolist()
    [0.0, 0.0]
    """
    if np.ndim(T) == 3:  # volumes: fmm.volume (imported here: it builds on this module)
        from .volume import trace_path_volume

        return trace_path_volume(T, start, spacing=spacing, step=step)
    T = _as_times(T)
    h0, h1 = _as_spacing(spacing)
    start = np.asarray(start)
    if not is_real_dtype(start.dtype):
        raise TypeError(f"`start` must be a real (row, col) pair; got {start!r}")
    if start.shape != (2,):
        raise ValueError(f"`start` must be a (row, col) pair; got shape {start.shape}")
    r, c = (float(v) for v in start)
    n_rows, n_cols = T.shape
    if not (0 <= r <= n_rows - 1 and 0 <= c <= n_cols - 1):
        raise ValueError(f"`start` must lie inside the grid [0, {n_rows - 1}] x [0, {n_cols - 1}]; "
                         f"got ({r}, {c})")
    nearest = (int(np.floor(r + 0.5)), int(np.floor(c + 0.5)))
    if T[nearest] == np.inf:
        raise ValueError(f"`start` ({r}, {c}) is unreachable: T is inf at its cell {nearest}")
    if isinstance(step, bool) or not isinstance(step, numbers.Real):
        raise TypeError(f"`step` must be a real number; got {step!r}")
    if not 0 < step <= 1:
        raise ValueError(f"`step` must be in (0, 1] (cells); got {step}")
    if step < MIN_STEP:
        raise ValueError(f"`step` must be at least MIN_STEP = {MIN_STEP} cells (a finer step adds "
                         f"no accuracy and only points); got {step}")
    bound = int(2 * T.size / step) + 100
    max_steps = min(bound, MAX_PATH_POINTS - 1)
    # the grid as one layer of a volume: the kernel of fmm.volume, compiled once for both
    path, status = _path_kernels.trace(T.reshape(T.shape + (1,)), r, c, 0.0, h0, h1, max(h0, h1),
                                       float(step), max_steps, False)
    path = np.ascontiguousarray(path[:, :2])
    if status == _path_kernels.LOCAL_MINIMUM:
        i, j = (int(np.floor(v + 0.5)) for v in path[-1])
        raise ValueError(f"`T` has a local minimum T = {T[i, j]} at cell ({i}, {j}) that is not a "
                         "source (T = 0); is T a travel-time map?")
    if status == _path_kernels.OUT_OF_STEPS and bound > max_steps:
        raise ValueError(f"the descent of `T` reached MAX_PATH_POINTS = {MAX_PATH_POINTS} points "
                         f"without reaching a source: `step` = {step} is too small for this "
                         f"{T.shape[0]} x {T.shape[1]} grid (a descent may need up to {bound} "
                         "points); use a larger step")
    if status == _path_kernels.OUT_OF_STEPS:
        raise ValueError(f"the descent of `T` did not reach a source in {max_steps} steps; "
                         "is T a travel-time map?")
    return path


def path_length(path, spacing=1.0):
    """Euclidean length of a polyline of (row, col) index positions.

    Parameters
    ----------
    path : (m, 2) array_like of float
        Positions (row, col) in index units, as from :func:`trace_path`.
    spacing : float or (2,) float, optional
        Grid spacing (row, col).

    Returns
    -------
    length : float
        ``sum |p[k+1] - p[k]|`` in physical units; 0 for a single point.

    Examples
    --------
    >>> from fmm import path_length
    >>> path_length([[0, 0], [3, 4], [3, 6]], spacing=0.5)
    3.5
    """
    if np.ndim(path) == 2 and np.shape(path)[1] == 3:  # a path in a volume
        from .volume import path_length_volume

        return path_length_volume(path, spacing)
    path = _as_path(path)
    h0, h1 = _as_spacing(spacing)
    steps = np.diff(path, axis=0)
    return float(np.hypot(steps[:, 0] * h0, steps[:, 1] * h1).sum())  # hypot: any spacing


def path_cost(path, cost, spacing=1.0):
    """Travel time ``∫ cost ds`` along a polyline of (row, col) index positions.

    Parameters
    ----------
    path : (m, 2) array_like of float
        Positions (row, col) in index units, inside the grid of ``cost``.
    cost : (n_rows, n_cols) array_like of float
        Slowness, > 0; ``inf`` on walls (a path through a wall costs ``inf``).
    spacing : float or (2,) float, optional
        Grid spacing (row, col).

    Returns
    -------
    total : float
        The integral, with ``cost`` piecewise constant on cells (each position takes the cost of
        its nearest cell) and the midpoint rule on pieces of at most a quarter cell.

    Notes
    -----
    On a path from :func:`trace_path` this approximates ``T[start]``; for a constant cost it is
    ``cost * path_length(path)`` exactly.

    Examples
    --------
    >>> import numpy as np
    >>> from fmm import path_cost
    >>> path_cost([[0, 0], [0, 2]], np.full((3, 3), 2.5))
    5.0
    """
    if np.ndim(cost) == 3:  # a volume
        from .volume import path_cost_volume

        return path_cost_volume(path, cost, spacing)
    path = _as_path(path)
    cost = _as_cost(cost)
    h0, h1 = _as_spacing(spacing)
    n_rows, n_cols = cost.shape
    if path.size and not ((path[:, 0] >= -0.5).all() and (path[:, 0] < n_rows - 0.5).all()
                          and (path[:, 1] >= -0.5).all() and (path[:, 1] < n_cols - 0.5).all()):
        raise ValueError(f"`path` must lie inside the grid of `cost` (shape {cost.shape}); "
                         f"found positions in rows [{path[:, 0].min()}, {path[:, 0].max()}], "
                         f"cols [{path[:, 1].min()}, {path[:, 1].max()}]")
    # as one layer of a volume (the kernel of fmm.volume): the positions (r, c, 0)
    path3 = np.zeros((path.shape[0], 3))
    path3[:, :2] = path
    return float(_path_kernels.path_cost(path3, np.ascontiguousarray(cost).reshape(cost.shape + (1,)),
                                         h0, h1, 1.0))
