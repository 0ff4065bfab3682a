"""Cached expensive mesh quantities for the mesh parts: geodesic matrices and Laplacian spectra.

Keys are content digests of the vertex and face arrays (plus the parameters), so a cache entry
is reused exactly when the same mesh is asked for the same thing, whatever its file name.
"""

import hashlib
from pathlib import Path

import numpy as np

from apps._io import cache_key, cached_arrays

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


def spectrum(v, f, k, cls="half_cotangent", cache_dir=None, *, mass="barycentric", label="mesh",
             workers=1):
    """The first ``k`` eigenpairs of ``L φ = λ M φ`` (``spectral.laplacian_spectrum``), cached.

    ``mass`` is ``'barycentric'`` or ``'scale_invariant'``. Returns ``(evals (k,), evecs (n, k))``.
    """
    import spectral

    key = cache_key(mesh=mesh_digest(v, f), what="spectrum", k=int(k), cls=cls, mass=mass,
                    version=CACHE_VERSION)

    def compute():
        evals, evecs = spectral.laplacian_spectrum(v, f, int(k), cls, mass=mass)
        return {"evals": evals, "evecs": evecs}

    out = cached_arrays(cache_dir, f"spectrum-{label}", key, compute)
    return out["evals"], out["evecs"]
