"""Part 6 (spectral figures): contract and the numbers the answers are written from."""

import numpy as np
import pytest

import meshgeo
from eikgeo import spectral_figures


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("spectral")
    return out, spectral_figures.run(out, quick=True, cache_dir=out / "cache", progress=False)


def test_result_follows_the_contract(quick_run):
    out, result = quick_run
    assert result["part"] == "spectral"
    files = {fig["file"] for fig in result["figures"]}
    assert {"spectral/eigenfunctions_half_cotangent.png", "spectral/eigenfunctions_uniform.png",
            "spectral/mean_curvature.png", "spectral/band_limited.png"} <= files
    for fig in result["figures"]:
        assert (out / fig["file"]).stat().st_size > 10_000
    assert len(result["answers"]) == 6


def test_first_eigenpair_is_zero_and_constant(quick_run):
    _, result = quick_run
    for x in result["numbers"]["first_eigenpair"].values():
        assert abs(x["lambda0"]) < 1e-8 * x["lambda1"] + 1e-10
        assert x["phi0_relative_spread"] < 1e-8


def test_isometric_pairs_have_matching_eigenfunctions(quick_run):
    _, result = quick_run
    for p in result["numbers"]["pairs"].values():
        # nearly isometric poses: the eigenfunctions correspond up to sign, except inside a
        # near-degenerate pair, whose span still agrees (cosines stay well above 1/√2)
        assert all(abs(c) > 0.7 for c in p["cosine_diagonal"])
        assert max(p["eigenvalue_relative_difference"]) < 0.05


def test_band_limited_error_decreases_with_k(quick_run):
    _, result = quick_run
    for errors in result["numbers"]["band_limited_relative_error"].values():
        values = list(errors.values())
        assert all(a >= b for a, b in zip(values, values[1:]))
    # the smooth distance function is captured far better than the delta
    err = result["numbers"]["band_limited_relative_error"]
    assert err["half_cotangent_distance"]["k50"] < 0.2 * err["half_cotangent_delta"]["k50"]


def test_distance_laplacian_is_about_one_over_r(quick_run):
    # Δr = 1/r near a point source on a smooth surface; M⁻¹L = −Δ with L = D − W
    _, result = quick_run
    assert 0.5 < result["numbers"]["half_cotangent_minus_r_times_MinvL_distance_near_source"] < 1.5


def test_cosine_matrix_sees_sign_flips():
    rng = np.random.default_rng(1)
    mass = rng.uniform(0.5, 2.0, 30)
    phi = rng.standard_normal((30, 3))
    C = spectral_figures.cosine_matrix(phi, phi * [1.0, -1.0, 2.0], mass)
    assert np.allclose(np.diag(C), [1.0, -1.0, 1.0])


def test_mean_curvature_of_a_sphere():
    v, f = meshgeo.icosphere(3, radius=2.0)
    h = spectral_figures.signed_mean_curvature(v, f, "half_cotangent")
    assert np.allclose(h, 0.5, rtol=1e-3)  # H = 1/R, outward normals give H > 0
