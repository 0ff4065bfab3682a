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


def _folded_sheet(h=0.1, r=0.15, length=2.0, width=1.0, seed=0):
    """A strip folded back on itself around a half cylinder of radius ``r``: two flat sheets
    ``2 r`` apart (3 sample spacings ``h`` at the default), jittered grid samples. Returns the
    points and their arc-length coordinates ``(s, w)`` on the unfolded strip."""
    rng = np.random.default_rng(seed)
    arc = np.pi * r
    s, w = np.meshgrid(np.arange(0, 2 * length + arc, h), np.arange(0, width, h))
    s = np.clip(s.ravel() + rng.uniform(-0.2, 0.2, s.size) * h, 0, 2 * length + arc)
    w = w.ravel() + rng.uniform(-0.2, 0.2, s.size) * h
    on_arc = (s >= length) & (s < length + arc)
    x = np.where(s < length, length - s, s - length - arc)
    x = np.where(on_arc, -r * np.sin((s - length) / r), x)
    z = np.where(s < length, r, np.where(on_arc, r * np.cos((s - length) / r), -r))
    return np.column_stack([x, w, z]), s, w


def test_bridges_between_close_sheets_are_cut():
    # the geodesic from the top sheet to the bottom one goes around the fold; the fans of the
    # 20 nearest neighbours reach across the gap: uncut, the march takes those bridges (a third
    # of the way); cut, most of the way (measured medians 0.35 and 0.76 of the unfolded length)
    p, s, w = _folded_sheet()
    top = int(np.argmin(np.abs(s - 1.0) + np.abs(w - 0.5)))
    bottom = np.flatnonzero(s > 2.0 + np.pi * 0.15 + 0.5)
    along = np.hypot(s[bottom] - s[top], w[bottom] - w[top])
    uncut = PointCloudMarcher(p, max_slope=None).distance(top)[bottom] / along
    cut = PointCloudMarcher(p).distance(top)[bottom] / along
    assert np.median(uncut) < 0.5 < 0.7 < np.median(cut)
    assert np.isfinite(cut).all() and (cut < 1.0 + 0.05).all()


def test_cut_never_splits_the_cloud():
    # two sheets far from any fold (two parallel squares): bridging triangles are all that joins
    # them; cutting would split the cloud, so they are kept and every point stays reachable
    rng = np.random.default_rng(2)
    a = rng.random((300, 3)) * [1.0, 1.0, 0.0]
    p = np.vstack([a, a[:, [0, 1, 2]] + [0.013, 0.017, 0.15]])
    d = PointCloudMarcher(p).distance(0)
    assert np.isfinite(d).all()


def test_cloud_triangles_are_distinct_sorted_rows():
    faces = cloud_triangles(_sphere(300, 3))
    assert (np.diff(faces, axis=1) > 0).all()
    assert len(np.unique(faces, axis=0)) == len(faces)


#: sources of the FAUST cloud tests, spread over the body
CLOUD_SOURCES = (0, 1000, 2500, 4000, 5500, 6800)


def _cloud_errors(v, f, marcher, variant):
    """Mean relative errors against tvb-gdist on the mesh ``(v, f)``, a source of
    `CLOUD_SOURCES` each: ``marcher``'s, ``variant``'s and potpourri3d's PointCloudHeatSolver's."""
    from validation.gdist_oracle import gdist_distance

    pp3d = require_oracle("potpourri3d")
    require_oracle("gdist")
    heat = pp3d.PointCloudHeatSolver(v)
    ours, other, theirs = [], [], []
    for s in CLOUD_SOURCES:
        exact = gdist_distance(v, f, [s])
        ours.append(_mean_relative_error(marcher.distance(s), exact, s))
        other.append(_mean_relative_error(variant.distance(s), exact, s))
        theirs.append(_mean_relative_error(heat.compute_distance(s), exact, s))
    return ours, other, theirs


@pytest.fixture(scope="module")
def faust():
    return read_mesh(data_file("faust", "tr_reg_000.off"))


@pytest.mark.slow
def test_faust_cloud_against_exact_mesh_geodesics_and_potpourri3d(faust):
    # mean relative error against tvb-gdist on the mesh (6 sources): measured 2.3 % for the march
    # (2.5 % without the tilted cut, 4.0 % with the slope cut only, 5.0 % with nothing cut),
    # 6.0 % for potpourri3d's PointCloudHeatSolver; what remains is where the pose brings two
    # parts within a sample spacing (the fans bridge them). The target: at most half of
    # potpourri3d's
    v, f = faust
    ours, before, theirs = _cloud_errors(v, f, PointCloudMarcher(v),
                                         PointCloudMarcher(v, cut_opposite=False))
    assert np.mean(ours) <= 0.5 * np.mean(theirs)
    assert np.mean(ours) < 0.8 * np.mean(before)
    assert ours[0] < 0.5 * theirs[0]


@pytest.mark.slow
def test_faust_pose_with_touching_parts():
    # tr_reg_025 (the arms near the body): mean relative error against tvb-gdist, 6 sources,
    # measured 2.50 % with the cut of tilted triangles, 3.68 % without, potpourri3d 6.88 %
    # (ratios 0.36 and 0.53; docs/library/robust.md has 22 poses)
    v, f = read_mesh(data_file("faust", "tr_reg_025.off"))
    ours, before, theirs = _cloud_errors(v, f, PointCloudMarcher(v),
                                         PointCloudMarcher(v, min_alignment=None))
    assert np.mean(ours) <= 0.45 * np.mean(theirs) < np.mean(before) * 0.9


def _facing_sheets(gap, n=30, seed=0):
    """Two jittered square sheets ``gap`` apart (spacing 1), joined along one side by a half
    cylinder: a folded strip. Returns the points and the exact distance from point 0 (on the
    bottom sheet, at the far end from the fold) to every point."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    x = x.ravel() + 0.2 * rng.random(n * n)
    y = y.ravel() + 0.2 * rng.random(n * n)
    r = gap / 2
    m = max(int(np.pi * r), 1)
    t, yy = np.meshgrid(np.linspace(0, np.pi, m + 2)[1:-1], np.arange(n, dtype=float))
    bottom = np.column_stack([x, y, np.zeros(n * n)])
    top = np.column_stack([x, y, np.full(n * n, gap)])
    fold = np.column_stack([n - 1 + 0.5 + r * np.sin(t.ravel()), yy.ravel(),
                            r - r * np.cos(t.ravel())])
    p = np.vstack([bottom, top, fold])
    # exact: bottom distance straight; top via the fold (unfold: the top sheet continues past it)
    end = n - 1 + 0.5
    unfolded_x = np.concatenate([x, 2 * end + np.pi * r - x, end + r * t.ravel()])
    unfolded_y = np.concatenate([y, y, yy.ravel()])
    exact = np.hypot(unfolded_x - x[0], unfolded_y - y[0])
    return p, exact


def test_facing_sheets_are_not_bridged():
    # two sheets 2 spacings apart: with the slope cut alone the top sheet's distances are 50 %
    # short (bridges); with the opposite-normal cut 14 % (measured; at 3 spacings 0.9 % and 0.4 %)
    p, exact = _facing_sheets(2.0)
    top = slice(900, 1800)
    ours = PointCloudMarcher(p).distance(0)
    slope_only = PointCloudMarcher(p, cut_opposite=False).distance(0)
    err = np.abs(ours[top] - exact[top]) / exact[top]
    err_before = np.abs(slope_only[top] - exact[top]) / exact[top]
    assert np.isfinite(ours).all()
    assert np.mean(err) < 0.2
    assert np.mean(err) < 0.4 * np.mean(err_before)


def test_oriented_normals_of_a_sphere_and_a_folded_strip():
    from fmm.point_cloud import oriented_normals

    p = _sphere(1500, 2)
    s = np.einsum("ij,ij->i", oriented_normals(p), p)
    assert (s > 0.9).all() or (s < -0.9).all()
    q, _ = _facing_sheets(3.0)
    n = oriented_normals(q)
    # the outward normals of the two sheets of a fold point away from each other
    assert np.sign(n[:900, 2]).std() == 0 and np.sign(n[900:1800, 2]).std() == 0
    assert np.sign(n[0, 2]) == -np.sign(n[900, 2])


@pytest.mark.parametrize(("points", "kwargs", "error", "match"), [
    (np.full((50, 3), np.nan), {}, ValueError, "`points` must be finite"),
    (np.vstack([_sphere(60), _sphere(60)[:1]]), {}, ValueError,
     "`points` holds 2 points equal to another"),
    (_sphere(20), {}, ValueError, "fewer than `n_neighbors` \\+ 1 = 21"),
    (np.zeros((1, 3)), {}, ValueError, "`points` holds a single point"),
    (np.outer(np.arange(40.0), [1.0, 0.0, 0.0]), {}, ValueError, "lie on one line"),
    (_sphere(40), {"n_neighbors": True}, TypeError, "`n_neighbors` must be an integer"),
    (_sphere(40), {"max_slope": 0.0}, ValueError, "`max_slope` must be a number in \\(0, 1\\]"),
    (_sphere(40), {"max_slope": "0.5"}, ValueError, "`max_slope` must be a number"),
    (_sphere(40), {"cut_opposite": 1}, TypeError, "`cut_opposite` must be a bool"),
    (_sphere(40), {"min_alignment": 0.0}, ValueError,
     "`min_alignment` must be a number in \\(0, 1\\]"),
    (_sphere(40), {"min_alignment": True}, ValueError, "`min_alignment` must be a number"),
    (_sphere(40), {"min_alignment": 1.5}, ValueError, "`min_alignment` must be a number"),
])
def test_bad_input_is_refused_naming_the_argument(points, kwargs, error, match):
    with pytest.raises(error, match=match):
        PointCloudMarcher(points, **kwargs)
