"""Cached expensive mesh quantities for the mesh parts: geodesic matrices and Laplacian spectra.

Both delegate to the checksummed on-disk caches of :mod:`fmm` and :mod:`spectral`, whose keys
hash the vertex and face arrays and every parameter, so an entry is reused exactly when the same
mesh is asked for the same thing, whatever its file name.
"""

from pathlib import Path

import numpy as np

from meshgeo import MeshWarning, atomic_write, content_key


#: Bump when the meaning of a cached array changes.
CACHE_VERSION = 1


def mesh_digest(v, f):
    """SHA-256 (hex, 24 characters) of the float64 vertices and int64 faces of a mesh."""
    return content_key(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64))[:24]


def geodesic_matrix(v, f, cache_dir=None, *, n_jobs=None, progress=False):
    """All-pairs fast-marching geodesic distances ``(n, n)``, symmetrised, cached.

    Uses the checksummed cache of :func:`fmm.geodesic_matrix` under ``cache_dir/geodesics``.
    """
    import fmm

    directory = None if cache_dir is None else Path(cache_dir) / "geodesics"
    return fmm.geodesic_matrix(v, f, symmetric=True, n_jobs=n_jobs, progress=progress,
                               cache_dir=directory)


def spectrum(v, f, k, cls="half_cotangent", cache_dir=None, *, mass="barycentric", n_jobs=None):
    """The first ``k`` eigenpairs of ``L φ = λ M φ`` by :func:`spectral.laplacian_spectrum`.

    Cached under ``cache_dir/spectra`` (checksummed files of :mod:`spectral.cache`). ``mass`` is
    ``'barycentric'`` (the assignment's ``M``) or ``'scale_invariant'``. Returns
    ``(evals (k,), evecs (n, k))``: ascending, M-orthonormal, signs by spectral's intrinsic rule.
    """
    import spectral
    from meshgeo import resolve_n_jobs

    directory = None if cache_dir is None else Path(cache_dir) / "spectra"
    # TODO(merge): pass n_jobs once spectral.laplacian_spectrum takes it (it took `workers`)
    return spectral.laplacian_spectrum(v, f, int(k), cls, mass=mass, cache_dir=directory,
                                       workers=resolve_n_jobs(n_jobs))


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
    from eikgeo._io import cache_key

    return cache_key(part=part, numbers=_stable_numbers(numbers), source=data_source,
                     version=version)


def cached_figures(cache_dir, part_dir, key, render):
    """Figures of a part, copied from ``cache_dir/figures/<key>/`` when rendered before.

    ``render()`` draws the figures into ``part_dir`` and returns ``[(file name, caption)]``. The
    rendered files and captions are stored under the key, so a second run with the same numbers
    copies them instead of drawing again (3-D mesh rendering dominates a cached run otherwise).
    """
    import json
    import shutil
    import warnings

    from eikgeo._io import write_json

    if cache_dir is None:
        return render()
    store = Path(cache_dir) / "figures" / key
    index = store / "figures.json"
    part_dir = Path(part_dir)
    if index.is_file():
        try:
            entries = json.loads(index.read_text(encoding="utf-8"))
            for name, _ in entries:
                atomic_write(part_dir / name, lambda tmp, name=name: shutil.copyfile(store / name, tmp))
            return [tuple(e) for e in entries]
        except (OSError, ValueError, TypeError) as exc:  # incomplete or corrupt: render again
            warnings.warn(f"ignoring the damaged figure cache {store}: it cannot be used "
                          f"({type(exc).__name__}: {exc}); rendering again", MeshWarning, stacklevel=2)
    entries = render()
    for name, _ in entries:
        atomic_write(store / name, lambda tmp, name=name: shutil.copyfile(part_dir / name, tmp))
    write_json(index, [list(e) for e in entries])
    return entries
