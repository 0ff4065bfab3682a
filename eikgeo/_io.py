"""Atomic output for the applications: nothing is ever half-written."""

import json
import os
from pathlib import Path

from meshgeo import atomic_write, load_arrays, save_arrays


def _temporary(path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


def save_figure(fig, path, **savefig_kwargs):
    """Save a matplotlib figure to ``path`` through a temporary file, then close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    savefig_kwargs.setdefault("dpi", 110)
    savefig_kwargs.setdefault("bbox_inches", "tight")
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format=path.suffix.lstrip(".") or "png",
                                                          **savefig_kwargs))
    finally:
        plt.close(fig)


def write_text(path, text):
    """Write ``text`` to ``path`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path, payload):
    """Write a JSON document atomically (NaN/inf are refused, so the report never shows them)."""
    return write_text(path, json.dumps(payload, indent=2, allow_nan=False))


def atomic_path(path):
    """A temporary sibling of ``path`` to write into; ``os.replace`` it onto ``path`` when done.

    Prefer :func:`meshgeo.atomic_write`, which also fsyncs and removes the temporary on failure.
    """
    return _temporary(path)


# --------------------------------------------------------------------------- input errors
class InputError(ValueError):
    """A missing or unreadable input file; the message is one line naming the file and why."""


def require_file(path, what):
    """Return ``Path(path)`` if it is an existing regular file, else raise `InputError`."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{what} not found: {path} does not exist")
    if not path.is_file():
        raise InputError(f"{what} unreadable: {path} is not a regular file")
    return path


def load_image(path, what="image"):
    """Read an image file into an ndarray (any dtype/channels as stored), or raise `InputError`."""
    from PIL import Image, UnidentifiedImageError

    path = require_file(path, what)
    try:
        with Image.open(path) as im:
            im.load()
            import numpy as np

            return np.asarray(im)
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise InputError(f"{what} unreadable: {path} is not an image PIL can decode ({exc})") from None


def load_mat_array(path, key, what="MAT file"):
    """Read array ``key`` from a MATLAB ``.mat`` file, or raise `InputError`."""
    import numpy as np
    import scipy.io

    path = require_file(path, what)
    try:
        contents = scipy.io.loadmat(path)
    except Exception as exc:  # scipy raises several types for corrupt files
        raise InputError(f"{what} unreadable: {path} is not a MAT file scipy can read ({exc})") from None
    if key not in contents:
        found = sorted(k for k in contents if not k.startswith("__"))
        raise InputError(f"{what} unreadable: {path} has no variable {key!r} (found {found})")
    return np.asarray(contents[key])


# --------------------------------------------------------------------------- cache
def file_digest(path, chunk=1 << 20):
    """SHA-256 of a file's bytes (hex), to key caches on input content rather than names."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(chunk), b""):
            h.update(block)
    return h.hexdigest()


def cache_key(**parts):
    """A short stable hex key for a dict of JSON-serialisable parameters."""
    import hashlib

    blob = json.dumps(parts, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def cached_arrays(cache_dir, name, key, compute):
    """Arrays from ``cache_dir/name-key.npz`` if present, else ``compute()`` saved there atomically.

    ``compute`` returns a dict of ndarrays (or values ``np.asarray`` accepts). With ``cache_dir=None``
    nothing is read or written. The file is a :mod:`meshgeo.array_store` file (atomic, keyed,
    checksummed): a damaged one is reported with a ``MeshWarning`` naming it, then recomputed and
    replaced.
    """
    import numpy as np

    if cache_dir is None:
        return {k: np.asarray(v) for k, v in compute().items()}
    path = Path(cache_dir) / f"{name}-{key}.npz"
    arrays = load_arrays(path, f"{name}-{key}")
    if arrays is None:
        arrays = {k: np.asarray(v) for k, v in compute().items()}
        save_arrays(path, f"{name}-{key}", **arrays)
    return arrays


def part_result(part, title, figures, numbers, answers, data_source):
    """The dict every part's ``run`` returns (the contract of :mod:`eikgeo.report`).

    ``figures`` are ``(file, caption)`` pairs with ``file`` relative to ``out_dir / part``.
    """
    return {
        "part": part,
        "title": title,
        "figures": [{"file": str(Path(part) / file), "caption": caption} for file, caption in figures],
        "numbers": numbers,
        "answers": answers,
        "data_source": data_source,
    }
