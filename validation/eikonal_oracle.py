"""Adapters to the reference grid Eikonal solvers, in our conventions (slowness, walls = inf).

Our ``fmm.travel_time(cost, sources)`` takes a SLOWNESS with ``inf`` walls and any number of
sources. The references differ (see ``shared/notes/oracle_conventions.py``):

- eikonalfm ``fast_marching(c, x_s, dx, order)`` takes a SPEED ``c``, exactly one source as an
  index tuple and a spacing SEQUENCE; a zero speed (our walls) breaks it (NaN or
  ``RuntimeError("Negative discriminant")`` on thick walls), so walls get a tiny speed instead and
  the front marches through them slowly.
- scikit-fmm ``travel_time(phi, speed, dx, order)`` measures from the zero contour of ``phi``;
  a point source is ``phi = -1`` on the cell and ``+1`` elsewhere, which puts the contour half a
  cell away (the source cell gets about 0.354 h, not 0). Walls are masked.

Both adapters return float64 arrays with ``inf`` on walls and unreachable cells.
"""

import numpy as np

#: speed given to wall cells for eikonalfm (1e-150 .. 1e-3 give identical free-space times)
WALL_SPEED = 1e-8


def _spacing_pair(spacing):
    values = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (2,))
    return float(values[0]), float(values[1])


def eikonalfm_travel_time(cost, source, spacing=1.0, order=2, wall_speed=WALL_SPEED):
    """eikonalfm's ``fast_marching`` for a slowness ``cost`` with ``inf`` walls and one source.

    Parameters
    ----------
    cost : (n_rows, n_cols) array_like of float
        Slowness > 0, ``inf`` on walls.
    source : (2,) int
        (row, col) of the single source.
    spacing : float or (2,) float
    order : {1, 2}
    wall_speed : float
        Speed given to walls (eikonalfm fails on speed 0).

    Returns
    -------
    T : (n_rows, n_cols) float64 array
        ``inf`` on walls and on cells whose time passes through a wall (time above half the cost
        of crossing one wall cell, ``min(spacing) / wall_speed / 2``).
    """
    import eikonalfm  # an optional (oracle) dependency: imported where it is called

    cost = np.asarray(cost, dtype=np.float64)
    walls = np.isinf(cost)
    speed = np.where(walls, wall_speed, 1.0 / np.where(walls, 1.0, cost))
    h = _spacing_pair(spacing)
    T = eikonalfm.fast_marching(speed, tuple(int(v) for v in source), h, int(order))
    T = np.asarray(T, dtype=np.float64)
    if walls.any():
        T[walls | (T >= 0.5 * min(h) / wall_speed)] = np.inf
    return T


def skfmm_available():
    """Whether scikit-fmm imports."""
    try:
        import skfmm  # noqa: F401  (optional; only whether it imports is asked)
    except ImportError:
        return False
    return True


def skfmm_travel_time(cost, source, spacing=1.0, order=2):
    """scikit-fmm's ``travel_time`` from a point source, walls masked.

    The source is the zero contour around the source cell, half a cell from its centre, so times
    are offset by about ``0.35 * cost * h`` near the source relative to a point source.

    Returns
    -------
    T : (n_rows, n_cols) float64 array
        ``inf`` on walls and unreachable cells.
    """
    import skfmm  # an optional (oracle) dependency: imported where it is called

    cost = np.asarray(cost, dtype=np.float64)
    walls = np.isinf(cost)
    phi = np.ones(cost.shape)
    phi[tuple(int(v) for v in source)] = -1.0
    if walls.any():
        phi = np.ma.MaskedArray(phi, mask=walls)
    speed = 1.0 / np.where(walls, 1.0, cost)
    h = _spacing_pair(spacing)
    T = skfmm.travel_time(phi, speed, dx=list(h), order=int(order))
    return np.ma.filled(np.ma.asarray(T, dtype=np.float64), np.inf)
