"""Part 4 (canonical forms): inputs, outputs, the contract, the errors, warnings, the helpers."""

import re
import warnings

import meshio
import numpy as np
import pytest

import meshgeo
from eikgeo.parts import mds as canonical_forms
from eikgeo.report.answers import refill
from eikgeo.runtime.io import InputError


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mds")
    first = canonical_forms.run(out, quick=True, cache_dir=out / "cache", progress=False)
    second = canonical_forms.run(out, quick=True, cache_dir=out / "cache", progress=False)
    return out, first, second


def _ellipsoid(path, level=2):
    v, f = meshgeo.icosphere(level)
    meshgeo.write_mesh(path, v * [1.0, 0.6, 2.0], f)
    return path


def test_result_follows_the_contract(quick_run):
    out, result, _ = quick_run
    assert result["part"] == "mds" and result["title"] and result["data_source"]
    assert {"man1", "man2"} <= set(result["numbers"])
    for fig in result["figures"]:
        path = out / fig["file"]
        assert path.is_file() and path.stat().st_size > 10_000 and fig["caption"]
        assert fig["item"] == "1.4"
    for qa in result["answers"]:
        assert qa["item"] == "1.4" and qa["answer"] == refill(qa, result["numbers"])
    assert result["rows"]


def test_four_errors_are_reported_and_quoted_in_the_answer(quick_run):
    _, result, _ = quick_run
    answer = result["answers"][0]["answer"]
    for name in ("man1", "man2"):
        x = result["numbers"][name]
        for method in canonical_forms.METHODS:
            for kind in canonical_forms.DISTANCES:
                err = x[f"error_{method}_{kind}"]
                # a non-Euclidean metric cannot be embedded exactly, and MDS is far from useless
                assert 0 < x[f"relative_error_{method}_{kind}"] < 0.5
                assert f"{err:.4g}" in answer
        assert x["spherical_converged"]


def test_canonical_forms_remove_the_pose(quick_run):
    # two poses of one subject: their canonical forms are closer in shape than the poses
    _, result, _ = quick_run
    x = result["numbers"]
    assert x["spread_difference_canonical"] < x["spread_difference_original"]
    assert "are closer than the poses" in result["answers"][1]["answer"]


def test_canonical_forms_are_written_as_ply_meshes(quick_run):
    out, result, _ = quick_run
    assert result["numbers"]["outputs"] == ["man1_mds_classical.ply", "man1_mds_spherical.ply",
                                            "man2_mds_classical.ply", "man2_mds_spherical.ply"]
    back = meshio.read(out / "mds" / "man1_mds_spherical.ply")
    x = result["numbers"]["man1"]
    assert back.points.shape == (x["vertices"],
                                 3) and len(back.cells_dict["triangle"]) == x["faces"]
    # spherical MDS puts every vertex on the sphere of the reported radius
    assert np.allclose(np.linalg.norm(back.points, axis=1), x["spherical_radius"])
    assert back.point_data["geodesic_from_top"].max() == pytest.approx(x["max_geodesic"], rel=0.5)


def test_second_run_reads_the_cache_and_gives_the_same_numbers(quick_run):
    _, first, second = quick_run
    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k != "timings_s"}
        return x

    assert strip(first["numbers"]) == strip(second["numbers"])


def test_one_user_mesh_alone(tmp_path):
    mesh = _ellipsoid(tmp_path / "egg.off")
    result = canonical_forms.run(tmp_path / "out", mesh=[mesh], progress=False)
    assert result["numbers"]["meshes"] == ["egg"]
    assert "no second pose" in result["answers"][1]["answer"]
    assert "found nothing to remove" in result["answers"][2]["answer"]
    assert (tmp_path / "out" / "mds" / "egg_mds_classical.ply").is_file()
    for qa in result["answers"]:
        assert qa["answer"] == refill(qa, result["numbers"])


def test_damaged_cache_warnings_reach_the_user(tmp_path):
    # every geodesic matrix of the run (the original's and both embeddings') is cached; damage
    # them all: each must be reported, including those marched on the embeddings
    mesh = _ellipsoid(tmp_path / "egg.ply", level=1)
    cache = tmp_path / "cache"
    canonical_forms.run(tmp_path / "out", mesh=[mesh], cache_dir=cache, progress=False)
    files = sorted((cache / "geodesics").glob("*.npz"))
    assert len(files) == 3
    for path in files:
        path.write_bytes(path.read_bytes()[:-40])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        canonical_forms.run(tmp_path / "out", mesh=[mesh], cache_dir=cache, progress=False)
    damaged = [w for w in caught if "damaged cache" in str(w.message)]
    assert sorted(str(p) for p in files) == sorted(
        next(str(p) for p in files if str(p) in str(w.message)) for w in damaged)


def test_only_the_degenerate_face_warning_is_silenced():
    v, f = meshgeo.icosphere(1)
    flat = v.copy()
    flat[:, 2] = 0.0  # squashed: many faces degenerate, which is expected of an embedding
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        D = canonical_forms.embedded_geodesics(flat, f, None, 1)
    assert D.shape == (len(v), len(v)) and not caught
    assert canonical_forms.degenerate_face_count(flat, f) > 0


def test_too_many_meshes_are_refused(tmp_path):
    meshes = [_ellipsoid(tmp_path / f"m{i}.ply", level=0) for i in range(3)]
    with pytest.raises(ValueError, match="--mesh: give one mesh or a pair; got 3"):
        canonical_forms.run(tmp_path / "out", mesh=meshes, progress=False)


def test_missing_assignment_meshes_are_all_named(tmp_path):
    names = f"{tmp_path / 'man1.ply'}, {tmp_path / 'man2.ply'} do not exist"
    with pytest.raises(InputError, match=re.escape(names)):
        canonical_forms.run(tmp_path / "out", assets=tmp_path, progress=False)


def test_missing_user_mesh_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match=re.escape(str(tmp_path / "x.ply")) + " does not exist"):
        canonical_forms.run(tmp_path / "out", mesh=[tmp_path / "x.ply"], progress=False)


def test_procrustes_recovers_a_rigid_motion(rng):
    v, _ = meshgeo.icosphere(1)
    v = v * [1.0, 2.0, 3.0]
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    moved = v @ q.T + [5.0, -1.0, 2.0]
    R = canonical_forms.procrustes_rotation(moved, v)
    back = (moved - moved.mean(axis=0)) @ R + v.mean(axis=0)
    assert np.allclose(back, v, atol=1e-12)
    assert np.allclose(canonical_forms.principal_spreads(moved),
                       canonical_forms.principal_spreads(v))


def test_largest_component_is_kept():
    small, fs = meshgeo.icosphere(0)
    big, fb = meshgeo.icosphere(1)
    v = np.vstack([small, big + 5.0])
    f = np.vstack([fs, fb + len(small)])
    kept_v, kept_f, kept = canonical_forms.largest_component(v, f)
    assert np.array_equal(kept, np.arange(len(small), len(v)))
    assert np.array_equal(kept_v, big + 5.0) and np.array_equal(kept_f, fb)


def test_n_jobs_reaches_the_geodesic_matrices(tmp_path, monkeypatch):
    mesh = _ellipsoid(tmp_path / "egg.ply", level=1)
    seen = []
    real = canonical_forms._mesh_cache.geodesic_matrix
    monkeypatch.setattr(canonical_forms._mesh_cache, "geodesic_matrix",
                        lambda *a, n_jobs=None, **kw: seen.append(n_jobs)
                        or real(*a, n_jobs=n_jobs, **kw))
    monkeypatch.setattr(canonical_forms, "_figures", lambda *args, **kwargs: [])
    canonical_forms.run(tmp_path / "out", mesh=[mesh], n_jobs=2, progress=False)
    assert seen == [2, 2, 2]  # the original's matrix and both embeddings'


def test_embedding_cache_follows_the_mds_code(tmp_path, monkeypatch, rng):
    """A cached embedding is the current code's: a change of `meshgeo.mds` computes it again."""
    points = rng.standard_normal((20, 3))
    D = meshgeo.great_circle_distances(points / np.linalg.norm(points, axis=1, keepdims=True))
    calls = []
    real_embed = canonical_forms.embed
    monkeypatch.setattr(canonical_forms, "embed", lambda *a, **k: calls.append(1) or real_embed(
        *a, **k))
    canonical_forms.cached_embed(D, tmp_path, "x", probe=False)
    canonical_forms.cached_embed(D, tmp_path, "x", probe=False)
    assert len(calls) == 1  # the second call read the cache
    real_key = meshgeo.code_key
    monkeypatch.setattr(meshgeo, "code_key", lambda *names, **kw: "edited" + real_key(*names, **kw))
    canonical_forms.cached_embed(D, tmp_path, "x", probe=False)
    assert len(calls) == 2
