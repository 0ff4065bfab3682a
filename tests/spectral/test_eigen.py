"""laplacian_spectrum: dense oracle, analytic spectra, invariances, inertia certificate, errors."""

import threading
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import spectral
from meshgeo import MeshWarning, capsule, code_key, grid_mesh, icosphere
from spectral import (
    _slicing,
    barycenter_vertex_mass_matrix,
    eigen,
    laplacian,
    laplacian_spectrum,
    sparse_spectrum,
)
from spectral._ldl import ShiftedPencil
from tests.spectral.meshes import bumpy_sphere, random_rotation, right_triangle


@pytest.fixture(scope="module")
def bumpy():
    v, f = icosphere(3)  # 642 vertices
    return bumpy_sphere(v), f


@pytest.fixture(scope="module")
def bumpy_dense(bumpy):
    v, f = bumpy
    return sparse_spectrum(laplacian(v, f), barycenter_vertex_mass_matrix(v, f), 200,
                           method="dense")[:2]


def _mass(v, f):
    return barycenter_vertex_mass_matrix(v, f)


def test_slicing_equals_dense_eigh(bumpy, bumpy_dense):
    v, f = bumpy
    evals, evecs, info = laplacian_spectrum(v, f, 200, method="slicing", return_info=True)
    ref_vals, ref_vecs = bumpy_dense
    assert info["method"] == "slicing" and info["slices"] >= 2
    # both are backward stable: eigenvalues agree to ~1e-12 relative; 1e-9 leaves margin
    assert np.abs(evals[1:] - ref_vals[1:]).max() <= 1e-9 * ref_vals[1:].min() * 10
    assert np.allclose(evals / ref_vals.max(), ref_vals / ref_vals.max(), atol=1e-12)
    # the bump breaks every symmetry: simple eigenvalues, eigenvectors equal up to sign
    overlap = np.abs(np.einsum("ij,ij->j", evecs, _mass(v, f) @ ref_vecs))
    gaps = np.diff(ref_vals)
    simple = np.r_[gaps[0], np.minimum(gaps[1:], gaps[:-1]), gaps[-1]] > 1e-6 * ref_vals.max()
    assert np.allclose(overlap[simple], 1.0, atol=1e-8)


def test_residuals_orthonormality_and_certificate(bumpy):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    evals, evecs, info = laplacian_spectrum(v, f, 200, method="slicing", return_info=True)
    residual = np.linalg.norm(L @ evecs - (M @ evecs) * evals, axis=0)
    relative = residual[1:] / np.linalg.norm(L @ evecs[:, 1:], axis=0)
    assert relative.max() <= 1e-8  # the bar; the solver aims at 1e-10 (rounded output)
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(200)).max() < 1e-9
    # the certificate: counts at the boundaries are the exact numbers of eigenvalues below them
    all_vals = np.linalg.eigvalsh(
        (sp.diags(1 / np.sqrt(M.diagonal())) @ L @ sp.diags(1 / np.sqrt(M.diagonal()))).toarray()
    )
    for bound, count in zip(info["bounds"], info["counts"]):
        assert count == np.searchsorted(all_vals, bound)


def test_inertia_counts_match_dense(bumpy, rng):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    pencil = ShiftedPencil(L, M)
    all_vals = np.linalg.eigvalsh(
        (sp.diags(1 / np.sqrt(M.diagonal())) @ L @ sp.diags(1 / np.sqrt(M.diagonal()))).toarray()
    )
    for shift in np.r_[-1.0, rng.uniform(0, all_vals[300], 12)]:
        factor = pencil.factor(shift)
        assert not factor.singular
        assert factor.negative == np.searchsorted(all_vals, shift)
        rhs = rng.standard_normal((len(v), 3))
        solution = factor.solve(rhs)
        assert np.linalg.norm((L - shift * M) @ solution - rhs) < 1e-8 * np.linalg.norm(rhs)


def test_block_solves_do_not_depend_on_the_block_width(bumpy, rng):
    # groups of 16 and 8 columns (vector kernels): a column's solution is the same bits alone,
    # in a last, partial group (its other lanes zero-filled by the kernel, not copied), or at
    # any place of a wider block, and solves the system
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    factor = ShiftedPencil(L, M).factor(7.5)
    rhs = rng.standard_normal((len(v), 40))
    block = factor.solve(rhs)
    assert np.linalg.norm((L - 7.5 * M) @ block - rhs) < 1e-9 * np.linalg.norm(rhs)
    for width in (1, 5, 8, 13, 24, 37):
        for start in (0, 40 - width):
            assert np.array_equal(factor.solve(rhs[:, start:start + width]),
                                  block[:, start:start + width])
    assert np.array_equal(factor.solve(rhs[:, 3]), block[:, 3])


def _tamper(monkeypatch, index):
    plan = _slicing._plan

    def tampered(problem, k, estimate, n_slices):
        bounds, counts = plan(problem, k, estimate, n_slices)
        counts[index] += 1  # claim one eigenvalue more below bounds[index] than there is
        return bounds, counts

    monkeypatch.setattr(_slicing, "_plan", tampered)


def test_a_slice_disagreeing_with_its_count_is_not_accepted(bumpy, bumpy_dense, monkeypatch):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    _tamper(monkeypatch, 1)  # slice 0 now "needs" one pair more than it holds, slice 1 one less
    evals, _, info = _slicing.slice_spectrum(L, M, 60, slices=2, n_jobs=1)
    # neither slice could be certified, so both were split and recounted: the result is right
    assert info["splits"] >= 2
    assert np.abs(evals - bumpy_dense[0][:60]).max() < 1e-9 * evals.max()


def test_a_wrong_total_count_raises(bumpy, monkeypatch):
    v, f = bumpy
    _tamper(monkeypatch, -1)
    with pytest.raises(spectral.SlicingError, match="expected"):
        _slicing.slice_spectrum(laplacian(v, f), _mass(v, f), 60, slices=2, n_jobs=1)


def test_slicing_error_is_public():
    # the class laplacian_spectrum documents under Raises, importable where users look for it
    assert spectral.SlicingError is _slicing.SlicingError and "SlicingError" in spectral.__all__
    assert issubclass(_slicing.NotConvergedError, spectral.SlicingError)
    assert issubclass(spectral.SlicingError, RuntimeError)


def test_pairs_at_the_rounding_floor_are_refined_not_split(bumpy, bumpy_dense, rng,
                                                           monkeypatch):
    # a converged slice whose count is right but with a few pairs above tol (the slice edge's
    # rounding floor) gets one inverse-iteration step per such pair, then Rayleigh-Ritz
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    ref_vals, ref_vecs = bumpy_dense
    problem = _slicing._Problem(L, M, tol=1e-10, block=8, seed=0)
    lower, upper = 0.5 * (ref_vals[39] + ref_vals[40]), 0.5 * (ref_vals[59] + ref_vals[60])
    y = ref_vecs[:, 40:60] * np.sqrt(M.diagonal())[:, None]  # work space: orthonormal
    y[:, [2, 9, 15]] += 1e-6 * rng.standard_normal((len(v), 3))
    vals = np.einsum("ij,ij->j", y, problem.work_stiffness @ y) / np.einsum("ij,ij->j", y, y)
    good = problem.accepted(vals, y)
    assert good.sum() == 17  # the three perturbed pairs fail the residual test
    out_vals, out_vecs = problem._refine(vals, y, good, lower, upper, 20)
    assert problem.refined == 3 and problem.accepted(out_vals, out_vecs).all()
    assert np.abs(out_vals - ref_vals[40:60]).max() <= 1e-10 * ref_vals[59]
    assert np.abs(out_vecs.T @ out_vecs - np.eye(20)).max() < 1e-12
    monkeypatch.setattr(_slicing, "REFINE_MAX_PAIRS", 2)  # too many failing pairs: not refined
    assert problem._refine(vals, y, good, lower, upper, 20) is None


def test_two_shift_threshold_separates_the_slice(bumpy_dense):
    # |1/((λ − σ₁)(λ − σ₂))| is at least the threshold on the whole slice and below it beyond the
    # edge farther from the centre, for centred and off-centre shifts
    vals = bumpy_dense[0][1:]
    lower, upper = 0.5 * (vals[40] + vals[41]), 0.5 * (vals[99] + vals[100])
    half = 0.5 * (upper - lower)
    for offset in (0.0, 0.15, -0.3):
        center = lower + half * (1 + offset)
        apart = _slicing.SHIFT_SPREAD * min(center - lower, upper - center)
        shifts = (center - apart, center + apart)
        threshold = _slicing._threshold(shifts, lower, upper)
        inside = (vals >= lower) & (vals < upper)
        mu = _slicing._filter(shifts, vals)
        assert (mu[inside] >= threshold).all()
        far = ~inside if offset == 0 else (vals < lower if offset > 0 else vals >= upper)
        assert (mu[far] < threshold).all()


def test_shifts_next_to_an_eigenvalue_are_moved(bumpy, bumpy_dense, monkeypatch):
    # a slice whose first shift falls on an eigenvalue (within 1e-11 relative): the three block
    # steps see it, the shifts move, and the slice is still solved to its count
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    ref_vals = bumpy_dense[0]
    problem = _slicing._Problem(L, M, tol=1e-10, block=8, seed=0)
    half = 0.5 * (ref_vals[110] - ref_vals[90])
    center = ref_vals[100] + _slicing.SHIFT_SPREAD * half * (1 + 1e-11)
    (lower, nu_low), (upper, nu_up) = (problem.count_below(center - half),
                                       problem.count_below(center + half))
    moved = []
    lanczos = _slicing._Problem._lanczos

    def spy(self, factors, *args):
        out = lanczos(self, factors, *args)
        moved.append(isinstance(out, tuple) and out[0] is _slicing.TOO_CLOSE)
        return out

    monkeypatch.setattr(_slicing._Problem, "_lanczos", spy)
    evals, _, _ = problem.solve_slice(lower, upper, nu_up - nu_low, 0)
    assert moved[0] and not moved[-1]
    assert np.abs(evals - ref_vals[nu_low:nu_up]).max() <= 1e-9 * ref_vals[nu_up]


def _certify(L, M, evals, evecs):
    """Independent checks of a spectrum: M-orthonormality, an eigenvalue within the residual
    bound ‖M^-½ r‖ of each λ, and inertia counts between the distinct computed eigenvalues."""
    k = len(evals)
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(k)).max() < 1e-9
    residual = L @ evecs - (M @ evecs) * evals
    bound = np.sqrt(np.einsum("ij,ij->j", residual, residual / M.diagonal()[:, None]))
    assert np.all(bound <= 1e-8 * evals[-1])  # a true eigenvalue lies within `bound` of each λ
    pencil = ShiftedPencil(L, M)
    edges = np.flatnonzero(np.diff(evals) > 1e-6 * evals[-1])
    for j in edges:  # between distinct eigenvalues: exactly j + 1 below
        assert pencil.factor(0.5 * (evals[j] + evals[j + 1])).negative == j + 1
    assert pencil.factor(evals[-1] * (1 + 1e-6)).negative >= k
    assert pencil.factor(-1e-3 * evals[1]).negative == 0


def test_vertex_of_valence_8000_gets_a_certified_spectrum():
    # a capsule closed by 8000-triangle fans: the poles' rows of L are ~1000 times the others, so
    # ‖Lφ − λMφ‖/‖Lφ‖ of the smooth low modes cannot get below ~2.5e-10 (slicing used to give up
    # with SlicingError); their backward error is 1.6e-16, which the certificate now accepts
    v, f = capsule(1.0, 2.0, n_around=8000, n_along=2, n_cap=2)
    evals, evecs, info = laplacian_spectrum(v, f, 10, return_info=True)
    assert info["method"] == "slicing" and evals[0] == 0.0
    L, M = laplacian(v, f), _mass(v, f)
    raw_vals, raw_vecs, _ = sparse_spectrum(L, M, 10)  # before rounding (which moves r by ~1e-7)
    _certify(L, M, raw_vals, raw_vecs)
    assert np.abs(evals - raw_vals).max() < 1e-9
    # rotational symmetry: modes cos mθ, sin mθ come in exact pairs
    assert np.allclose(evals[2], evals[3], rtol=1e-9) and np.allclose(evals[5], evals[6], rtol=1e-9)


def _never_converges(monkeypatch):
    monkeypatch.setattr(_slicing._Problem, "solve_slice", lambda self, *args: None)


def test_auto_falls_back_when_slicing_cannot_certify(bumpy, bumpy_dense, monkeypatch):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    _never_converges(monkeypatch)
    with pytest.raises(_slicing.NotConvergedError, match="did not converge"):
        sparse_spectrum(L, M, 12, method="slicing")
    ref_vals = bumpy_dense[0][:12]
    evals, evecs, info = sparse_spectrum(L, M, 12)  # 642 vertices: dense fallback
    assert info["method"] == "dense" and "did not converge" in info["fallback_from"]
    assert np.abs(evals - ref_vals).max() < 1e-9 * ref_vals.max()
    monkeypatch.setattr(eigen, "DENSE_FALLBACK_MAX", 100)  # as if the mesh were large
    evals, evecs, info = sparse_spectrum(L, M, 12)
    assert info["method"] == "shift_invert"
    assert np.abs(evals - ref_vals).max() < 1e-9 * ref_vals.max()
    _certify(L, M, evals, evecs)
    assert info["counts"][-1] >= 12 and info["bounds"][-1] > evals[-1]


def test_shift_invert_fallback_checks_its_count(bumpy, monkeypatch):
    v, f = bumpy
    count_below = _slicing._Problem.count_below

    def miscounted(self, bound, **kwargs):
        shift, count = count_below(self, bound, **kwargs)
        return shift, count + (bound > 0)  # one phantom eigenvalue the solver did not find

    monkeypatch.setattr(_slicing._Problem, "count_below", miscounted)
    with pytest.raises(_slicing.NotConvergedError, match="the inertia counts"):
        _slicing.shift_invert_spectrum(laplacian(v, f), _mass(v, f), 12)


def test_single_vector_lanczos_finds_repeated_eigenvalues():
    # icosahedral symmetry: exact multiplicities 3, 4, 5; one Lanczos vector per step finds one
    # copy at a time, and only the inertia count tells the solver to keep going
    v, f = icosphere(3)
    L, M = laplacian(v, f), _mass(v, f)
    evals, _, _ = _slicing.slice_spectrum(L, M, 60, block=1, n_jobs=1)
    ref = sparse_spectrum(L, M, 60, method="dense")[0]
    assert np.abs(evals - ref).max() < 1e-9 * ref.max()


def test_icosphere_approaches_spherical_harmonics():
    # l(l+1) with multiplicity 2l+1 for l = 0..4 (25 eigenpairs); error O(h²) per level
    degree = np.repeat(np.arange(5), 2 * np.arange(5) + 1)
    exact = degree * (degree + 1.0)
    errors = []
    for level in (2, 3, 4):
        evals, _ = laplacian_spectrum(*icosphere(level), 25)
        errors.append(np.abs(evals[1:] - exact[1:]).max() / exact[1:].max())
        groups = [evals[degree == j] for j in range(5)]
        assert all(np.ptp(g) < 0.1 * (2 * j + 2) for j, g in enumerate(groups))
    assert errors[-1] < 0.01
    assert errors[0] / errors[1] > 3 and errors[1] / errors[2] > 3  # second order: ~4


def test_icosphere_level4_k300_slicing():
    v, f = icosphere(4)  # 2562 vertices; k = 300 covers l = 0..16 plus part of l = 17
    evals, evecs, info = laplacian_spectrum(v, f, 300, return_info=True)
    assert info["method"] == "slicing" and info["slices"] >= 4
    degree = np.floor(np.sqrt(np.arange(300))).astype(int)
    exact = degree * (degree + 1.0)
    # discretization error grows with l (∝ (l h)²); at l = 17 it is ~11 % on this mesh
    assert np.all(np.abs(evals[1:] - exact[1:]) / exact[1:] < 0.12)
    M = _mass(v, f)
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(300)).max() < 1e-9
    assert evals[0] == 0 and np.allclose(evecs[:, 0], 1 / np.sqrt(M.sum()))


def test_rectangle_neumann_spectrum_converges():
    a, b = 2.0, 1.0
    i, j = np.meshgrid(np.arange(8), np.arange(8))
    exact = np.sort((np.pi**2 * (i**2 / a**2 + j**2 / b**2)).ravel())[:10]
    errors = []
    for rows in (6, 11, 21):
        v, f = grid_mesh(rows, 2 * rows - 1, size=(a, b))
        evals, _ = laplacian_spectrum(v, f, 10)
        errors.append(np.abs(evals[1:] - exact[1:]).max() / exact[-1])
    assert errors[-1] < 0.01
    assert errors[0] / errors[1] > 3 and errors[1] / errors[2] > 3


def test_scaling_divides_eigenvalues_by_s_squared(bumpy):
    v, f = bumpy
    evals, evecs = laplacian_spectrum(v, f, 30)
    for s in (0.01, 3.0):
        scaled, scaled_vecs = laplacian_spectrum(s * v, f, 30)
        assert np.allclose(scaled * s**2, evals, rtol=1e-9, atol=1e-9)
        assert np.allclose(scaled_vecs * s, evecs, atol=1e-8)  # M scales by s²


@pytest.mark.parametrize("s", [1e-6, 1e-3, 1e3, 1e6, 1e7, 1e8, 1e12])
def test_rounding_follows_the_unit_of_length(bumpy, s):
    # a fixed 12-decimal rounding zeroed every eigenvalue from s = 1e7 on and every eigenvector
    # entry at s = 1e12; rounding in the mesh's own unit keeps the digits at every scale
    v, f = bumpy
    evals, evecs = laplacian_spectrum(v, f, 10)
    scaled, scaled_vecs = laplacian_spectrum(s * v, f, 10)
    assert scaled[0] == 0.0
    assert np.allclose(scaled[1:] * s**2, evals[1:], rtol=1e-9, atol=0)
    assert np.allclose(scaled_vecs * s, evecs, rtol=0, atol=1e-9 * np.abs(evecs).max())
    M = _mass(s * v, f)
    assert np.abs(scaled_vecs.T @ (M @ scaled_vecs) - np.eye(10)).max() < 1e-9


@pytest.mark.parametrize("s", [1e-150, 1e-50, 1e50, 1e150])
def test_spectrum_at_extreme_scales(bumpy, s):
    # the pencil is solved scaled by powers of four (the solver raised LinAlgError from 1e145)
    v, f = bumpy
    evals, evecs = laplacian_spectrum(v, f, 10)
    scaled, scaled_vecs = laplacian_spectrum(s * v, f, 10)
    assert np.allclose(scaled[1:] * s**2, evals[1:], rtol=1e-9, atol=0)
    assert np.allclose(scaled_vecs * s, evecs, rtol=0, atol=1e-9 * np.abs(evecs).max())


def test_spectrum_beyond_float64_areas_is_refused(bumpy):
    v, f = bumpy
    with pytest.raises(ValueError, match="barycentric vertex areas .* outside the float64 range"):
        laplacian_spectrum(1e200 * v, f, 6)  # areas 1e400: the mass matrix held NaN


@pytest.mark.parametrize("method", ["dense", "slicing"])
def test_pencil_of_extreme_magnitude(bumpy, bumpy_dense, method):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    ref_vals = bumpy_dense[0][:12]
    evals, evecs, info = sparse_spectrum(1e100 * L, 1e-100 * M, 12, method=method)
    assert np.allclose(evals[1:], 1e200 * ref_vals[1:], rtol=1e-9, atol=0)
    assert np.abs(evecs.T @ (1e-100 * M @ evecs) - np.eye(12)).max() < 1e-9
    if method == "slicing":
        assert info["bounds"][-1] > evals[-1] and info["bounds"][-1] < 1e200 * ref_vals.max() * 2


def test_unit_scale_rounding_is_twelve_decimals(bumpy):
    v, f = bumpy  # area about 13: the unit is 1, the assignment's 12 decimals exactly
    for scale in (1.0, 0.3):  # areas 13 and 1.2, still in [1, 100)
        evals, evecs = laplacian_spectrum(scale * v, f, 10)
        assert np.array_equal(evals, np.round(evals, 12))
        assert np.array_equal(evecs, np.round(evecs, 12))
    evals, _ = laplacian_spectrum(0.1 * v, f, 10)  # area 0.13: unit 0.1, eigenvalues ~ 100 λ
    assert np.array_equal(evals, np.round(evals, 10)) and not np.array_equal(
        evals, np.round(evals, 9))


def test_first_pair_is_zero_and_constant(bumpy):
    v, f = bumpy
    for method in ("dense", "slicing"):
        evals, evecs = laplacian_spectrum(v, f, 12, method=method)
        assert evals[0] == 0.0
        assert np.allclose(evecs[:, 0], 1 / np.sqrt(_mass(v, f).sum()), rtol=1e-10)
        assert (np.diff(evals) >= 0).all()


def test_sign_rule_is_rigid_motion_and_relabelling_consistent(bumpy, rng):
    v, f = bumpy
    evals, evecs = laplacian_spectrum(v, f, 40, method="slicing")
    moved = v @ random_rotation(rng).T + np.array([0.3, 1.0, -2.0])
    _, moved_vecs = laplacian_spectrum(moved, f, 40, method="slicing")
    perm = rng.permutation(len(v))
    inverse = np.argsort(perm)
    _, perm_vecs = laplacian_spectrum(v[perm], inverse[f], 40)
    # same intrinsic geometry: the third-moment sign rule picks the same signs
    assert np.allclose(moved_vecs, evecs, atol=1e-8)
    assert np.allclose(perm_vecs, evecs[perm], atol=1e-8)
    assert np.array_equal(evals, np.round(evals, 12))


def test_uniform_laplacian_spectrum_matches_dense():
    v, f = icosphere(3)
    L = laplacian(v, f, "uniform")
    M = _mass(v, f)
    evals, _ = laplacian_spectrum(v, f, 30, "uniform", method="slicing")
    ref = sparse_spectrum(L, M, 30, method="dense")[0]
    assert np.allclose(evals, ref, rtol=1e-9, atol=1e-9)


def test_scale_invariant_spectrum_does_not_change_with_scale():
    v, f = capsule(1.0, 2.0, n_around=16)
    results = []
    for s in (1.0, 25.0):
        with pytest.warns(MeshWarning, match="raised to that floor"):  # the flat cylinder
            results.append(laplacian_spectrum(s * v, f, 20, mass="scale_invariant")[0])
    assert np.allclose(results[0], results[1], rtol=1e-9, atol=1e-10)
    # while the area-based spectrum scales by 1/s²
    plain = [laplacian_spectrum(s * v, f, 5)[0] for s in (1.0, 25.0)]
    assert np.allclose(plain[1] * 625, plain[0], rtol=1e-9)


def test_explicit_mass_matrix_equals_named_one(bumpy):
    v, f = bumpy
    named = laplacian_spectrum(v, f, 10)
    explicit = laplacian_spectrum(v, f, 10, mass=_mass(v, f).tocsc())
    assert np.array_equal(named[0], explicit[0]) and np.array_equal(named[1], explicit[1])
    voronoi = laplacian_spectrum(v, f, 10, mass="voronoi")[0]
    assert np.allclose(voronoi[1:4], named[0][1:4], rtol=0.05)  # both ≈ 2/R² on a bumped sphere


def test_vertex_only_in_a_zero_area_face_is_refused(bumpy):
    v, f = bumpy
    v = np.vstack([v, v[f[0, 0]]])  # a copy of a vertex: its only face has zero area
    f = np.vstack([f, [f[0, 0], f[0, 1], len(v) - 1]])
    for mass in ("barycentric", "voronoi"):
        with pytest.raises(ValueError, match=f"1 vertices have zero {mass} area"):
            laplacian_spectrum(v, f, 5, mass=mass)


def test_zero_area_face_among_good_ones_gives_finite_spectrum():
    v, f = grid_mesh(8, 8)
    v = np.vstack([v, [0.5 / 7, 0.0, 0.0]])  # on the bottom edge between vertices 0 and 1
    f = np.vstack([f, [0, 1, len(v) - 1], [len(v) - 1, 1, 9]])  # one degenerate, one good face
    with pytest.warns(MeshWarning, match="degenerate"):
        evals, evecs = laplacian_spectrum(v, f, 6)
    assert np.isfinite(evals).all() and np.isfinite(evecs).all()


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"k": 0}, ValueError, r"`k` must be in 1\.\.641"),
        ({"k": 642}, ValueError, r"`k` must be in 1\.\.641"),
        ({"k": 2.0}, TypeError, "`k` must be an integer"),
        ({"k": True}, TypeError, "`k` must be an integer"),
        ({"cls": "cot"}, ValueError, "`cls` must be one of"),
        ({"mass": "area"}, ValueError, "`mass` must be one of"),
        ({"mass": np.eye(3)}, TypeError, "scipy.sparse matrix"),
        ({"mass": sp.identity(5)}, ValueError, r"shape \(642, 642\)"),
        ({"mass": sp.random(642, 642, density=0.01, random_state=0) + sp.identity(642)},
         ValueError, "symmetric"),
        ({"mass": -sp.identity(642)}, ValueError, "positive diagonal"),
        ({"mass": sp.identity(642) * np.nan}, ValueError, "NaN or inf"),
        ({"method": "arpack"}, ValueError, "`method` must be one of"),
        ({"tol": 0.5}, ValueError, "`tol`"),
        ({"n_jobs": 0, "method": "slicing"}, ValueError, "`n_jobs` must be >= 1"),
        ({"n_jobs": 1.5}, TypeError, "`n_jobs` must be an integer or None"),
        ({"cache_dir": 3}, TypeError, "`cache_dir` must be a path"),
        ({"tol": "tight"}, ValueError, "`tol`"),
    ],
)
def test_errors(bumpy, kwargs, error, match):
    v, f = bumpy
    kwargs = {"k": 5, **kwargs}
    with pytest.raises(error, match=match):
        laplacian_spectrum(v, f, **kwargs)


def test_sparse_spectrum_checks_its_matrices(bumpy):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    with pytest.raises(TypeError, match="`stiffness` must be a square scipy.sparse matrix"):
        sparse_spectrum(L.toarray(), M, 3)
    with pytest.raises(ValueError, match="`mass` must have shape"):
        sparse_spectrum(L, M[:5, :5], 3)
    with pytest.raises(ValueError, match=r"`k` must be in 1\.\."):
        sparse_spectrum(L, M, 0)


def test_isolated_vertex_is_refused():
    v, f = right_triangle()
    v = np.vstack([v, [1.0, 1, 1]])
    with pytest.raises(ValueError, match="1 vertices are in no face"):
        laplacian_spectrum(v, f, 2)


def test_cache_hit_corruption_and_atomic_write(bumpy, tmp_path):
    v, f = bumpy
    first, first_vecs, info = laplacian_spectrum(v, f, 8, cache_dir=tmp_path, return_info=True)
    assert not info["cached"]
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"  # no temporary file left behind
    again, again_vecs, info = laplacian_spectrum(v, f, 8, cache_dir=tmp_path, return_info=True)
    assert info["cached"] and np.array_equal(again, first)
    assert np.array_equal(again_vecs, first_vecs)
    # a different k, cls or mass is a different entry
    laplacian_spectrum(v, f, 9, cache_dir=tmp_path)
    laplacian_spectrum(v, f, 8, "uniform", cache_dir=tmp_path)
    assert len(list(tmp_path.iterdir())) == 3
    # corrupt: flip bytes inside the stored arrays -> checksum fails -> recomputed and rewritten
    raw = bytearray(files[0].read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    files[0].write_bytes(bytes(raw))
    with pytest.warns(MeshWarning, match="recomputing"):
        redo, _, info = laplacian_spectrum(v, f, 8, cache_dir=tmp_path, return_info=True)
    assert not info["cached"] and np.array_equal(redo, first)
    files[0].write_bytes(b"not a zip file")
    with pytest.warns(MeshWarning, match=r"spectrum-\w+\.npz: it cannot be read"):
        laplacian_spectrum(v, f, 8, cache_dir=tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert laplacian_spectrum(v, f, 8, cache_dir=tmp_path, return_info=True)[2]["cached"]


def test_indefinite_stiffness_is_refused_by_the_inertia(bumpy):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    with pytest.raises(spectral.SlicingError, match="not semi-definite"):
        sparse_spectrum(L - 50.0 * M, M, 5, method="slicing")


def test_failed_cache_write_leaves_no_temporary_file(bumpy, tmp_path, monkeypatch):
    from spectral import cache

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(cache.np, "savez", broken)
    v, f = bumpy
    with pytest.raises(OSError, match="disk full"):
        laplacian_spectrum(v, f, 4, cache_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_non_diagonal_mass_matrix_slicing_equals_dense(bumpy):
    v, f = bumpy
    L, M = laplacian(v, f), _mass(v, f)
    coupled = (M + 1e-3 * L).tocsr()  # symmetric positive definite, not diagonal
    evals, evecs, _ = sparse_spectrum(L, coupled, 40, method="slicing")
    ref = sparse_spectrum(L, coupled, 40, method="dense")[0]
    assert np.abs(evals - ref).max() < 1e-9 * ref.max()
    assert np.abs(evecs.T @ (coupled @ evecs) - np.eye(40)).max() < 1e-9


def test_orient_eigenvectors_rule():
    from spectral import orient_eigenvectors

    weights = np.ones(4)
    skewed = np.array([-3.0, 1.0, 1.0, 1.0])  # third moment -24: flipped
    odd = np.array([0.5, -2.0, 2.0, -0.5])  # third moment 0: entry of largest |value| (first) > 0
    evecs = orient_eigenvectors(np.c_[skewed, odd, -odd], weights)
    assert np.array_equal(evecs[:, 0], -skewed)
    assert np.array_equal(evecs[:, 1], -odd) and np.array_equal(evecs[:, 2], -odd)


def test_orient_eigenvectors_checks_its_input():
    from spectral import orient_eigenvectors

    evecs = np.array([[1.0, -2.0], [-3.0, 0.5], [0.5, 0.5]])
    weights = np.ones(3)
    cases = [
        ((evecs.astype(np.float32), weights), TypeError, "float64 numpy array.*got float32"),
        ((evecs.tolist(), weights), TypeError, "float64 numpy array.*got list"),
        ((evecs[:, 0], weights), ValueError, r"shape \(n, k\).*got shape \(3,\)"),
        ((np.where(evecs > 0, evecs, np.nan), weights), ValueError, "`evecs` must be finite"),
        ((evecs.copy(), np.ones(4)), ValueError, r"`weights` must have shape \(3,\)"),
        ((evecs.copy(), np.array([1.0, -1.0, 1.0])), ValueError, "finite and >= 0"),
        ((evecs.copy(), np.array([1.0, np.nan, 1.0])), ValueError, "finite and >= 0"),
        ((evecs.copy(), np.array(["a", "b", "c"])), TypeError, "`weights` must be a real array"),
    ]
    for args, error, match in cases:
        with pytest.raises(error, match=match):
            orient_eigenvectors(*args)
    frozen = evecs.copy()
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        orient_eigenvectors(frozen, weights)
    out = evecs.copy()
    assert orient_eigenvectors(out, weights) is out  # in place


def _record_threads(monkeypatch, barrier=None):
    """Record the thread of every slice solve and the pool sizes asked for."""
    threads, pools = set(), []
    solve = _slicing._solve_recursive
    executor = _slicing.ThreadPoolExecutor

    def recording(problem, *task):
        threads.add(threading.get_ident())
        if barrier is not None and task[3] < barrier.parties:
            barrier.wait()  # the first slices meet: they run in distinct threads at once
        return solve(problem, *task)

    def pool(max_workers, *args, **kwargs):
        pools.append(max_workers)
        return executor(max_workers, *args, **kwargs)

    monkeypatch.setattr(_slicing, "_solve_recursive", recording)
    monkeypatch.setattr(_slicing, "ThreadPoolExecutor", pool)
    return threads, pools


def test_n_jobs_one_solves_every_slice_in_the_calling_thread(bumpy, monkeypatch):
    v, f = bumpy
    threads, pools = _record_threads(monkeypatch)
    _, _, info = laplacian_spectrum(v, f, 200, method="slicing", n_jobs=1, return_info=True)
    assert info["slices"] >= 3 and threads == {threading.get_ident()} and pools == [1]


def test_n_jobs_two_uses_two_threads(bumpy, bumpy_dense, monkeypatch):
    v, f = bumpy
    threads, pools = _record_threads(monkeypatch, threading.Barrier(2, timeout=30))
    evals, _, info = laplacian_spectrum(v, f, 200, method="slicing", n_jobs=2, return_info=True)
    assert pools == [2] and len(threads) == 2 and threading.get_ident() not in threads
    assert info["slices"] % 2 == 0  # whole rounds of the pool
    assert np.abs(evals[1:] - bumpy_dense[0][1:]).max() < 1e-9 * bumpy_dense[0].max()


def test_the_results_do_not_depend_on_n_jobs(bumpy):
    # one plan whatever the threads, each slice solved alike: the same bits (so a cache keyed
    # without n_jobs, and the engine's workers on one thread each, agree with a threaded run)
    v, f = bumpy
    one = laplacian_spectrum(v, f, 200, method="slicing", n_jobs=1, return_info=True)
    two = laplacian_spectrum(v, f, 200, method="slicing", n_jobs=2, return_info=True)
    assert one[2]["slices"] == two[2]["slices"] and one[2]["bounds"] == two[2]["bounds"]
    assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])


def test_workers_is_a_deprecated_alias_of_n_jobs(bumpy, monkeypatch):
    v, f = bumpy
    threads, pools = _record_threads(monkeypatch)
    with pytest.warns(DeprecationWarning, match="`workers` is deprecated.*use `n_jobs`"):
        old = laplacian_spectrum(v, f, 120, method="slicing", workers=1)
    assert pools == [1] and np.array_equal(old[0], laplacian_spectrum(v, f, 120, n_jobs=1)[0])
    L, M = laplacian(v, f), _mass(v, f)
    with pytest.warns(DeprecationWarning, match="`workers` is deprecated"):
        sparse_spectrum(L, M, 5, method="dense", workers=1)
    with pytest.warns(DeprecationWarning), pytest.raises(TypeError, match="not both"):
        laplacian_spectrum(v, f, 5, n_jobs=2, workers=2)
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="`workers` must be"):
        _slicing.slice_spectrum(L, M, 5, workers=0)


def test_progress_callback_counts_the_slices(bumpy):
    v, f = bumpy
    calls = []
    _, _, info = laplacian_spectrum(v, f, 200, method="slicing", n_jobs=2, return_info=True,
                                    callback=lambda done, total: calls.append((done, total)))
    total = info["slices"]
    assert calls == [(j, total) for j in range(1, total + 1)]
    calls.clear()
    laplacian_spectrum(v, f, 10, method="dense", callback=lambda *a: calls.append(a))
    assert calls == [(1, 1)]

    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # a callback's exception stops the solve
        laplacian_spectrum(v, f, 200, method="slicing", n_jobs=2, callback=stop)


def test_cache_dir_must_be_a_directory(bumpy, tmp_path):
    v, f = bumpy
    file = tmp_path / "a-file"
    file.write_text("x")
    with pytest.raises(ValueError, match="`cache_dir` .* exists and is not a directory"):
        laplacian_spectrum(v, f, 5, cache_dir=file)


def test_cache_key_follows_the_solver_source(bumpy, tmp_path, monkeypatch):
    from spectral import cache

    v, f = bumpy
    laplacian_spectrum(v, f, 6, cache_dir=tmp_path)
    assert laplacian_spectrum(v, f, 6, cache_dir=tmp_path, return_info=True)[2]["cached"]
    # another solver source (any edit of the solver modules) gives another key: recomputed
    monkeypatch.setattr(cache, "algorithm_key", lambda: "edited solver")
    assert not laplacian_spectrum(v, f, 6, cache_dir=tmp_path, return_info=True)[2]["cached"]
    monkeypatch.undo()
    key = cache.algorithm_key()
    assert len(key) == 64 and key == code_key(*cache.SOLVER_MODULES)
    assert not hasattr(cache, "FORMAT_VERSION")


def test_an_interrupt_stops_the_slices_still_running(bumpy, monkeypatch):
    """Ctrl-C (here a callback's KeyboardInterrupt after the first slice) stops the slices on
    the other threads at their next factorization or block step; the solve returns once they
    have stopped, none of them runs to its end."""
    v, f = bumpy
    events = []
    first = threading.Lock()
    solve_into = _slicing._solve_into

    def spy(problem, *args):
        if not first.acquire(blocking=False):  # every slice but the first waits for the stop
            assert problem.stop.wait(timeout=60)
        try:
            out = solve_into(problem, *args)
        except _slicing._Stopped:
            events.append("stopped")
            raise
        events.append("finished")
        return out

    def stop(done, total):
        events.append("interrupt")
        raise KeyboardInterrupt

    monkeypatch.setattr(_slicing, "_solve_into", spy)
    with pytest.raises(KeyboardInterrupt):
        laplacian_spectrum(v, f, 200, method="slicing", n_jobs=2, callback=stop)
    assert events[:2] == ["finished", "interrupt"]
    # the other thread's slice (and the next one the first thread may have picked up) stopped;
    # those not started were cancelled
    assert events[2:] and set(events[2:]) == {"stopped"}
    L, M = laplacian(v, f), barycenter_vertex_mass_matrix(v, f)
    problem = _slicing._Problem(L, M, tol=1e-10, block=8, seed=0)
    problem.stop.set()
    with pytest.raises(_slicing._Stopped):  # at a factorization
        problem.count_below(1.0)
