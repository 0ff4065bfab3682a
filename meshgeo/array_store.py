"""A keyed, checksummed ``.npz`` store written atomically, and atomic writes of plain files.

One file holds named arrays, the key they were stored under and a SHA-256 checksum of both. A
reader gets the arrays back only if the file reads, was written by this store, holds the key it
asks for, matches its checksum and, optionally, holds the shapes and dtypes it expects; otherwise
it gets a :class:`meshgeo.MeshWarning` naming the file and the problem, and ``None``, so the
caller recomputes and overwrites the file. Writers never leave a half-written target: data go to a
temporary sibling that is fsynced and then renamed onto the target with ``os.replace``.
"""

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ._checks import MeshWarning

#: Written into every file; a file with another value was not written by this version of the store.
STORE_FORMAT = "meshgeo.array_store-1"
_RESERVED = ("key", "checksum", "store_format")


def content_key(*parts):
    """SHA-256 (hex) of a sequence of arrays and other values, for cache keys and checksums.

    An ndarray contributes its dtype, shape and C-ordered bytes; anything else its ``repr``. Parts
    are separated, so ``("ab", "c")`` and ``("a", "bc")`` differ.

    Parameters
    ----------
    *parts : ndarray or any value with a deterministic ``repr``

    Returns
    -------
    key : str
        64 hexadecimal characters.

    Examples
    --------
    >>> content_key(np.zeros(3), "laplacian", 5) == content_key(np.zeros(3), "laplacian", 5)
    True
    """
    digest = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            digest.update(str((part.dtype.str, part.shape)).encode())
            digest.update(np.ascontiguousarray(part).tobytes())
        else:
            digest.update(repr(part).encode())
        digest.update(b"\x00")
    return digest.hexdigest()


def atomic_write(path, write_fn):
    """Write a file through a temporary sibling: ``write_fn(tmp)``, fsync, ``os.replace``.

    Parameters
    ----------
    path : str or os.PathLike
        Target; its directory is created if missing.
    write_fn : callable
        ``write_fn(tmp)`` writes the whole file to the :class:`pathlib.Path` ``tmp`` (it may open
        it or hand it to a library writer); its return value is ignored.

    Returns
    -------
    path : pathlib.Path

    Notes
    -----
    The temporary file lives in the target's directory (so the rename is atomic on one file
    system) and is removed if ``write_fn``, the fsync or the rename fails; the exception then
    propagates and the target keeps its previous content, if any.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    tmp = Path(tmp)
    try:
        write_fn(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _checksum(key, arrays):
    parts = [key]
    for name in sorted(arrays):
        parts += [name, arrays[name]]
    return content_key(*parts)


def save_arrays(path, key, /, **arrays):
    """Store named arrays under ``key`` in the ``.npz`` file ``path``, atomically, with a checksum.

    Parameters
    ----------
    path : str or os.PathLike
    key : str
        What the arrays are a function of (typically a :func:`content_key`).
    **arrays : array_like
        Stored with ``np.asarray``; object arrays are refused (they would need pickle).

    Returns
    -------
    path : pathlib.Path

    Raises
    ------
    TypeError
        ``key`` is not a str, or an array has dtype object.
    ValueError
        No arrays, or an array is named ``key``, ``checksum`` or ``store_format``.
    """
    if not isinstance(key, str):
        raise TypeError(f"`key` must be a str; got {type(key).__name__}")
    if not arrays:
        raise ValueError("`save_arrays` needs at least one array; got none")
    clash = sorted(set(arrays) & set(_RESERVED))
    if clash:
        raise ValueError(f"array names {clash} are reserved by the store ({', '.join(_RESERVED)})")
    arrays = {name: np.asarray(value) for name, value in arrays.items()}
    for name, array in arrays.items():
        if array.dtype == object:
            raise TypeError(f"array {name!r} has dtype object, which .npz cannot store without pickle")

    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays, key=np.array(key), checksum=np.array(_checksum(key, arrays)),
                     store_format=np.array(STORE_FORMAT))

    return atomic_write(path, write)


def _text(array):
    """The str held by a 0-d unicode array, else None (also for a missing member)."""
    if array is None or array.dtype.kind != "U" or array.ndim != 0:
        return None
    return str(array[()])


def _problem(arrays, stored, key, expect):
    """What is wrong with a file's contents, or None."""
    if _text(stored["store_format"]) != STORE_FORMAT:
        return f"it was not written by {STORE_FORMAT}"
    if _text(stored["key"]) != key:
        return "its key does not match"
    if _text(stored["checksum"]) != _checksum(key, arrays):
        return "its checksum does not match its data"
    for name, (shape, dtype) in (expect or {}).items():
        if name not in arrays:
            return f"it holds no array {name!r}"
        array = arrays[name]
        shape_ok = len(array.shape) == len(shape) and all(
            want is None or want == got for want, got in zip(shape, array.shape))
        if not shape_ok or (dtype is not None and array.dtype != np.dtype(dtype)):
            return (f"it holds a {array.dtype} array of shape {array.shape} as {name!r}, "
                    f"not {np.dtype(dtype) if dtype is not None else 'any dtype'} of shape {shape}")
    return None


def load_arrays(path, key, *, expect=None):
    """The arrays stored under ``key`` in ``path``, or None when absent or damaged.

    Parameters
    ----------
    path : str or os.PathLike
    key : str
        The key the caller would store them under; a file holding another key is stale.
    expect : mapping of str to (shape, dtype), optional
        Arrays that must be present, each with that shape (a tuple; ``None`` entries match any
        length) and dtype (``None``: any).

    Returns
    -------
    arrays : dict of str to ndarray, or None
        Every stored array (fully read; the file is closed). None if ``path`` does not exist, or,
        after a :class:`meshgeo.MeshWarning` naming the file and the problem, if it cannot be read,
        was not written by this store, holds another key, fails its checksum or does not hold
        what ``expect`` asks for.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            contents = {name: np.array(data[name]) for name in data.files}
        stored = {name: contents.pop(name, None) for name in _RESERVED}
        problem = _problem(contents, stored, key, expect)
    except Exception as exc:  # a truncated or garbled file raises anything from zipfile or numpy
        problem = f"it cannot be read ({type(exc).__name__}: {exc})"
    if problem is None:
        return contents
    warnings.warn(f"ignoring the damaged cache file {path}: {problem}; recomputing", MeshWarning,
                  stacklevel=2)
    return None
