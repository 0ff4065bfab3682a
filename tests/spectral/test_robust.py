"""spectral.robust_laplacian: hand cases, robust-laplacian as oracle, adversarial inputs, errors."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from meshgeo import MeshWarning, icosphere, read_mesh
from spectral import barycenter_vertex_mass_matrix, laplacian, robust_laplacian
from tests.conftest import data_file, random_soup, require_oracle
from tests.spectral.meshes import bumpy_sphere, random_rotation, sliver_surface

MATRIX_RTOL = 1e-10
EIGEN_RTOL = 1e-8


def _rel(a, b):
    """Largest entry of ``|a − b|`` over the largest of ``|b|``."""
    return abs(a - b).max() / abs(b).max()


def _off_diagonal(L):
    c = sp.coo_matrix(L)
    return c.data[c.row != c.col]


def _assert_sound(L, M, *, isolated=()):
    """Symmetric, off-diagonals ≤ 0, M diagonal > 0, L 1 = 0 away from unreferenced vertices."""
    n = L.shape[0]
    assert L.shape == M.shape == (n, n)
    assert np.isfinite(L.data).all() and np.isfinite(M.data).all()
    assert abs(L - L.T).max() == 0
    assert (_off_diagonal(L) <= 0).all()
    assert M.nnz == n and (M.diagonal() > 0).all()
    assert (M - sp.diags(M.diagonal())).nnz == 0
    residual = L @ np.ones(n)
    keep = np.setdiff1d(np.arange(n), isolated)
    assert abs(residual[keep]).max() <= 1e-12 * abs(L.diagonal()).max()


def _fan(k, rng, radii=(0.5, 2.0), heights=(0.0, 1.0)):
    """``k`` triangles on the edge 0-1 (the z axis), third vertices around it at random."""
    theta = rng.uniform(0, 2 * np.pi, k)
    radius = rng.uniform(*radii, k)
    ring = np.column_stack([radius * np.cos(theta), radius * np.sin(theta),
                            rng.uniform(*heights, k)])
    v = np.vstack([[0.0, 0, 0], [0, 0, 1], ring])
    f = np.column_stack([np.zeros(k, int), np.ones(k, int), 2 + np.arange(k)])
    return v, f


def _sliver_sphere(aspect=1e6):
    """An icosphere whose face 10 is squeezed to a sliver of aspect ``aspect``."""
    v, f = icosphere(2)
    v = np.array(v, dtype=float)
    p, q, r = f[10]
    mid = 0.5 * (v[q] + v[r])
    v[p] = mid + (v[p] - mid) * (np.linalg.norm(v[q] - v[r]) / aspect) / np.linalg.norm(v[p] - mid)
    return v, np.asarray(f)




def _two_components():
    v, f = icosphere(1)
    v = np.asarray(v, float)
    f = np.asarray(f)
    return np.vstack([v, v + 3.0]), np.vstack([f, f + len(v)])


def _adversarial():
    rng = np.random.default_rng(5)
    v, f = icosphere(1)
    v = np.asarray(v, float)
    f = np.asarray(f)
    collinear = (np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]]),
                 np.array([[0, 1, 2], [0, 2, 3]]))
    coincident = (np.vstack([v, v[:1]]), np.vstack([f, [[0, len(v), 1]]]))  # a zero-length edge
    return {
        "sliver aspect 1e6": _sliver_sphere(1e6),
        "fan of 1000 on an edge": _fan(1000, rng),
        # third vertices near the edge's middle: angles of ~170° opposite it, ~2600 flips
        "obtuse fan of 1000 on an edge": _fan(1000, rng, (0.01, 0.1), (0.3, 0.7)),
        "duplicated faces": (v, np.vstack([f, f[:7], f[3:9, ::-1]])),
        "zero-area (collinear) face": collinear,
        "zero-area face on coincident points": coincident,
        "two components": _two_components(),
        "soup": random_soup(rng, 10, 40),
    }


ADVERSARIAL = _adversarial()


# --- hand-derived cases ------------------------------------------------------------------------

def test_one_triangle_is_the_cotan_laplacian():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    f = np.array([[0, 1, 2]])
    L, M = robust_laplacian(v, f)
    # a strict triangle is not mollified (ε = 0) and is Delaunay: ½(cot) weights, area / 3
    np.testing.assert_allclose(L.toarray(), [[1, -0.5, -0.5], [-0.5, 0.5, 0], [-0.5, 0, 0.5]],
                               atol=1e-15)
    np.testing.assert_allclose(M.diagonal(), [1 / 6] * 3, rtol=1e-15)
    assert isinstance(L, sp.csr_matrix) and L.has_sorted_indices


def test_delaunay_manifold_mesh_gives_the_cotan_laplacian():
    # every edge of a (bumpy) icosphere is already Delaunay: no flip, the ordinary operator
    v, f = icosphere(2)
    v = bumpy_sphere(np.asarray(v, float), 0.05)
    L, M = robust_laplacian(v, f)
    assert (_off_diagonal(laplacian(v, f)) < 0).all()  # the premise: all weights positive
    assert _rel(L, laplacian(v, f)) < 1e-13
    assert _rel(M, barycenter_vertex_mass_matrix(v, f)) < 1e-13


def test_non_delaunay_edge_is_flipped():
    # a kite whose diagonal 0-2 sees two obtuse angles (cot sum < 0): the flip to 1-3 removes it
    v = np.array([[-1.0, 0, 0], [0, -0.2, 0], [1, 0, 0], [0, 0.2, 0]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    assert _off_diagonal(laplacian(v, f)).max() > 0
    L, M = robust_laplacian(v, f)
    assert L[0, 2] == 0 and L[1, 3] < 0
    assert (_off_diagonal(L) <= 0).all()
    np.testing.assert_allclose(M.diagonal().sum(), 0.4, rtol=1e-12)  # the area, flips keep it


def test_boundary_edge_is_glued_to_itself():
    # one face: the cover is two copies glued along all three edges; halving gives the face back
    v = np.array([[0.0, 0, 0], [3, 0, 0], [0, 4, 0]])
    L, M = robust_laplacian(v, np.array([[0, 1, 2]]))
    np.testing.assert_allclose(M.diagonal().sum(), 6.0, rtol=1e-14)
    np.testing.assert_allclose(-L[1, 2], 0.0, atol=1e-15)  # opposite the right angle


def test_unreferenced_vertex_gets_robust_laplacians_rows():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    L, M = robust_laplacian(v, np.array([[0, 1, 2]]))
    assert L[3, 3] == 1 and L[3].nnz == 1
    np.testing.assert_allclose(M[3, 3], 1e-3 / 6, rtol=1e-14)
    _assert_sound(L, M, isolated=[3])


def test_repeated_vertex_faces_are_dropped_with_a_warning():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    with pytest.warns(MeshWarning, match="1 of 2 faces repeat a vertex"):
        L, M = robust_laplacian(v, np.array([[0, 1, 2], [0, 0, 1]]))
    L1, M1 = robust_laplacian(v, np.array([[0, 1, 2]]))
    assert abs(L - L1).max() == 0 and abs(M - M1).max() == 0


# --- robust-laplacian as the oracle ------------------------------------------------------------

def _clamped(L):
    """``L`` with its positive off-diagonals ``L_ij`` (weights ``w_ij = −L_ij`` in ``[−1e-6, 0)``)
    set to 0 and added to ``L_ii`` (the weight clamped at 0 leaves the diagonal ``Σ_j w_ij``):
    what robust_laplacian makes of robust-laplacian's near-ties."""
    c = sp.coo_matrix(L)
    drop = (c.row != c.col) & (c.data > 0)
    shift = np.bincount(c.row[drop], weights=c.data[drop], minlength=L.shape[0]).astype(float)
    keep = ~drop
    kept = sp.csr_matrix((c.data[keep], (c.row[keep], c.col[keep])), shape=L.shape)
    return sp.csr_matrix(kept + sp.diags(shift))


def _raw_oracle(v, f):
    rl = require_oracle("robust_laplacian")
    return rl.mesh_laplacian(np.asarray(v, float), np.asarray(f, np.int64))


def _oracle(v, f):
    """robust-laplacian's ``(L, M)``, its positive off-diagonals (≤ 5e-7) clamped to 0."""
    L, M = _raw_oracle(v, f)
    return _clamped(L), M


@pytest.fixture(scope="module")
def faust():
    return read_mesh(data_file("faust", "tr_reg_000.off"))


def test_faust_equals_robust_laplacian(faust):
    v, f = faust
    L, M = robust_laplacian(v, f)
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL
    assert _rel(M, M2) < MATRIX_RTOL
    _assert_sound(L, M)


def test_sliver_surface_equals_robust_laplacian():
    # a 5041-vertex scan-like grid with one sliver of aspect ~1e6: mollified, flipped away
    v, f, _ = sliver_surface(squeeze=1e-6)
    L, M = robust_laplacian(v, f)
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL
    assert _off_diagonal(laplacian(v, f)).max() > 1e5  # the extrinsic operator's bad weight


@pytest.mark.parametrize("name", sorted(ADVERSARIAL))
def test_adversarial_inputs_equal_robust_laplacian(name):
    v, f = ADVERSARIAL[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        L, M = robust_laplacian(v, f)
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL


@pytest.mark.parametrize("seed", range(8))
def test_random_non_manifold_soups_equal_robust_laplacian(seed):
    # 12 vertices, 30 faces: edges of up to ~6 faces, some faces duplicated (ties in the angular
    # order, decided as geometry-central decides them)
    v, f = random_soup(np.random.default_rng(seed), 12, 30)
    L, M = robust_laplacian(v, f)
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL


@pytest.fixture(scope="module")
def decimated(faust):
    """FAUST tr_reg_000 decimated by quadric edge collapse (``igl.qslim``) to 3000 faces: an
    irregular remeshing (1502 vertices, triangles of aspect up to ~40)."""
    igl = require_oracle("igl")
    v, f = faust
    out = igl.qslim(v, f, 3000)
    return np.array(out[0], dtype=float), np.array(out[1], dtype=np.int64)


def _with_slivers(v, f, count=15, squeeze=1e-6, seed=3):
    """``count`` faces squeezed to slivers: a corner moved to ``squeeze`` of its distance from
    the midpoint of the opposite side (aspect ~1e6; neighbouring faces fold)."""
    v = v.copy()
    rng = np.random.default_rng(seed)
    for k in rng.choice(len(f), count, replace=False):
        p, a, b = f[k]
        mid = 0.5 * (v[a] + v[b])
        v[p] = mid + squeeze * (v[p] - mid)
    return v, f


def _non_manifold(v, f, seed=4):
    """Fins on 60 edges (a third face on a manifold edge), 20 duplicated faces and a second
    component (a small icosphere)."""
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(f), 60, replace=False)
    a, b = f[pick, 0], f[pick, 1]
    tips = 0.5 * (v[a] + v[b]) + 0.02 * rng.standard_normal((60, 3))
    fins = np.column_stack([a, b, len(v) + np.arange(60)])
    ball_v, ball_f = icosphere(1)
    ball_v = 0.1 * np.asarray(ball_v) + 1.0
    faces = np.vstack([f, fins, f[rng.choice(len(f), 20, replace=False)],
                       np.asarray(ball_f) + len(v) + 60])
    return np.vstack([v, tips, ball_v]), faces


def _assert_same_spectrum(ours, ref):
    """Relative ``EIGEN_RTOL`` above ``1e-8 λ_max``; the zero eigenvalues to ``1e-10 λ_max``."""
    small = ref < 1e-8 * ref[-1]
    assert abs(ours[small]).max(initial=0) < 1e-10 * ref[-1]
    np.testing.assert_allclose(ours[~small], ref[~small], rtol=EIGEN_RTOL)


@pytest.mark.parametrize("build", [lambda v, f: (v, f), _with_slivers, _non_manifold],
                         ids=["decimated", "decimated with slivers", "decimated non-manifold"])
def test_remeshed_faust_matrices_and_spectra_equal_robust_laplacians(decimated, build):
    v, f = build(*decimated)
    L, M = robust_laplacian(v, f)
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL
    _assert_sound(L, M)
    _assert_same_spectrum(_low_eigenvalues(L, M, 100),
                          _low_eigenvalues(*_raw_oracle(v, f), 100))


@pytest.mark.parametrize("seed", range(4))
def test_many_coincident_faces_on_one_edge_equal_robust_laplacian(seed):
    # 17-400 faces on the edge 0-1 with only 2-7 distinct third vertices, in either orientation:
    # the angular order has ties among many faces, which libstdc++'s introsort (not a stable
    # sort past 16 elements) decides; a stable sort gave 3-12 % differences on such soups
    rng = np.random.default_rng(seed)
    k = int(rng.integers(17, 400))
    ring = rng.standard_normal((int(rng.integers(2, 8)), 3))
    v = np.vstack([[0.0, 0, 0], [0, 0, 1], ring])
    f = np.column_stack([np.zeros(k, int), np.ones(k, int), 2 + rng.integers(0, len(ring), k)])
    swap = rng.random(k) < 0.5
    f[swap] = f[swap][:, [1, 0, 2]]
    L, M = robust_laplacian(v, f)
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL
    _assert_sound(L, M)


@settings(max_examples=60, deadline=None)
@given(keys=st.lists(st.sampled_from([-3.0, -1.0, 0.0, 0.5, 2.0, np.nan]), min_size=0,
                     max_size=80),
       distinct=st.booleans())
def test_std_sort_orders_by_decreasing_key(keys, distinct):
    import meshgeo._intrinsic_kernels as kernels

    key = np.array(keys, dtype=float)
    if distinct:
        key = np.random.default_rng(len(keys)).permutation(len(keys)).astype(float)
    seq = np.arange(len(key))
    kernels._std_sort(seq, key)
    assert sorted(seq) == list(range(len(key)))  # a permutation
    if not np.isnan(key).any():
        assert (np.diff(key[seq]) <= 0).all()
        if distinct:
            assert (seq == np.argsort(-key)).all()
    heap = np.arange(len(key))
    kernels._heap_sort(heap, 0, len(key), np.nan_to_num(key, nan=-9.0))
    assert (np.diff(np.nan_to_num(key, nan=-9.0)[heap]) <= 0).all()


#: Up to this size the eigenvalues are computed densely: shift-invert Lanczos can miss one
#: eigenvalue of a close pair near the end of the range asked for (seen once at the 96th of 100 on
#: the decimated non-manifold FAUST, the matrices equal to 1e-14), which would fail the test on
#: the oracle's account, not ours.
DENSE_EIGEN_MAX = 4000


def _low_eigenvalues(L, M, k):
    if L.shape[0] <= DENSE_EIGEN_MAX:
        import scipy.linalg

        return scipy.linalg.eigh(L.toarray(), M.toarray(), eigvals_only=True,
                                 subset_by_index=[0, k - 1])
    return np.sort(sla.eigsh(L.tocsc(), k=k, M=M.tocsc(), sigma=-1e-3, which="LM",
                             return_eigenvectors=False))


@pytest.mark.slow
def test_faust_first_100_eigenvalues_equal_robust_laplacians(faust):
    v, f = faust
    ours = _low_eigenvalues(*robust_laplacian(v, f), 100)
    ref = _low_eigenvalues(*_raw_oracle(v, f), 100)
    assert abs(ours[0]) < 1e-8 * ref[-1]
    np.testing.assert_allclose(ours[1:], ref[1:], rtol=EIGEN_RTOL)


@pytest.mark.parametrize("name", sorted(ADVERSARIAL))
def test_adversarial_spectra_equal_robust_laplacians(name):
    v, f = ADVERSARIAL[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        L, M = robust_laplacian(v, f)
    L2, M2 = _raw_oracle(v, f)
    k = min(100, L.shape[0])
    ours = sl.eigh(L.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, k - 1])
    ref = sl.eigh(L2.toarray(), M2.toarray(), eigvals_only=True, subset_by_index=[0, k - 1])
    np.testing.assert_allclose(ours, ref, rtol=EIGEN_RTOL, atol=1e-10 * ref[-1])


def test_near_tie_keeps_robust_laplacians_diagonal_and_clamps_its_weight():
    # a planar quad, cocircular but for 1e-7: the diagonal 0-2 has weight ≈ −1e-7, inside the
    # flip tolerance 1e-6: robust-laplacian keeps it with L_02 > 0; we keep the same
    # triangulation (same M) and set the weight to 0 (maximum principle)
    d = 1e-7
    v = np.array([[1.0, 0, 0], [0, 1 - d, 0], [-1, 0, 0], [0, -1, 0]])  # 1 inside the circle
    f = np.array([[0, 1, 2], [0, 2, 3]])
    L2, M2 = _raw_oracle(v, f)
    assert L2[0, 2] > 0
    L, M = robust_laplacian(v, f)
    assert L[0, 2] == 0 and (_off_diagonal(L) <= 0).all()
    assert _rel(M, M2) < MATRIX_RTOL
    assert _rel(L, _clamped(L2)) < MATRIX_RTOL
    assert 0 < _rel(L, L2) < 1e-6


@pytest.mark.parametrize("jitter", [0.0, 1e-9, 1e-7])
def test_near_cocircular_grid(jitter):
    # a planar grid of squares (every quad cocircular) jittered by `jitter`: hundreds of weights
    # within 1e-6 of 0. Same triangulation and M as robust-laplacian, L its clamped L; the
    # clamping (entries ≤ 5e-7) moves the eigenvalues by up to ~1e-7 relative (measured 7.6e-8)
    from meshgeo import grid_mesh

    v, f = grid_mesh(30, 30, jitter=0.0, seed=1)
    v = np.array(v, dtype=float)
    v[:, :2] += jitter * np.random.default_rng(0).standard_normal((len(v), 2))
    L, M = robust_laplacian(v, f)
    L2, M2 = _raw_oracle(v, f)
    assert (_off_diagonal(L2) > 0).sum() > 100  # the premise: many near-ties
    _assert_sound(L, M)
    assert _rel(M, M2) < MATRIX_RTOL
    assert _rel(L, _clamped(L2)) < MATRIX_RTOL
    ours = _low_eigenvalues(L, M, 100)
    _assert_same_spectrum(ours, _low_eigenvalues(_clamped(L2), M2, 100))
    ref = _low_eigenvalues(L2, M2, 100)
    np.testing.assert_allclose(ours[1:], ref[1:], rtol=2e-7)


# --- adversarial inputs: the guarantees -------------------------------------------------------

@pytest.mark.parametrize("name", sorted(ADVERSARIAL))
def test_adversarial_inputs_give_a_sound_operator(name):
    v, f = ADVERSARIAL[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        L, M = robust_laplacian(v, f)
    _assert_sound(L, M)


def test_two_components_have_a_two_dimensional_kernel():
    L, M = robust_laplacian(*_two_components())
    evals = sl.eigh(L.toarray(), M.toarray(), eigvals_only=True)
    assert abs(evals[:2]).max() < 1e-10 * evals[-1] and evals[2] > 1e-3


def test_mass_sums_to_the_mollified_area(rng):
    v, f = icosphere(2)
    v = np.asarray(v, float)
    area = barycenter_vertex_mass_matrix(v, f).diagonal().sum()
    M = robust_laplacian(v, f)[1]
    np.testing.assert_allclose(M.diagonal().sum(), area, rtol=1e-4)  # ε of 1e-5 mean edge


# --- properties ---------------------------------------------------------------------------------

def test_rigid_motion_and_scaling(rng):
    v, f = ADVERSARIAL["soup"]
    L, M = robust_laplacian(v, f)
    moved = 3.5 * v @ random_rotation(rng).T + [1.0, -2.0, 0.5]
    Lm, Mm = robust_laplacian(moved, f)
    assert _rel(Lm, L) < 1e-10
    assert _rel(Mm, 3.5**2 * M) < 1e-10


def test_relabelling_vertices_permutes_the_matrices(rng):
    v, f = ADVERSARIAL["fan of 1000 on an edge"]
    perm = rng.permutation(len(v))
    inverse = np.argsort(perm)
    L, M = robust_laplacian(v, f)
    Lp, Mp = robust_laplacian(v[perm], inverse[f])
    assert _rel(Lp, L[perm][:, perm]) < 1e-12
    assert _rel(Mp, M[perm][:, perm]) < 1e-12


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 9), m=st.integers(1, 25),
       flat=st.booleans())
def test_random_soups_are_sound_and_match_the_oracle(seed, n, m, flat):
    rng = np.random.default_rng(seed)
    v, f = random_soup(rng, n, m)
    if flat:  # nearly planar: slivers and near-cocircular quads
        v[:, 2] *= 1e-7
    L, M = robust_laplacian(v, f)
    _assert_sound(L, M, isolated=np.setdiff1d(np.arange(n), f))
    L2, M2 = _oracle(v, f)
    assert _rel(L, L2) < MATRIX_RTOL and _rel(M, M2) < MATRIX_RTOL


# --- errors -------------------------------------------------------------------------------------

def test_bad_input_raises_a_clear_error():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    f = np.array([[0, 1, 2]])
    with pytest.raises(ValueError, match="`vertices` must be finite; found 1 vertices"):
        robust_laplacian(np.array([[0.0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]), f)
    with pytest.raises(ValueError, match=r"`faces` must index vertices 0..2; found .*\[0, 3\]"):
        robust_laplacian(v, np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match=r"`faces` must index vertices 0..2; found .*\[-1, 1\]"):
        robust_laplacian(v, np.array([[0, 1, -1]]))
    with pytest.raises(ValueError, match="`vertices` must have shape"):
        robust_laplacian(v[:, :2], f)
    with pytest.raises(TypeError, match="`faces` must be an integer array"):
        robust_laplacian(v, f.astype(float))
    with pytest.raises(ValueError, match="`mollify_factor` must be finite and >= 0"):
        robust_laplacian(v, f, mollify_factor=-1e-5)
    with pytest.raises(ValueError, match="`mollify_factor` must be finite and >= 0"):
        robust_laplacian(v, f, mollify_factor=np.nan)
    with pytest.raises(TypeError, match="`mollify_factor` must be a real number; got bool"):
        robust_laplacian(v, f, mollify_factor=True)
    with pytest.raises(TypeError, match="`mollify_factor` must be a real number; got complex"):
        robust_laplacian(v, f, mollify_factor=1e-5 + 0j)
    with pytest.raises(ValueError, match="all 1 faces repeat a vertex"):
        robust_laplacian(v, np.array([[0, 0, 1]]))


def test_degenerate_face_without_mollification_is_refused():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(ValueError, match="1 faces are degenerate .*mollify_factor > 0"):
        robust_laplacian(v, np.array([[0, 1, 2]]), mollify_factor=0)
    L, M = robust_laplacian(v, np.array([[0, 1, 2]]))  # mollified: a thin but true triangle
    _assert_sound(L, M)


def test_coincident_vertices_and_too_small_a_factor_are_refused():
    v = np.zeros((3, 3))
    with pytest.raises(ValueError, match="every edge of the mesh has zero length"):
        robust_laplacian(v, np.array([[0, 1, 2]]))
    collinear = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.raises(ValueError, match="`mollify_factor=1e-300` is too small"):
        robust_laplacian(collinear, np.array([[0, 1, 2]]), mollify_factor=1e-300)


@pytest.mark.parametrize("exponent", [-250, 250])
def test_extreme_scales(exponent):
    # coordinates of 2**±250 (1e±75): squared lengths would leave float64 without the exact
    # power-of-two rescaling; L is scale invariant, M scales by the square
    v, f = ADVERSARIAL["sliver aspect 1e6"]
    L, M = robust_laplacian(v, f)
    Ls, Ms = robust_laplacian(np.ldexp(v, exponent), f)
    assert _rel(Ls, L) < 1e-14
    assert _rel(np.ldexp(Ms.toarray(), -2 * exponent), M.toarray()) < 1e-14


def test_flip_guard_and_refused_flips_are_reported(monkeypatch):
    import meshgeo._intrinsic_kernels as kernels
    import spectral.robust as robust

    v = np.array([[-1.0, 0, 0], [0, -0.2, 0], [1, 0, 0], [0, 0.2, 0]])  # the kite: one flip
    f = np.array([[0, 1, 2], [0, 2, 3]])
    monkeypatch.setattr(robust, "MAX_FLIPS_PER_EDGE", 0)
    with pytest.raises(RuntimeError, match="did not finish within 0 flips per edge"):
        robust_laplacian(v, f)
    monkeypatch.undo()

    def refusing(*args):  # no flip, three refused: the kite's diagonal keeps its negative weight
        return 0, 3

    monkeypatch.setattr(kernels, "flip_to_delaunay", refusing)
    with pytest.warns(MeshWarning, match="3 non-Delaunay edges of the tufted cover could not"):
        L, M = robust_laplacian(v, f)
    assert L[0, 2] == 0 and (_off_diagonal(L) <= 0).all()  # clamped
