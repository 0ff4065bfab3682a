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


def _stable_numbers(numbers):
    """``numbers`` without run-dependent entries (timings, worker counts), for a figure key."""
    if isinstance(numbers, dict):
        return {k: _stable_numbers(v) for k, v in numbers.items()
                if not (k.endswith("_s") or "seconds" in k or "timings" in k or k == "workers")}
    if isinstance(numbers, (list, tuple)):
        return [_stable_numbers(v) for v in numbers]
    return numbers


def figures_key(part, numbers, data_source, version):
    """A key for a part's figures: they are a function of its inputs, as are its numbers."""
    from apps._io import cache_key

    return cache_key(part=part, numbers=_stable_numbers(numbers), source=data_source,
                     version=version)


def cached_figures(cache_dir, part_dir, key, render):
    """Figures of a part, copied from ``cache_dir/figures/<key>/`` when rendered before.

    ``render()`` draws the figures into ``part_dir`` and returns ``[(file name, caption)]``. The
    rendered files and captions are stored under the key, so a second run with the same numbers
    copies them instead of drawing again (3-D mesh rendering dominates a cached run otherwise).
    """
    import json
    import os
    import shutil

    from apps._io import atomic_path, write_json

    if cache_dir is None:
        return render()
    store = Path(cache_dir) / "figures" / key
    index = store / "figures.json"
    part_dir = Path(part_dir)
    if index.is_file():
        try:
            entries = json.loads(index.read_text(encoding="utf-8"))
            for name, _ in entries:
                tmp = atomic_path(part_dir / name)
                shutil.copyfile(store / name, tmp)
                os.replace(tmp, part_dir / name)
            return [tuple(e) for e in entries]
        except (OSError, ValueError):
            pass  # incomplete or corrupt: render again
    entries = render()
    store.mkdir(parents=True, exist_ok=True)
    for name, _ in entries:
        tmp = atomic_path(store / name)
        shutil.copyfile(part_dir / name, tmp)
        os.replace(tmp, store / name)
    write_json(index, [list(e) for e in entries])
    return entries
