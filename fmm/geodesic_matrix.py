"""All-pairs (or many-source) geodesic distance matrices on triangle meshes, in parallel, cached."""

import numbers
import os
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from meshgeo import as_mesh, as_vertex_indices, content_key, load_arrays, save_arrays

from ._mesh_kernels import march_rows, symmetrize_in_place
from .mesh import MeshMarcher

# Part of every cache key: bump it whenever the kernel's output changes.
ALGORITHM_VERSION = "fmm-mesh-wide-4"
_CACHE_PREFIX = "geodesic_matrix-"


def _n_jobs(n_jobs):
    available = os.cpu_count() or 1
    if n_jobs is None:
        return available
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, numbers.Integral):
        raise TypeError(f"`n_jobs` must be an integer or None; got {type(n_jobs).__name__}")
    if n_jobs == -1:
        return available
    if n_jobs < 1:
        raise ValueError(f"`n_jobs` must be >= 1, or -1 / None for all {available} cores; got {n_jobs}")
    return int(n_jobs)


def _cache_key(v, f, sources, symmetric):
    return content_key(ALGORITHM_VERSION, v, f, "all" if sources is None else sources, symmetric)


def geodesic_matrix(vertices, faces, sources=None, *, symmetric=True, n_jobs=None, progress=False,
                    cache_dir=None):
    """Geodesic distances from each source to every vertex, one fast march a source.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    sources : (k,) int array, optional
        Source vertices (rows of the result); default all ``n`` vertices.
    symmetric : bool, optional
        Average the matrix with its transpose where both are known: on all pairs the result is
        ``(D + D.T) / 2``; with given sources the ``(k, k)`` block of the source columns
        ``D[:, sources]`` is averaged with its transpose. Fast marching is not exactly symmetric
        (``D[i, j]`` and ``D[j, i]`` differ by the discretisation error).
    n_jobs : int, optional
        Threads (each runs a ``nogil`` numba march on its own buffers); ``None`` or ``-1``: all
        cores.
    progress : bool, optional
        Show a tqdm progress bar (updated once per chunk of sources).
    cache_dir : str or os.PathLike, optional
        Directory of an on-disk cache. The file name is a hash of ``(vertices, faces, sources,
        symmetric, ALGORITHM_VERSION)``; it is written atomically (temporary file, then
        ``os.replace``) with a checksum, and a file that fails to load, has the wrong key or shape,
        or the wrong checksum is reported with a ``MeshWarning`` and recomputed.

    Returns
    -------
    D : (k, n) float64 array
        ``D[r, j]`` the distance from ``sources[r]`` to vertex ``j``; ``inf`` where unreachable.

    Raises
    ------
    TypeError, ValueError
        Invalid mesh, sources, ``n_jobs`` or ``cache_dir``.

    Notes
    -----
    Cost: ``k`` marches of :class:`fmm.MeshMarcher` spread over ``n_jobs`` threads, and
    ``8 k n`` bytes of memory (380 MB for all pairs of FAUST's 6890 vertices).
    """
    v, f = as_mesh(vertices, faces)
    n = len(v)
    given = sources is not None
    source_array = as_vertex_indices(sources, n) if given else np.arange(n, dtype=np.int64)
    if not isinstance(symmetric, (bool, np.bool_)):
        raise TypeError(f"`symmetric` must be a bool; got {type(symmetric).__name__}")
    symmetric = bool(symmetric)
    workers = _n_jobs(n_jobs)
    path = key = None
    if cache_dir is not None:
        if not isinstance(cache_dir, (str, os.PathLike)):
            raise TypeError(f"`cache_dir` must be a path (str or os.PathLike); got {type(cache_dir).__name__}")
        directory = Path(cache_dir)
        if directory.exists() and not directory.is_dir():
            raise ValueError(f"`cache_dir` {directory} exists and is not a directory")
        directory.mkdir(parents=True, exist_ok=True)
        key = _cache_key(v, f, source_array if given else None, symmetric)
        path = directory / f"{_CACHE_PREFIX}{key}.npz"
        cached = load_arrays(path, key, expect={"distance": ((len(source_array), n), np.float64)})
        if cached is not None:
            return cached["distance"]

    marcher = MeshMarcher(v, f)
    distance = np.full((len(source_array), n), np.inf)
    _march_all(marcher, source_array, distance, workers, progress)
    if symmetric:
        if given:
            block = distance[:, source_array]
            distance[:, source_array] = 0.5 * (block + block.T)
        else:
            symmetrize_in_place(distance)
    if path is not None:
        save_arrays(path, key, distance=distance)
    return distance


def _march_all(marcher, sources, out, workers, progress):
    k = len(sources)
    # Enough chunks for load balance and a lively progress bar, few enough to keep overhead low.
    chunk = int(max(1, min(64, -(-k // (8 * workers)))))
    bounds = [(a, min(a + chunk, k)) for a in range(0, k, chunk)]
    table, rank = marcher._table, marcher._rank
    no_cost = np.empty(0)
    with tqdm(total=k, disable=not progress, desc="geodesic matrix", unit="source") as bar, \
            threadpool_limits(limits=1):
        if workers == 1:
            for a, b in bounds:
                march_rows(table, rank, no_cost, False, sources[a:b], out[a:b])
                bar.update(b - a)
            return
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(march_rows, table, rank, no_cost, False, sources[a:b], out[a:b]): b - a
                       for a, b in bounds}
            for future in as_completed(futures):
                future.result()
                bar.update(futures[future])
