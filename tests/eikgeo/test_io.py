"""eikgeo._io: cached arrays (reuse, damaged files reported and recomputed), atomic writes, input readers."""

import os

import numpy as np
import pytest

from eikgeo._io import cached_arrays, write_text
from meshgeo import MeshWarning


def _counting(result):
    calls = []

    def compute():
        calls.append(1)
        return result

    return compute, calls


def test_cached_arrays_computes_once_and_reuses(tmp_path):
    compute, calls = _counting({"a": [1.0, 2.0], "b": np.eye(2)})
    first = cached_arrays(tmp_path, "part", "0123", compute)
    again = cached_arrays(tmp_path, "part", "0123", compute)
    assert len(calls) == 1 and [p.name for p in tmp_path.iterdir()] == ["part-0123.npz"]
    for name in ("a", "b"):
        np.testing.assert_array_equal(again[name], first[name])


def test_cached_arrays_without_a_directory_writes_nothing(tmp_path):
    compute, calls = _counting({"a": [1.0]})
    cached_arrays(None, "part", "0123", compute)
    cached_arrays(None, "part", "0123", compute)
    assert len(calls) == 2


@pytest.mark.parametrize(
    "damage, reason",
    [
        (lambda path: path.write_bytes(b"garbage"), "it cannot be read"),
        (lambda path: path.rename(path.with_name("part-other.npz")) or None, None),
    ],
    ids=["garbled", "renamed"],
)
def test_damaged_cached_arrays_warn_and_recompute(tmp_path, damage, reason):
    compute, calls = _counting({"a": np.arange(3.0)})
    path = tmp_path / "part-0123.npz"
    cached_arrays(tmp_path, "part", "0123", compute)
    damage(path)
    if reason is None:
        # A file under another name holds another key: reading it as "other" is a key mismatch.
        with pytest.warns(MeshWarning, match="part-other.npz: its key does not match"):
            cached_arrays(tmp_path, "part", "other", compute)
    else:
        with pytest.warns(MeshWarning, match=rf"part-0123\.npz: {reason}"):
            again = cached_arrays(tmp_path, "part", "0123", compute)
        np.testing.assert_array_equal(again["a"], np.arange(3.0))
    assert len(calls) == 2


def test_write_text_failure_leaves_no_file(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        write_text(tmp_path / "r.txt", "x")
    assert list(tmp_path.iterdir()) == []
