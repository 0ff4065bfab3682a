"""Classical and spherical multidimensional scaling."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import orthogonal_procrustes
from scipy.spatial.distance import cdist

from meshgeo import (
    MeshWarning,
    classical_mds,
    embedding_error,
    great_circle_distances,
    icosphere,
    spherical_mds,
)


def euclidean(X):
    return cdist(X, X)


def random_sphere_points(rng, n, radius, hemisphere=False):
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    if hemisphere:
        u[:, 2] = np.abs(u[:, 2])
    return radius * u


# Eigenpairs of a well-conditioned n x n matrix are accurate to ~1e-13 relative; 1e-9 is generous
# and still fails for any real error (a wrong centring gives O(1) errors).
EXACT = 1e-9


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_classical_mds_recovers_points_up_to_rigid_motion(rng, dim):
    points = rng.uniform(-3, 3, size=(40, dim))
    X = classical_mds(euclidean(points), dim=dim)
    assert X.shape == (40, dim)
    np.testing.assert_allclose(X.mean(axis=0), 0, atol=EXACT)
    centred = points - points.mean(axis=0)
    rotation, _ = orthogonal_procrustes(X, centred)
    np.testing.assert_allclose(X @ rotation, centred, atol=EXACT * 6)


def test_classical_mds_three_points_by_hand():
    D = np.array([[0.0, 3, 4], [3, 0, 5], [4, 5, 0]])
    X, values = classical_mds(D, dim=2, return_eigenvalues=True)
    np.testing.assert_allclose(euclidean(X), D, atol=EXACT)
    # Eigenvalues of B are the variances n * σ² along the principal axes: sum = Σ d²_ij / n.
    assert values.sum() == pytest.approx((9 + 16 + 25) / 3)


def test_classical_mds_extra_dimension_is_zero_and_large_n_path(rng):
    flat = np.c_[rng.uniform(size=(30, 2)), np.zeros(30)]
    X = classical_mds(euclidean(flat), dim=3)
    np.testing.assert_allclose(X[:, 2], 0, atol=1e-6)  # sqrt of a rounding-level eigenvalue
    # Above 1500 points the Lanczos path is used: same exactness.
    points = rng.uniform(size=(1600, 3))
    D = euclidean(points)
    X = classical_mds(D)
    assert embedding_error(D, euclidean(X)) / np.linalg.norm(D) < EXACT


def test_classical_mds_non_euclidean_warns_and_clips():
    # d(0, 1) = 3 > d(0, 2) + d(2, 1) = 2 breaks the triangle inequality: B is indefinite.
    D = np.ones((4, 4)) - np.eye(4)
    D[0, 1] = D[1, 0] = 3.0
    with pytest.warns(MeshWarning, match="eigenvalues are negative"):
        X, values = classical_mds(D, dim=4, return_eigenvalues=True)
    assert values.min() < 0
    np.testing.assert_array_equal(X[:, values < 0], 0.0)


def test_classical_mds_accepts_small_asymmetry_and_symmetrises(rng):
    points = rng.uniform(size=(20, 3))
    D = euclidean(points)
    noisy = D * (1 + 1e-3 * rng.uniform(size=D.shape))  # like an unsymmetrised FMM matrix
    X = classical_mds(noisy)
    assert embedding_error(D, euclidean(X)) / np.linalg.norm(D) < 2e-3


@settings(deadline=None, max_examples=20)
@given(st.integers(0, 2**31 - 1))
def test_classical_mds_relabelling_permutes_the_output(seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(size=(15, 3))
    perm = rng.permutation(15)
    D = euclidean(points)
    X = classical_mds(D)
    Y = classical_mds(D[np.ix_(perm, perm)])
    np.testing.assert_allclose(euclidean(Y), euclidean(X)[np.ix_(perm, perm)], atol=EXACT)


@pytest.mark.parametrize(
    ("D", "kwargs", "error", "match"),
    [
        (np.zeros((3, 2)), {}, ValueError, r"`D` must be a square \(n, n\) matrix"),
        (np.zeros((1, 1)), {}, ValueError, "at least 2 points"),
        (np.array([[0, np.nan], [np.nan, 0]]), {}, ValueError, "found 2 NaN or inf"),
        (np.array([[0, -1.0], [-1.0, 0]]), {}, ValueError, "must be non-negative"),
        (np.array([[0, 1.0], [2.0, 0]]), {}, ValueError, r"must be symmetric: max \|D - D\^T\|"),
        (np.array([[1.0, 1.0], [1.0, 0]]), {}, ValueError, "must have a zero diagonal"),
        (np.zeros((3, 3)), {}, ValueError, "all zeros"),
        (np.array([[0, "a"], ["a", 0]]), {}, TypeError, "`D` must be a real array"),
        (np.ones((2, 2), dtype=bool), {}, TypeError, "`D` must be a real array"),
        (np.ones((3, 3)) - np.eye(3), {"dim": 0}, ValueError, r"`dim` must be in 1..3"),
        (np.ones((3, 3)) - np.eye(3), {"dim": 4}, ValueError, r"`dim` must be in 1..3"),
        (np.ones((3, 3)) - np.eye(3), {"dim": 2.0}, TypeError, "`dim` must be an integer"),
    ],
)
def test_classical_mds_errors(D, kwargs, error, match):
    with pytest.raises(error, match=match):
        classical_mds(D, **kwargs)


def test_embedding_error_by_hand_and_errors():
    D = np.array([[0.0, 1], [1, 0]])
    assert embedding_error(D, np.zeros((2, 2))) == pytest.approx(np.sqrt(2))
    assert embedding_error(D, D) == 0.0
    with pytest.raises(ValueError, match="`D` and `D_hat` must have the same shape"):
        embedding_error(D, np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"`D_hat` must be a square \(n, n\) matrix"):
        embedding_error(D, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="`D_hat` must be finite"):
        embedding_error(D, np.full((2, 2), np.inf))
    with pytest.raises(TypeError, match="`D` must be a real array"):
        embedding_error(np.array([["a"]]), D)


def test_great_circle_distances_by_hand():
    X = 2.0 * np.array([[1.0, 0, 0], [0, 1, 0], [-1, 0, 0]])
    quarter, half = np.pi / 2, np.pi
    expected = 2.0 * np.array([[0, quarter, half], [quarter, 0, quarter], [half, quarter, 0]])
    np.testing.assert_allclose(great_circle_distances(X), expected)
    with pytest.raises(ValueError, match=r"`X` must have shape \(n, 3\)"):
        great_circle_distances(np.zeros((3, 2)))


# L-BFGS stops when an iteration gains less than tol = 1e-12 of the stress: distances then match
# to ~1e-6 relative or better (stress ~ error²). 1e-5 is the bound asserted.
SPHERE_RTOL = 1e-5


@pytest.mark.parametrize("hemisphere", [False, True], ids=["sphere", "hemisphere"])
def test_spherical_mds_fit_recovers_points_and_radius(rng, hemisphere):
    radius = 2.0
    points = random_sphere_points(rng, 80, radius, hemisphere)
    D = great_circle_distances(points)
    X, info = spherical_mds(D, radius="fit", return_info=True)
    assert X.shape == (80, 3)
    assert info["radius"] == pytest.approx(radius, rel=SPHERE_RTOL)
    np.testing.assert_allclose(np.linalg.norm(X, axis=1), info["radius"], rtol=1e-12)
    assert embedding_error(D, great_circle_distances(X)) / np.linalg.norm(D) < SPHERE_RTOL
    # Up to a rotation or reflection about the centre, the points themselves come back.
    rotation, _ = orthogonal_procrustes(X, points)
    np.testing.assert_allclose(X @ rotation, points, atol=radius * 10 * SPHERE_RTOL)


def test_spherical_mds_default_radius_rule():
    # Icosphere vertices come in antipodal pairs: max(D) = π R, so the default R = max(D)/π is
    # exact.
    v, _ = icosphere(2, radius=3.0)
    D = great_circle_distances(v)
    X, info = spherical_mds(D, return_info=True)
    assert info["radius"] == D.max() / np.pi == pytest.approx(3.0, rel=1e-12)
    assert info["converged"] and info["relative_stress"] < SPHERE_RTOL
    np.testing.assert_allclose(np.linalg.norm(X, axis=1), D.max() / np.pi, rtol=1e-12)
    # Without an antipodal pair the rule underestimates R, and the fit is only approximate.
    half = v[v[:, 2] > 0.5]
    D_half = great_circle_distances(half)
    X, info = spherical_mds(D_half, return_info=True)
    assert info["radius"] == pytest.approx(D_half.max() / np.pi) and info["radius"] < 3.0


def test_spherical_mds_fixed_radius_is_kept():
    v, _ = icosphere(2, radius=3.0)
    D = great_circle_distances(v)
    X = spherical_mds(D, radius=3.0)
    np.testing.assert_allclose(np.linalg.norm(X, axis=1), 3.0, rtol=1e-12)
    X, info = spherical_mds(D, radius=5.0, return_info=True)  # a wrong radius: kept, worse fit
    np.testing.assert_allclose(np.linalg.norm(X, axis=1), 5.0, rtol=1e-12)
    assert info["relative_stress"] > 0.05


def test_spherical_mds_noisy_distances(rng):
    points = random_sphere_points(rng, 60, 1.0)
    D = great_circle_distances(points)
    noise = 1 + 0.01 * rng.standard_normal(D.shape)
    noisy = D * (noise + noise.T) / 2
    X, info = spherical_mds(noisy, radius="fit", return_info=True)
    # 1 % multiplicative noise: the fit cannot beat the noise, and must not be much worse.
    assert info["relative_stress"] < 0.01
    assert embedding_error(D, great_circle_distances(X)) / np.linalg.norm(D) < 0.01


def test_spherical_mds_fit_on_flat_data_warns(rng):
    points = np.c_[rng.uniform(size=(40, 2)), np.zeros(40)]
    with pytest.warns(MeshWarning, match="closer to flat than spherical"):
        spherical_mds(euclidean(points), radius="fit")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"radius": 0.0}, ValueError, "`radius` must be > 0 and finite"),
        ({"radius": np.nan}, ValueError, "`radius` must be > 0 and finite"),
        ({"radius": "1"}, TypeError, "`radius` must be None, a real number or 'fit'"),
        ({"radius": True}, TypeError, "`radius` must be None, a real number or 'fit'"),
        ({"max_iter": -1}, ValueError, "`max_iter` must be an integer >= 0"),
        ({"max_iter": 1.5}, ValueError, "`max_iter` must be an integer >= 0"),
        ({"tol": -1.0}, ValueError, "`tol` must be a real number >= 0"),
    ],
)
def test_spherical_mds_errors(kwargs, error, match):
    D = great_circle_distances(icosphere(0)[0])
    with pytest.raises(error, match=match):
        spherical_mds(D, **kwargs)


def test_spherical_mds_needs_three_points():
    with pytest.raises(ValueError, match="at least 3 points"):
        spherical_mds(np.array([[0.0, 1], [1, 0]]))


# --------------------------------------------------------------------------- the pair kernels
@pytest.mark.parametrize("radius", [None, 1.7], ids=["fitted", "fixed"])
def test_stress_gradient_matches_finite_differences(rng, radius):
    from meshgeo.mds import _stress_and_gradient

    points = random_sphere_points(rng, 40, 1.0)
    D = great_circle_distances(points) * (1 + 0.05 * rng.random((40, 40)))
    D = (D + D.T) / 2
    np.fill_diagonal(D, 0.0)
    x = rng.standard_normal(120)
    stress, gradient, _ = _stress_and_gradient(x, D, radius)
    # the stress summed directly, as the NumPy form did
    U = x.reshape(-1, 3) / np.linalg.norm(x.reshape(-1, 3), axis=1, keepdims=True)
    theta = np.arccos(np.clip(U @ U.T, -1, 1))
    R = np.sum(theta * D) / np.sum(theta * theta) if radius is None else radius
    residual = R * theta - D
    np.fill_diagonal(residual, 0.0)
    assert stress == pytest.approx(0.5 * np.sum(residual**2), rel=1e-12)
    step = 1e-6
    numeric = np.array([(_stress_and_gradient(x + step * e, D, radius)[0]
                         - _stress_and_gradient(x - step * e, D, radius)[0]) / (2 * step)
                        for e in np.eye(120)])
    # central differences: error ~ step² |S'''| + eps |S| / step, about 1e-8 of the gradient here
    np.testing.assert_allclose(gradient, numeric, rtol=0, atol=1e-6 * np.abs(numeric).max())


def test_spherical_mds_holds_no_square_temporaries(rng):
    """Beside its own symmetrised copy of ``D`` and the start's Gram matrix, spherical MDS works a
    row of pairs at a time: the NumPy form held about ten (n, n) arrays at once."""
    import tracemalloc

    D = great_circle_distances(random_sphere_points(rng, 600, 1.0))
    spherical_mds(D, max_iter=2)  # compile the kernels outside the measurement
    tracemalloc.start()
    try:
        spherical_mds(D, max_iter=5)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 3.2 * D.nbytes, f"peak {peak / D.nbytes:.1f} (n, n) arrays"


def test_mds_leaves_the_callers_matrix_alone(rng):
    D = great_circle_distances(random_sphere_points(rng, 30, 1.0))
    D[0, 1] *= 1.001  # asymmetric within the tolerance: symmetrised on the copy only
    before = D.copy()
    classical_mds(D)
    spherical_mds(D, max_iter=3)
    assert np.array_equal(D, before)


def test_spherical_mds_does_not_depend_on_the_threads(rng):
    D = great_circle_distances(random_sphere_points(rng, 150, 1.0)) * 1.01
    one, info_one = spherical_mds(D, radius="fit", max_iter=20, return_info=True, n_jobs=1)
    two, info_two = spherical_mds(D, radius="fit", max_iter=20, return_info=True, n_jobs=2)
    assert np.array_equal(one, two) and info_one == info_two
    assert np.array_equal(great_circle_distances(one, n_jobs=1),
                          great_circle_distances(one, n_jobs=3))


def test_spherical_mds_from_two_threads_at_once(rng):
    """Callers' threads may run it concurrently (numba's parallel layer would abort here)."""
    from concurrent.futures import ThreadPoolExecutor

    D = great_circle_distances(random_sphere_points(rng, 120, 1.0))
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda _: spherical_mds(D, max_iter=10), range(4)))
    assert all(np.array_equal(results[0], r) for r in results)


@pytest.mark.parametrize("n_jobs", [0, -2, 1.5, "2"])
def test_spherical_mds_refuses_a_bad_n_jobs(n_jobs):
    D = great_circle_distances(icosphere(1)[0])
    with pytest.raises((ValueError, TypeError), match="n_jobs"):
        spherical_mds(D, n_jobs=n_jobs)
