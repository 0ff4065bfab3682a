"""fmm.PointCloudMarcher: the sphere's great circles, the exact mesh geodesic of FAUST's vertices
(tvb-gdist) against potpourri3d's heat method on the same cloud, farthest points, bad input."""

import numpy as np
import pytest

from fmm import PointCloudMarcher
from fmm.point_cloud import cloud_triangles
from meshgeo import read_mesh
from tests.conftest import data_file, require_oracle


def _sphere(n, seed=0):
    p = np.random.default_rng(seed).standard_normal((n, 3))
    return p / np.linalg.norm(p, axis=1)[:, None]


def _mean_relative_error(d, exact, source):
    keep = np.arange(len(exact)) != source
    return float(np.mean(np.abs(d[keep] - exact[keep]) / exact[keep]))


def test_planar_grid_distances_are_euclidean():
    # a flat convex cloud: the point-source update is exact on flat triangles, so the march is
    # exact wherever the straight segment crosses triangles (up to MeshMarcher's float32 lengths,
    # 1e-6 relative), and never shorter than the chord
    x, y = np.meshgrid(np.arange(15.0), np.arange(15.0))
    p = np.column_stack([x.ravel() + 0.01 * y.ravel() ** 2, y.ravel(), np.zeros(225)])
    d = PointCloudMarcher(p, n_neighbors=10).distance(112)
    exact = np.linalg.norm(p - p[112], axis=1)
    assert d[112] == 0 and (d >= exact * (1 - 2e-6)).all()
    assert np.median(np.abs(d - exact) / np.maximum(exact, 1)) < 2e-6
    assert np.abs(d - exact).max() < 0.1 * exact.max()


def test_sphere_converges_to_great_circles():
    errors = []
    for n in (500, 2000, 8000):
        p = _sphere(n, 1)
        d = PointCloudMarcher(p).distance(0)
        exact = np.arccos(np.clip(p @ p[0], -1, 1))
        errors.append(float(np.abs(d - exact)[1:].mean()))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.01


def test_distances_farthest_points_and_rigid_motion():
    p = _sphere(1500, 2)
    marcher = PointCloudMarcher(p)
    rows = marcher.distances([0, 7, 9], symmetric=False)
    np.testing.assert_allclose(rows[1], marcher.distance(7), rtol=1e-12)
    points, radius = marcher.farthest_points(2, return_radius=True)
    assert points[0] == 0 and p[points[1]] @ p[0] < -0.95 and radius[1] > 3.0
    # a power-of-two scaling changes no rounding decision: the same triangles, twice the values
    np.testing.assert_allclose(PointCloudMarcher(2.0 * p).distance(0), 2.0 * marcher.distance(0),
                               rtol=1e-6)
    # a translation rounds the coordinates otherwise, and near-ties of the empty-circle test
    # (accepted within 1e-4 of the neighbourhood size) may fall the other way (a few triangles)
    shifted = PointCloudMarcher(p + 5.0).distance(0)
    assert np.abs(shifted - marcher.distance(0)).mean() < 5e-3  # measured 1.7e-3


def test_cloud_triangles_are_distinct_sorted_rows():
    faces = cloud_triangles(_sphere(300, 3))
    assert (np.diff(faces, axis=1) > 0).all()
    assert len(np.unique(faces, axis=0)) == len(faces)


@pytest.fixture(scope="module")
def faust():
    return read_mesh(data_file("faust", "tr_reg_000.off"))


@pytest.mark.slow
def test_faust_cloud_against_exact_mesh_geodesics_and_potpourri3d(faust):
    # mean relative error against tvb-gdist on the mesh (6 sources): measured 5.7 % for the
    # march, 6.0 % for potpourri3d's PointCloudHeatSolver; both are dominated by the places where
    # the pose brings two parts within a sample spacing (the fans bridge them). Source 0 has no
    # such shortcut: 0.47 % against 2.4 %
    from validation.gdist_oracle import gdist_distance

    pp3d = require_oracle("potpourri3d")
    require_oracle("gdist")
    v, f = faust
    marcher = PointCloudMarcher(v)
    heat = pp3d.PointCloudHeatSolver(v)
    ours, theirs = [], []
    for s in (0, 1000, 2500, 4000, 5500, 6800):
        exact = gdist_distance(v, f, [s])
        ours.append(_mean_relative_error(marcher.distance(s), exact, s))
        theirs.append(_mean_relative_error(heat.compute_distance(s), exact, s))
    assert np.mean(ours) < np.mean(theirs)
    assert ours[0] < 0.5 * theirs[0]


@pytest.mark.parametrize(("points", "kwargs", "error", "match"), [
    (np.full((50, 3), np.nan), {}, ValueError, "`points` must be finite"),
    (np.vstack([_sphere(60), _sphere(60)[:1]]), {}, ValueError,
     "`points` holds 2 points equal to another"),
    (_sphere(20), {}, ValueError, "fewer than `n_neighbors` \\+ 1 = 31"),
    (np.zeros((1, 3)), {}, ValueError, "`points` holds a single point"),
    (np.outer(np.arange(40.0), [1.0, 0.0, 0.0]), {}, ValueError, "lie on one line"),
    (_sphere(40), {"n_neighbors": True}, TypeError, "`n_neighbors` must be an integer"),
])
def test_bad_input_is_refused_naming_the_argument(points, kwargs, error, match):
    with pytest.raises(error, match=match):
        PointCloudMarcher(points, **kwargs)
