"""Part 7 (classification): contract, the accuracy table, helpers, and the cache."""

import numpy as np
import pytest

from eikgeo import classification


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("classify")
    first = classification.run(out, quick=True, cache_dir=out / "cache", progress=False)
    second = classification.run(out, quick=True, cache_dir=out / "cache", progress=False)
    return out, first, second


def test_result_follows_the_contract(quick_run):
    out, result, _ = quick_run
    assert result["part"] == "classify" and "shape family" in result["data_source"]
    files = {fig["file"] for fig in result["figures"]}
    for name in ("shapedna", "gps", "hks", "mean_curvature"):
        assert f"classify/mds_{name}.png" in files
    assert "classify/hks_times.png" in files
    for fig in result["figures"]:
        assert (out / fig["file"]).stat().st_size > 10_000
    assert len(result["answers"]) == 5


def test_accuracy_table_covers_every_descriptor_and_k(quick_run):
    _, result, _ = quick_run
    acc = result["numbers"]["accuracy"]
    for k in result["numbers"]["ks"]:
        for name in ("ShapeDNA", "GPS", "GPS sign-aligned", "HKS"):
            assert f"{name} k={k}" in acc
    assert "mean curvature" in acc
    for a in acc.values():
        assert 0.0 <= a["subject"] <= 1.0 and 0.0 <= a["pose"] <= 1.0


def test_intrinsic_descriptors_find_the_subject(quick_run):
    # the family's subjects differ by ~9% in geodesic distances, its poses by ~2%: a spectral
    # descriptor must tell subjects apart far above chance (25% with 4 subjects)
    _, result, _ = quick_run
    acc = result["numbers"]["accuracy"]
    k = result["numbers"]["ks"][-1]
    assert acc[f"ShapeDNA k={k}"]["subject"] >= 0.75
    assert acc[f"HKS k={k}"]["subject"] >= 0.75
    g = result["numbers"]["geodesic_distortion"]
    assert g["within_subject"] < 0.5 * g["between_subjects"]


def test_second_run_uses_the_cache(quick_run):
    _, first, second = quick_run
    assert first["numbers"]["accuracy"] == second["numbers"]["accuracy"]
    assert first["figures"] == second["figures"]


def test_loo_accuracy_and_distances():
    X = np.array([[0.0], [0.1], [5.0], [5.2], [10.0]])
    D = classification.pairwise_distances(X)
    assert np.allclose(D, np.abs(X - X.T))
    # the last point is alone in its class, so its nearest neighbour (5.2) is wrong
    assert classification.loo_nearest_neighbour_accuracy(D, [0, 0, 1, 1, 2]) == pytest.approx(4 / 5)


def test_sign_alignment_undoes_flips():
    rng = np.random.default_rng(2)
    ref = rng.standard_normal((40, 6))
    flipped = ref * np.array([1, -1, 1, -1, -1, 1])
    assert np.allclose(classification.sign_aligned(flipped, ref), ref)


def test_hks_times_follow_the_spectrum():
    evals = np.array([0.0, 2.0, 3.0, 50.0])
    t = classification.hks_times(evals, 4)
    assert len(t) == classification.N_TIMES
    assert t[0] == pytest.approx(4 * np.log(10) / 50.0) and t[-1] == pytest.approx(4 * np.log(10) / 2.0)
    assert np.allclose(np.diff(np.log(t)), np.log(t[1] / t[0]))
