"""Small meshes for the spectral tests, built here so the tests say what they contain."""

import numpy as np


def right_triangle():
    """Legs 1 along x and y: angles 90° at vertex 0, 45° at 1 and 2."""
    return np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]])


def unit_square():
    """Two triangles of the unit square sharing the diagonal 1-3."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    return v, np.array([[0, 1, 3], [1, 2, 3]])


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def bumpy_sphere(v, amplitude=0.08):
    """An icosphere pushed radially by a smooth asymmetric bump: no repeated eigenvalues."""
    x, y, z = v.T
    # a generic cubic: no reflection or rotation of the icosphere leaves it unchanged
    bump = x + 0.35 * y + 0.6 * y * y + 0.3 * x * z + 0.45 * z**3 + 0.25 * x * y * y
    radius = 1.0 + amplitude * bump
    return v * radius[:, None]
