"""Private numba kernels of :mod:`meshgeo.mds`: spherical MDS's stress and gradient, and
great-circle distances, a row of pairs at a time, so that no ``(n, n)`` temporary is made (the
NumPy forms held about ten of them: 90 bytes a pair of points in the ``mds`` command).

No checks here: ``U`` is C-contiguous ``(n, 3)`` float64 of unit rows, ``D`` C-contiguous
``(n, n)`` float64, symmetric with a zero diagonal (the wrapper's checks). Rows are independent
(``prange``); sums over all pairs are made from per-row sums in row order, so the result does not
depend on the number of threads.
"""

import numpy as np
from numba import njit, prange

#: a pair's sine is floored here in the gradient (the numerator vanishes with it)
SINE_FLOOR = 1e-12


@njit(cache=True, nogil=True, inline="always")
def _angle(U, i, j):
    """cos and angle of unit rows ``i`` and ``j``, the cosine clipped to [-1, 1]."""
    c = U[i, 0] * U[j, 0] + U[i, 1] * U[j, 1] + U[i, 2] * U[j, 2]
    c = min(max(c, -1.0), 1.0)
    return c, np.arccos(c)


@njit(cache=True, nogil=True, parallel=True)
def radius_sums(U, D):
    """``(Σ θ_ij D_ij, Σ θ_ij²)`` over the ordered pairs ``i ≠ j``: the stress-minimising radius is
    their ratio. A pass of its own: the split form that would give the stress and gradient for any
    radius from one pass (``Σ D/s u_j - R Σ θ/s u_j``) cancels catastrophically at antipodal
    pairs, where ``s`` is floored (a gradient of 0.13 instead of 4e-12 at an exact solution)."""
    n = U.shape[0]
    cross = np.zeros(n)
    square = np.zeros(n)
    for i in prange(n):
        a = 0.0
        b = 0.0
        for j in range(n):
            if j != i:
                theta = _angle(U, i, j)[1]
                a += theta * D[i, j]
                b += theta * theta
        cross[i] = a
        square[i] = b
    return cross.sum(), square.sum()


@njit(cache=True, nogil=True, parallel=True)
def stress_and_gradient(U, D, radius, gradient):
    """Stress ``1/2 Σ_{i≠j} (R θ_ij - D_ij)²`` of unit rows ``U``; writes its gradient in ``U``
    (``(n, 3)``, before the tangent projection) into ``gradient``.

    The gradient of row ``i`` is ``Σ_j w_ij u_j`` with ``w_ij = -R r_ij / max(sin θ_ij,
    SINE_FLOOR)``, ``r_ij = R θ_ij - D_ij`` (``d θ_ij / d u_i = -(u_j - cos θ_ij u_i) /
    sin θ_ij``; the ``u_i`` part is normal to the sphere and removed by the caller's projection).
    """
    n = U.shape[0]
    row_stress = np.zeros(n)
    for i in prange(n):
        s = 0.0
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for j in range(n):
            if j == i:
                continue
            c, theta = _angle(U, i, j)
            r = radius * theta - D[i, j]
            s += r * r
            w = -radius * r / max(np.sqrt(max(1.0 - c * c, 0.0)), SINE_FLOOR)
            g0 += w * U[j, 0]
            g1 += w * U[j, 1]
            g2 += w * U[j, 2]
        row_stress[i] = s
        gradient[i, 0] = g0
        gradient[i, 1] = g1
        gradient[i, 2] = g2
    return 0.5 * row_stress.sum()


@njit(cache=True, nogil=True, parallel=True)
def great_circle(X, radius, out):
    """``out[i, j] = radius * atan2(|x_i × x_j|, <x_i, x_j>)`` for rows of ``X`` (any norms)."""
    n = X.shape[0]
    for i in prange(n):
        for j in range(n):
            ax, ay, az = X[i, 0], X[i, 1], X[i, 2]
            bx, by, bz = X[j, 0], X[j, 1], X[j, 2]
            cx = ay * bz - az * by
            cy = az * bx - ax * bz
            cz = ax * by - ay * bx
            dot = ax * bx + ay * by + az * bz
            out[i, j] = radius * np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)
