"""meshgeo.intrinsic: the tufted Delaunay cover and the point-cloud fans, and their checks."""

import numpy as np
import pytest

import meshgeo._intrinsic_kernels as kernels
from meshgeo import icosphere, point_cloud_faces, tufted_delaunay
from meshgeo.intrinsic import as_point_cloud, cover_matrices, point_cloud_neighbors


def test_cover_of_a_closed_mesh_has_two_sheets_and_keeps_the_area():
    v, f = icosphere(2)
    t = tufted_delaunay(v, f)
    assert t.faces.shape == (2 * len(f), 3) and len(t.length) == 3 * len(f)
    assert t.n_flips == 0 and t.mollification == 0.0  # an icosphere is Delaunay, not degenerate
    assert (t.twin[t.twin] == np.arange(len(t.twin))).all()  # gluing is an involution
    a, b, c = t.face_lengths.T
    s = (a + b + c) / 2
    area = np.sqrt(s * (s - a) * (s - b) * (s - c)).sum() / 2
    e = np.asarray(v)[np.asarray(f)]
    exact = np.linalg.norm(np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0]), axis=1).sum() / 2
    np.testing.assert_allclose(area, exact, rtol=1e-12)


def test_kite_is_flipped():
    v = np.array([[-1.0, 0, 0], [0, -0.2, 0], [1, 0, 0], [0, 0.2, 0]])
    t = tufted_delaunay(v, np.array([[0, 1, 2], [0, 2, 3]]))
    assert t.n_flips == 2  # the long diagonal, on both sheets
    assert np.isclose(t.length.min(), 0.4)


@pytest.mark.parametrize(("faces", "match"), [
    (np.array([[0, 1, 2], [0, 0, 1]]), "`faces`: 1 faces repeat a vertex"),
    (np.array([[0, 1, 2]]), "`vertices`: 1 vertices are in no face"),
])
def test_cover_refuses_unprepared_input(faces, match):
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [3, 3, 3]])[: faces.max() + 1 + (
        1 if "no face" in match else 0)]
    with pytest.raises(ValueError, match=match):
        tufted_delaunay(v, faces)


def test_fans_of_a_sheared_grid_are_its_triangles_three_times():
    # away from the border each triangle comes from each of its corners; border fans add slivers
    # of their own (a boundary point's half-disc, triangulated from it alone)
    x, y = np.meshgrid(np.arange(8.0), np.arange(8.0))
    p = np.column_stack([x.ravel() + 0.01 * y.ravel() ** 2, y.ravel(), 0 * x.ravel()])
    faces = point_cloud_faces(p, 8)
    rows, counts = np.unique(np.sort(faces, axis=1), axis=0, return_counts=True)
    inner = ((x.ravel() > 0) & (x.ravel() < 7) & (y.ravel() > 0) & (y.ravel() < 7))[rows].all(1)
    assert inner.sum() == 2 * 5 * 5 and (counts[inner] == 3).all()
    assert (faces[:, 0][:, None] != faces[:, 1:]).all()


def test_drop_self_removes_the_point_or_the_farthest():
    idx = np.array([[0, 4, 5], [3, 1, 2], [0, 1, 2]])
    np.testing.assert_array_equal(kernels.drop_self(idx), [[4, 5], [3, 2], [0, 1]])


def test_neighbors_are_by_distance_and_exclude_the_point():
    p = np.random.default_rng(0).standard_normal((100, 3))
    nb = point_cloud_neighbors(p, 5)
    assert nb.shape == (100, 5) and (nb != np.arange(100)[:, None]).all()
    d = np.linalg.norm(p[nb] - p[:, None], axis=2)
    assert (np.diff(d, axis=1) >= 0).all()


@pytest.mark.parametrize(("points", "k", "error", "match"), [
    (np.zeros((1, 3)), 30, ValueError, "single point"),
    (np.random.default_rng(0).random((10, 3)), 10, ValueError, "fewer than `n_neighbors`"),
    (np.random.default_rng(0).random((10, 3)), 2, ValueError, "at least 3"),
    (np.random.default_rng(0).random((10, 3)), 2.5, TypeError, "must be an integer"),
    (np.outer(np.arange(10.0), [1, 1, 1]), 3, ValueError, "lie on one line"),
    (np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [np.inf, 0, 0]]), 2, ValueError, "finite"),
])
def test_as_point_cloud_errors_name_the_argument(points, k, error, match):
    with pytest.raises(error, match=match):
        as_point_cloud(points, k)


def test_duplicates_are_named():
    p = np.random.default_rng(0).random((10, 3))
    p[7] = p[2]
    with pytest.raises(ValueError, match=r"points 2 and 7 are both"):
        point_cloud_neighbors(p, 3)


def test_morton_ordered_queries_give_the_same_neighbours(monkeypatch):
    import meshgeo.intrinsic as intrinsic

    p = np.random.default_rng(1).standard_normal((3000, 3))
    plain = point_cloud_neighbors(p, 12)
    monkeypatch.setattr(intrinsic, "MORTON_QUERY_MIN", 0)
    np.testing.assert_array_equal(point_cloud_neighbors(p, 12), plain)
    order = intrinsic._morton_order(p)
    assert sorted(order) == list(range(3000))


def test_centred_normals_of_a_sphere_are_radial():
    # the true centroid: radial to 1e-2 on a 2000-point sphere (robust-laplacian's off-centre fit,
    # which point_cloud_faces keeps, is not what this function returns)
    from meshgeo import point_cloud_normals

    p = np.random.default_rng(0).standard_normal((2000, 3))
    p /= np.linalg.norm(p, axis=1)[:, None]
    p += [5.0, 0.0, 0.0]  # far from the origin, where the off-centre fit is worst
    n = point_cloud_normals(p)
    radial = p - [5.0, 0.0, 0.0]
    assert np.median(1 - np.abs((n * radial).sum(axis=1))) < 1e-3


def test_cover_matrices_of_an_icosphere_are_its_cotan_laplacian():
    import scipy.sparse as sp

    v, f = icosphere(2)
    indptr, indices, data, mass, clamped = cover_matrices(tufted_delaunay(v, f))
    L = sp.csr_matrix((data, indices, indptr), shape=(len(v), len(v)))
    assert clamped == 0
    assert abs(L - L.T).max() == 0.0
    assert abs(L @ np.ones(len(v))).max() < 1e-12
    e = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert abs(mass.sum() - 0.5 * np.linalg.norm(e, axis=1).sum()) < 1e-12


def test_cover_matrices_checks_its_triangulation():
    import dataclasses

    v, f = icosphere(1)
    t = tufted_delaunay(v, f)
    with pytest.raises(TypeError, match="IntrinsicTriangulation"):
        cover_matrices((t.vert, t.twin))
    with pytest.raises(ValueError, match="t.length"):
        cover_matrices(dataclasses.replace(t, length=t.length.astype(np.float32)))
    with pytest.raises(ValueError, match="halfedges"):
        cover_matrices(dataclasses.replace(t, twin=t.twin[:-3].copy()))
    with pytest.raises(ValueError, match="t.vert"):
        cover_matrices(dataclasses.replace(t, n_vertices=3))
