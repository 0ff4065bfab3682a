"""libigl adapters for the spectral operators, in OUR conventions (see oracle_conventions.py).

- ``igl.cotmatrix`` is NEGATIVE semi-definite (diagonal < 0, off-diagonals ``+½(cot α + cot β)``);
  :func:`igl_laplacian` returns ``-cotmatrix``, comparable with :func:`spectral.laplacian`.
- ``igl.massmatrix`` takes ``igl.MASSMATRIX_TYPE_BARYCENTRIC`` / ``..._VORONOI``; both diagonal.
- Inputs are converted to float64 / int64 (libigl 2.6 nanobind signatures); outputs are CSR.
"""

import numpy as np
import scipy.sparse as sp

MASS_TYPES = ("barycentric", "voronoi")


def _igl():
    import igl  # imported lazily: libigl is an optional (oracle) dependency

    return igl


def _mesh(v, f):
    return np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64)


def igl_cotmatrix(v, f):
    """libigl's own ``cotmatrix`` (negative semi-definite), as CSR."""
    v, f = _mesh(v, f)
    return sp.csr_matrix(_igl().cotmatrix(v, f))


def igl_laplacian(v, f):
    """``-igl.cotmatrix(v, f)``: the positive semi-definite ``L = D − W`` of :mod:`spectral`."""
    return -igl_cotmatrix(v, f)


def igl_weighted_adjacency(v, f):
    """Off-diagonal part of ``igl.cotmatrix``: ``W_ij = ½(cot α_ij + cot β_ij)``, zero diagonal."""
    cot = igl_cotmatrix(v, f)
    return (cot - sp.diags(cot.diagonal())).tocsr()


def igl_mass_matrix(v, f, kind="barycentric"):
    """``igl.massmatrix`` of type ``'barycentric'`` or ``'voronoi'`` (mixed), as CSR."""
    if kind not in MASS_TYPES:
        raise ValueError(f"`kind` must be one of {MASS_TYPES}; got {kind!r}")
    igl = _igl()
    code = igl.MASSMATRIX_TYPE_BARYCENTRIC if kind == "barycentric" else igl.MASSMATRIX_TYPE_VORONOI
    v, f = _mesh(v, f)
    return sp.csr_matrix(igl.massmatrix(v, f, code))


def relative_difference(ours, theirs):
    """``max |ours − theirs| / max |theirs|`` of two sparse matrices of the same shape."""
    if ours.shape != theirs.shape:
        raise ValueError(f"shapes differ: {ours.shape} vs {theirs.shape}")
    scale = abs(theirs).max()
    return float(abs(ours - theirs).max() / scale) if scale > 0 else float(abs(ours).max())
