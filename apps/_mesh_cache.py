"""Cached expensive mesh quantities for the mesh parts: geodesic matrices and Laplacian spectra.

Both delegate to the checksummed on-disk caches of :mod:`fmm` and :mod:`spectral`, whose keys
hash the vertex and face arrays and every parameter, so an entry is reused exactly when the same
mesh is asked for the same thing, whatever its file name.
"""

import hashlib
from pathlib import Path

import numpy as np


#: Bump when the meaning of a cached array changes.
CACHE_VERSION = 1


def mesh_digest(v, f):
    """SHA-256 (hex, 24 characters) of the float64 vertices and int64 faces of a mesh."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(v, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(f, dtype=np.int64).tobytes())
    return h.hexdigest()[:24]


def geodesic_matrix(v, f, cache_dir=None, *, jobs=None, progress=False):
    """All-pairs fast-marching geodesic distances ``(n, n)``, symmetrised, cached.

    Uses the checksummed cache of :func:`fmm.geodesic_matrix` under ``cache_dir/geodesics``.
    """
    import fmm

    directory = None if cache_dir is None else Path(cache_dir) / "geodesics"
    return fmm.geodesic_matrix(v, f, symmetric=True, n_jobs=jobs, progress=progress,
                               cache_dir=directory)


def spectrum(v, f, k, cls="half_cotangent", cache_dir=None, *, mass="barycentric", workers=None):
    """The first ``k`` eigenpairs of ``L φ = λ M φ`` by :func:`spectral.laplacian_spectrum`.

    Cached under ``cache_dir/spectra`` (checksummed files of :mod:`spectral.cache`). ``mass`` is
    ``'barycentric'`` (the assignment's ``M``) or ``'scale_invariant'``. Returns
    ``(evals (k,), evecs (n, k))``: ascending, M-orthonormal, signs by spectral's intrinsic rule.
    """
    import os

    import spectral

    directory = None if cache_dir is None else Path(cache_dir) / "spectra"
    workers = max(1, min(2, workers or os.cpu_count() or 1))
    return spectral.laplacian_spectrum(v, f, int(k), cls, mass=mass, cache_dir=directory,
                                       workers=workers)
