"""fmm.IntrinsicMarcher: geodesics on the intrinsic Delaunay cover of any mesh; tvb-gdist as the
oracle on FAUST with slivers and fins, today's MeshMarcher as the bar."""

import warnings

import numpy as np
import pytest

from fmm import IntrinsicMarcher, MeshMarcher
from meshgeo import MeshWarning, grid_mesh, read_mesh
from tests.conftest import data_file, require_oracle
from validation.bench.robust import squeezed, with_fins


def test_fin_is_reached_by_unfolding_across_its_edge():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]])
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])
    d = IntrinsicMarcher(v, f).distance(1)
    # the table stores float32 lengths and layouts (MeshMarcher's): 6e-8 relative each
    assert np.allclose(d, [1, 0, 1, np.sqrt(2), 1 / np.sqrt(2) + 1], rtol=1e-6, atol=0)


def test_flat_grid_with_a_sliver_is_euclidean_to_first_order():
    v, f = grid_mesh(30, 30, jitter=0.2, seed=1)
    p, q, r = f[400]
    mid = 0.5 * (v[q] + v[r])
    v[p] = mid + 1e-6 * (v[p] - mid)  # a sliver of aspect 1e6 (its neighbours fold)
    d = IntrinsicMarcher(v, f).distance(435)
    exact = np.linalg.norm(v - v[435], axis=1)
    assert (d >= exact * (1 - 1e-9)).all()  # never shorter than the chord on a flat mesh
    # measured 1.2e-5 (without the unfolded updates about 2.6e-4)
    assert np.mean(np.abs(d - exact)[exact > 0] / exact[exact > 0]) < 1e-4


def test_unreferenced_vertex_and_sources():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    m = IntrinsicMarcher(v, np.array([[0, 1, 2]]))
    assert np.isinf(m.distance(0)[3]) and m.distance(3)[3] == 0
    assert m.distance([1, 2])[0] == 1.0
    assert m.distances([0, 1]).shape == (2, 4)
    pts, radius = m.farthest_points(3, return_radius=True)
    assert len(set(pts.tolist())) == 3 and radius[1] >= radius[2]


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"faces": [[0, 0, 1]]}, ValueError, "all 1 faces repeat a vertex"),
    ({"faces": [[0, 1, 7]]}, ValueError, "faces"),
    ({"mollify_factor": -1.0}, ValueError, "`mollify_factor` must be finite"),
    ({"mollify_factor": "x"}, TypeError, "`mollify_factor` must be a real number"),
])
def test_bad_input_is_refused(kwargs, error, match):
    args = {"vertices": np.eye(3), "faces": [[0, 1, 2]], **kwargs}
    with pytest.raises(error, match=match):
        IntrinsicMarcher(args.pop("vertices"), args.pop("faces"), **args)


def test_bad_sources_are_refused():
    m = IntrinsicMarcher(np.eye(3), [[0, 1, 2]])
    with pytest.raises(ValueError, match="`sources` must lie in 0 .. 2"):
        m.distance(3)
    with pytest.raises(ValueError, match="`sources` must be"):
        m.distance(0.5)


@pytest.mark.slow
def test_faust_slivers_and_fins_against_tvb_gdist():
    # mean relative error against tvb-gdist (6 sources, the bench): tr_reg_000 0.285 %
    # (MeshMarcher 0.238 %), with 200 slivers of squeeze 1e-6 0.310 % (0.273 %), with 300 fins on
    # the manifold part 0.285 % (0.241 %): within 1.2 times today's marcher (without the unfolded
    # updates 0.50 %, twice it)
    from validation.gdist_oracle import gdist_distance

    require_oracle("gdist")
    v, f = read_mesh(data_file("faust", "tr_reg_000.off"))
    fv, ff = with_fins(v, f, 300)
    for mv, mf, rv, rf in ((squeezed(v, f, 200, 1e-6), f) * 2, (fv, ff, v, f)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MeshWarning)
            ours, raw = IntrinsicMarcher(mv, mf), MeshMarcher(mv, mf)
        for s in (0, 2500):
            exact = gdist_distance(rv, rf, [s])
            keep = np.isfinite(exact) & (np.arange(len(exact)) != s)
            e_ours = np.mean(np.abs(ours.distance(s)[: len(exact)] - exact)[keep] / exact[keep])
            e_raw = np.mean(np.abs(raw.distance(s)[: len(exact)] - exact)[keep] / exact[keep])
            assert e_ours < 0.005
            assert e_ours < 1.4 * e_raw
