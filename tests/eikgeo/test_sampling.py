"""Part 5 (farthest point sampling): the contract, covering radii, the weighted variant."""

import numpy as np
import pytest

import meshgeo
from eikgeo import sampling


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fps")
    return out, sampling.run(out, quick=True, cache_dir=out / "cache", progress=False)


def test_result_follows_the_contract(quick_run):
    out, result = quick_run
    assert result["part"] == "fps" and result["data_source"]
    assert len(result["figures"]) == 2
    for fig in result["figures"]:
        assert (out / fig["file"]).stat().st_size > 10_000 and fig["caption"]
    assert len(result["answers"]) == 2


def test_covering_radius_shrinks_and_stays_near_the_hexagonal_bound(quick_run):
    _, result = quick_run
    counts = result["numbers"]["sample_counts"]
    names = [k for k in result["numbers"] if isinstance(result["numbers"][k], dict) and "area" in result["numbers"][k]]
    assert len(names) == 3
    for name in names:
        x = result["numbers"][name]
        radii = [x[f"covering_radius_n{n}"] for n in counts]
        assert all(a > b for a, b in zip(radii, radii[1:]))
        # greedy FPS is a 2-approximation of the optimal covering radius, and the optimum on a
        # surface of area A is at least about the hexagonal radius (Kershner); 1/2 allows for the
        # curved surface and the discrete vertex set, 4 for the factor 2 and the same effects
        for n in counts:
            assert 0.5 < x[f"covering_over_hexagonal_n{n}"] < 4.0


def test_weighted_sampling_prefers_curved_regions(quick_run):
    _, result = quick_run
    for name, x in result["numbers"].items():
        if isinstance(x, dict) and "curved_quarter_share_weighted" in x:
            assert x["curved_quarter_share_weighted"] > x["curved_quarter_share_uniform"]


def test_curvature_cost_is_one_plus_normalised_clipped_curvature():
    v, f = meshgeo.capsule(0.2, 1.0, n_around=16)
    cost = sampling.curvature_cost(v, f)
    assert cost.min() >= 1.0 and np.isfinite(cost).all()
    assert np.mean(cost - 1.0) == pytest.approx(1.0)  # |H| / mean |H| has mean 1 (after clipping)


def test_hexagonal_covering_radius():
    # n hexagons of circumradius r tile the area: A = n * 3√3/2 * r²
    r = sampling.hexagonal_covering_radius(3 * np.sqrt(3) / 2 * 100, 100)
    assert r == pytest.approx(1.0)


def test_sample_prefix_property():
    v, f = meshgeo.icosphere(2)
    points, radius = sampling.sample(v, f, 20, first=0)
    short, _ = sampling.sample(v, f, 5, first=0)
    assert np.array_equal(points[:6], short) and len(set(points.tolist())) == 21
    assert np.all(np.diff(radius[1:]) <= 1e-12)
