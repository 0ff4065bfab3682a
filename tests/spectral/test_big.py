"""Big meshes (issue #26): nested dissection, the multifrontal LDLᵀ, the 41k rung of the ladder.

The larger rungs are measured by ``python -m validation.bench big`` only, never here.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from meshgeo import capsule, icosphere
from meshgeo.tolerances import ORTHONORMALITY_ATOL
from spectral import (
    _ldl,
    _ldl_kernels,
    _ordering,
    _slicing,
    barycenter_vertex_mass_matrix,
    laplacian,
    laplacian_spectrum,
    sparse_spectrum,
)
from tests.spectral.meshes import bumpy_sphere


@pytest.fixture(scope="module")
def sphere41k():
    v, f = icosphere(6)  # the ladder's first rung: 40 962 vertices
    return v, f, laplacian(v, f), barycenter_vertex_mass_matrix(v, f)


@pytest.fixture
def supernodal_everywhere(monkeypatch):
    """The nested-dissection ordering and the multifrontal kernel at every size (fresh cache of
    symbolic analyses, which is keyed by the pattern only)."""
    monkeypatch.setattr(_ldl, "SUPERNODAL_FROM", 0)
    monkeypatch.setattr(_ldl, "_STRUCTURES", {})


def _dense_pencil_eigenvalues(L, M):
    scale = sp.diags(1.0 / np.sqrt(M.diagonal()))
    return np.linalg.eigvalsh((scale @ L @ scale).toarray())


def test_nested_dissection_is_a_permutation_numbering_separators_last():
    # a path of 7 vertices: a BFS from an end has the middle vertex as its median level
    path = sp.diags([np.ones(6), np.ones(6)], [-1, 1], shape=(7, 7)).tocsr()
    perm = _ordering.nested_dissection_ordering(path, leaf=1)
    assert sorted(perm.tolist()) == list(range(7))
    assert perm[-1] == 3  # the separator of the whole path is last
    assert set(perm[:3]) | set(perm[3:6]) == {0, 1, 2, 4, 5, 6}
    assert {perm[2], perm[5]} == {1, 5}  # then those of its halves
    # two disconnected triangles and an isolated vertex: every vertex once
    blocks = sp.block_diag([np.ones((3, 3)), np.ones((3, 3)), np.ones((1, 1))]).tocsr()
    assert sorted(_ordering.nested_dissection_ordering(blocks, leaf=1).tolist()) == list(range(7))


def test_hubs_are_numbered_last(supernodal_everywhere):
    # a capsule closed by two 1000-triangle fans: a breadth-first level through a pole holds a
    # whole ring, so the poles (more than 10 √n neighbours) are left out and numbered last;
    # measured: 56 576 entries in the factor, 3 553 142 with the poles dissected
    v, f = capsule(1.0, 2.0, n_around=1000, n_along=2, n_cap=2)
    L = laplacian(v, f)
    poles = np.flatnonzero(np.diff(L.tocsr().indptr) > 1000)
    assert len(poles) == 2
    structure = _ldl._Structure(L.tocsr())
    assert sorted(structure.perm[-2:].tolist()) == sorted(poles.tolist())
    assert structure.exact_nnz < 20 * len(v)


def test_nested_dissection_fills_less_than_superlu_minimum_degree(sphere41k):
    v, f, L, M = sphere41k
    pattern = (L + M).tocsr()
    structure = _ldl._Structure(pattern)
    assert structure.supernodal and structure.ordering == "nested_dissection"
    assert np.array_equal(np.sort(structure.perm), np.arange(len(v)))
    mmd = _ldl.minimum_degree_ordering((L + 10.0 * M + sp.identity(len(v))).tocsr())
    upper = sp.triu(pattern[mmd][:, mmd]).tocsc()
    upper.sort_indices()
    _, mmd_ptr = _ldl_kernels.ldl_symbolic(len(v), upper.indptr.astype(np.int64),
                                           upper.indices.astype(np.int64))
    # measured: 1.88M against 2.53M (docs/library/spectral.md)
    assert structure.exact_nnz < 0.8 * mmd_ptr[-1]
    # relaxed supernodes store a few explicit zeros, never fewer entries than the exact factor
    assert structure.exact_nnz <= structure.l_ptr[-1] < 1.3 * structure.exact_nnz


def test_multifrontal_factor_reproduces_the_matrix(supernodal_everywhere, rng):
    v, f = icosphere(3)
    v = bumpy_sphere(v)
    L, M = laplacian(v, f), barycenter_vertex_mass_matrix(v, f)
    pencil = _ldl.ShiftedPencil(L, M)
    assert pencil.structure.supernodal
    shift = 20.0
    factor = pencil.factor(shift)
    n = len(v)
    lower = sp.csc_matrix((factor.l_val, factor.l_idx, pencil.l_ptr), shape=(n, n)).toarray()
    unit = lower + np.eye(n)
    product = unit @ np.diag(factor.d) @ unit.T
    perm = pencil.perm
    target = (L - shift * M).toarray()[np.ix_(perm, perm)]
    assert np.abs(product - target).max() < 1e-12 * np.abs(target).max()
    # the entries a relaxed supernode stores beyond the exact pattern are exact zeros
    upper = sp.triu(sp.csr_matrix(target)).tocsc()
    upper.sort_indices()
    parent, exact_ptr = _ldl_kernels.ldl_symbolic(n, upper.indptr.astype(np.int64),
                                                  upper.indices.astype(np.int64))
    idx = np.empty(exact_ptr[-1], dtype=np.int64)
    val = np.empty(exact_ptr[-1])
    d = np.zeros(n)
    _ldl_kernels.ldl_numeric(n, upper.indptr.astype(np.int64), upper.indices.astype(np.int64),
                             upper.data, parent, exact_ptr, idx, val, d)
    in_pattern = sp.csc_matrix((np.ones(len(idx)), idx, exact_ptr), shape=(n, n)).toarray() > 0
    assert (lower[~in_pattern] == 0.0).all()
    assert np.allclose(lower[in_pattern], sp.csc_matrix((val, idx, exact_ptr), shape=(n, n))
                       .toarray()[in_pattern], rtol=1e-9, atol=1e-12)
    assert pencil.l_ptr[-1] > pencil.structure.exact_nnz  # some explicit zeros were stored
    # inertia = eigenvalues below the shift
    assert factor.negative == np.searchsorted(_dense_pencil_eigenvalues(L, M), shift)
    rhs = rng.standard_normal((n, 5))
    solution = factor.solve(rhs)
    assert np.linalg.norm((L - shift * M) @ solution - rhs) < 1e-9 * np.linalg.norm(rhs)


def test_multifrontal_and_up_looking_kernels_agree_on_the_41k_sphere(sphere41k, rng):
    v, f, L, M = sphere41k
    pencil = _ldl.ShiftedPencil(L, M)
    assert pencil.structure.supernodal
    factor = pencil.factor(7.0)  # between l(l+1) = 6 and 12: 1 + 3 + 5 eigenvalues below
    assert not factor.singular and factor.negative == 9
    # the up-looking kernel on the same ordering: the same pivots to rounding
    structure = pencil.structure
    index = sp.csr_matrix(((L - 7.0 * M).tocsr()))
    upper = sp.triu(index[structure.perm][:, structure.perm]).tocsc()
    upper.sort_indices()
    parent, l_ptr = _ldl_kernels.ldl_symbolic(len(v), upper.indptr.astype(np.int64),
                                              upper.indices.astype(np.int64))
    l_idx = np.empty(l_ptr[-1], dtype=np.int64)
    l_val = np.empty(l_ptr[-1])
    d = np.zeros(len(v))
    negative, zero = _ldl_kernels.ldl_numeric(
        len(v), upper.indptr.astype(np.int64), upper.indices.astype(np.int64), upper.data,
        parent, l_ptr, l_idx, l_val, d)
    assert (negative, zero) == (9, 0)
    assert np.abs(d - factor.d).max() < 1e-9 * np.abs(d).max()
    rhs = rng.standard_normal((len(v), 8))
    solution = factor.solve(rhs)
    assert np.allclose(solution, sla.spsolve((L - 7.0 * M).tocsc(), rhs), rtol=1e-8, atol=1e-10)


def test_supernodal_slicing_equals_the_minimum_degree_path(monkeypatch):
    v, f = icosphere(3)
    v = bumpy_sphere(v)
    L, M = laplacian(v, f), barycenter_vertex_mass_matrix(v, f)
    reference, _, info = sparse_spectrum(L, M, 60, method="slicing")
    assert info["ordering"] == "MMD_AT_PLUS_A"
    monkeypatch.setattr(_ldl, "SUPERNODAL_FROM", 0)
    monkeypatch.setattr(_ldl, "_STRUCTURES", {})
    evals, evecs, info = sparse_spectrum(L, M, 60, method="slicing")
    assert info["ordering"] == "nested_dissection"
    assert np.allclose(evals[1:], reference[1:], rtol=1e-10, atol=0)
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(60)).max() < ORTHONORMALITY_ATOL


def test_sphere_41k_spectrum_is_certified_with_the_analytic_multiplicities(sphere41k):
    v, f, L, M = sphere41k
    evals, evecs, info = sparse_spectrum(L, M, 16, method="slicing", n_jobs=2)
    assert info["ordering"] == "nested_dissection" and info["method"] == "slicing"
    assert info["factor_nnz"] >= info["factor_nnz_exact"] > 0
    # the unit sphere's l(l + 1) with multiplicity 2l + 1: clusters of 1, 3, 5, 7 (within 1 %;
    # the icosahedral symmetry of the mesh keeps l = 1, 2 exact and splits l = 3 into 3 + 4)
    gaps = np.flatnonzero(np.diff(evals) > 1e-2 * evals[-1]) + 1
    assert np.diff(np.r_[0, gaps, len(evals)]).tolist() == [1, 3, 5, 7]
    fine = np.flatnonzero(np.diff(evals) > 1e-9 * evals[-1]) + 1
    assert np.diff(np.r_[0, fine, len(evals)]).tolist() in ([1, 3, 5, 3, 4], [1, 3, 5, 4, 3])
    exact = np.repeat([0.0, 2.0, 6.0, 12.0], [1, 3, 5, 7])
    assert np.allclose(evals, exact, rtol=1e-3, atol=1e-9)
    # certified: residuals, M-orthonormality, and the inertia count above the last pair
    residual = np.linalg.norm(L @ evecs - (M @ evecs) * evals, axis=0)
    assert (residual[1:] / np.linalg.norm(L @ evecs[:, 1:], axis=0)).max() <= 1e-10
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(16)).max() < ORTHONORMALITY_ATOL
    assert info["counts"][-1] >= 16 and info["bounds"][-1] > evals[-1]


def test_laplacian_spectrum_on_the_41k_sphere_rounds_and_orients(sphere41k):
    v, f, L, M = sphere41k
    evals, evecs = laplacian_spectrum(v, f, 10)
    assert evals[0] == 0.0
    assert np.allclose(evals[1:4], 2.0, rtol=1e-6) and np.allclose(evals[4:9], 6.0, rtol=1e-3)
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(10)).max() < ORTHONORMALITY_ATOL


def test_a_refinement_factors_once_for_a_cluster_of_equal_eigenvalues():
    # the sphere's l = 2 eigenvalue has 5 exactly equal copies on an icosphere (icosahedral
    # symmetry): refining them paid one factorization each, and again at every later check
    # (973 factorizations for one k = 200 spectrum of the 41k sphere); now one for the group
    v, f = icosphere(3)
    L, M = laplacian(v, f), barycenter_vertex_mass_matrix(v, f)
    problem = _slicing._Problem(L, M, tol=1e-10, block=8, seed=0)
    scale = 1.0 / np.sqrt(M.diagonal())
    theta, y = np.linalg.eigh((sp.diags(scale) @ L @ sp.diags(scale)).toarray())
    inside = slice(4, 9)  # λ ≈ 6 (2l + 1 = 5), the slice [4, 9)
    vals, vecs = theta[inside].copy(), y[:, inside].copy()
    assert np.ptp(vals) < 1e-9 * vals[0]
    vecs[:, 1:4] += 1e-6 * y[:, 20:23]  # three of them off by 1e-6 along other eigenvectors
    good = problem.accepted(vals, vecs)
    assert good.tolist() == [True, False, False, False, True]
    budget = [_slicing.SLICE_FACTORIZATIONS]
    refined = problem._refine(vals, vecs, good, 4.0, 9.0, 5, budget)
    assert refined is not None and problem.factorizations == 1
    assert budget == [_slicing.SLICE_FACTORIZATIONS - 1]
    assert problem.accepted(*refined).all()


def _backward_error(problem, factor, rhs, x):
    residual = rhs - (problem.work_stiffness @ x - factor.shift * x)
    norm = problem.work_norm + abs(factor.shift)
    return (np.linalg.norm(residual, axis=0) / (norm * np.linalg.norm(x, axis=0))).max()


def test_solves_of_a_grown_factorization_are_refined(sphere41k):
    # the pivot-free LDLᵀ of L − σM at σ = 112.47 (121 eigenvalues below it) meets a small pivot:
    # its solves are backward stable only to ~1e-13 (the positive definite one's: 1e-16); one
    # step of iterative refinement brings them to rounding
    v, f, L, M = sphere41k
    problem = _slicing._Problem(L, M, tol=2e-11, block=8, seed=0)  # floor ~1.2e-11 unrefined
    rhs = np.random.default_rng(1).standard_normal((len(v), 8))
    grown = problem.factor(112.46976247900211)
    plain = grown.solve(rhs)
    assert _backward_error(problem, grown, rhs, plain) > 1e-14
    checked = _slicing._CheckedFactor(problem, grown, 101.93)
    refined = checked.solve(rhs)
    assert checked.refine and problem.refined_factors == 1
    assert _backward_error(problem, grown, rhs, refined) < 1e-15
    assert np.array_equal(checked.solve(rhs.copy(), overwrite=True), checked.solve(rhs))
    # a factor whose solves are accurate enough is used as it is, bit for bit
    healthy = _slicing._CheckedFactor(problem, problem.factor(163.3602375209979), 101.93)
    assert np.array_equal(healthy.solve(rhs), healthy.factor.solve(rhs)) and not healthy.refine
    definite = _slicing._CheckedFactor(problem, problem.factor(-0.01), 1e-3)
    assert definite.refine is False  # positive definite: never measured


def _grown_slice(sphere41k, monkeypatch):
    """``(problem, lower, upper, solve_slice's output)`` for the 41k sphere's slice [101.93,
    173.90) of k = 200 at tol 2e-12, the backward-error route closed (the tests below)."""
    _, _, L, M = sphere41k
    monkeypatch.setattr(_slicing, "BACKWARD_ERROR_FLOOR", 0.0)
    problem = _slicing._Problem(L, M, tol=2e-12, block=8, seed=0)
    lower, below = problem.count_below(101.93)
    upper, up = problem.count_below(173.90)
    out = problem.solve_slice(lower, upper, up - below, 2)
    assert out is not None and up - below == 69
    return problem, lower, upper, out


def test_a_slice_served_by_a_grown_factorization_reaches_the_rounding_floor(sphere41k, monkeypatch):
    # the 41k sphere's slice [101.93, 173.90) of k = 200 (the 23-fold cluster l = 11 inside): the
    # factor at its lower shift 112.47 has grown, and without refined solves its pairs stopped at
    # relative residuals 1e-12 – 1.2e-11 (on the 164k sphere, at the same place, 1e-10 – 6e-10:
    # 12–15 pairs of the cluster above tol, 10 factorizations and a split); with them, ≤ 1e-13.
    # Here the backward-error route is closed and tol set at 2e-12, which only refined solves meet
    # (the refined solves serve a slice whose moved shifts grow again: MOVE_GROWN off here)
    monkeypatch.setattr(_slicing, "MOVE_GROWN", False)
    problem, lower, upper, (evals, evecs, _) = _grown_slice(sphere41k, monkeypatch)
    assert len(evals) == 69 and problem.factorizations == 4 and problem.refined == 0
    assert problem.refined_factors >= 1
    relative, _ = problem.residuals(evals, evecs)
    assert relative.max() <= 2e-12
    assert np.abs(evecs.T @ evecs - np.eye(69)).max() < 1e-13


def test_a_big_slice_moves_shifts_whose_factorization_has_grown(sphere41k, monkeypatch):
    # the same slice as above: its lower shift's factor grows, so it moves both shifts (5 % of
    # its half-width, two more factorizations) instead of refining every solve, and is
    # certified at the same bar; the pairs are those of the refined run. At this tol (50 times
    # the default's) the moved shifts grow too and are refined: a slice moves only once
    problem, lower, upper, (evals, evecs, stats) = _grown_slice(sphere41k, monkeypatch)
    assert len(evals) == 69 and problem.factorizations == 6
    assert problem.refined_factors == 2 and problem.refined == 0  # the moved shifts' factors
    center = 0.5 * (lower + upper)
    assert abs(0.5 * sum(stats["shifts"]) - center) > 0.04 * 0.5 * (upper - lower)
    relative, _ = problem.residuals(evals, evecs)
    assert relative.max() <= 2e-12
    assert np.abs(evecs.T @ evecs - np.eye(69)).max() < 1e-13
    monkeypatch.setattr(_slicing, "MOVE_GROWN", False)
    again = _slicing._Problem(*sphere41k[2:], tol=2e-12, block=8, seed=0)
    reference = again.solve_slice(lower, upper, 69, 2)[0]
    assert np.abs(evals - reference).max() < 1e-10 * upper


def test_pipelined_slices_and_speculative_lower_count_keep_the_bits(supernodal_everywhere,
                                                                    monkeypatch):
    # on a pool, a big pencil counts its lower bound beside the bracket and starts each slice
    # once its boundaries are placed: the same plan and the same bits as one thread
    v, f = icosphere(3)
    v = bumpy_sphere(v)
    L, M = laplacian(v, f), barycenter_vertex_mass_matrix(v, f)
    calls = []
    speculate = _slicing._speculate

    def spy(problem, submit, speculative, guess):
        calls.append((submit is not None, guess))
        return speculate(problem, submit, speculative, guess)

    monkeypatch.setattr(_slicing, "_speculate", spy)
    one = _slicing.slice_spectrum(L, M, 120, n_jobs=1)
    assert calls and not any(pooled for pooled, _ in calls)
    calls.clear()
    two = _slicing.slice_spectrum(L, M, 120, n_jobs=2)
    assert calls and all(pooled for pooled, _ in calls)
    assert one[2]["slices"] == two[2]["slices"] >= 2 and one[2]["bounds"] == two[2]["bounds"]
    assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])
    # one speculative count for each bracket guess that did not end the bracket
    assert two[2]["factorizations"] == one[2]["factorizations"] + len(calls) - 1
    monkeypatch.setattr(_slicing, "PIPELINE", False)
    three = _slicing.slice_spectrum(L, M, 120, n_jobs=2)
    assert np.array_equal(three[0], two[0]) and np.array_equal(three[1], two[1])


def test_a_slice_gives_up_when_its_factorizations_are_spent(monkeypatch):
    v, f = icosphere(3)
    L, M = laplacian(v, f), barycenter_vertex_mass_matrix(v, f)
    problem = _slicing._Problem(L, M, tol=1e-10, block=8, seed=0)
    lower, below = problem.count_below(4.0)
    upper, up = problem.count_below(30.0)
    monkeypatch.setattr(_slicing, "SLICE_FACTORIZATIONS", 1)  # a two-sided slice needs two
    assert problem.solve_slice(lower, upper, up - below, 1) is None
    assert problem.factorizations == 3
    # split: the known counts at both ends are reused, only the middle is counted
    monkeypatch.setattr(_slicing, "SLICE_FACTORIZATIONS", 10)
    calls = []
    solve = problem.solve_slice

    def fail_first(*args):  # the whole slice fails once, its halves are solved
        calls.append(args)
        return None if len(calls) == 1 else solve(*args)

    monkeypatch.setattr(problem, "solve_slice", fail_first)
    evals, _, _ = _slicing._solve_recursive(problem, lower, upper, up - below, 1, 0, below)
    assert len(evals) == up - below and problem.splits == 1
    assert problem.factorizations == 3 + 1 + 4  # the middle, and two shifts for each half


def test_slice_boundaries_of_a_big_pencil_avoid_the_spheres_clusters(sphere41k):
    # k = 200 cuts [0, 253.5) at 36.2, 108.6 and 181.1 by widths; 108.6 and 181.1 lie 1.1 and
    # 0.19 below the clusters l = 10 (21 eigenvalues at 109.7) and l = 13 (27 at 181.2), where
    # the slices beside them converge slowly or not at all (the 164k sphere split two): the
    # probe moves such a boundary into the gap below the cluster
    v, f, L, M = sphere41k
    evals, evecs, info = sparse_spectrum(L, M, 200, method="slicing", n_jobs=2)
    bounds = np.array(info["bounds"])
    width = (bounds[-1] - bounds[0]) / (0.5 + (len(bounds) - 2))
    for bound in bounds[1:-1]:
        assert np.abs(evals - bound).min() > 0.02 * width
    assert info["splits"] == 0 and info["factorizations"] <= 16
    residual = np.linalg.norm(L @ evecs - (M @ evecs) * evals, axis=0)
    assert (residual[1:] / np.linalg.norm(L @ evecs[:, 1:], axis=0)).max() <= 1e-10
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(200)).max() < ORTHONORMALITY_ATOL
    sizes = np.diff(np.r_[0, np.flatnonzero(np.diff(evals) > 1e-2 * evals[1:]) + 1, 200])
    assert sizes.tolist()[:-1] == [2 * deg + 1 for deg in range(len(sizes) - 1)]
