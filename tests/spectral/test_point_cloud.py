"""spectral.point_cloud_laplacian and the spectra of point clouds: robust-laplacian as oracle,
properties of random clouds, bad input."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from meshgeo import icosphere, read_mesh
from spectral import (
    heat_kernel_signature,
    laplacian_spectrum,
    point_cloud_laplacian,
    point_cloud_spectrum,
    robust_laplacian,
    shape_dna,
)
from tests.conftest import data_file, random_soup, require_oracle
from tests.spectral.meshes import random_rotation
from validation.sampling import sample_surface

#: Matrices against robust-laplacian's. The construction (neighbours, normals with Eigen's signs,
#: the angular walk and its thresholds, the tufted cover) is reproduced step for step, so the only
#: source of difference is rounding: our normals differ from Eigen's JacobiSVD by at most ~1e-14
#: (another order of summation), which can flip an empty-circle test only within ~1e-14 of its
#: threshold (seen once, at 100 000 points: 1.5e-9). FAUST: 9e-15.
MATRIX_RTOL = 1e-8
#: The issue's bound for the first 100 eigenvalues is 1e-3 (room for ties broken otherwise); with
#: the same triangles the eigenvalues agree as the mesh ones do (FAUST: 7.7e-14), so the test
#: asserts the mesh Laplacian's 1e-8.
EIGEN_RTOL = 1e-8


def _rel(a, b):
    return abs(a - b).max() / abs(b).max()


def _sphere(n, seed=0):
    p = np.random.default_rng(seed).standard_normal((n, 3))
    return p / np.linalg.norm(p, axis=1)[:, None]


def _faust_cloud(n, seed=0):
    """``n`` points sampled uniformly (by area) on FAUST tr_reg_000."""
    v, f = read_mesh(data_file("faust", "tr_reg_000.off"))
    return sample_surface(v, f, n, seed=seed)


def _assert_sound(L, M):
    """Symmetric, off-diagonals ≤ 0, M diagonal > 0, no NaN, constants in the kernel of each
    connected component."""
    n = L.shape[0]
    assert np.isfinite(L.data).all() and np.isfinite(M.data).all()
    assert abs(L - L.T).max() == 0
    c = sp.coo_matrix(L)
    assert (c.data[c.row != c.col] <= 0).all()
    assert M.nnz == n and (M.diagonal() > 0).all()
    n_comp, label = csgraph.connected_components(L, directed=False)
    scale = abs(L.diagonal()).max()
    for comp in range(n_comp):
        indicator = (label == comp).astype(float)
        assert abs(L @ indicator).max() <= 1e-11 * scale


def _oracle(points, **kwargs):
    rl = require_oracle("robust_laplacian")
    return rl.point_cloud_laplacian(np.asarray(points, float), **kwargs)


def _low_eigenvalues(L, M, k):
    return np.sort(sla.eigsh(L.tocsc(), k=k, M=M.tocsc(), sigma=-1e-3, which="LM",
                             return_eigenvectors=False))


# --- hand cases ------------------------------------------------------------------------------

def test_planar_grid_mass_is_its_area_and_constants_are_harmonic():
    # a 12 x 12 unit grid, slightly sheared so that no four points are cocircular: the local
    # fans triangulate the square [0, 11]² about three times; M sums to about its area
    x, y = np.meshgrid(np.arange(12.0), np.arange(12.0))
    p = np.column_stack([x.ravel() + 0.01 * y.ravel() ** 2, y.ravel(), np.zeros(144)])
    L, M = point_cloud_laplacian(p, n_neighbors=8)
    _assert_sound(L, M)
    assert abs(M.sum() - 121.0) < 0.05 * 121
    # a linear function is harmonic inside wherever the fans cover the plane exactly three
    # times (the cotan Laplacian of a flat triangulation is exact on linear functions): at most
    # interior points, not all (a fan one neighbourhood misses makes the cover uneven there)
    interior = (p[:, 0] > 1.5) & (p[:, 0] < 9.5) & (p[:, 1] > 1.5) & (p[:, 1] < 9.5)
    for coord in (p[:, 0], p[:, 1]):
        assert (abs((L @ coord)[interior]) < 1e-9).mean() > 0.8


def test_scaling_and_rigid_motion(rng):
    p = _sphere(300, 3)
    L, M = point_cloud_laplacian(p)
    q = 3.5 * p @ random_rotation(rng).T + [1.0, -2.0, 0.5]
    L2, M2 = point_cloud_laplacian(q)
    assert _rel(L2, L) < 1e-8
    assert _rel(M2, 3.5**2 * M) < 1e-8


def test_relabelling_changes_only_how_copies_are_glued(rng):
    # the union holds each triangle about three times, and the tufted cover glues coincident
    # copies in their order in the face list: relabelling the points reorders them, so L moves
    # (here by 1 %) as robust-laplacian's does; the area and robust-laplacian agreement stay
    p = _sphere(300, 4)
    perm = rng.permutation(300)
    L, M = point_cloud_laplacian(p)
    L2, M2 = point_cloud_laplacian(p[perm])
    np.testing.assert_allclose(M2.sum(), M.sum(), rtol=1e-12)
    R2, RM2 = _oracle(p[perm])
    assert _rel(L2, R2) < MATRIX_RTOL and _rel(M2, RM2) < MATRIX_RTOL


# --- robust-laplacian as the oracle ----------------------------------------------------------

@pytest.fixture(scope="module")
def faust_vertices():
    return read_mesh(data_file("faust", "tr_reg_000.off"))[0]


def test_faust_vertices_as_a_cloud_equal_robust_laplacian(faust_vertices):
    L, M = point_cloud_laplacian(faust_vertices)
    L2, M2 = _oracle(faust_vertices)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL
    _assert_sound(L, M)


@pytest.mark.slow
def test_faust_cloud_first_100_eigenvalues_equal_robust_laplacians(faust_vertices):
    ours = _low_eigenvalues(*point_cloud_laplacian(faust_vertices), 100)
    ref = _low_eigenvalues(*_oracle(faust_vertices), 100)
    assert abs(ours[0]) < 1e-8 * ref[-1]
    np.testing.assert_allclose(ours[1:], ref[1:], rtol=EIGEN_RTOL)


@pytest.mark.parametrize(("name", "k"), [("faust sample", 30), ("sphere", 30), ("sphere", 8),
                                         ("flat noisy", 12)])
def test_clouds_equal_robust_laplacian(name, k):
    rng = np.random.default_rng(7)
    if name == "faust sample":
        p = _faust_cloud(3000)
    elif name == "sphere":
        p = _sphere(1500, 1)
    else:
        p = rng.random((1000, 3)) * [1.0, 1.0, 1e-3]
    L, M = point_cloud_laplacian(p, n_neighbors=k)
    L2, M2 = _oracle(p, n_neighbors=k)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL
    _assert_sound(L, M)


#: ``svd.matrixU().col(2)`` of Eigen 3.4's ``JacobiSVD(m, ComputeThinU)`` for the ``3 × 30``
#: matrix ``m = a.T`` of :func:`test_normals_have_eigens_signs` (a 12-line C++ program; numpy's SVD
#: gives the same vector for ``a`` and ``-a``, Eigen opposite ones).
EIGEN_LEAST_U = np.array([-0.0045129078959666464, 0.006205922355880255, 0.99997055966165083])


def test_points_in_no_triangle_get_robust_laplacians_rows():
    # a line of points far from a noisy patch: with 5 neighbours each sees only the line, whose
    # fans are empty (collinear), so they are in no triangle: L_ii = 1, M_ii = 1e-3 of the
    # smallest other mass (of M / 3), as robust-laplacian gives them
    rng = np.random.default_rng(3)
    line = np.column_stack([np.zeros(12), np.zeros(12), 100 + np.arange(12.0)])
    p = np.vstack([rng.random((80, 3)) * [8, 8, 0.01], line])
    L, M = point_cloud_laplacian(p, n_neighbors=5)
    L2, M2 = _oracle(p, n_neighbors=5)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL
    np.testing.assert_array_equal(L.diagonal()[80:], 1.0)
    assert (L[80:].nnz == 12) and (M.diagonal()[80:] < 1e-2 * M.diagonal()[:80].min()).all()


def test_a_cloud_without_triangles_is_refused():
    # two parallel lines: not collinear as a whole, but every 3-neighbourhood is on one line
    p = np.vstack([np.column_stack([np.arange(10.0), np.zeros(10), np.zeros(10)]),
                   np.column_stack([np.arange(10.0), 100 + np.zeros(10), np.zeros(10)])])
    with pytest.raises(ValueError, match="no neighbourhood of the 20 points gives a triangle"):
        point_cloud_laplacian(p, n_neighbors=3)


def test_exact_grid_ties_move_the_spectrum_by_about_one_percent():
    # an exact 20 x 20 grid: equidistant neighbours, which cKDTree and nanoflann (robust-
    # laplacian's k-d tree) order differently, and cocircular quads everywhere: the fans differ
    # (L by 9 %), the area by 0.1 %, the first 100 eigenvalues by 0.6-1.0 % (k = 8, 10, 12, 30)
    import scipy.linalg as sl

    x, y = np.meshgrid(np.arange(20.0), np.arange(20.0))
    p = np.column_stack([x.ravel(), y.ravel(), np.zeros(400)])
    L, M = point_cloud_laplacian(p, n_neighbors=10)
    L2, M2 = _oracle(p, n_neighbors=10)
    _assert_sound(L, M)
    np.testing.assert_allclose(M.sum(), M2.sum(), rtol=2e-3)
    ours = sl.eigh(L.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, 99])
    ref = sl.eigh(L2.toarray(), M2.toarray(), eigvals_only=True, subset_by_index=[0, 99])
    np.testing.assert_allclose(ours[1:], ref[1:], rtol=2e-2)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_normals_have_eigens_signs(sign):
    # the sign of each normal orients its fan and decides the walk's near-ties: with numpy's
    # eigenvector signs (about half of them opposite) FAUST's cloud differed from
    # robust-laplacian's by 0.12 in L and 3.8e-3 in its first 100 eigenvalues
    import meshgeo._intrinsic_kernels as kernels

    a = np.random.default_rng(0).standard_normal((30, 3)) * [3.0, 2.0, 0.1]
    a = sign * (a - a.mean(axis=0))
    out = np.empty(3)
    kernels._least_left_singular_vector(a.copy(), out)
    np.testing.assert_allclose(out, sign * EIGEN_LEAST_U, atol=1e-14)


# --- properties ------------------------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(20, 200), k=st.integers(3, 15),
       kind=st.sampled_from(["sphere", "blob", "flat", "two"]))
def test_random_clouds_give_sound_matrices(seed, n, k, kind):
    rng = np.random.default_rng(seed)
    if kind == "sphere":
        p = _sphere(n, seed)
    elif kind == "blob":
        p = rng.standard_normal((n, 3)) * [1.0, 0.5, 0.2]
    elif kind == "flat":
        p = rng.random((n, 3)) * [1.0, 1.0, 1e-6]
    else:  # two far clusters: at least two components
        p = np.vstack([_sphere(n // 2 + k, seed), _sphere(n // 2 + k, seed + 1) + 10.0])
    L, M = point_cloud_laplacian(p, n_neighbors=min(k, len(p) - 1))
    _assert_sound(L, M)
    if kind == "two":
        assert csgraph.connected_components(L, directed=False)[0] >= 2


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(4, 14), m=st.integers(1, 40),
       flat=st.booleans())
def test_random_soups_give_sound_matrices(seed, n, m, flat):
    v, f = random_soup(seed, n, m, flat)
    used = np.unique(f)
    L, M = robust_laplacian(v, f)
    L, M = L[used][:, used], M[used][:, used]
    _assert_sound(sp.csr_matrix(L), sp.csr_matrix(M))


# --- spectra and descriptors of clouds -------------------------------------------------------

def test_point_cloud_spectrum_of_a_sphere():
    p = _sphere(3000, 2)
    evals, evecs, info = point_cloud_spectrum(p, 9, return_info=True)
    assert evals[0] == 0
    np.testing.assert_allclose(evals[1:4], 2.0, rtol=0.1)  # l(l + 1), random sampling
    np.testing.assert_allclose(evals[4:9], 6.0, rtol=0.1)
    np.testing.assert_allclose(info["area"], 4 * np.pi, rtol=0.01)
    L, M = point_cloud_laplacian(p)
    np.testing.assert_allclose(evecs.T @ (M @ evecs), np.eye(9), atol=1e-9)


def test_shape_dna_and_hks_of_a_cloud_are_scale_invariant():
    p = _sphere(1000, 5)
    e1, v1, i1 = point_cloud_spectrum(p, 6, return_info=True)
    e2, v2, i2 = point_cloud_spectrum(2.0 * p, 6, return_info=True)
    np.testing.assert_allclose(shape_dna(e2, i2["area"]), shape_dna(e1, i1["area"]), rtol=1e-8)
    hks1 = heat_kernel_signature(e1, v1, [0.1, 1.0])
    hks2 = heat_kernel_signature(e2, v2, [0.4, 4.0])  # times scale by s², values by 1/s²
    np.testing.assert_allclose(4.0 * hks2, hks1, rtol=1e-6)


def test_laplacian_spectrum_robust_dispatch():
    # a Delaunay mesh: the robust Laplacian is the cotan one, so the spectra agree
    v, f = icosphere(3)
    ours = laplacian_spectrum(v, f, 9, "robust")[0]
    np.testing.assert_allclose(ours, laplacian_spectrum(v, f, 9)[0], rtol=1e-9, atol=1e-12)
    # a non-manifold mesh (a fin on an edge), which the cotan operator serves badly
    fin = np.vstack([np.asarray(v, float), [[0.0, 0.0, 2.0]]])
    faces = np.vstack([f, [[f[0, 0], f[0, 1], len(v)]]])
    evals = laplacian_spectrum(fin, faces, 5, "robust")[0]
    L, M = robust_laplacian(fin, faces)
    np.testing.assert_allclose(evals, _low_eigenvalues(L, M, 5), rtol=1e-8, atol=1e-12)


def test_laplacian_spectrum_robust_cache(tmp_path):
    v, f = icosphere(2)
    first = laplacian_spectrum(v, f, 5, "robust", cache_dir=tmp_path, return_info=True)
    again = laplacian_spectrum(v, f, 5, "robust", cache_dir=tmp_path, return_info=True)
    assert not first[2]["cached"] and again[2]["cached"]
    np.testing.assert_array_equal(first[0], again[0])
    cotan = laplacian_spectrum(v, f, 5, cache_dir=tmp_path, return_info=True)
    assert not cotan[2]["cached"]  # another key


def test_robust_spectrum_refuses_other_masses():
    v, f = icosphere(1)
    with pytest.raises(ValueError, match="`mass` must be 'barycentric'"):
        laplacian_spectrum(v, f, 4, "robust", mass="voronoi")


# --- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize(("points", "kwargs", "error", "match"), [
    (np.full((50, 3), np.nan), {}, ValueError, "`points` must be finite; found 50"),
    (np.vstack([_sphere(60), _sphere(60)[:2]]), {}, ValueError,
     "`points` holds 4 points equal to another"),
    (_sphere(20), {}, ValueError, "`points` has 20 points, fewer than `n_neighbors` \\+ 1 = 31"),
    (np.zeros((1, 3)), {}, ValueError, "`points` holds a single point"),
    (np.outer(np.arange(40.0), [1.0, 2.0, 3.0]), {}, ValueError,
     "`points`: all 40 points lie on one line"),
    (_sphere(40), {"n_neighbors": 2}, ValueError, "`n_neighbors` must be at least 3"),
    (_sphere(40), {"n_neighbors": 5.0}, TypeError, "`n_neighbors` must be an integer"),
    (_sphere(40), {"n_neighbors": 8, "mollify_factor": -1.0}, ValueError,
     "`mollify_factor` must be finite and >= 0"),
    (np.zeros((40, 2)), {}, ValueError, "`points` must have shape \\(n, 3\\)"),
    (np.full((40, 3), "a"), {}, TypeError, "`points` must be a real array"),
])
def test_bad_input_is_refused_naming_the_argument(points, kwargs, error, match):
    with pytest.raises(error, match=match):
        point_cloud_laplacian(points, **kwargs)
    if error is ValueError and "mollify" not in match:
        with pytest.raises(error, match=match):
            point_cloud_spectrum(points, 4, **kwargs)
