"""Private numba kernels of :mod:`meshgeo.mds`: spherical MDS's stress and gradient, and
great-circle distances, a row of pairs at a time, so that no ``(n, n)`` temporary is made (the
NumPy forms held about ten of them).

No checks here: ``U`` is C-contiguous ``(n, 3)`` float64 of unit rows, ``D`` C-contiguous
``(n, n)`` float64, symmetric with a zero diagonal (the wrapper's checks). Each kernel does the
rows ``start:stop`` and writes one result a row, without the GIL, so the wrapper's threads share
the rows (no numba ``parallel``: its default threading layer aborts when two Python threads
launch kernels at once); sums over all pairs are made from the rows' sums in row order, so the
result does not depend on the number of threads.
"""

import numpy as np
from numba import njit

#: a pair's sine is floored here in the gradient (the numerator vanishes with it)
SINE_FLOOR = 1e-12


@njit(cache=True, nogil=True, inline="always")
def _angle(U, i, j):
    """cos and angle of unit rows ``i`` and ``j``, the cosine clipped to [-1, 1]."""
    c = U[i, 0] * U[j, 0] + U[i, 1] * U[j, 1] + U[i, 2] * U[j, 2]
    c = min(max(c, -1.0), 1.0)
    return c, np.arccos(c)


@njit(cache=True, nogil=True)
def radius_sums(U, D, start, stop, cross, square):
    """``cross[i] = Σ_j θ_ij D_ij`` and ``square[i] = Σ_j θ_ij²`` (``j ≠ i``) for the rows
    ``start:stop``: the stress-minimising radius is the ratio of their totals.

    A pass of its own: the split form that would give the stress and gradient for any radius
    from one pass (``Σ D/s u_j - R Σ θ/s u_j``) cancels catastrophically at antipodal pairs,
    where ``s`` is floored (a gradient of 0.13 instead of 4e-12 at an exact solution)."""
    n = U.shape[0]
    for i in range(start, stop):
        a = 0.0
        b = 0.0
        for j in range(n):
            if j != i:
                theta = _angle(U, i, j)[1]
                a += theta * D[i, j]
                b += theta * theta
        cross[i] = a
        square[i] = b


@njit(cache=True, nogil=True)
def stress_and_gradient(U, D, radius, start, stop, row_stress, gradient):
    """For the rows ``start:stop``: ``row_stress[i] = Σ_j (R θ_ij - D_ij)²`` (``j ≠ i``; the
    stress ``1/2 Σ_{i≠j}`` is half their total) and ``gradient[i]``, the row's part of the
    gradient in ``U`` before the tangent projection.

    The gradient of row ``i`` is ``Σ_j w_ij u_j`` with ``w_ij = -R r_ij / max(sin θ_ij,
    SINE_FLOOR)``, ``r_ij = R θ_ij - D_ij`` (``d θ_ij / d u_i = -(u_j - cos θ_ij u_i) /
    sin θ_ij``; the ``u_i`` part is normal to the sphere and removed by the caller's projection).
    """
    n = U.shape[0]
    for i in range(start, stop):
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


@njit(cache=True, nogil=True)
def great_circle(X, radius, start, stop, out):
    """``out[i, j] = radius * atan2(|x_i × x_j|, <x_i, x_j>)`` for the rows ``start:stop`` of
    ``X`` (any norms)."""
    n = X.shape[0]
    for i in range(start, stop):
        for j in range(n):
            ax, ay, az = X[i, 0], X[i, 1], X[i, 2]
            bx, by, bz = X[j, 0], X[j, 1], X[j, 2]
            cx = ay * bz - az * by
            cy = az * bx - ax * bz
            cz = ax * by - ay * bx
            dot = ax * bx + ay * by + az * bz
            out[i, j] = radius * np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), dot)
