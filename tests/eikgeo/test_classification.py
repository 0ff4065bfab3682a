"""Part 7 (classification): inputs, the contract, the HKS range choice, streamed GPS, the cache."""

import os
import re
import subprocess
import sys
import tempfile

import numpy as np
import pytest

import meshgeo
from eikgeo.parts import classify as classification
from eikgeo.report.answers import refill
from eikgeo.runtime import io as _io
from eikgeo.runtime.io import InputError
from tests.conftest import REPO_ROOT


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("classify")
    first = classification.run(out, quick=True, cache_dir=out / "cache", progress=False)
    return out, first


@pytest.fixture
def no_figures(monkeypatch):
    """Skip drawing (the figures are checked on the quick run): these tests check numbers."""
    monkeypatch.setattr(classification, "_figures", lambda *args, **kwargs: [])


def _family(folder, names, level=2):
    """Ellipsoids of one triangulation: 'subject' sets the proportions, 'pose' a small bend."""
    folder.mkdir(parents=True, exist_ok=True)
    v, f = meshgeo.icosphere(level)
    for name, (subject, pose) in names.items():
        w = v * [1.0, 1.0 + 0.5 * subject, 1.0 - 0.15 * subject]
        w = w + [0.0, 0.0, 0.05 * pose] * (w[:, 1:2] ** 2)
        meshgeo.write_mesh(folder / name, w, f)
    return folder


def test_result_follows_the_contract(quick_run):
    out, result = quick_run
    assert result["part"] == "classify" and "shape family" in result["data_source"]
    files = {fig["file"] for fig in result["figures"]}
    for name in ("shapedna", "gps", "hks", "mean_curvature"):
        assert f"classify/mds_{name}.png" in files
    assert "classify/hks_times.png" in files
    for fig in result["figures"]:
        assert (out / fig["file"]).stat().st_size > 10_000 and fig["item"] == "2.6"
    assert len(result["answers"]) == 5
    for qa in result["answers"]:
        assert qa["item"] == "2.6" and qa["answer"] == refill(qa, result["numbers"])
    assert result["rows"]


def test_accuracy_table_covers_every_descriptor_and_k(quick_run):
    _, result = quick_run
    acc = result["numbers"]["accuracy"]
    for k in result["numbers"]["ks"]:
        for name in ("ShapeDNA", "GPS", "GPS sign-aligned", "HKS"):
            assert f"{name} k={k}" in acc
    assert "mean curvature" in acc
    for a in acc.values():
        assert 0.0 <= a["subject"] <= 1.0 and 0.0 <= a["pose"] <= 1.0


def test_the_chosen_hks_range_is_the_best_and_is_used_in_the_table(quick_run):
    _, result = quick_run
    x = result["numbers"]
    ranges, chosen = x["hks_ranges"], x["hks_chosen"]
    assert {"local", "middle", "global", "full"} <= set(ranges)
    assert ranges["local"]["stop"] == pytest.approx(ranges["middle"]["start"])
    assert ranges["full"]["start"] == ranges["local"]["start"]
    assert ranges["full"]["stop"] == ranges["global"]["stop"]
    best = max(r["subject"] for r in ranges.values())
    assert ranges[chosen]["subject"] == best
    k = x["ks"][-1]
    assert x["accuracy"][f"HKS k={k}"]["subject"] == ranges[chosen]["subject"]
    assert f"Chosen: {chosen}" in result["answers"][3]["answer"]


def test_ids_are_one_based(quick_run):
    _, result = quick_run
    x = result["numbers"]
    assert min(x["subject_ids"]) == 1 and max(x["subject_ids"]) == 4
    assert min(x["pose_ids"]) == 1


def test_intrinsic_descriptors_find_the_subject(quick_run):
    # the family's subjects differ by ~9% in geodesic distances, its poses by ~2%: a spectral
    # descriptor must tell subjects apart far above chance (25% with 4 subjects)
    _, result = quick_run
    acc = result["numbers"]["accuracy"]
    k = result["numbers"]["ks"][-1]
    assert acc[f"ShapeDNA k={k}"]["subject"] >= 0.75
    assert acc[f"HKS k={k}"]["subject"] >= 0.75
    g = result["numbers"]["geodesic_distortion"]
    assert g["within_subject"] < 0.5 * g["between_subjects"]


def test_streamed_gps_distances_equal_the_direct_ones(tmp_path, rng):
    gps = rng.standard_normal((5, 40, 7)).astype(np.float32)
    files = []
    for i, g in enumerate(gps):
        files.append(tmp_path / f"g{i}.npy")
        np.save(files[-1], np.ascontiguousarray(g.T))  # one row per eigenfunction
    c = classification.column_products(files)
    for k in (3, 8):
        direct = classification.pairwise_distances(gps[:, :, :k - 1].astype(np.float64))
        assert np.allclose(classification.gps_distances(c, [k])[k], direct, atol=1e-9)
    flipped = gps * np.where(rng.random((5, 1, 7)) < 0.5, -1.0, 1.0).astype(np.float32)
    for i, g in enumerate(flipped):
        np.save(files[i], np.ascontiguousarray(g.T))
    aligned = classification.gps_distances(classification.column_products(files), [8],
                                           aligned=True)[8]
    signs = np.sign(np.einsum("avl,vl->al", flipped, flipped[0]))
    direct = classification.pairwise_distances((flipped * signs[:, None, :]).astype(np.float64))
    assert np.allclose(aligned, direct, atol=1e-9)


def test_labels_csv(tmp_path, no_figures):
    names = {"a.ply": (0, 0), "b.ply": (0, 1), "c.off": (1, 0), "d.ply": (1, 1)}
    folder = _family(tmp_path / "m", names)
    (tmp_path / "labels.csv").write_text(
        "file,label,pose\na.ply,thin,up\nb.ply,thin,down\nc.off,wide,up\nd.ply,wide,down\n")
    result = classification.run(tmp_path / "out", meshes=folder, labels=tmp_path / "labels.csv",
                                k=[5, 10], progress=False, n_jobs=1)
    x = result["numbers"]
    assert x["mesh_names"] == ["a", "b", "c", "d"] and x["subject_names"] == ["thin", "wide"]
    assert x["subject_ids"] == [1, 1, 2, 2] and x["pose_ids"] == [2, 1, 2, 1]
    assert x["gps_vertices"] == 162 and x["workers"] == 1
    assert x["accuracy"]["ShapeDNA k=10"]["subject"] == 1.0
    for qa in result["answers"]:
        assert qa["answer"] == refill(qa, x)


def test_labels_without_pose_score_subjects_only(tmp_path, no_figures):
    folder = _family(tmp_path / "m", {"a.ply": (0, 0), "b.ply": (0, 1), "c.ply": (1, 0)}, level=1)
    (tmp_path / "l.csv").write_text("file,label\na.ply,x\nb.ply,x\nc.ply,y\n")
    result = classification.run(tmp_path / "out", meshes=folder, labels=tmp_path / "l.csv",
                                k=[4, 8], progress=False, n_jobs=1)
    assert not result["numbers"]["has_pose"]
    assert "pose" not in result["numbers"]["accuracy"]["ShapeDNA k=8"]
    assert "No pose labels" in result["answers"][1]["answer"]


def test_faust_names_need_no_csv_and_the_given_hks_range_is_used(tmp_path, no_figures):
    names = {"tr_reg_000.ply": (0, 0), "tr_reg_001.ply": (0, 1), "tr_reg_010.off": (1, 0),
             "tr_reg_011.ply": (1, 1), "notes.txt": (0, 0)}
    folder = _family(tmp_path / "m", {n: sp for n, sp in names.items() if n != "notes.txt"},
                     level=1)
    (folder / "notes.txt").write_text("not a mesh")
    result = classification.run(tmp_path / "out", meshes=folder, k=[4, 8], hks_times=(0.01, 1.0),
                                progress=False, n_jobs=1)
    x = result["numbers"]
    assert x["subject_ids"] == [1, 1, 2, 2] and x["pose_ids"] == [1, 2, 1, 2]
    assert x["hks_chosen"] == "given"
    assert (x["hks_chosen_times"][0] == pytest.approx(0.01)
            and x["hks_chosen_times"][-1] == pytest.approx(1.0))
    assert "given with --hks-times" in result["answers"][3]["answer"]


def test_input_errors(tmp_path):
    folder = _family(tmp_path / "m", {"a.ply": (0, 0), "b.ply": (1, 0)}, level=1)
    with pytest.raises(InputError, match="no file named tr_reg_XYZ"):
        classification.run(tmp_path / "out", meshes=folder, progress=False)
    (tmp_path / "bad.csv").write_text("name,label\na.ply,x\n")
    with pytest.raises(InputError, match="needs columns file,label"):
        classification.run(tmp_path / "out", meshes=folder, labels=tmp_path / "bad.csv",
                           progress=False)
    (tmp_path / "gone.csv").write_text("file,label\na.ply,x\nz.ply,y\nq.off,y\n")
    with pytest.raises(InputError, match=re.escape(f"{folder / 'z.ply'}, {folder / 'q.off'}")):
        classification.run(tmp_path / "out", meshes=folder, labels=tmp_path / "gone.csv",
                           progress=False)
    with pytest.raises(ValueError, match="--labels labels the files of --meshes DIR"):
        classification.run(tmp_path / "out", labels=tmp_path / "bad.csv", progress=False)
    with pytest.raises(InputError, match="at least two registrations"):
        classification.run(tmp_path / "out", faust=folder, progress=False)


def test_meshes_must_share_a_vertex_count(tmp_path):
    folder = tmp_path / "m"
    meshgeo.write_mesh(folder / "a.ply", *meshgeo.icosphere(1))
    meshgeo.write_mesh(folder / "b.ply", *meshgeo.icosphere(2))
    (tmp_path / "l.csv").write_text("file,label\na.ply,x\nb.ply,y\n")
    with pytest.raises(ValueError, match="one vertex count"):
        classification.run(tmp_path / "out", meshes=folder, labels=tmp_path / "l.csv", k=[4, 8],
                           progress=False)


def test_n_jobs_reaches_the_process_pool(tmp_path, no_figures):
    names = {f"tr_reg_{i:03d}.ply": (i // 10, i % 10) for i in (0, 1, 10)}
    folder = _family(tmp_path / "m", names, level=1)
    result = classification.run(tmp_path / "out", meshes=folder, k=[4, 8], n_jobs=2, progress=False)
    assert result["numbers"]["workers"] == 2 and result["numbers"]["solver_threads"] == 1


def test_workers_are_capped_by_the_available_memory(tmp_path, monkeypatch, no_figures):
    names = {f"tr_reg_{i:03d}.ply": (i // 10, i % 10) for i in (0, 1, 10)}
    folder = _family(tmp_path / "m", names, level=1)
    # room for the part and one worker (what its memory check asks), not for two workers
    need = (classification.MEMORY_BASE + classification.MEMORY_PER_VERTEX * 162
            + classification.worker_bytes(162, 8) - classification.WORKER_BASE_BYTES)
    assert 0.75 * need < 2 * classification.worker_bytes(162, 8)
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: need)
    result = classification.run(tmp_path / "out", meshes=folder, k=[4, 8], n_jobs=2,
                                progress=False)
    assert result["numbers"]["workers"] == 1 and result["numbers"]["solver_threads"] == 2
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: None)
    assert classification.memory_workers(6890, 1000) > 2


def test_second_run_uses_the_cache_which_keeps_no_gps_file(tmp_path, monkeypatch, no_figures):
    names = {f"tr_reg_{i:03d}.ply": (i // 10, i % 10) for i in (0, 1, 10, 11)}
    folder = _family(tmp_path / "m", names, level=1)
    cache = tmp_path / "cache"
    run = lambda: classification.run(tmp_path / "out", meshes=folder, k=[4, 8],  # noqa: E731
                                     quick=True, cache_dir=cache, progress=False)
    with _io.cache_tally() as tally:
        first = run()
    assert tally["computed"] >= 5  # four bundles and the GPS distances
    # the GPS files were scratch: the cache keeps the distance matrices made from them
    assert list(cache.rglob("*.npy")) == [] and len(list(cache.rglob("gps-distances-*"))) == 1
    calls = []
    real = classification.mesh_bundle
    monkeypatch.setattr(classification, "mesh_bundle",
                        lambda *a, **kw: calls.append(1) or real(*a, **kw))
    with _io.cache_tally() as tally:
        second = run()
    # nothing is computed again: the report may call the part "from the cache"
    assert calls == [] and tally["computed"] == 0 and tally["read"] >= 5
    assert first["numbers"]["accuracy"] == second["numbers"]["accuracy"]
    # without the distances the GPS files are needed again: their bundles are recomputed
    for distances in cache.rglob("gps-distances-*"):
        distances.unlink()
    third = run()
    assert len(calls) == 4 and list(cache.rglob("*.npy")) == []
    assert third["numbers"]["accuracy"] == first["numbers"]["accuracy"]
    assert run()["numbers"]["accuracy"] == first["numbers"]["accuracy"] and len(calls) == 4


def test_progress_counts_every_mesh_on_one_bar(tmp_path, monkeypatch, no_figures):
    names = {f"tr_reg_{i:03d}.ply": (i // 10, i % 10) for i in (0, 1, 10, 11)}
    folder = _family(tmp_path / "m", names, level=1)
    seen = []
    with meshgeo.Progress(4, callback=lambda done, total: seen.append((done, total))) as bar:
        classification.run(tmp_path / "out", meshes=folder, k=[4, 8], quick=True, progress=bar)
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]  # the reference mesh too


def test_a_failing_mesh_is_named_and_left_out(tmp_path, no_figures):
    names = {f"tr_reg_{i:03d}.ply": (i // 10, i % 10) for i in (0, 1, 10, 11)}
    folder = _family(tmp_path / "m", names, level=1)
    (folder / "tr_reg_011.ply").write_bytes(b"ply\nformat nonsense\n")
    with pytest.warns(meshgeo.MeshWarning, match="tr_reg_011"):
        result = classification.run(tmp_path / "out", meshes=folder, k=[4, 8], n_jobs=1,
                                    progress=False)
    x = result["numbers"]
    assert x["mesh_names"] == ["tr_reg_000", "tr_reg_001", "tr_reg_010"]
    assert [f["mesh"] for f in x["failures"]] == ["tr_reg_011"] and x["failures"][0]["reason"]
    assert x["subject_ids"] == [1, 1, 2]


def test_column_products_in_blocks_equal_the_pairwise_sums(tmp_path, rng):
    gps = rng.standard_normal((4, 23, 5)).astype(np.float32)
    files = []
    for i, g in enumerate(gps):
        files.append(tmp_path / f"g{i}.npy")
        np.save(files[-1], np.ascontiguousarray(g.T))  # one row per eigenfunction
    direct = np.einsum("ivl,jvl->ijl", gps.astype(np.float64), gps.astype(np.float64))
    for block_bytes in (1, 8 * 23 * 4 * 3, 1 << 20):  # one row, 3 rows, everything at once
        c = classification.column_products(files, block_bytes=block_bytes)
        assert c.shape == (4, 4, 5) and np.allclose(c, direct, rtol=1e-12, atol=1e-12)
    np.save(files[2], np.ascontiguousarray(gps[2][:, :4].T))
    with pytest.raises(ValueError, match="one shape"):
        classification.column_products(files)
    np.save(files[2], gps[2].T)  # Fortran order: not a file mesh_bundle writes
    with pytest.raises(ValueError, match="C-ordered float32"):
        classification.column_products(files)
    np.save(files[2], np.ascontiguousarray(gps[2].T)[:, :-1])
    with open(files[2], "r+b") as fh:  # a header that promises more than the file holds
        data = fh.read().replace(b"(5, 22)", b"(5, 23)")
        fh.seek(0)
        fh.write(data)
    with pytest.raises(ValueError, match="shorter than its header"):
        classification.column_products(files)


_PEAK_SCRIPT = """
import resource, sys
import numpy as np
from eikgeo.parts import classify
files = sys.argv[1:]
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
classify.column_products(files, block_bytes=1 << 20, n_jobs=1)
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) // 1024)
"""


@pytest.mark.skipif(sys.platform != "linux", reason="ru_maxrss in kilobytes (Linux)")
def test_column_products_hold_one_block_not_the_files(tmp_path, rng):
    # memory-mapped and read whole, the files would all stay resident (the 2.7 GB of FAUST)
    files = []
    for i in range(20):  # 400 MB in all
        files.append(tmp_path / f"g{i}.npy")
        np.save(files[-1], rng.standard_normal((100, 50_000)).astype(np.float32))
    run = subprocess.run([sys.executable, "-c", _PEAK_SCRIPT, *map(str, files)], check=True,
                         capture_output=True, text=True, cwd=REPO_ROOT,
                         env={**os.environ, "PYTHONPATH": str(REPO_ROOT)})
    growth_mb = int(run.stdout.split()[-1])
    assert growth_mb < 100, f"column_products grew the peak RSS by {growth_mb} MB"


def test_loo_accuracy_and_distances():
    X = np.array([[0.0], [0.1], [5.0], [5.2], [10.0]])
    D = classification.pairwise_distances(X)
    assert np.allclose(D, np.abs(X - X.T))
    # the last point is alone in its class, so its nearest neighbour (5.2) is wrong
    assert classification.loo_nearest_neighbour_accuracy(D, [0, 0, 1, 1, 2]) == pytest.approx(4 / 5)
    assert classification.separation_ratio(D, [0, 0, 1, 1, 2]) > 1.0


def test_time_grid_contains_every_range():
    evals = np.array([0.0, 2.0, 3.0, 50.0])
    t = classification.time_grid(evals, 4)
    assert (t[0] == pytest.approx(4 * np.log(10) / 50.0)
            and t[-1] == pytest.approx(4 * np.log(10) / 2.0))
    for name, idx in classification.grid_ranges().items():
        assert len(idx) == classification.N_TIMES
        times = t[idx]
        assert np.allclose(np.diff(np.log(times)), np.log(times[1] / times[0]))  # an expspace


def test_without_a_cache_the_gps_files_are_removed(tmp_path, monkeypatch, no_figures):
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    names = {f"tr_reg_{i:03d}.ply": (i // 10, i % 10) for i in (0, 1, 10)}
    folder = _family(tmp_path / "m", names, level=1)
    classification.run(tmp_path / "out", meshes=folder, k=[4, 8], quick=True, progress=False)
    assert list((tmp_path / "tmp").iterdir()) == []
