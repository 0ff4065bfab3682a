"""Atomic output for the applications: nothing is ever half-written."""

import json
import os
from pathlib import Path


def _temporary(path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


def save_figure(fig, path, **savefig_kwargs):
    """Save a matplotlib figure to ``path`` through a temporary file, then close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    tmp = _temporary(path)
    savefig_kwargs.setdefault("dpi", 110)
    savefig_kwargs.setdefault("bbox_inches", "tight")
    fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", **savefig_kwargs)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def write_text(path, text):
    """Write ``text`` to ``path`` atomically."""
    tmp = _temporary(path)
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return Path(path)


def write_json(path, payload):
    """Write a JSON document atomically (NaN/inf are refused, so the report never shows them)."""
    return write_text(path, json.dumps(payload, indent=2, allow_nan=False))


def atomic_path(path):
    """A temporary sibling of ``path`` to write into; ``os.replace`` it onto ``path`` when done."""
    return _temporary(path)
