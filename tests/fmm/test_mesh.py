"""fmm.mesh: hand-derived cases, analytic oracles, options, messy meshes and every error path."""

import warnings

import numpy as np
import pytest

from fmm import MeshMarcher, geodesic_distance
from meshgeo import MeshWarning, edge_lengths, grid_mesh, icosphere

# Rounding: the update table stores lengths and triangle layouts in float32 (unit roundoff
# u = 2**-24 = 6e-8) and every update computes in float64. One update's value moves by a few u
# relative for a well-shaped triangle, and the errors of the O(path length) updates behind a
# value add up relative to it, not to each other's sum, so 1e-6 (16 u) bounds these small meshes.
ROUNDING = 1e-6


def _unfolded_corner_to_corner(p, q, r, s):
    """Exact polyhedral distance from p to s over the two triangles (p, q, r), (q, s, r), computed
    by laying both out flat on either side of qr (valid when the segment crosses qr)."""
    qr = r - q
    e = qr / np.linalg.norm(qr)

    def flat(x, sign):
        along = np.dot(x - q, e)
        height = np.linalg.norm((x - q) - along * e)
        return np.array([along, sign * height])

    a, b = flat(p, 1.0), flat(s, -1.0)
    return np.linalg.norm(a - b), a, b, np.linalg.norm(qr)


def test_single_triangle_gives_its_edge_lengths():
    v = np.array([[0.0, 0, 0], [3, 0, 0], [0, 4, 0]])
    f = np.array([[0, 1, 2]])
    np.testing.assert_allclose(geodesic_distance(v, f, 0), [0, 3, 4], rtol=0, atol=0)
    np.testing.assert_allclose(geodesic_distance(v, f, 1), [3, 0, 5], rtol=ROUNDING)


def test_two_folded_triangles_are_unfolded_exactly():
    # A quad folded along its diagonal qr: the distance from p to s is the straight line in the
    # unfolding (it crosses qr), not the path through q or r.
    p, q, r, s = (np.array(x, float)
                  for x in ([0, 0, 0], [1, -0.2, 0], [0.9, 1.1, 0.3], [1.8, 1.0, 0.9]))
    v = np.array([p, q, r, s])
    f = np.array([[0, 1, 2], [1, 3, 2]])
    exact, a, b, length = _unfolded_corner_to_corner(p, q, r, s)
    along = a[0] + (b[0] - a[0]) * a[1] / (a[1] - b[1])
    assert 0 < along < length, "the test's geodesic must cross the shared edge"
    d = geodesic_distance(v, f, 0)
    assert d[3] == pytest.approx(exact, rel=ROUNDING)
    assert d[3] < min(d[1] + np.linalg.norm(s - q), d[2] + np.linalg.norm(s - r))


@pytest.mark.parametrize("jitter", [0.0, 0.1, 0.24])
def test_flat_jittered_grid_is_euclidean(jitter):
    # The issue asks for mean relative error <= 1%. On a flat convex mesh the point-source update
    # is exact given exact inputs and the 1-ring is exact, so by induction every value is exact
    # up to rounding: we assert that, which implies the 1%.
    v, f = grid_mesh(31, jitter=jitter, seed=7)
    for source in (0, 15 * 31 + 15, 31 * 31 - 5):
        exact = np.linalg.norm(v - v[source], axis=1)
        d = geodesic_distance(v, f, source)
        np.testing.assert_allclose(d, exact, rtol=ROUNDING, atol=ROUNDING)


def test_icosphere_converges_to_great_circle_distance_at_order_one():
    errors, spacings = [], []
    for level in (3, 4, 5, 6):
        v, f = icosphere(level)
        d = geodesic_distance(v, f, 0)
        great_circle = np.arccos(np.clip(v @ v[0], -1.0, 1.0))
        errors.append(np.mean(np.abs(d - great_circle)))
        spacings.append(edge_lengths(v, f).mean())
    order = np.polyfit(np.log(spacings), np.log(errors), 1)[0]
    assert order >= 0.9, f"observed order {order:.2f}, errors {errors}"


def test_marcher_is_reusable_and_matches_the_one_off_call():
    v, f = icosphere(3)
    marcher = MeshMarcher(v, f)
    for source in (0, 17, 300):
        np.testing.assert_array_equal(marcher.distance(source), geodesic_distance(v, f, source))
    assert marcher.n_vertices == len(v) and marcher.n_faces == len(f)


def test_one_plain_index_takes_the_same_march_as_every_other_form():
    # distance() skips the general index checks for a plain in-range int (Python or numpy): same
    # result, and a bad int still gets the checked error.
    v, f = icosphere(2)
    marcher = MeshMarcher(v, f)
    d = marcher.distance(7)
    for same in (np.int64(7), np.int32(7), np.uint64(7), [7], np.array([7, 7])):
        np.testing.assert_array_equal(marcher.distance(same), d)
    for bad in (len(v), -1, np.int64(len(v)), np.int64(-1), np.int32(-1)):
        with pytest.raises(ValueError, match="sources"):
            marcher.distance(bad)
    with pytest.raises(TypeError, match="sources"):
        marcher.distance(True)


def test_compact_stencil_is_close_to_the_wide_one():
    # Both approximate the same polyhedral distance; the sphere's discretisation error at level 3
    # is below 1% of the distance (see the convergence test), so they differ by less than 2%.
    v, f = icosphere(3)
    wide = MeshMarcher(v, f).distance(0)
    compact = MeshMarcher(v, f, stencil="compact").distance(0)
    np.testing.assert_allclose(compact[1:], wide[1:], rtol=0.02)


def test_several_sources_give_the_distance_to_the_nearest():
    # Flat: exact away from the bisectors. Triangle updates only combine bases reached from the
    # same source, so at a bisector a vertex may get an edge (Dijkstra) update from one side: a
    # real path, never below the exact distance, and longer by less than one edge length h.
    v, f = grid_mesh(25, jitter=0.2, seed=3)
    sources = [0, 300, 624]
    to_each = np.sort(np.linalg.norm(v[:, None] - v[sources][None], axis=2), axis=1)
    exact = to_each[:, 0]
    d = geodesic_distance(v, f, sources)
    h = edge_lengths(v, f).max()
    assert np.all(d[sources] == 0)
    assert np.all(d >= exact * (1 - ROUNDING))
    assert np.all(d - exact <= h)
    far_from_bisectors = to_each[:, 1] - to_each[:, 0] > 3 * h
    np.testing.assert_allclose(d[far_from_bisectors], exact[far_from_bisectors], rtol=ROUNDING)


def test_constant_cost_scales_the_distance():
    v, f = icosphere(3)
    d = geodesic_distance(v, f, 5)
    np.testing.assert_allclose(geodesic_distance(v, f, 5, cost=np.full(len(v), 2.5)), 2.5 * d,
                               rtol=ROUNDING)


def test_slow_band_is_avoided_through_its_gap():
    # A flat square with a slow vertical band (cost 50, vertices x = 0.95 .. 1.05) open above
    # y = 1.6. Going straight through costs at least the two band edges, 2 * 0.05 * 50 = 5; going
    # round through the gap costs about the length of the polyline via (1, 1.65), about 3.07.
    v, f = grid_mesh(41, jitter=0.0, size=2.0)
    x, y = v[:, 0], v[:, 1]
    cost = np.where((np.abs(x - 1.0) < 0.06) & (y < 1.58), 50.0, 1.0)
    source = int(np.argmin((x - 0.5) ** 2 + (y - 0.2) ** 2))
    target = int(np.argmin((x - 1.5) ** 2 + (y - 0.2) ** 2))
    d = geodesic_distance(v, f, source, cost=cost)
    unit = geodesic_distance(v, f, source)
    corner = np.array([1.0, 1.65, 0.0])
    via_gap = np.linalg.norm(v[source] - corner) + np.linalg.norm(corner - v[target])
    assert d[target] >= unit[target]
    assert d[target] <= 1.02 * via_gap  # flat FMM is exact; 2% covers the grid near the gap
    assert d[target] < 5.0


def test_higher_cost_never_gives_a_shorter_time(rng):
    v, f = grid_mesh(15, jitter=0.2, seed=1)
    v[:, 2] = 0.1 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1])
    low = rng.uniform(0.5, 2.0, len(v))
    high = low * rng.uniform(1.0, 3.0, len(v))
    d_low = geodesic_distance(v, f, 0, cost=low)
    d_high = geodesic_distance(v, f, 0, cost=high)
    assert np.all(d_high >= d_low * (1 - 1e-9))


def test_max_distance_just_below_the_farthest_vertex_leaves_only_it_unreached():
    # the farthest vertex is the last one queued: popped past max_distance with the heap empty
    v, f = grid_mesh(9)
    marcher = MeshMarcher(v, f)
    full = marcher.distance(0)
    far = int(np.argmax(full))
    cut = marcher.distance(0, max_distance=float(np.sort(full)[-2]))
    assert np.isinf(cut[far])
    np.testing.assert_array_equal(np.delete(cut, far), np.delete(full, far))


def test_max_distance_stops_the_front():
    v, f = icosphere(4)
    full = geodesic_distance(v, f, 0)
    near = geodesic_distance(v, f, 0, max_distance=1.0)
    reached = full <= 1.0
    np.testing.assert_array_equal(near[reached], full[reached])
    assert np.all(np.isinf(near[~reached]))
    assert np.count_nonzero(np.isfinite(geodesic_distance(v, f, 0, max_distance=0.0))) == 1


def test_stop_at_reaches_the_targets_and_stops():
    v, f = icosphere(4)
    full = geodesic_distance(v, f, 0)
    targets = [10, 20]
    partial = geodesic_distance(v, f, 0, stop_at=targets)
    np.testing.assert_array_equal(partial[targets], full[targets])
    finite = np.isfinite(partial)
    np.testing.assert_array_equal(partial[finite], full[finite])
    assert finite.sum() < len(v) and np.all(full[finite] <= full[targets].max())


def test_other_components_and_unreferenced_vertices_are_unreachable():
    v1, f1 = icosphere(2)
    v2, f2 = icosphere(1)
    v = np.concatenate([v1, v2 + [5.0, 0, 0], [[9.0, 9, 9]]])
    f = np.concatenate([f1, f2 + len(v1)])
    d = geodesic_distance(v, f, 0)
    # Equal up to the table's rounding: the marcher computes in units of the whole mesh's extent.
    np.testing.assert_allclose(d[: len(v1)], geodesic_distance(v1, f1, 0), rtol=ROUNDING)
    assert np.all(np.isinf(d[len(v1):]))
    lonely = geodesic_distance(v, f, len(v) - 1)
    assert lonely[-1] == 0 and np.all(np.isinf(lonely[:-1]))
    both = geodesic_distance(v, f, [0, len(v1)])
    assert np.all(np.isfinite(both[:-1])) and np.isinf(both[-1])


def test_non_manifold_book_of_three_pages_is_exact():
    # Three flat pages glued along the spine x = 0: each pair of pages unfolds to a plane, so the
    # distance from a vertex on page 0 to a vertex on page 1 is the straight line in that plane.
    page_v, page_f = grid_mesh(6, 6, size=1.0)  # x in [0, 1] is the distance from the spine
    spine = np.flatnonzero(page_v[:, 0] == 0)
    pages_v, pages_f, index = [], [], []
    for k in range(3):
        angle = 2 * np.pi * k / 3
        placed = np.c_[page_v[:, 0] * np.cos(angle), page_v[:, 1], page_v[:, 0] * np.sin(angle)]
        remap = np.arange(len(page_v)) + sum(len(p) for p in pages_v)
        if k:
            remap[spine] = index[0][spine]
            keep = np.setdiff1d(np.arange(len(page_v)), spine)
            new = np.arange(len(keep)) + sum(len(p) for p in pages_v)
            remap[keep] = new
            placed = placed[keep]
        pages_v.append(placed)
        pages_f.append(remap[page_f])
        index.append(remap)
    v, f = np.concatenate(pages_v), np.concatenate(pages_f)
    source = index[0][int(np.argmin((page_v[:, 0] - 0.6) ** 2 + (page_v[:, 1] - 0.4) ** 2))]
    d = geodesic_distance(v, f, source)
    flat_source = np.array([-0.6, 0.4])
    for k in (1, 2):
        xs, ys = page_v[:, 0], page_v[:, 1]
        exact = np.hypot(xs - flat_source[0], ys - flat_source[1])
        np.testing.assert_allclose(d[index[k]], exact, rtol=ROUNDING)


def test_degenerate_and_duplicated_faces_do_not_change_the_answer():
    v, f = grid_mesh(9, jitter=0.2, seed=4)
    clean = geodesic_distance(v, f, 0)
    # a coincident and a collinear vertex
    v_extra = np.concatenate([v, [v[10], 0.5 * (v[3] + v[4])]])
    n = len(v)
    f_messy = np.concatenate([f, f[:5], [[3, 3, 4], [3, 4, n + 1], [10, n, 11]]])
    with pytest.warns(MeshWarning, match="3 of .* faces are degenerate"):
        messy = geodesic_distance(v_extra, f_messy, 0)
    np.testing.assert_allclose(messy[:n], clean, rtol=ROUNDING)
    assert messy[n] == pytest.approx(clean[10], rel=ROUNDING)
    assert messy[n + 1] == pytest.approx(np.linalg.norm(v_extra[n + 1] - v[0]), rel=ROUNDING)


def test_a_mesh_of_one_degenerate_face_is_handled():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    with pytest.warns(MeshWarning, match="degenerate"):
        d = geodesic_distance(v, [[0, 1, 2]], 0)
    np.testing.assert_allclose(d, [0, 1, 2])


def test_a_face_with_a_repeated_index_still_joins_its_vertices_both_ways():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 3, 0]])
    f = np.array([[0, 1, 2], [2, 2, 3]])  # vertex 3 hangs on by the degenerate face only
    with pytest.warns(MeshWarning, match="1 of 2 faces are degenerate"):
        marcher = MeshMarcher(v, f)
    np.testing.assert_allclose(marcher.distance(0), [0, 1, 1, 3])
    np.testing.assert_allclose(marcher.distance(3), [3, 2 + np.sqrt(2), 2, 0])


def test_no_warning_on_a_clean_mesh():
    v, f = icosphere(2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        geodesic_distance(v, f, 0)


# --------------------------------------------------------------------------- errors
@pytest.fixture(scope="module")
def marcher():
    v, f = icosphere(1)
    return MeshMarcher(v, f)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"sources": 42}, ValueError, r"`sources` must be in 0\.\.41; found indices in \[42, 42\]"),
        ({"sources": -1}, ValueError, r"`sources` must be in 0\.\.41"),
        ({"sources": []}, ValueError, r"`sources` is empty"),
        ({"sources": 1.0}, TypeError,
         r"`sources` must be integer vertex indices; got dtype float64"),
        ({"sources": [[0, 1]]}, ValueError, r"`sources` must be an index or a 1-D array"),
        ({"sources": 0, "cost": np.ones(5)}, ValueError, r"`cost` must have shape \(42,\)"),
        ({"sources": 0, "cost": np.zeros(42)}, ValueError, r"`cost` must be > 0 and finite"),
        ({"sources": 0, "cost": np.full(42, -1.0)}, ValueError, r"`cost` must be > 0 and finite"),
        ({"sources": 0, "cost": np.full(42, np.inf)}, ValueError, r"`cost` must be > 0 and finite"),
        ({"sources": 0, "cost": np.full(42, np.nan)}, ValueError, r"`cost` contains 42 NaN"),
        ({"sources": 0, "cost": np.array(["a"] * 42)}, TypeError, r"`cost` must be a real array"),
        ({"sources": 0, "max_distance": -1.0}, ValueError, r"`max_distance` must be >= 0"),
        ({"sources": 0, "max_distance": np.nan}, ValueError, r"`max_distance` must be >= 0"),
        ({"sources": 0, "max_distance": "far"}, TypeError,
         r"`max_distance` must be a real number; got str"),
        ({"sources": 0, "max_distance": True}, TypeError,
         r"`max_distance` must be a real number; got bool"),
        ({"sources": 0, "stop_at": 99}, ValueError, r"`stop_at` must be in 0\.\.41"),
        ({"sources": 0, "stop_at": [0.5]}, TypeError, r"`stop_at` must be integer vertex indices"),
    ],
)
def test_distance_rejects_bad_arguments(marcher, kwargs, error, match):
    kwargs = dict(kwargs)
    sources = kwargs.pop("sources")
    with pytest.raises(error, match=match):
        marcher.distance(sources, **kwargs)


@pytest.mark.parametrize(
    "v, f, kwargs, error, match",
    [
        (np.zeros((3, 2)), [[0, 1, 2]], {}, ValueError, r"`vertices` must have shape \(n, 3\)"),
        ([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]], [[0, 1, 2]], {}, ValueError,
         r"`vertices` must be finite"),
        (np.eye(3), [[0, 1, 3]], {}, ValueError,
         r"`faces` must index vertices 0\.\.2; found indices in \[0, 3\]"),
        (np.eye(3), [[0.0, 1.0, 2.0]], {}, TypeError, r"`faces` must be an integer array"),
        (np.eye(3), [[0, 1]], {}, ValueError, r"`faces` must have shape \(m, 3\)"),
        (np.eye(3), np.zeros((0, 3), int), {}, ValueError, r"`faces` is empty"),
        (np.eye(3), [[0, 1, 2]], {"stencil": "huge"}, ValueError,
         r"`stencil` must be one of \('compact', 'wide'\)"),
        (np.eye(3), [[0, 1, 2]], {"stencil": ["wide"]}, ValueError, r"`stencil` must be one of"),
    ],
)
def test_marcher_rejects_bad_meshes(v, f, kwargs, error, match):
    with pytest.raises(error, match=match):
        MeshMarcher(v, f, **kwargs)


def test_one_off_checks_like_the_marcher():
    v, f = icosphere(1)
    with pytest.raises(ValueError, match=r"`sources` must be in 0\.\.41"):
        geodesic_distance(v, f, 100)
    with pytest.raises(ValueError, match=r"`faces` must index vertices"):
        geodesic_distance(v, f + 100, 0)


def test_docstring_example_runs():
    import doctest

    import fmm.mesh

    result = doctest.testmod(fmm.mesh, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def test_one_marcher_serves_several_threads():
    from concurrent.futures import ThreadPoolExecutor

    v, f = icosphere(3)
    marcher = MeshMarcher(v, f)
    expected = [marcher.distance(s) for s in range(20)]
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(marcher.distance, range(20)))
    for got, want in zip(results, expected):
        np.testing.assert_array_equal(got, want)


# --------------------------------------------------------------------------- extreme scales
@pytest.mark.parametrize("scale", [1e-300, 1e-50, 1e-6, 1.0, 3.7, 1e6, 1e40, 1e300])
def test_distances_scale_with_the_mesh_over_the_float64_range(scale):
    # The marcher computes on the mesh divided by its extent, so the float32 table sees the same
    # numbers at every scale (up to the float64 rounding of the division).
    v, f = icosphere(3)
    cost = 1.0 + 0.5 * np.abs(v[:, 0])
    marcher, scaled = MeshMarcher(v, f), MeshMarcher(v * scale, f)
    for kwargs in ({}, {"cost": cost}):
        d = marcher.distance([0, 50], **kwargs)
        np.testing.assert_allclose(scaled.distance([0, 50], **kwargs), scale * d, rtol=1e-9, atol=0)
    D = marcher.distances([3, 7])
    np.testing.assert_allclose(scaled.distances([3, 7]), scale * D, rtol=1e-9, atol=0)
    limited = scaled.distance(0, max_distance=scale * 1.0)
    np.testing.assert_array_equal(np.isfinite(limited),
                                  np.isfinite(marcher.distance(0, max_distance=1.0)))
    points, radius = marcher.farthest_points(10, return_radius=True)
    scaled_points, scaled_radius = scaled.farthest_points(10, return_radius=True)
    np.testing.assert_array_equal(scaled_points, points)
    np.testing.assert_allclose(scaled_radius, scale * radius, rtol=1e-9)
    path = marcher.trace_path(d, 600)
    np.testing.assert_allclose(scaled.trace_path(scale * d, 600), scale * path, rtol=1e-9,
                               atol=scale * 1e-12)


def test_a_mesh_whose_extent_overflows_is_refused():
    v, f = icosphere(1)
    with pytest.raises(ValueError, match=r"`vertices` span more than the float64 range"):
        MeshMarcher(v * 1e308, f)


# --------------------------------------------------------------------------- one rule for bad faces
def _degenerate_count(call):
    """The count in the ``"<k> of <m> faces are degenerate"`` MeshWarning of ``call()`` (0 if
    none)."""
    import re

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        call()
    counts = [int(match.group(1)) for w in caught if issubclass(w.category, MeshWarning)
              for match in [re.search(r"(\d+) of \d+ faces are degenerate", str(w.message))]
              if match]
    assert len(counts) <= 1, [str(w.message) for w in caught]
    return counts[0] if counts else 0


@pytest.mark.parametrize("name", ["man1", "man2"])
@pytest.mark.parametrize("height, bad", [
    (None, 0),  # the file as read
    ("repeated", 2),  # faces (a, a, b), (b, c, c)
    ("coincident", 1),  # a face on a new vertex at a's place: one edge of length 0
    (1e-6, 0),  # a sliver of height 1e-6 x its longest edge: a real face
    (0.0, 1),  # a new vertex at the middle of ab
    (1e-14, 1),
    (1e-9, 0),
])
def test_reading_marching_and_the_laplacian_count_the_same_bad_faces(name, height, bad):
    # meshgeo.find_defects (repeated index + zero area), the MeshMarcher warning and the
    # spectral.laplacian warning apply one rule, meshgeo.tolerances.ZERO_AREA_RTOL.
    import meshgeo
    import spectral
    from tests.conftest import data_file

    path = data_file("assignment", f"{name}.ply")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)  # the file's other defects, reported on read
        v, f = meshgeo.read_mesh(path)
    a, b, c = f[0]
    n = len(v)
    if height == "repeated":
        f = np.concatenate([f, [[a, a, b], [b, c, c]]])
    elif height == "coincident":
        v, f = np.concatenate([v, v[[a]]]), np.concatenate([f, [[a, b, n]]])
    elif height is not None:
        edge = v[b] - v[a]
        normal = np.cross(edge, v[c] - v[a])
        point = (0.5 * (v[a] + v[b])
                 + height * np.linalg.norm(edge) * normal / np.linalg.norm(normal))
        v, f = np.concatenate([v, [point]]), np.concatenate([f, [[a, b, n]]])
    defects = meshgeo.find_defects(v, f)
    read = len(defects.degenerate_faces) + len(defects.zero_area_faces)
    marched = _degenerate_count(lambda: MeshMarcher(v, f))
    laplacian = _degenerate_count(lambda: spectral.laplacian(v, f, "half_cotangent"))
    assert read == bad
    assert marched == read
    assert laplacian == read


def test_update_triangles_that_overflow_their_arrays_are_rebuilt_larger():
    from fmm import _mesh_table

    v, f = icosphere(2)
    lengths = _mesh_table.face_edge_lengths(v, f)
    ptr, face_of = _mesh_table.vertex_face_csr(f, len(v))
    neighbour = _mesh_table.face_neighbours(f, ptr, face_of)
    none = np.zeros(0, np.int64)  # no face with a repeated index
    rtol = 1e-12

    def arrays(size):
        return [np.empty(size, np.int32) for _ in range(3)] + [np.empty((size, 5), np.float32),
                                                               np.empty(size, np.bool_)]

    assert _mesh_table._fill_corner_triangles(f, lengths, neighbour, ptr, face_of, 2.0, rtol,
                                              *arrays(10), none) == (-1, 0)
    *got, n_split = _mesh_table._corner_triangles(f, lengths, neighbour, ptr, face_of, 2.0, rtol,
                                                  capacity=10)  # doubled 7 times
    assert n_split > 0 and len({len(a) for a in got}) == 1 and len(got[0]) > 3 * len(f)
    big = arrays(100 * len(f))
    n_tri, n_big = _mesh_table._fill_corner_triangles(f, lengths, neighbour, ptr, face_of, 2.0,
                                                      rtol, *big, none)
    assert (n_tri, n_big) == (len(got[0]), n_split)
    for a, want in zip(got, big):
        np.testing.assert_array_equal(a, want[:n_tri])


def test_table_moved_onto_huge_pages_gives_the_same_marches(monkeypatch):
    # From the second march on the update table is a copy in a huge-page mapping (where the
    # system has one): the same values, so the same distances, with either table.
    from fmm import _march_state as state_module

    record = np.dtype([("a", "<i4"), ("b", "<f4")])
    arrays = (np.arange(300_000, dtype=np.int32), np.ones(70_000, record), np.arange(5.0))
    copies = state_module._on_huge_pages(arrays)
    for array, copy in zip(arrays, copies):
        assert copy.dtype == array.dtype and copy.ctypes.data % 64 == 0
        np.testing.assert_array_equal(copy, array)
    small = (np.arange(10),)
    assert state_module._on_huge_pages(small) is small

    moved = []
    real = state_module._on_huge_pages

    def spy(tables):
        moved.append(real(tables))
        return moved[-1]

    monkeypatch.setattr(state_module, "_on_huge_pages", spy)
    v, f = icosphere(4)
    marcher = MeshMarcher(v, f)
    first = marcher.distance(3)
    assert not moved  # a one-off march keeps the table it was built with
    for source in (3, 100):
        np.testing.assert_array_equal(marcher.distance(source), geodesic_distance(v, f, source))
    np.testing.assert_array_equal(marcher.distance(3), first)
    assert len(moved) == 1  # moved once, at the second march


# --------------------------------------------------------------------------- construction progress
def test_construction_reports_each_step_and_stops_when_the_callback_raises():
    from fmm import _mesh_table

    v, f = icosphere(3)
    seen = []
    marcher = MeshMarcher(v, f, callback=lambda done, total: seen.append((done, total)))
    total = _mesh_table.BUILD_STEPS + 1
    assert seen == [(k, total) for k in range(1, total + 1)]
    np.testing.assert_array_equal(marcher.distance(0), MeshMarcher(v, f).distance(0))

    class Stop(Exception):
        pass

    def stop(done, total):
        if done == 2:
            raise Stop

    with pytest.raises(Stop):
        MeshMarcher(v, f, callback=stop)


def test_construction_progress_bar_and_ctrl_c(capsys):
    import os
    import signal

    v, f = icosphere(3)
    MeshMarcher(v, f, progress=True)
    assert "marcher" in capsys.readouterr().err

    def interrupt(done, total):  # Ctrl-C arriving during the construction
        if done == 1:
            os.kill(os.getpid(), signal.SIGINT)

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            MeshMarcher(v, f, callback=interrupt)
    finally:
        signal.signal(signal.SIGINT, previous)
