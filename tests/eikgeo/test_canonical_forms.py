"""Part 4 (canonical forms): the contract, the errors, and the helpers."""

import re

import numpy as np
import pytest

import meshgeo
from eikgeo import canonical_forms
from eikgeo._io import InputError


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mds")
    first = canonical_forms.run(out, quick=True, cache_dir=out / "cache", progress=False)
    second = canonical_forms.run(out, quick=True, cache_dir=out / "cache", progress=False)
    return out, first, second


def test_result_follows_the_contract(quick_run):
    out, result, _ = quick_run
    assert result["part"] == "mds" and result["title"] and result["data_source"]
    assert {"man1", "man2"} <= set(result["numbers"])
    for fig in result["figures"]:
        path = out / fig["file"]
        assert path.is_file() and path.stat().st_size > 10_000 and fig["caption"]
    assert all(qa["question"] and qa["answer"] for qa in result["answers"])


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


def test_second_run_reads_the_cache_and_gives_the_same_numbers(quick_run):
    _, first, second = quick_run
    strip = lambda x: {k: v for k, v in x.items() if k != "timings_s"}  # noqa: E731
    assert strip(first["numbers"]) == strip(second["numbers"])


def test_missing_assignment_mesh_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match=re.escape(str(tmp_path / "man1.ply")) + " does not exist"):
        canonical_forms.run(tmp_path / "out", assets=tmp_path, progress=False)


def test_procrustes_recovers_a_rigid_motion(rng):
    v, _ = meshgeo.icosphere(1)
    v = v * [1.0, 2.0, 3.0]
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    moved = v @ q.T + [5.0, -1.0, 2.0]
    R = canonical_forms.procrustes_rotation(moved, v)
    back = (moved - moved.mean(axis=0)) @ R + v.mean(axis=0)
    assert np.allclose(back, v, atol=1e-12)
    assert np.allclose(canonical_forms.principal_spreads(moved), canonical_forms.principal_spreads(v))


def test_largest_component_is_kept():
    small, fs = meshgeo.icosphere(0)
    big, fb = meshgeo.icosphere(1)
    v = np.vstack([small, big + 5.0])
    f = np.vstack([fs, fb + len(small)])
    kept_v, kept_f, kept = canonical_forms.largest_component(v, f)
    assert np.array_equal(kept, np.arange(len(small), len(v)))
    assert np.array_equal(kept_v, big + 5.0) and np.array_equal(kept_f, fb)
