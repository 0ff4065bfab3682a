"""fmm.IntrinsicMarcher: geodesics on the intrinsic Delaunay cover of any mesh; tvb-gdist as the
oracle on FAUST with slivers and fins, today's MeshMarcher as the bar."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from fmm import IntrinsicMarcher, MeshMarcher, _intrinsic_table
from meshgeo import MeshWarning, grid_mesh, icosphere, read_mesh
from tests.conftest import data_file, random_soup, require_oracle
from validation.bench.robust import squeezed, with_fins


def test_fin_is_reached_by_unfolding_across_its_edge():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]])
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])
    d = IntrinsicMarcher(v, f).distance(1)
    # the table stores float32 lengths and layouts (MeshMarcher's): 6e-8 relative each
    assert np.allclose(d, [1, 0, 1, np.sqrt(2), 1 / np.sqrt(2) + 1], rtol=1e-6, atol=0)


def test_without_flips_it_is_the_mesh_marcher_bitwise():
    v, f = icosphere(3)
    ours, raw = IntrinsicMarcher(v, f), MeshMarcher(v, f)
    assert ours.n_flips == 0 and ours.n_copies == 0 and ours.mollification == 0
    for s in (0, 100, 641):
        assert np.array_equal(ours.distance(s), raw.distance(s))
    assert np.array_equal(ours.distances([3, 7]), raw.distances([3, 7], symmetric=False))
    a, ra = ours.farthest_points(20, return_radius=True)
    b, rb = raw.farthest_points(20, return_radius=True)
    assert np.array_equal(a, b) and np.array_equal(ra, rb)
    for stencil in ("compact", "wide"):
        assert np.array_equal(IntrinsicMarcher(v, f, stencil=stencil).distance(5),
                              MeshMarcher(v, f, stencil=stencil).distance(5))


def test_without_flips_the_table_is_the_mesh_marchers():
    # the input's edges are sides of the cover's faces there: their bare edges were one more
    # pair each way in every vertex's block (1.5 times the pairs, 1.17-1.28 times the time a
    # source; docs/library/robust.md, Session 12: the time a source)
    v, f = icosphere(3)
    for stencil in ("compact", "wide"):
        ours, raw = IntrinsicMarcher(v, f, stencil=stencil), MeshMarcher(v, f, stencil=stencil)
        # the same table size (with the bare edges: 1.5 times MeshMarcher's pairs) and the same
        # distances, read through the public API (tests/fmm/test_privates.py)
        assert ours.nbytes == raw.nbytes
        assert np.array_equal(ours.distance(7), raw.distance(7))


def test_a_bare_edge_is_dropped_only_where_the_table_has_it_no_longer():
    # target 0's run: the triangle (0; 1, 2), |01| = 1, |02| = 2, then bare edges to 1 and 2
    tq = np.zeros(6, np.int32)
    tu = np.array([1, 1, 1, 2, 2, 2], np.int32)
    tw = np.array([2, 1, 1, 2, 2, 2], np.int32)
    r = np.array([0.0, 1.0, 0.5, 2.5, 1.5, 1.5])
    pos = np.column_stack([r, 0 * r, r, 0 * r])
    pos[0] = [1.0, 0.0, 0.0, 2.0]
    bare = np.array([False, True, True, True, True, True])
    keep = _intrinsic_table._covered_mask(tq, tu, tw, pos, bare, np.ones(6, np.bool_))
    # |01| = 1 covers the bare edge of 1 (equal) but not that of 0.5; the bare 1.5 covers 2.5;
    # of the two equal bare edges to 2 (below |02| = 2) the first is kept
    assert keep.tolist() == [True, False, True, False, True, False]
    # a triangle that is a repeat (not distinct) covers nothing
    keep = _intrinsic_table._covered_mask(tq[:2], tu[:2], tw[:2], pos[:2], bare[:2],
                                          np.array([False, True]))
    assert keep.tolist() == [False, True]


def test_obtuse_boundary_triangle_keeps_its_long_side():
    # the doubled triangle's long side is flipped into a loop around the obtuse corner: faces
    # with a repeated vertex, crossed by the unfolding on halfedges (by labels it was 1.786)
    v = np.array([[0.0, 0, 0], [1.3, 0, 0], [0.2, 0.4, 0]])
    ours = IntrinsicMarcher(v, [[0, 1, 2]])
    assert ours.n_flips > 0
    exact = np.linalg.norm(v[:, None] - v[None], axis=2)
    assert np.allclose(ours.distances(), exact, rtol=1e-6, atol=0)


def test_fins_are_cut_off_and_leave_the_surface_alone():
    # a flat grid and fins on 12 of its edges: cut off, the grid's distances are those without
    # fins, and a fin's tip is reached across its edge
    v, f = grid_mesh(15, jitter=0.2, seed=2)
    inner = np.flatnonzero((np.abs(v[f][..., :2] - 0.5) < 0.45).all(axis=(1, 2)))  # no boundary
    e = f[np.random.default_rng(0).choice(inner, 12, replace=False)][:, :2]
    height = 0.01  # obtuse fins (about 150 degrees at the tip): the cover flips their edges
    tips = 0.5 * (v[e[:, 0]] + v[e[:, 1]]) + [0.0, 0.0, height]
    fv = np.vstack([v, tips])
    ff = np.vstack([f, np.column_stack([e, len(v) + np.arange(12)])])
    plain = IntrinsicMarcher(v, f)
    ours = IntrinsicMarcher(fv, ff)
    assert ours.n_copies == 24  # both ends of each fin's edge
    for s in (0, 112):
        d = ours.distance(s)
        assert np.allclose(d[: len(v)], plain.distance(s), rtol=1e-12, atol=0)
        # a fin's tip through the fin from its edge: between the straight distance in the plane
        # to the tip unfolded away from the source, and the edge updates
        tip = d[len(v):]
        edge_update = np.minimum(d[e[:, 0]] + np.linalg.norm(tips - v[e[:, 0]], axis=1),
                                 d[e[:, 1]] + np.linalg.norm(tips - v[e[:, 1]], axis=1))
        assert np.all(tip <= edge_update * (1 + 1e-6))  # float32 table
        mid = tips - [0.0, 0.0, height]
        normal = np.cross(v[e[:, 1]] - v[e[:, 0]], [0.0, 0.0, 1.0])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        normal *= np.sign(((mid - v[s]) * normal).sum(axis=1))[:, None]
        assert np.all(tip >= np.linalg.norm(mid + height * normal - v[s], axis=1) * (1 - 1e-6))
    # (uncut, the cover flips the fins' edges, and the grid's distances move by 8.5e-9 only: a flat
    # grid is marched exactly either way; the bumpy sphere below tells the two apart)
    assert IntrinsicMarcher(fv, ff, cut_non_manifold=False).n_flips > plain.n_flips


def test_a_fan_of_faces_on_one_edge_is_crossed_from_any_face_to_any_other():
    # 200 obtuse triangles on the edge (0,0,0)-(0,0,1), tips near its middle: from one tip to
    # another the soup's geodesic crosses the edge, |tip_a tip_b| with both faces unfolded into
    # one plane. The cut glues the faces in pairs, so these faces also keep their own update
    # triangle (without it: 12 times the distance, through the edge's ends); measured 3.2e-6
    # mean, 5.7e-6 largest (float32 table), as MeshMarcher
    rng = np.random.default_rng(0)
    k = 200
    z = 0.5 + 0.05 * rng.standard_normal(k)
    r = 0.02 + 0.03 * rng.random(k)
    phi = rng.uniform(0, 2 * np.pi, k)
    v = np.vstack([[0.0, 0, 0], [0, 0, 1], np.column_stack([r * np.cos(phi), r * np.sin(phi), z])])
    f = np.column_stack([np.zeros(k, int), np.ones(k, int), 2 + np.arange(k)])
    ours = IntrinsicMarcher(v, f)
    assert ours.n_flips > 0 and ours.n_copies > 0
    d = ours.distance(2)[3:]
    exact = np.sqrt((z[1:] - z[0]) ** 2 + (r[1:] + r[0]) ** 2)
    assert np.max(np.abs(d - exact) / exact) < 2e-5


def _bumpy_icosphere():
    v, f = icosphere(4)
    v = np.asarray(v, float)
    return v * (1 + 0.08 * np.sin(3 * v[:, :1]) * np.cos(2 * v[:, 1:2])), np.asarray(f)


def _gdist_error(marcher, v, f, sources):
    from validation.gdist_oracle import gdist_distance

    errors = []
    for s in sources:
        exact = gdist_distance(v, f, [s])
        keep = np.isfinite(exact) & (np.arange(len(exact)) != s)
        d = marcher.distance(s)[: len(exact)]
        errors.append(np.mean(np.abs(d - exact)[keep] / exact[keep]))
    return float(np.mean(errors))


def test_slivers_and_fins_at_least_as_accurate_as_mesh_marcher():
    # a bumpy icosphere(4) (2562 vertices) with 73 slivers of aspect 1e6 (neighbours fold) and,
    # apart, 102 fins; mean relative error against tvb-gdist over 3 sources, measured: slivers
    # 0.540e-3 against MeshMarcher's 0.613e-3 (0.88), fins 0.480e-3 against 0.491e-3 (0.98;
    # without the cut along non-manifold edges 0.500e-3, 1.02, so this fails without it)
    require_oracle("gdist")
    v, f = _bumpy_icosphere()
    sources = (0, 854, 1708)
    slivers = squeezed(v, f, len(f) // 70, 1e-6)
    fv, ff = with_fins(v, f, len(f) // 50)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        cases = ((slivers, f, slivers, f, 0.95), (fv, ff, v, f, 1.0))
        for mv, mf, rv, rf, bound in cases:
            ours = _gdist_error(IntrinsicMarcher(mv, mf), rv, rf, sources)
            raw = _gdist_error(MeshMarcher(mv, mf), rv, rf, sources)
            assert ours < bound * raw


def test_flat_grid_with_a_sliver_is_euclidean_to_first_order():
    v, f = grid_mesh(30, 30, jitter=0.2, seed=1)
    p, q, r = f[400]
    mid = 0.5 * (v[q] + v[r])
    v[p] = mid + 1e-6 * (v[p] - mid)  # a sliver of aspect 1e6 (its neighbours fold)
    d = IntrinsicMarcher(v, f).distance(435)
    exact = np.linalg.norm(v - v[435], axis=1)
    assert (d >= exact * (1 - 1e-9)).all()  # never shorter than the chord on a flat mesh
    # measured 1.2e-5 (without the unfolded updates about 2.6e-4)
    assert np.mean(np.abs(d - exact)[exact > 0] / exact[exact > 0]) < 1e-4


def test_unreferenced_vertex_and_sources():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    m = IntrinsicMarcher(v, np.array([[0, 1, 2]]))
    assert np.isinf(m.distance(0)[3]) and m.distance(3)[3] == 0
    assert m.distance([1, 2])[0] == 1.0
    assert m.distances([0, 1]).shape == (2, 4)
    pts, radius = m.farthest_points(3, return_radius=True)
    assert len(set(pts.tolist())) == 3 and radius[1] >= radius[2]


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"faces": [[0, 0, 1]]}, ValueError, "all 1 faces repeat a vertex"),
    ({"faces": [[0, 1, 7]]}, ValueError, "faces"),
    ({"mollify_factor": -1.0}, ValueError, "`mollify_factor` must be finite"),
    ({"mollify_factor": "x"}, TypeError, "`mollify_factor` must be a real number"),
])
def test_bad_input_is_refused(kwargs, error, match):
    args = {"vertices": np.eye(3), "faces": [[0, 1, 2]], **kwargs}
    with pytest.raises(error, match=match):
        IntrinsicMarcher(args.pop("vertices"), args.pop("faces"), **args)


def test_bad_sources_are_refused():
    m = IntrinsicMarcher(np.eye(3), [[0, 1, 2]])
    with pytest.raises(ValueError, match=r"`sources` must be in 0..2"):
        m.distance(3)
    with pytest.raises(TypeError, match="`sources` must be integer vertex indices"):
        m.distance(0.5)
    with pytest.raises(ValueError, match="`first` must be in 0..2"):
        m.farthest_points(1, first=3)


@pytest.mark.slow
def test_faust_slivers_and_fins_against_tvb_gdist():
    # mean relative error against tvb-gdist (6 sources, the bench): tr_reg_000 0.2375 %
    # (MeshMarcher 0.2384 %), with 200 slivers of squeeze 1e-6 0.2569 % (0.2728 %), with 300 fins
    # on the manifold part 0.2374 % (0.2411 %); the earlier Dijkstra-order kernel was 1.13-1.2
    # times MeshMarcher's error. Here the mean of sources 0 and 2500 (the measure is a
    # mean over sources): slivers 0.2736 % (0.2832 %), fins 0.2463 % (0.2499 %); per source the
    # fins' source 0 is 0.2250 % against 0.2225 % since the cover's bent bases are made straight
    # (they had lowered the distances, which fast marching overestimates: 0.2220 % before)
    from validation.gdist_oracle import gdist_distance

    require_oracle("gdist")
    v, f = read_mesh(data_file("faust", "tr_reg_000.off"))
    fv, ff = with_fins(v, f, 300)
    for mv, mf, rv, rf in ((squeezed(v, f, 200, 1e-6), f) * 2, (fv, ff, v, f)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MeshWarning)
            ours, raw = IntrinsicMarcher(mv, mf), MeshMarcher(mv, mf)
        e_ours, e_raw = [], []
        for s in (0, 2500):
            exact = gdist_distance(rv, rf, [s])
            keep = np.isfinite(exact) & (np.arange(len(exact)) != s)
            for m, e in ((ours, e_ours), (raw, e_raw)):
                d = m.distance(s)[: len(exact)]
                e.append(np.mean(np.abs(d - exact)[keep] / exact[keep]))
        assert max(e_ours) < 0.005
        assert np.mean(e_ours) <= np.mean(e_raw)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"stencil": "round"}, ValueError, "`stencil` must be one of"),
    ({"max_distance": -1.0}, ValueError, "`max_distance` must be >= 0"),
    ({"max_distance": "far"}, TypeError, "`max_distance` must be a real number"),
])
def test_bad_options_are_refused(kwargs, error, match):
    v, f = np.eye(3), [[0, 1, 2]]
    with pytest.raises(error, match=match):
        if "stencil" in kwargs:
            IntrinsicMarcher(v, f, **kwargs)
        else:
            IntrinsicMarcher(v, f).distance(0, **kwargs)


def test_farthest_points_refuses_bad_counts_and_unused_firsts():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    m = IntrinsicMarcher(v, [[0, 1, 2]])
    with pytest.raises(ValueError, match=r"`n` must lie in 1 .. 3"):
        m.farthest_points(4)
    with pytest.raises(TypeError, match="`n` must be an integer"):
        m.farthest_points(2.0)
    with pytest.raises(ValueError, match="`first` = 3 is a vertex in no face"):
        m.farthest_points(2, first=3)


def test_max_distance_stops_the_march():
    v, f = grid_mesh(11)
    d = IntrinsicMarcher(v, f).distance(0, max_distance=0.5)
    full = IntrinsicMarcher(v, f).distance(0)
    assert np.array_equal(np.isinf(d), full > 0.5 + 1e-9) or np.all(np.isinf(d) == (full > 0.5))
    assert np.array_equal(d[np.isfinite(d)], full[np.isfinite(d)])


def test_open_tetrahedron_is_never_below_its_edges():
    # The minimal reproducer (of random soups of 3 faces on 4 vertices): three faces of a
    # tetrahedron about vertex 2. Its cover glues each boundary edge front to back; four flips
    # bend cover edges over those folds, and with such an edge as the base of an update
    # triangle the distance from 0 to 1 came out 0.9726 of the input edge 0-1 joining them.
    v = np.array([[-1.9, -3.0, 1.2], [1.6, 1.3, -0.4], [-0.1, -0.3, 1.4], [0.9, 0.1, 0.7]])
    f = np.array([[3, 0, 2], [1, 2, 0], [3, 1, 2]])
    chord = np.linalg.norm(v[:, None] - v[None], axis=2)
    bent = IntrinsicMarcher(v, f, straight_bases=False).distances()
    assert bent[0, 1] < 0.98 * chord[0, 1]  # the defect, kept measurable by the option
    d = IntrinsicMarcher(v, f).distances()
    assert (d >= chord * (1 - 1e-6)).all()
    # every pair is joined by an input edge (a straight path on the surface): the distance
    assert np.allclose(d, chord, rtol=1e-6, atol=0)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 9), m=st.integers(1, 25),
       flat=st.booleans())
def test_random_soups_are_never_below_the_straight_distance(seed, n, m, flat):
    # A geodesic is never shorter than the chord. Before the cover's bent bases were made
    # straight (fmm/_intrinsic_table.straight_bases) 26 % of such soups in space and 43 % of the
    # flat ones had a distance below 1 - 1e-6 of it, down to 0.62. In space none now (1000
    # soups); nearly flat soups (z times 1e-7) have grazing updates, where the circle
    # intersection of the point-source update magnifies the float32 rounding of the table
    # (6e-8) up to 1e-5 (1300 flat soups: 14 below 1 - 1e-6, worst 1.5e-5 below; MeshMarcher
    # on the same soups 9 below, worst 3.2e-6 below): 1e-4 there.
    v, f = random_soup(seed, n, m, flat)
    d = IntrinsicMarcher(v, f).distances()
    chord = np.linalg.norm(v[:, None] - v[None], axis=2)
    reach = np.isfinite(d)
    assert (d[reach] >= chord[reach] * (1 - (1e-4 if flat else 1e-6))).all()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 9), m=st.integers(1, 25),
       flat=st.booleans())
def test_random_soups(seed, n, m, flat):
    # any soup: a source at 0, reached exactly where the input's edges reach, never longer than
    # the shortest path along the input's edges (each a path on the surface; plus the
    # mollification of each); the straight distance as a lower bound: the test below. Not
    # asserted: scale invariance, which near-ties (the pairing at a non-manifold edge, the
    # flips) break on 9 of 600 soups scaled by 1e-30 or 1e30 (docs/library/robust.md)
    v, f = random_soup(seed, n, m, flat)  # flat: slivers and zero-area faces, mollified
    marcher = IntrinsicMarcher(v, f)
    d = marcher.distances()
    assert np.all(np.diag(d) == 0) and not np.isnan(d).any() and (d >= 0).all()
    chord = np.linalg.norm(v[:, None] - v[None], axis=2)
    w = np.zeros((n, n))
    for a, b in np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]):
        w[a, b] = w[b, a] = chord[a, b] + marcher.mollification
    graph = dijkstra(w)
    assert np.array_equal(np.isfinite(d), np.isfinite(graph))
    reach = np.isfinite(graph)
    assert (d[reach] <= graph[reach] * (1 + 1e-6)).all()


@pytest.mark.parametrize("scale", [1e-30, 3.5, 1e30])
def test_distances_scale_with_the_mesh(scale):
    v, f = _bumpy_icosphere()
    fv, ff = with_fins(squeezed(v, f, 30, 1e-6), f, 40)
    d = IntrinsicMarcher(fv, ff).distance([0, 900])
    assert np.allclose(IntrinsicMarcher(fv * scale, ff).distance([0, 900]), d * scale, rtol=1e-6,
                       atol=0)
