"""On-disk cache of spectra: one ``.npz`` file per (mesh, operator, mass, k, tolerance).

Files are written atomically (a temporary file in the same directory, then ``os.replace``) and
carry a SHA-256 checksum of their arrays; a file that cannot be read or whose checksum does not
match is reported with a :class:`meshgeo.MeshWarning` and ignored, so the caller recomputes it.
"""

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from meshgeo import MeshWarning

FORMAT_VERSION = "spectral-cache-1"


def _digest(*parts):
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str((part.dtype.str, part.shape)).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(repr(part).encode())
        h.update(b"\x00")
    return h.hexdigest()


def matrix_token(matrix):
    """A content hash of a sparse matrix (canonical CSR), for use in cache keys."""
    csr = sp.csr_matrix(matrix, copy=True)
    csr.sum_duplicates()
    csr.sort_indices()
    return "sparse:" + _digest(np.asarray(csr.shape), csr.indptr.astype(np.int64),
                               csr.indices.astype(np.int64), csr.data.astype(np.float64))


def spectrum_key(v, f, cls, mass, k, tol):
    """Hex key of a spectrum: hash of the vertex and face arrays and every solver setting."""
    return _digest(FORMAT_VERSION, np.asarray(v, np.float64), np.asarray(f, np.int64),
                   cls, mass, int(k), float(tol))


def _path(cache_dir, key):
    return Path(cache_dir) / f"spectrum-{key[:32]}.npz"


def _checksum(evals, evecs):
    return _digest(evals, evecs)


def load_spectrum(cache_dir, key):
    """``(evals, evecs)`` stored under ``key``, or ``None`` when absent, stale or corrupt."""
    path = _path(cache_dir, key)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            stored_key = str(data["key"])
            evals = np.array(data["evals"])
            evecs = np.array(data["evecs"])
            checksum = str(data["checksum"])
    except Exception as exc:  # truncated zip, missing member, bad header: all mean "recompute"
        warnings.warn(f"spectrum cache file {path} is unreadable ({exc}); recomputing",
                      MeshWarning, stacklevel=3)
        return None
    if stored_key != key or checksum != _checksum(evals, evecs):
        warnings.warn(f"spectrum cache file {path} fails its checksum; recomputing",
                      MeshWarning, stacklevel=3)
        return None
    return evals, evecs


def save_spectrum(cache_dir, key, evals, evecs):
    """Store a spectrum atomically; returns the file path."""
    directory = Path(cache_dir)
    directory.mkdir(parents=True, exist_ok=True)
    path = _path(directory, key)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".spectrum-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, key=np.array(key), evals=evals, evecs=evecs,
                     checksum=np.array(_checksum(evals, evecs)))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
