"""Issue #23 item 16: every mesh command refuses, before it writes anything, work whose memory
estimate exceeds the available memory (one line naming the mesh, the need and what is
available; exit status 2). The available memory is monkeypatched at the one place the project
reads it, ``meshgeo.work.available_memory``."""

import numpy as np
import pytest

import meshgeo
from eikgeo import cli
from eikgeo.parts import classify, fps, mds, retrieve, scale_invariance, spectral

#: What the machine has, as the commands see it in these tests.
SMALL = 5 << 20


@pytest.fixture
def meshes(tmp_path):
    """Two small meshes, a folder of four FAUST-named copies (classify, retrieve)."""
    v, f = meshgeo.icosphere(2)
    a, b = tmp_path / "blob.ply", tmp_path / "egg.ply"
    meshgeo.write_mesh(a, v * [1.0, 1.3, 0.8], f)
    meshgeo.write_mesh(b, v * [1.2, 1.0, 0.9], f)
    folder = tmp_path / "family"
    folder.mkdir()
    for i, index in enumerate((0, 1, 10, 11)):
        meshgeo.write_mesh(folder / f"tr_reg_{index:03d}.ply", v * [1.0 + 0.1 * i, 1.0, 1.0], f)
    return a, b, folder


def _commands(a, b, folder):
    return {
        "fps": (["fps", "--mesh", str(a), "--n", "10"], "fps on blob"),
        "mds": (["mds", "--mesh", str(a)], "mds on blob"),
        "spectral": (["spectral", "--mesh", str(a), "--k", "5,10"], "spectral on blob"),
        "scale-invariance": (["scale-invariance", "--mesh", str(a), "--mesh", str(b)],
                             "scale-invariance on "),
        "classify": (["classify", "--meshes", str(folder), "--k", "5,10"],
                     "classify on tr_reg_000"),
        "retrieve": (["retrieve", "--gallery", str(folder)], "retrieve on tr_reg_"),
    }


@pytest.mark.parametrize("command", ["fps", "mds", "spectral", "scale-invariance", "classify",
                                     "retrieve"])
def test_a_command_refuses_work_larger_than_the_available_memory(command, meshes, tmp_path,
                                                                 monkeypatch, capsys):
    argv, named = _commands(*meshes)[command]
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: SMALL)
    out = tmp_path / "out"
    status = cli.main([*argv, "--out", str(out), "--no-cache", "--no-progress", "--jobs", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and named in err[0], err
    assert "needs about" in err[0] and "but only 5 MiB are available" in err[0], err
    assert not out.exists()  # nothing written


def test_the_estimates_grow_with_the_mesh():
    """The per-command models the checks use: more vertices (and eigenpairs) need more."""
    for need in (fps.memory_needed, mds.memory_needed, scale_invariance.memory_needed,
                 lambda n: spectral.memory_needed(n, 50), lambda n: retrieve.memory_needed(n, 50),
                 lambda n: classify.worker_bytes(n, 50)):
        small, big = need(1_000), need(1_000_000)
        assert 0 < small < big
    assert mds.memory_needed(100_000) > 8 * 100_000**2  # at least the float64 matrix
    assert spectral.memory_needed(10**5, 1000) > spectral.memory_needed(10**5, 10)
    assert retrieve.memory_needed(10**5, 50, workers=2) == 2 * retrieve.memory_needed(10**5, 50)


def test_check_memory_message_and_unknown_memory(monkeypatch):
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: 3 << 30)
    meshgeo.check_memory(2 << 30, "a job")  # fits
    with pytest.raises(MemoryError, match=r"^a job needs about 4 GiB of memory but only 3 GiB "
                                          r"are available"):
        meshgeo.check_memory(4 << 30, "a job")
    with pytest.raises(ValueError, match="a job needs about"):
        meshgeo.check_memory(4 << 30, "a job", error=ValueError)
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: None)
    meshgeo.check_memory(1 << 60, "a job")  # unknown: nothing is checked


def test_available_memory_reads_the_system():
    available = meshgeo.available_memory()
    assert available is None or (isinstance(available, int) and available > 0)


@pytest.mark.parametrize("n, text", [(0, "0 B"), (1023, "1023 B"), (1536, "1.5 KiB"),
                                     (5 << 20, "5 MiB"), (int(3.1 * 2**30), "3.1 GiB")])
def test_format_bytes(n, text):
    assert meshgeo.format_bytes(n) == text


def test_display_mesh_keeps_small_meshes_and_shrinks_big_ones():
    v, f = meshgeo.icosphere(4)  # 5120 faces
    same = fps.display_mesh(v, f, np.arange(len(v)), max_faces=10_000)
    assert same[0] is v and same[1] is f
    dv, df, values = fps.display_mesh(v, f, np.ones(len(v)), max_faces=1_000)
    assert 500 < len(df) < 2_000 and df.max() < len(dv)
    assert np.allclose(values, 1.0)  # averaged per cluster
    assert np.all(np.linalg.norm(dv, axis=1) > 0.95)  # clusters of a unit sphere's vertices


def test_one_display_copy_serves_every_field_drawn_on_a_mesh():
    v, f = meshgeo.icosphere(4)
    copy = fps.display_copy(v, f, max_faces=1_000)
    for field in (v[:, 0], np.arange(len(v)) % 7):
        dv, df, values = fps.display_mesh(v, f, field, max_faces=1_000)
        assert np.array_equal(dv, copy.v) and np.array_equal(df, copy.f)
        assert np.array_equal(values, copy.values(field))
    assert copy.values(None) is None
    small = fps.display_copy(v, f)  # 5120 faces: drawn as they are
    height = v[:, 1]
    assert small.v is v and small.f is f and small.values(height) is height
