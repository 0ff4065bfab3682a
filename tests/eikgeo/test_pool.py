"""Part 2 — optical path length and Snell's law."""

import numpy as np
import pytest
import scipy.io

from eikgeo import InputError, pool
from tests.conftest import data_file


def _two_layers(rows=120, cols=160, surface=50, n1=1.0, n2=1.5):
    n = np.full((rows, cols), n1)
    n[surface:] = n2
    return n


def _refracted_ray(theta1_deg, n1, n2, surface, cols_start=10.0, rows=120):
    """A polyline from row 0 to the bottom obeying Snell exactly at the row ``surface``."""
    t1 = np.radians(theta1_deg)
    t2 = np.arcsin(n1 * np.sin(t1) / n2)
    up = np.linspace(0, surface, 60)
    down = np.linspace(surface, rows - 1, 80)[1:]
    col_at_surface = cols_start + surface * np.tan(t1)
    path = np.r_[np.c_[up, cols_start + up * np.tan(t1)],
                 np.c_[down, col_at_surface + (down - surface) * np.tan(t2)]]
    return path, np.degrees(t2)


@pytest.mark.parametrize("theta1", [10.0, 35.0, 60.0])
def test_snell_check_recovers_exact_angles(theta1):
    n1, n2, surface = 1.0, 1.5, 50
    n = _two_layers(surface=surface, n1=n1, n2=n2)
    path, theta2 = _refracted_ray(theta1, n1, n2, surface)
    crossing = pool.interface_crossing(path, n)
    assert crossing["top"] == surface - 1 and crossing["bottom"] == surface
    snell = pool.snell_check(path, n, crossing, window=25)
    assert snell["air"]["theta_deg"] == pytest.approx(theta1, abs=1e-9)
    assert snell["water"]["theta_deg"] == pytest.approx(theta2, abs=1e-9)
    assert snell["air"]["n_sin_theta"] == pytest.approx(snell["water"]["n_sin_theta"], rel=1e-12)


def test_snell_invariant_constant_on_a_straight_ray():
    n = np.full((50, 50), 1.2)
    path = np.c_[np.linspace(0, 40, 81), np.linspace(0, 30, 81)]
    inv = pool.snell_invariant(path, n)
    assert np.allclose(inv, 1.2 * 0.6)          # sin θ = 30 / 50 against the vertical


def _check(result, out_dir):
    assert set(result) == {"part", "title", "figures", "numbers", "answers", "data_source"}
    assert [f["file"] for f in result["figures"]] == ["pool/pool_paths.png", "pool/pool_opl_map.png",
                                                      "pool/pool_snell.png"]
    for fig in result["figures"]:
        assert (out_dir / fig["file"]).stat().st_size > 0
    x = result["numbers"]
    assert x["opl_symmetry_rel_diff"] < 0.01                   # acceptance: symmetric within 1%
    # the OPL lies between n_air and n_water times the straight distance, and below the straight
    # segment's OPL (the ray minimises it)
    (r0, c0), (r1, c1) = x["water_point_rc"], x["air_point_rc"]
    d = np.hypot(r1 - r0, c1 - c0) * x["spacing_px"]
    assert x["n_air"] * d <= x["opl_water_to_air_fmm"] <= x["straight_line_opl"] * 1.005
    assert x["snell_theta_water_deg"] < x["snell_theta_air_deg"]   # bends towards the normal
    return x


def test_procedural_pool_run(tmp_path):
    x = _check(pool.run(tmp_path, quick=True, progress=False), tmp_path)
    # Chord angles from a traced path with position error e over a chord of length L are off by
    # about e/L rad; the quick grid has short chords (a few px), so allow 5% on n sin θ.
    assert x["snell_rel_diff"] < 0.05


@pytest.mark.slow
def test_real_pool(tmp_path):
    assets = data_file("assignment", "pool.mat").parent
    x = _check(pool.run(tmp_path, assets=assets, progress=False), tmp_path)
    assert x["image_shape"] == [500, 800] and x["water_point_rc"] == [499, 399]
    # chords of >= 10 px with sub-pixel tracing error: n sin θ within 2%
    assert x["snell_rel_diff"] < 0.02


def test_missing_and_unreadable_pool(tmp_path):
    with pytest.raises(InputError, match=r"pool indices of refraction not found: .*pool.mat does not exist"):
        pool.run(tmp_path, assets=tmp_path, progress=False)
    scipy.io.savemat(tmp_path / "pool.mat", {"m": np.ones((4, 4))})
    with pytest.raises(InputError, match=r"has no variable 'n' \(found \['m'\]\)"):
        pool.run(tmp_path, assets=tmp_path, progress=False)
    scipy.io.savemat(tmp_path / "pool.mat", {"n": np.zeros((600, 600))})
    with pytest.raises(InputError, match=r"must be finite and > 0; found range \[0.0, 0.0\]"):
        pool.run(tmp_path, assets=tmp_path, progress=False)
    scipy.io.savemat(tmp_path / "pool.mat", {"n": np.ones((100, 100))})
    with pytest.raises(InputError, match=r"the water point \(x, y\) = \(399, 499\) lies outside it"):
        pool.run(tmp_path, assets=tmp_path, progress=False)
