"""MeshMarcher.distances and fmm.geodesic_matrix: rows equal single marches, symmetry, threads,
progress, the cache, the memory check and Ctrl-C."""

import errno
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import fmm
import fmm.mesh
import meshgeo
from fmm import MeshMarcher, geodesic_matrix
from meshgeo import MeshWarning, grid_mesh, icosphere
from tests.conftest import REPO_ROOT, default_sigint

_CACHE_PREFIX = "geodesic_matrix-"


@pytest.fixture(scope="module")
def sphere():
    return icosphere(2)


def test_rows_are_single_source_marches(sphere):
    v, f = sphere
    sources = np.array([5, 0, 161, 5])
    D = geodesic_matrix(v, f, sources, symmetric=False)
    marcher = MeshMarcher(v, f)
    assert D.shape == (4, len(v)) and D.dtype == np.float64
    for row, source in zip(D, sources):
        np.testing.assert_array_equal(row, marcher.distance(source))


def test_all_pairs_symmetrised_and_thread_count_independent(sphere):
    v, f = sphere
    raw = geodesic_matrix(v, f, symmetric=False, n_jobs=1)
    assert raw.shape == (len(v), len(v))
    np.testing.assert_array_equal(np.diag(raw), 0.0)
    np.testing.assert_array_equal(geodesic_matrix(v, f, symmetric=False, n_jobs=2), raw)
    symmetric = geodesic_matrix(v, f, n_jobs=-1)
    np.testing.assert_array_equal(symmetric, 0.5 * (raw + raw.T))
    np.testing.assert_array_equal(symmetric, symmetric.T)


@pytest.mark.parametrize("workers", [1, 2, 3])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_threaded_symmetrisation_averages_every_pair_once(workers, dtype):
    # 1000 rows: 16 block rows, split over the threads (shares of the triangle, not of the rows)
    matrix = np.random.default_rng(3).random((1000, 1000)).astype(dtype)
    expected = 0.5 * (matrix + matrix.T)
    fmm.mesh._symmetrize(matrix, workers)
    np.testing.assert_array_equal(matrix, expected)


def test_given_sources_symmetrise_their_block(sphere):
    v, f = sphere
    sources = np.array([3, 40, 100])
    raw = geodesic_matrix(v, f, sources, symmetric=False)
    D = geodesic_matrix(v, f, sources)
    block = raw[:, sources]
    np.testing.assert_array_equal(D[:, sources], 0.5 * (block + block.T))
    rest = np.setdiff1d(np.arange(len(v)), sources)
    np.testing.assert_array_equal(D[:, rest], raw[:, rest])


def test_unreachable_pairs_are_inf():
    v1, f1 = icosphere(1)
    v = np.concatenate([v1, v1 + 5.0])
    f = np.concatenate([f1, f1 + len(v1)])
    D = geodesic_matrix(v, f)
    n = len(v1)
    assert np.all(np.isinf(D[:n, n:])) and np.all(np.isinf(D[n:, :n]))
    assert np.all(np.isfinite(D[:n, :n]))


def test_progress_bar_counts_every_source(sphere, capsys):
    v, f = sphere
    # The bar (meshgeo.Progress, cleared when done) shows its label and total; the counts it
    # receives are those of the callback, tested below.
    geodesic_matrix(v, f, progress=True, n_jobs=2)
    err = capsys.readouterr().err
    assert "geodesic matrix" in err and f"/{len(v)}" in err


def test_cache_is_written_once_and_reused(sphere, tmp_path):
    v, f = sphere
    calls = []
    D = geodesic_matrix(v, f, cache_dir=tmp_path, callback=lambda done, total: calls.append(done))
    assert calls and calls[-1] == len(v)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].name.startswith(_CACHE_PREFIX) and files[0].suffix == ".npz"
    assert not list(tmp_path.glob("*.tmp"))
    calls.clear()  # a cache hit marches no row, so the callback is never called
    np.testing.assert_array_equal(
        geodesic_matrix(v, f, cache_dir=str(tmp_path),
                        callback=lambda done, total: calls.append(done)), D
    )
    assert calls == []


def test_cache_key_separates_inputs(sphere, tmp_path):
    v, f = sphere
    geodesic_matrix(v, f, cache_dir=tmp_path)
    geodesic_matrix(v, f, symmetric=False, cache_dir=tmp_path)
    geodesic_matrix(v, f, [1, 2], cache_dir=tmp_path)
    geodesic_matrix(v * 2, f, cache_dir=tmp_path)
    geodesic_matrix(v, f, stencil="compact", cache_dir=tmp_path)
    geodesic_matrix(v, f, cost=np.full(len(v), 2.0), cache_dir=tmp_path)
    assert len(list(tmp_path.iterdir())) == 6


@pytest.mark.parametrize(
    "damage, reason",
    [
        (lambda path: path.write_bytes(path.read_bytes()[:100]), "cannot be read"),
        (lambda path: path.write_bytes(b"not a numpy file"), "cannot be read"),
        ("flip", "checksum does not match"),
        ("shape", "holds a float64 array of shape"),
        ("key", "key does not match"),
    ],
)
def test_damaged_cache_is_reported_and_recomputed(sphere, tmp_path, damage, reason):
    v, f = sphere
    D = geodesic_matrix(v, f, cache_dir=tmp_path)
    (path,) = tmp_path.iterdir()
    if callable(damage):
        damage(path)
    else:
        with np.load(path) as data:
            stored = {name: data[name] for name in data.files}
        if damage == "flip":
            stored["distance"][3, 7] += 1.0
        elif damage == "shape":
            # A well-formed file under the right key, with the wrong shape: written by the store.
            from meshgeo import save_arrays

            save_arrays(path, path.stem[len(_CACHE_PREFIX):], distance=stored["distance"][:5])
            stored = None
        else:
            stored["key"] = np.frombuffer(b"0" * 40, np.uint8)
        if stored is not None:
            with open(path, "wb") as fh:
                np.savez(fh, **stored)
    with pytest.warns(MeshWarning, match=rf"{path.name}: .*{reason}"):
        again = geodesic_matrix(v, f, cache_dir=tmp_path)
    np.testing.assert_array_equal(again, D)
    # The recomputed matrix replaced the damaged file.
    np.testing.assert_array_equal(geodesic_matrix(v, f, cache_dir=tmp_path), D)


def test_failed_write_leaves_no_temporary_file(sphere, tmp_path, monkeypatch):
    v, f = sphere

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        geodesic_matrix(v, f, cache_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"sources": [999]}, ValueError, r"`sources` must be in 0\.\.161"),
        ({"sources": []}, ValueError, r"`sources` is empty"),
        ({"n_jobs": 0}, ValueError, r"`n_jobs` must be >= 1, or -1 / None"),
        ({"n_jobs": -2}, ValueError, r"`n_jobs` must be >= 1"),
        ({"n_jobs": 1.5}, TypeError, r"`n_jobs` must be an integer or None; got float"),
        ({"n_jobs": True}, TypeError, r"`n_jobs` must be an integer or None; got bool"),
        ({"symmetric": "yes"}, TypeError, r"`symmetric` must be a bool; got str"),
        ({"cache_dir": 42}, TypeError, r"`cache_dir` must be a path"),
        ({"callback": 42}, TypeError, r"`callback` must be callable"),
        ({"stencil": "huge"}, ValueError, r"`stencil` must be one of"),
        ({"cost": np.ones(3)}, ValueError, r"`cost` must have shape \(162,\)"),
    ],
)
def test_rejects_bad_arguments(sphere, kwargs, error, match):
    v, f = sphere
    with pytest.raises(error, match=match):
        geodesic_matrix(v, f, **kwargs)


def test_cache_dir_that_is_a_file_is_rejected(sphere, tmp_path):
    v, f = sphere
    path = tmp_path / "plain.txt"
    path.write_text("x")
    with pytest.raises(ValueError, match="exists and is not a directory"):
        geodesic_matrix(v, f, cache_dir=path)


def test_bad_mesh_is_rejected():
    with pytest.raises(ValueError, match=r"`faces` must index vertices"):
        geodesic_matrix(np.eye(3), [[0, 1, 5]])


# ------------------------------------------------------------------ options reach the matrix
def test_stencil_and_cost_reach_the_matrix(sphere, rng):
    v, f = sphere
    cost = rng.uniform(0.5, 2.0, len(v))
    sources = [0, 17, 100]
    for stencil in ("compact", "wide"):
        marcher = MeshMarcher(v, f, stencil=stencil)
        D = geodesic_matrix(v, f, sources, stencil=stencil, cost=cost, symmetric=False)
        np.testing.assert_array_equal(D, marcher.distances(sources, cost=cost, symmetric=False))
        for row, source in zip(D, sources):
            np.testing.assert_array_equal(row, marcher.distance(source, cost=cost))
    wide = geodesic_matrix(v, f, sources, symmetric=False)
    compact = geodesic_matrix(v, f, sources, stencil="compact", symmetric=False)
    assert not np.array_equal(wide, compact)


def test_callback_counts_rows_and_its_exception_stops_the_work(sphere):
    v, f = sphere
    seen = []
    geodesic_matrix(v, f, n_jobs=2, callback=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (len(v), len(v)) and all(a < b for (a, _), (b, _) in zip(seen, seen[1:]))

    def stop(done, total):
        raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        geodesic_matrix(v, f, n_jobs=2, callback=stop)


# --------------------------------------------------------------------------- memory check
def test_a_matrix_too_large_for_memory_is_refused(sphere, monkeypatch, tmp_path):
    v, f = sphere
    full = geodesic_matrix(v, f)
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: 100_000)
    needed = 8 * len(v) * len(v)
    with pytest.raises(ValueError, match=rf"162 x 162 float64 distance matrix needs {needed} "
                                          r"bytes .* only 100000 bytes .* fewer `sources` \(about "
                                          r"77 rows fit.*float32.*out=PATH"):
        geodesic_matrix(v, f)
    with pytest.raises(ValueError, match=rf"float32 distance matrix needs {needed // 2} bytes"):
        geodesic_matrix(v, f, dtype=np.float32)
    assert geodesic_matrix(v, f, [0, 1, 2]).shape == (3, len(v))  # 3 rows fit
    # Streamed to a file, the matrix needs no memory of its size.
    np.testing.assert_array_equal(geodesic_matrix(v, f, out=tmp_path / "D.npy"), full)


def test_available_memory_reads_meminfo():
    available = meshgeo.available_memory()
    if not os.path.exists("/proc/meminfo"):
        assert available is None
    else:
        assert isinstance(available, int) and available > 0


# --------------------------------------------------------------------------- Ctrl-C
_INTERRUPTED = """
import sys
import numpy as np
import fmm, meshgeo
v, f = meshgeo.grid_mesh(150)
marcher = fmm.MeshMarcher(v, f)
marcher.distances([0, 1], n_jobs=2)  # compiled before the clock starts

first = [None]

def started(done, total):
    if first[0] is None:
        first[0] = done
        print("started", flush=True)

try:
    marcher.distances(np.arange(600), n_jobs=2, callback=started, symmetric=False)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(3)
print("finished", flush=True)
"""


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_ctrl_c_stops_the_matrix_within_seconds(n_jobs):
    # 600 rows of 22500 vertices: many seconds of work; Ctrl-C must end it after the marches under
    # way (one a thread, tens of milliseconds each).
    code = _INTERRUPTED.replace("n_jobs=2, callback", f"n_jobs={n_jobs}, callback")
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env, cwd=REPO_ROOT,
                             preexec_fn=default_sigint)
    try:
        assert child.stdout.readline().strip() == "started", child.stderr.read()
        sent = time.perf_counter()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=30)
    finally:
        child.kill()
    elapsed = time.perf_counter() - sent
    assert child.returncode == 3 and out.split() == ["interrupted"], err
    assert elapsed < 4.0


# --------------------------------------------------------------------------- dtype, mask, out=PATH
def test_float32_result_is_the_rounded_float64_one(sphere):
    v, f = sphere
    D64 = geodesic_matrix(v, f, symmetric=False)
    D32 = geodesic_matrix(v, f, symmetric=False, dtype=np.float32)
    assert D32.dtype == np.float32
    np.testing.assert_array_equal(D32, D64.astype(np.float32))
    np.testing.assert_allclose(geodesic_matrix(v, f, dtype=np.float32), geodesic_matrix(v, f),
                               rtol=1e-7)


def test_mask_leaves_out_rows_and_columns(sphere):
    v, f = sphere
    mask = v[:, 2] > 0.6  # a cap, like a cortex's medial wall
    keep = np.flatnonzero(~mask)
    full = geodesic_matrix(v, f)
    np.testing.assert_array_equal(geodesic_matrix(v, f, mask=mask), full[np.ix_(keep, keep)])
    sources = keep[[0, 5, 9]]
    np.testing.assert_array_equal(geodesic_matrix(v, f, sources, mask=mask),
                                  geodesic_matrix(v, f, sources)[:, keep])


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"mask": np.zeros(162, int)}, TypeError,
         r"`mask` must be a bool array \(True = excluded\); got dtype int64"),
        ({"mask": np.zeros(5, bool)}, ValueError, r"`mask` must have shape \(162,\)"),
        ({"mask": np.ones(162, bool)}, ValueError, r"`mask` excludes every vertex"),
        ({"mask": np.arange(162) < 3, "sources": [1, 7]}, ValueError,
         r"`sources` include vertices excluded by `mask`: \[1\]"),
        ({"dtype": np.int32}, ValueError, r"`dtype` must be numpy.float64 or numpy.float32"),
        ({"dtype": "nonsense"}, ValueError, r"`dtype` must be numpy.float64 or numpy.float32"),
        ({"out": 3}, TypeError, r"`out` must be a path"),
        ({"out": "D.txt"}, ValueError, r"`out` must name a .npy file"),
        ({"out": "D.npy", "cache_dir": "cache"}, ValueError,
         r"give `cache_dir` or `out`, not both"),
    ],
)
def test_rejects_bad_streaming_arguments(sphere, kwargs, error, match, tmp_path, monkeypatch):
    v, f = sphere
    monkeypatch.chdir(tmp_path)
    with pytest.raises(error, match=match):
        geodesic_matrix(v, f, **kwargs)


def test_out_streams_the_matrix_to_a_npy_file(sphere, tmp_path):
    v, f = sphere
    for dtype in (np.float64, np.float32):
        path = tmp_path / f"D-{np.dtype(dtype).name}.npy"
        D = geodesic_matrix(v, f, out=path, dtype=dtype, n_jobs=2)
        assert isinstance(D, np.memmap) and D.dtype == dtype and not D.flags.writeable
        np.testing.assert_array_equal(np.load(path, mmap_mode="r"),
                                      geodesic_matrix(v, f, dtype=dtype))
    sources = [4, 60, 61]
    np.testing.assert_array_equal(geodesic_matrix(v, f, sources, out=tmp_path / "rows.npy"),
                                  geodesic_matrix(v, f, sources))


def test_out_refuses_a_file_it_did_not_write(sphere, tmp_path):
    v, f = sphere
    path = tmp_path / "D.npy"
    np.save(path, np.zeros(3))
    with pytest.raises(ValueError, match=r"exists and is not a result of this computation"):
        geodesic_matrix(v, f, out=path)
    other = tmp_path / "E.npy"
    geodesic_matrix(v, f, [1, 2], out=other)
    with pytest.raises(ValueError, match=r"exists and is not a result of this computation"):
        geodesic_matrix(v, f, [1, 3], out=other)  # another computation's file
    np.testing.assert_array_equal(np.load(path), np.zeros(3))


def test_interrupted_stream_resumes_with_only_the_missing_rows(sphere, tmp_path):
    v, f = sphere
    path = tmp_path / "D.npy"

    def stop_after_two_blocks(done, total):
        if done > 40:
            raise RuntimeError("stopped")

    with pytest.raises(RuntimeError, match="stopped"):
        geodesic_matrix(v, f, out=path, n_jobs=1, callback=stop_after_two_blocks)
    totals = []
    D = geodesic_matrix(v, f, out=path, n_jobs=2, callback=lambda done, total: totals.append(total))
    assert 0 < totals[0] < len(v) - 40  # only the rest was marched
    np.testing.assert_array_equal(D, geodesic_matrix(v, f))
    totals.clear()
    again = geodesic_matrix(v, f, out=path, callback=lambda d, t: totals.append(t))
    np.testing.assert_array_equal(again, D)
    assert totals == []  # finished: returned at once


_STREAM_INTERRUPTED = """
import sys, time
import numpy as np
import fmm, meshgeo
v, f = meshgeo.grid_mesh(30)

def slow(done, total):
    if done > 0:  # a block is journaled (before the callback): there is something to resume
        print("started", flush=True)
    time.sleep(0.3)  # keeps the run going long enough to be interrupted

try:
    fmm.geodesic_matrix(v, f, out=sys.argv[1], n_jobs=2, callback=slow)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(3)
"""


def test_stream_interrupted_by_ctrl_c_resumes_to_the_uninterrupted_result(tmp_path):
    path = tmp_path / "D.npy"
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    child = subprocess.Popen([sys.executable, "-c", _STREAM_INTERRUPTED, str(path)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             cwd=REPO_ROOT, preexec_fn=default_sigint)
    try:
        assert child.stdout.readline().strip() == "started", child.stderr.read()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        child.kill()
    assert child.returncode == 3 and "interrupted" in out, err
    v, f = grid_mesh(30)
    totals = []
    D = geodesic_matrix(v, f, out=path, callback=lambda done, total: totals.append(total))
    assert totals and totals[0] < len(v)
    np.testing.assert_array_equal(D, geodesic_matrix(v, f))


def test_streaming_memory_stays_far_below_the_matrix_size(tmp_path):
    # tracemalloc sees numpy's allocations: the in-memory matrix is one of them, the file is not.
    import tracemalloc

    # Streaming keeps two blocks of 64 rows in flight a thread: 1/6 of these 800 rows.
    v, f = icosphere(4)
    sources = np.arange(800)
    size = 8 * len(sources) * len(v)
    marcher = MeshMarcher(v, f)
    marcher.distances([0, 1], out=tmp_path / "warm.npy")  # compile outside the measurement
    tracemalloc.start()
    try:
        marcher.distances(sources, out=tmp_path / "D.npy", n_jobs=1)
        _, streamed = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        marcher.distances(sources, n_jobs=1)
        _, in_memory = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert in_memory >= size
    assert streamed < size / 4


def test_block_symmetrisation_equals_the_numpy_formula_with_repeated_sources(sphere):
    v, f = sphere
    sources = np.array([5, 0, 161, 5, 40, 0])
    raw = geodesic_matrix(v, f, sources, symmetric=False)
    want = raw.copy()
    block = raw[:, sources]
    want[:, sources] = 0.5 * (block + block.T)
    np.testing.assert_array_equal(geodesic_matrix(v, f, sources), want)


# -------------------------------------------------------- out=PATH: nothing lost, nothing silently
# wrong (issue #23): PATH is a complete, verified matrix or does not exist.
def _streamed(tmp_path, name="D.npy", **kwargs):
    v, f = icosphere(3)  # 642 rows of 2568 bytes in float32
    path = tmp_path / name
    D = geodesic_matrix(v, f, out=path, dtype=np.float32, n_jobs=2, **kwargs)
    return v, f, path, np.array(D)


def test_a_finished_matrix_has_a_checksum_record_and_no_work_files(tmp_path):
    v, f, path, D = _streamed(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D.npy", "D.npy.sha256.json"]
    np.testing.assert_array_equal(fmm.verify_matrix(path), D)
    np.testing.assert_array_equal(D, geodesic_matrix(v, f, dtype=np.float32))


def test_a_truncated_finished_matrix_is_detected_and_its_blocks_recomputed(tmp_path):
    v, f, path, D = _streamed(tmp_path)
    size = path.stat().st_size
    os.truncate(path, size // 2)  # as `truncate -s` does
    totals = []
    with pytest.warns(MeshWarning, match=r"row blocks fail their SHA-256 checksums.*recomputing"):
        again = geodesic_matrix(v, f, out=path, dtype=np.float32,
                                callback=lambda d, t: totals.append(t))
    np.testing.assert_array_equal(again, D)
    assert totals and totals[0] == 642 - 7 * 41  # only the lost blocks were marched (see below)
    np.testing.assert_array_equal(fmm.verify_matrix(path), D)
    os.truncate(path, size // 2)
    # 642 rows in 16 blocks of 41; 320 whole rows are left, so blocks 0..6 (rows 0..286) are good
    with pytest.raises(ValueError, match=r"D\.npy: 9 of its 16 row blocks fail their SHA-256 "
                                         r"checksums \(first bad block 7: rows 287\.\.327\); the "
                                         r"file has 824392 of its 1648784 bytes"):
        fmm.verify_matrix(path)


@pytest.mark.parametrize("sources", [None, [3, 600, 3, 17, 400]])
def test_changed_bytes_in_a_finished_matrix_are_detected_and_recomputed_exactly(tmp_path, sources):
    v, f = icosphere(3)
    path = tmp_path / "D.npy"
    D = np.array(geodesic_matrix(v, f, sources, out=path, dtype=np.float32))

    def damage():
        with open(path, "r+b") as fh:  # 16 bytes inside the file, as a bad sector would
            fh.seek(path.stat().st_size // 2)
            fh.write(b"\xff" * 16)

    damage()
    with pytest.warns(MeshWarning, match=r"1 of its \d+ row blocks fail.*recomputing those blocks"):
        again = geodesic_matrix(v, f, sources, out=path, dtype=np.float32)
    np.testing.assert_array_equal(again, D)  # the symmetrised values, exactly
    fmm.verify_matrix(path)
    damage()
    with pytest.raises(ValueError, match=r"D\.npy: 1 of its \d+ row blocks fail .*first bad block"):
        fmm.verify_matrix(path)


def test_verify_matrix_refuses_a_file_without_its_record(tmp_path):
    path = tmp_path / "D.npy"
    np.save(path, np.zeros((3, 3), np.float32))
    with pytest.raises(ValueError, match=r"D\.npy has no checksum record D\.npy\.sha256\.json"):
        fmm.verify_matrix(path)
    with pytest.raises(FileNotFoundError, match=r"E\.npy does not exist"):
        fmm.verify_matrix(tmp_path / "E.npy")


def test_a_journalled_block_changed_on_disk_is_recomputed_on_resume(tmp_path):
    v, f = icosphere(3)
    path = tmp_path / "D.npy"

    def stop(done, total):
        if done > 200:
            raise RuntimeError("stopped")

    with pytest.raises(RuntimeError, match="stopped"):
        geodesic_matrix(v, f, out=path, dtype=np.float32, n_jobs=1, callback=stop)
    assert not path.exists()
    partial = tmp_path / "D.npy.partial"
    with open(partial, "r+b") as fh:
        fh.seek(128 + 10 * 2568)  # inside block 0 (a 128-byte header, rows of 2568 bytes)
        fh.write(b"\x00" * 16)
    with pytest.warns(MeshWarning, match=r"1 journalled row blocks fail.*first bad block 0"):
        D = geodesic_matrix(v, f, out=path, dtype=np.float32)
    np.testing.assert_array_equal(D, geodesic_matrix(v, f, dtype=np.float32))


_STREAM_KILLED = """
import sys, time
import numpy as np
import fmm, meshgeo
v, f = meshgeo.icosphere(3)

def slow(done, total):
    print("started", done, flush=True)
    time.sleep(0.2)

fmm.geodesic_matrix(v, f, out=sys.argv[1], dtype=np.float32, n_jobs=1, callback=slow)
print("finished", flush=True)
"""


def test_a_killed_streaming_run_leaves_nothing_at_the_final_name_and_resumes_exactly(tmp_path):
    path = tmp_path / "D.npy"
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    child = subprocess.Popen([sys.executable, "-c", _STREAM_KILLED, str(path)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             cwd=REPO_ROOT)
    try:
        assert child.stdout.readline().startswith("started"), child.stderr.read()
        time.sleep(0.5)  # a few blocks written
        child.send_signal(signal.SIGKILL)
        child.communicate(timeout=30)
    finally:
        child.kill()
    assert child.returncode == -signal.SIGKILL
    assert not path.exists()  # only the work files, under names that say so
    assert (tmp_path / "D.npy.partial").exists() and (tmp_path / "D.npy.journal").exists()
    v, f = icosphere(3)
    totals = []
    D = geodesic_matrix(v, f, out=path, dtype=np.float32, callback=lambda d, t: totals.append(t))
    assert totals and totals[0] < len(v)
    np.testing.assert_array_equal(D, geodesic_matrix(v, f, dtype=np.float32))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D.npy", "D.npy.sha256.json"]


def test_too_little_free_disk_is_an_oserror_naming_the_path_and_the_bytes(sphere, tmp_path,
                                                                           monkeypatch):
    import collections
    import shutil

    v, f = sphere
    usage = collections.namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**6, 10**6 - 1000, 1000))
    with pytest.raises(OSError, match=rf"needs {128 + 162 * 162 * 8} bytes but {tmp_path} has 1000 "
                                      r"bytes free") as info:
        geodesic_matrix(v, f, out=tmp_path / "D.npy")
    assert info.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_a_disk_filling_up_mid_stream_is_an_oserror_and_the_run_resumes(sphere, tmp_path,
                                                                         monkeypatch):
    v, f = sphere
    path = tmp_path / "D.npy"
    real_pwrite, calls = os.pwrite, [0]

    def pwrite(fd, data, offset):
        calls[0] += 1
        if calls[0] == 4:  # the header, then two blocks, then a full disk
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_pwrite(fd, data, offset)

    monkeypatch.setattr(os, "pwrite", pwrite)
    needed = 128 + 162 * 162 * 8  # header and float64 rows
    with pytest.raises(OSError, match=rf"cannot write the streamed matrix {tmp_path}/D\.npy\."
                                      rf"partial \(No space left on device\).*needs {needed}"):
        geodesic_matrix(v, f, out=path, n_jobs=1)
    assert not path.exists()
    monkeypatch.setattr(os, "pwrite", real_pwrite)
    np.testing.assert_array_equal(geodesic_matrix(v, f, out=path), geodesic_matrix(v, f))
