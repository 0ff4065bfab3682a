"""Exact geodesics (``MeshMarcher.distance(method="exact")``, ``fmm.ExactGeodesics``).

Tolerance: both this solver and tvb-gdist compute the exact polyhedral distance, each in float64
through a chain of unfoldings (rigid 2-D frame changes, a few roundings each), so they differ by
rounding only: measured at most 7e-15 relative at any vertex on FAUST tr_reg_000 and 1e-15 on the
icospheres. ``RTOL = 1e-11`` leaves three orders of margin for longer chains and is two orders
inside the issue's 1e-9; a solver that misses one window is off by far more (an edge crossing
instead of a straight line: 1e-4 relative or more on these meshes).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fmm
import meshgeo
from tests.conftest import data_file, require_oracle

RTOL = 1e-11


def exact(v, f, sources, **kwargs):
    return fmm.MeshMarcher(v, f).distance(sources, method="exact", **kwargs)


def gdist_distance(v, f, source):
    gdist = require_oracle("gdist")
    d = gdist.compute_gdist(np.ascontiguousarray(v, np.float64), np.ascontiguousarray(f, np.int32),
                            source_indices=np.array([source], np.int32))
    return np.where(d >= 1e99, np.inf, d)


def assert_close(d, reference, rtol=RTOL):
    assert np.array_equal(np.isfinite(d), np.isfinite(reference))
    finite = np.isfinite(reference)
    scale = reference[finite].max()
    error = np.abs(d[finite] - reference[finite])
    assert error.max() <= rtol * scale, f"max error {error.max() / scale:.3g} x the largest"


# ------------------------------------------------------------------------------ tiny cases
def test_one_triangle_gives_the_edge_lengths():
    v = np.array([[0.0, 0, 0], [3, 0, 0], [1, 2, 0]])
    d = exact(v, [[0, 1, 2]], 0)
    np.testing.assert_allclose(d, [0, 3, np.sqrt(5)], rtol=1e-15)


def test_bent_strip_unfolds():
    # two triangles folded 90 degrees along the edge 1-2: the path from 0 to 3 is straight in
    # the unfolding, |(0, 0) - (2, 2)| after laying the second face flat
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]])
    f = np.array([[0, 1, 2], [1, 3, 2]])
    d = exact(v, f, 0)
    # unfolded: vertex 3 lands at (2, 1) in the plane of the first face
    np.testing.assert_allclose(d[3], np.sqrt(5), rtol=1e-14)


def test_flat_sheet_is_euclidean(rng):
    v, f = meshgeo.grid_mesh(9, 7, size=(2.0, 1.5), jitter=0.2, seed=3)
    for source in (0, 31, len(v) - 1):
        d = exact(v, f, source)
        assert_close(d, np.linalg.norm(v - v[source], axis=1))


def cube_surface(n):
    """Unit cube surface, an n x n grid of squares a face, each split in two."""
    t = np.linspace(0.0, 1.0, n + 1)
    points, faces = [], []
    for axis in range(3):
        for side in (0.0, 1.0):
            a, b = [i for i in range(3) if i != axis]
            grid = np.zeros(((n + 1) ** 2, 3))
            u, w = np.meshgrid(t, t, indexing="ij")
            grid[:, a], grid[:, b], grid[:, axis] = u.ravel(), w.ravel(), side
            base = sum(len(p) for p in points)
            idx = base + np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
            q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1)
            q = q.reshape(-1, 4)
            faces += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
            points.append(grid)
    v, f = np.concatenate(points), np.concatenate(faces)
    v, inverse = np.unique(np.round(v, 12), axis=0, return_inverse=True)
    return v, inverse.ravel()[f]


def test_rays_through_the_vertices_of_a_regular_grid():
    # no jitter: the diagonals from the corner pass exactly through vertices (flat, no windows)
    v, f = meshgeo.grid_mesh(9)
    solver = fmm.ExactGeodesics(v, f)
    for source in (0, 40):
        assert_close(solver.distance(source), np.linalg.norm(v - v[source], axis=1))


def test_cube_surface_from_a_corner_by_unfolding():
    v, f = cube_surface(4)
    source = int(np.flatnonzero(np.all(v == 0.0, axis=1))[0])
    d = exact(v, f, source)
    x, y, z = v.T
    # on a face through the corner: straight; on a far face (coordinate 1): across one of the
    # two faces beside it, unfolded about their common edge
    expected = np.linalg.norm(v, axis=1)
    for axis in range(3):
        far = v[:, axis] == 1.0
        p, q = [c for i, c in enumerate((x, y, z)) if i != axis]
        across = np.minimum(np.hypot(1 + p, q), np.hypot(p, 1 + q))
        expected = np.where(far, across, expected)
    assert_close(d, expected)
    assert d[np.flatnonzero(np.all(v == 1.0, axis=1))[0]] == pytest.approx(np.sqrt(5), rel=1e-14)


def test_open_prism_is_flat_when_unrolled():
    # a 12-sided prism without caps: developable, the distance is the straight line in the
    # unrolled strip, around either way
    sides, rings, height = 12, 6, 2.0
    angle = 2 * np.pi * np.arange(sides) / sides
    z = np.linspace(0.0, height, rings)
    v = np.array([[np.cos(a), np.sin(a), h] for h in z for a in angle])
    idx = np.arange(sides * rings).reshape(rings, sides)
    nxt = np.roll(idx, -1, axis=1)
    f = np.concatenate([np.stack([idx[:-1], nxt[:-1], nxt[1:]], -1).reshape(-1, 3),
                        np.stack([idx[:-1], nxt[1:], idx[1:]], -1).reshape(-1, 3)])
    side = 2 * np.sin(np.pi / sides)
    source = idx[2, 3]
    d = exact(v, f, source)
    ring, column = np.divmod(np.arange(len(v)), sides)
    steps = np.abs(column - 3)
    around = side * np.minimum(steps, sides - steps)
    assert_close(d, np.hypot(around, z[ring] - z[2]))


def test_zero_area_face_carries_distance_along_its_edges():
    # the square split at the midpoint 4 of its bottom edge, plus a zero-area face (0, 4, 1)
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0, 0]])
    f = np.array([[0, 4, 3], [4, 1, 2], [4, 2, 3], [0, 4, 1]])
    solver = fmm.ExactGeodesics(v, f)
    assert solver.n_degenerate == 1
    for source in range(5):
        assert_close(solver.distance(source), np.linalg.norm(v - v[source], axis=1))


# ------------------------------------------------------------------ against tvb-gdist
def jittered_icosphere():
    v, f = meshgeo.icosphere(2)
    return v + 0.04 * np.random.default_rng(7).standard_normal(v.shape), f


def open_hemisphere():
    v, f = meshgeo.icosphere(3)
    keep = (v[f][:, :, 2] > -0.3).all(axis=1)
    return v, f[keep]


def subdivided_jittered():
    # meshgeo.subdivide's edge midpoints are flat (angle sum 2 pi to rounding): they emit no
    # windows, the windows beside a ray through one meet on it
    return meshgeo.subdivide(*jittered_icosphere())


MESHES = {
    "icosphere1": lambda: meshgeo.icosphere(1),
    "icosphere2": lambda: meshgeo.icosphere(2),
    "icosphere3": lambda: meshgeo.icosphere(3),
    "jittered": jittered_icosphere,  # saddles and convex vertices mixed
    "boundary": open_hemisphere,  # a boundary loop (its unused vertices stay inf)
    "torus": lambda: meshgeo.torus(1.0, 0.35, 24, 12),  # non-convex: saddles inside the hole
    "capsule": lambda: meshgeo.capsule(0.5, 1.0, n_around=12),
    "subdivided": subdivided_jittered,
}


@pytest.mark.parametrize("name", sorted(MESHES))
def test_equal_to_tvb_gdist_on_small_meshes(name):
    v, f = MESHES[name]()
    marcher = fmm.MeshMarcher(v, f)
    used = np.unique(f)
    for source in used[[0, len(used) // 3, -1]]:
        d = marcher.distance(int(source), method="exact")
        assert_close(d, gdist_distance(v, f, int(source)))


def test_equal_to_tvb_gdist_on_faust():
    v, f = meshgeo.read_mesh(data_file("faust", "tr_reg_000.off"))
    marcher = fmm.MeshMarcher(v, f)
    for source in (0, 4000):
        assert_close(marcher.distance(source, method="exact"), gdist_distance(v, f, source))


# ------------------------------------------------------------------ options and the API
def test_several_sources_give_the_nearest():
    v, f = jittered_icosphere()
    marcher = fmm.MeshMarcher(v, f)
    single = [marcher.distance(s, method="exact") for s in (3, 50, 120)]
    np.testing.assert_array_equal(marcher.distance([3, 50, 120], method="exact"),
                                  np.minimum.reduce(single))


def test_max_distance_and_stop_at_keep_the_final_values():
    v, f = meshgeo.icosphere(3)
    marcher = fmm.MeshMarcher(v, f)
    full = marcher.distance(0, method="exact")
    near = marcher.distance(0, method="exact", max_distance=1.0)
    inside = full <= 1.0
    np.testing.assert_array_equal(near[inside], full[inside])
    assert np.isinf(near[~inside]).all() and (~inside).any()
    target = int(np.argsort(full)[len(full) // 4])
    stopped = marcher.distance(0, method="exact", stop_at=target)
    assert stopped[target] == full[target]
    assert np.isinf(stopped).any()
    reached = np.isfinite(stopped)
    np.testing.assert_array_equal(stopped[reached], full[reached])


def test_distances_rows_equal_single_solves():
    v, f = meshgeo.icosphere(2)
    marcher = fmm.MeshMarcher(v, f)
    D = marcher.distances([0, 7, 99], method="exact", symmetric=False, n_jobs=2)
    for row, source in zip(D, (0, 7, 99)):
        np.testing.assert_array_equal(row, marcher.distance(source, method="exact"))


def test_scaling_scales_the_distances():
    v, f = jittered_icosphere()
    d = exact(v, f, 5)
    np.testing.assert_allclose(exact(v * 1e-30, f, 5), d * 1e-30, rtol=1e-14)
    np.testing.assert_allclose(exact(v * 3.0, f, 5), d * 3.0, rtol=1e-14)


def test_non_manifold_edge_is_refused():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]])
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    marcher = fmm.MeshMarcher(v, f)
    with pytest.raises(ValueError, match="`faces` has 1 non-manifold edges.*clean_mesh"):
        marcher.distance(0, method="exact")
    assert np.isfinite(marcher.distance(0)).all()  # fast marching takes it


def test_bad_arguments_are_refused():
    v, f = meshgeo.icosphere(1)
    marcher = fmm.MeshMarcher(v, f)
    with pytest.raises(ValueError, match="`method` must be one of"):
        marcher.distance(0, method="mmp")
    with pytest.raises(ValueError, match="`cost` is not supported"):
        marcher.distance(0, method="exact", cost=np.ones(len(v)))
    with pytest.raises(ValueError, match="`sources` must be in"):
        marcher.distance(len(v), method="exact")
    with pytest.raises(ValueError, match="`max_distance` must be >= 0"):
        marcher.distance(0, method="exact", max_distance=-1.0)
    with pytest.raises(ValueError, match="`method` must be one of"):
        marcher.distances([0], method="heat")


def test_unreferenced_vertex_and_other_component_are_inf():
    v1, f1 = meshgeo.icosphere(1)
    v = np.concatenate([v1, v1 + 5.0, [[9.0, 9, 9]]])
    f = np.concatenate([f1, f1 + len(v1)])
    d = exact(v, f, 0)
    assert np.isfinite(d[:len(v1)]).all() and np.isinf(d[len(v1):]).all()
    assert exact(v, f, len(v) - 1)[len(v) - 1] == 0.0


# ------------------------------------------------------------------------- properties
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), amplitude=st.floats(0.0, 0.15))
def test_metric_properties_on_random_meshes(seed, amplitude):
    v, f = meshgeo.icosphere(1)
    v = v * (1.0 + amplitude * np.random.default_rng(seed).standard_normal((len(v), 1)))
    v = v + amplitude * np.random.default_rng(seed + 1).standard_normal(v.shape)
    D = fmm.MeshMarcher(v, f).distances(method="exact", symmetric=False, n_jobs=1)
    scale = D.max()
    tol = RTOL * scale
    np.testing.assert_allclose(D, D.T, rtol=0, atol=tol)  # d(a, b) = d(b, a)
    assert (np.diag(D) == 0).all()
    # triangle inequality d(a, c) <= d(a, b) + d(b, c), all triples
    assert (D[:, None, :] <= D[:, :, None] + D[None, :, :] + tol).all()
    chord = np.linalg.norm(v[:, None] - v[None], axis=-1)
    assert (D >= chord - tol).all()  # never shorter than the straight line


# ------------------------------------------------------------- sources inside faces
def split_face(v, f, face, bary):
    """The mesh with the point ``bary`` of ``face`` made a vertex (index ``len(v)``) by splitting
    the face in three: the same surface, so the distances at the old vertices are unchanged."""
    a, b, c = f[face]
    n = len(v)
    faces = np.concatenate([np.delete(f, face, axis=0), [[a, b, n], [b, c, n], [c, a, n]]])
    return np.vstack([v, np.asarray(bary) @ v[f[face]]]), faces


@pytest.mark.parametrize("name", ["icosphere3", "jittered", "torus", "boundary"])
def test_point_in_a_face_equals_tvb_gdist_from_the_split_vertex(name):
    v, f = MESHES[name]()
    solver = fmm.ExactGeodesics(v, f)
    rng = np.random.default_rng(11)
    for face in rng.choice(len(f), 3, replace=False):
        bary = rng.dirichlet([1.0, 1.0, 1.0])
        v2, f2 = split_face(v, f, int(face), bary)
        expected = gdist_distance(v2, f2, len(v))[:len(v)]
        assert_close(solver.distance(face=int(face), bary=bary), expected)


def test_point_in_a_face_on_faust():
    v, f = meshgeo.read_mesh(data_file("faust", "tr_reg_000.off"))
    solver = fmm.ExactGeodesics(v, f)
    bary = np.array([0.2, 0.5, 0.3])
    v2, f2 = split_face(v, f, 5000, bary)
    assert_close(solver.distance(face=5000, bary=bary), gdist_distance(v2, f2, len(v))[:len(v)])


def test_point_sources_on_a_flat_sheet_are_euclidean_and_combine():
    v, f = meshgeo.grid_mesh(9, 7, size=(2.0, 1.5), jitter=0.2, seed=3)
    solver = fmm.ExactGeodesics(v, f)
    faces = np.array([3, 40, 77])
    bary = np.array([[0.2, 0.3, 0.5], [1.0, 0.0, 0.0], [0.0, 0.5, 0.5]])  # inside, vertex, edge
    points = np.einsum("pk,pkd->pd", bary, v[f[faces]])
    for p in range(3):
        d = solver.distance(face=faces[p], bary=bary[p])
        assert_close(d, np.linalg.norm(v - points[p], axis=1))
    both = solver.distance(7, face=faces, bary=bary)
    near = np.min(np.linalg.norm(v[:, None] - np.vstack([points, v[7]])[None], axis=2), axis=1)
    assert_close(both, near)


def test_point_sources_are_checked():
    v, f = meshgeo.icosphere(1)
    solver = fmm.ExactGeodesics(v, f)
    with pytest.raises(ValueError, match="`face` and `bary` go together"):
        solver.distance(face=0)
    with pytest.raises(ValueError, match="at least one source"):
        solver.distance()
    with pytest.raises(ValueError, match="`face` must be in"):
        solver.distance(face=len(f), bary=[1, 0, 0])
    with pytest.raises(TypeError, match="`face` must be integer"):
        solver.distance(face=0.5, bary=[1, 0, 0])
    with pytest.raises(ValueError, match=r"`bary` must have shape \(2, 3\)"):
        solver.distance(face=[0, 1], bary=[1, 0, 0])
    with pytest.raises(ValueError, match="non-negative"):
        solver.distance(face=0, bary=[1.5, -0.5, 0])
    with pytest.raises(ValueError, match="sum to 1"):
        solver.distance(face=0, bary=[0.5, 0.2, 0.2])
    vz = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0, 0]])
    fz = np.array([[0, 4, 3], [4, 1, 2], [4, 2, 3], [0, 4, 1]])
    with pytest.raises(ValueError, match="`face` 3 has zero area"):
        fmm.ExactGeodesics(vz, fz).distance(face=3, bary=[1 / 3, 1 / 3, 1 / 3])


# --------------------------------------------------------------------- shortest paths
def polyline_length(path):
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def test_paths_on_a_flat_sheet_are_straight_segments():
    v, f = meshgeo.grid_mesh(9, 7, size=(2.0, 1.5), jitter=0.2, seed=3)
    solver = fmm.ExactGeodesics(v, f)
    for start, source in ((62, 0), (5, 58), (40, 40)):
        path = solver.trace_path(start, source)
        np.testing.assert_array_equal(path[0], v[start])
        np.testing.assert_allclose(path[-1], v[source], rtol=0, atol=1e-15)
        chord = v[source] - v[start]
        offsets = np.cross(path - v[start], chord)  # every point on the segment start-source
        assert np.abs(offsets).max() <= 1e-12
        assert polyline_length(path) == pytest.approx(np.linalg.norm(chord), rel=1e-12)
        if start != source:
            assert len(path) > 3  # the edge crossings, not just the two ends


def test_paths_on_the_cube_unfold_straight():
    v, f = cube_surface(4)
    solver = fmm.ExactGeodesics(v, f)
    source = int(np.flatnonzero(np.all(v == 0.0, axis=1))[0])
    d = solver.distance(source)
    far = int(np.flatnonzero(np.all(v == 1.0, axis=1))[0])
    for start in (far, 17, 60):
        path = solver.trace_path(start, source)
        assert polyline_length(path) == pytest.approx(d[start], rel=1e-12)
        # on the surface of the cube: each point has a coordinate 0 or 1
        on_face = np.isclose(path, 0.0, atol=1e-14) | np.isclose(path, 1.0, atol=1e-14)
        assert on_face.any(axis=1).all()
    path = solver.trace_path(far, source)  # to the far corner: sqrt(5), across one edge
    assert polyline_length(path) == pytest.approx(np.sqrt(5.0), rel=1e-14)


def test_path_lengths_equal_the_distances_on_faust():
    v, f = meshgeo.read_mesh(data_file("faust", "tr_reg_000.off"))
    solver = fmm.ExactGeodesics(v, f)
    d = solver.distance(0)
    for start in (100, 3000, 5555, 6889):
        path = solver.trace_path(start, 0)
        assert polyline_length(path) == pytest.approx(d[start], rel=1e-9)
    bary = np.array([0.2, 0.3, 0.5])
    d = solver.distance(face=10, bary=bary)
    path = solver.trace_path(4000, face=10, bary=bary)
    np.testing.assert_allclose(path[-1], bary @ v[f[10]], rtol=0, atol=1e-15)
    assert polyline_length(path) == pytest.approx(d[4000], rel=1e-9)


def test_trace_path_is_checked():
    v1, f1 = meshgeo.icosphere(1)
    v = np.concatenate([v1, v1 + 5.0])
    f = np.concatenate([f1, f1 + len(v1)])
    solver = fmm.ExactGeodesics(v, f)
    with pytest.raises(ValueError, match="`start` 15 is not reachable"):
        solver.trace_path(15, len(v1) + 1)
    with pytest.raises(ValueError, match="`start` must be in"):
        solver.trace_path(len(v), 0)
    with pytest.raises(ValueError, match="`start` must be one vertex"):
        solver.trace_path([1, 2], 0)
    with pytest.raises(ValueError, match="at least one source"):
        solver.trace_path(1)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), jitter=st.floats(0.0, 0.24), nx=st.integers(3, 9),
       ny=st.integers(3, 9))
def test_equal_to_the_straight_line_on_random_flat_sheets(seed, jitter, nx, ny):
    v, f = meshgeo.grid_mesh(nx, ny, size=(1.7, 1.1), jitter=jitter, seed=seed % 1000)
    rng = np.random.default_rng(seed)
    solver = fmm.ExactGeodesics(v, f)
    source = int(rng.integers(len(v)))
    assert_close(solver.distance(source), np.linalg.norm(v - v[source], axis=1))
    face = int(rng.integers(len(f)))
    bary = rng.dirichlet([1.0, 1.0, 1.0])
    assert_close(solver.distance(face=face, bary=bary),
                 np.linalg.norm(v - bary @ v[f[face]], axis=1))


def test_paths_on_a_subdivided_mesh_with_flat_vertices():
    # the solve behind trace_path does not merge windows (a merged window's parents are one
    # part's): the lengths still equal the (merged) distances
    v, f = subdivided_jittered()
    solver = fmm.ExactGeodesics(v, f)
    d = solver.distance(3)
    for start in (100, 500, len(v) - 1):
        assert polyline_length(solver.trace_path(start, 3)) == pytest.approx(d[start], rel=1e-9)


def test_marcher_trace_path_exact_reads_the_windows():
    v, f = meshgeo.icosphere(3)
    marcher = fmm.MeshMarcher(v, f)
    field = marcher.distance(0)
    exact = marcher.distance(0, method="exact")
    path = marcher.trace_path(field, 500, method="exact")
    assert np.array_equal(path[0], v[500]) and np.allclose(path[-1], v[0])
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert length == pytest.approx(exact[500], rel=1e-9)
    # the fast-marching descent is not the exact path: its length is the field's, not exact
    descent = marcher.trace_path(field, 500)
    assert np.linalg.norm(np.diff(descent, axis=0), axis=1).sum() != pytest.approx(length,
                                                                                  rel=1e-9)
    with pytest.raises(ValueError, match="no source"):
        marcher.trace_path(field + 1.0, 500, method="exact")
    with pytest.raises(ValueError, match="`method`"):
        marcher.trace_path(field, 500, method="heat")


def test_full_buffers_are_doubled_and_the_solve_run_again():
    # a thread's pool and queue start small here: each fills, is doubled, the solve runs again;
    # the distances are those of a solver with room from the start, and the buffers are kept
    v, f = meshgeo.icosphere(3)
    solver = fmm.ExactGeodesics(v, f)
    reference = fmm.ExactGeodesics(v, f).distance(5)
    work = solver._workspace()
    work[0], work[1] = work[0][:4], work[1][:4]  # one block of the pool
    work[2], work[3] = work[2][:1], work[3][:1]  # one queue entry
    d = solver.distance(5)
    np.testing.assert_array_equal(d, reference)
    kept = solver._workspace()
    assert len(kept[0]) >= solver.last_stats["window_pool"] > 4
    assert len(kept[2]) > 1
    # a second solve in the same thread reuses them
    np.testing.assert_array_equal(solver.distance(5), reference)
    assert solver._workspace()[0] is kept[0]


def test_windows_are_queued_in_lists_by_the_vertex_they_face():
    # one queue entry a vertex's list of windows, popped as a batch, sifted up in place when its
    # key drops: far fewer pops than windows (one a window, and more, before the lists)
    v, f = meshgeo.subdivide(*meshgeo.icosphere(2))
    v = v * (1.0 + 0.1 * np.sin(3.0 * v[:, [0]]) * np.cos(2.0 * v[:, [1]]))  # saddles too
    solver = fmm.ExactGeodesics(v, f)
    reference = gdist_distance(v, f, 7)
    assert_close(solver.distance(7), reference)
    stats = solver.last_stats
    assert stats["pseudo_source_events"] > 0
    assert 0 < stats["queue_pops"] < stats["windows_created"] / 2


def test_threads_get_their_own_buffers():
    from concurrent.futures import ThreadPoolExecutor

    v, f = meshgeo.icosphere(3)
    solver = fmm.ExactGeodesics(v, f)
    rows = np.arange(0, len(v), 37)
    with ThreadPoolExecutor(2) as pool:
        together = list(pool.map(solver.distance, rows))
    for r, d in zip(rows, together):
        np.testing.assert_array_equal(d, fmm.ExactGeodesics(v, f).distance(r))


def test_solver_pickles_without_its_buffers():
    import pickle

    v, f = meshgeo.icosphere(2)
    solver = fmm.ExactGeodesics(v, f)
    d = solver.distance(3)
    copy = pickle.loads(pickle.dumps(solver))
    np.testing.assert_array_equal(copy.distance(3), d)


def test_windows_merge_only_where_a_vertex_is_flat():
    # merging is skipped on meshes without a near-flat vertex or an open fan (the walk's merge
    # test costs 4% on FAUST): there the distances are those of the merging solve bit for bit;
    # with flat vertices (edge midpoints) windows are merged
    v, f = jittered_icosphere()
    solver = fmm.ExactGeodesics(v, f)
    assert not solver._merge
    d = solver.distance(5)
    assert solver.last_stats["children_merged"] == 0
    merged, _ = solver._solve(np.array([5]), np.inf, np.empty(0, np.int64),
                              np.empty(0, np.int64), np.empty((0, 3)), True)
    assert np.array_equal(d, merged)
    sub = fmm.ExactGeodesics(*subdivided_jittered())
    assert sub._merge
    sub.distance(3)
    assert sub.last_stats["children_merged"] > 0


def test_kernel_index_helpers():
    """The hot path's ``% 3`` replacements and the propagated window's face-edge code agree with
    the plain arithmetic they stand for."""
    from fmm import _exact_kernels as kernels

    for k in range(3):
        assert kernels._next3(k) == (k + 1) % 3
        assert kernels._prev3(k) == (k + 2) % 3
    for fk in (0, 1, 2, 3, 17, 3 * 100_000 + 2):
        assert kernels.done_face_edge(float(fk)) == fk
        assert kernels.done_face_edge(float(-1 - fk)) == fk
