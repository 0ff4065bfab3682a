"""Defect finding and repair, on hand-made cases and the assignment's messy files."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from meshgeo import (
    CleanReport,
    MeshWarning,
    clean_mesh,
    connected_components,
    find_defects,
    icosphere,
    is_manifold,
    is_watertight,
    misoriented_edges,
    read_mesh,
    zero_area_faces,
)
from meshgeo.cleaning import ZERO_AREA_RTOL
from tests.conftest import data_file

SQUARE_V = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
TETRA_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])


def clean_quietly(v, f, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        return clean_mesh(v, f, return_report=True, **kwargs)


def test_duplicates_degenerate_and_unreferenced_by_hand():
    # vertex 4 unused, vertex 5 only in a degenerate face
    v = np.r_[SQUARE_V, [[9.0, 9, 9]], [[5.0, 5, 5]]]
    f = np.array([[0, 1, 2], [2, 0, 1], [0, 2, 3], [3, 2, 0], [5, 5, 0]])
    with pytest.warns(MeshWarning,
                      match="removed 2 duplicated face.*removed 1 degenerate.*2 unreferenced"):
        v2, f2, vertex_map, report = clean_mesh(v, f, return_report=True)
    np.testing.assert_array_equal(f2, [[0, 1, 2], [0, 2, 3]])  # first of each set, orientation kept
    np.testing.assert_array_equal(vertex_map, [0, 1, 2, 3])
    np.testing.assert_array_equal(v2, v[vertex_map])
    np.testing.assert_array_equal(report.kept_faces, [0, 2])
    assert report.counts() == {
        "duplicated_faces": 2, "degenerate_faces": 1, "zero_area_faces": 0, "fin_faces": 0,
        "split_vertices": 0, "unreferenced_vertices": 2,
    }


def test_vertex_map_is_new_to_old():
    v = np.array([[7.0, 0, 0], [0, 0, 0], [1, 0, 0], [8.0, 0, 0], [0, 1, 0]])
    f = np.array([[1, 2, 4]])
    v2, f2, vertex_map, _ = clean_quietly(v, f)
    np.testing.assert_array_equal(vertex_map, [1, 2, 4])
    np.testing.assert_array_equal(v2, v[vertex_map])
    np.testing.assert_array_equal(vertex_map[f2], f)  # faces map back to the input faces
    field = np.arange(5.0) * 10
    np.testing.assert_array_equal(field[vertex_map], [10, 20, 40])


def test_clean_mesh_on_a_clean_mesh_changes_nothing_and_is_silent():
    v, f = icosphere(1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v2, f2, vertex_map = clean_mesh(v, f, make_manifold=True)
    np.testing.assert_array_equal(v2, v)
    np.testing.assert_array_equal(f2, f)
    np.testing.assert_array_equal(vertex_map, np.arange(len(v)))


def test_zero_area_rule():
    L = 2.0
    v = np.array([[0.0, 0, 0], [L, 0, 0], [L / 2, 0, 0], [L / 2, 1e-13 * L, 0],
                  [L / 2, 1e-11 * L, 0]])
    f = np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    # Heights 0 and 1e-13 L give 2A/L² = 0 and 1e-13 <= 1e-12: zero-area; 1e-11 L is not.
    assert ZERO_AREA_RTOL == 1e-12
    np.testing.assert_array_equal(zero_area_faces(v, f), [0, 1])
    coincident = np.array([[1.0, 1, 1]] * 3)
    np.testing.assert_array_equal(zero_area_faces(coincident, [[0, 1, 2]]), [0])
    _, f2, _, report = clean_quietly(v, f, drop_zero_area=True)
    assert report.zero_area_faces == 2
    # the remaining face, reindexed (0, 1, 4) -> (0, 1, 2)
    np.testing.assert_array_equal(f2, [[0, 1, 2]])
    _, f3, _, report = clean_quietly(v, f)  # kept by default
    assert len(f3) == 3 and report.zero_area_faces == 0


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e200, 1e300])
def test_zero_area_rule_is_scale_free(scale):
    # at 1e200 (squares overflow) and 1e-200 (squares underflow) every face counted as zero-area
    L = 2.0
    v = np.array([[0.0, 0, 0], [L, 0, 0], [L / 2, 0, 0], [L / 2, 1e-13 * L, 0],
                  [L / 2, 1e-11 * L, 0]])
    f = np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    np.testing.assert_array_equal(zero_area_faces(v * scale, f), [0, 1])
    sphere_v, sphere_f = icosphere(1)
    assert zero_area_faces(sphere_v * scale, sphere_f).size == 0
    assert find_defects(sphere_v * scale, sphere_f).is_clean


def test_zero_area_rtol_is_the_one_of_meshgeo_tolerances():
    import meshgeo.cleaning
    import meshgeo.tolerances

    assert meshgeo.cleaning.ZERO_AREA_RTOL is meshgeo.tolerances.ZERO_AREA_RTOL
    import re

    source = open(meshgeo.cleaning.__file__, encoding="utf-8").read()
    assert not re.search(r"^ZERO_AREA_RTOL\s*=", source, re.MULTILINE), "defined twice"


def test_fin_on_an_interior_edge_is_removed():
    # Square split on 0-2, plus a fin (0, 2, 4) standing up on the diagonal.
    v = np.r_[SQUARE_V, [[0.5, 0.5, 1.0]]]
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])
    assert not is_manifold(f)
    v2, f2, vertex_map, report = clean_quietly(v, f, make_manifold=True)
    assert report.fin_faces == 1 and report.unreferenced_vertices == 1
    np.testing.assert_array_equal(f2, [[0, 1, 2], [0, 2, 3]])
    assert is_manifold(f2)


def test_bubble_glued_on_an_edge_is_removed_whole():
    # A closed icosphere and a small tetrahedron sharing one of its edges: that edge has 4 faces.
    v, f = icosphere(1)
    a, b = f[0, 0], f[0, 1]
    apex = len(v)
    bubble_v = np.r_[v, [v[a] * 1.2 + 0.01, v[b] * 1.2 - 0.01]]
    c, d = apex, apex + 1
    bubble = np.array([[b, a, c], [a, b, d], [a, d, c], [b, c, d]])  # tetra (a, b, c, d)
    faces = np.r_[f, bubble]
    assert not is_manifold(faces)
    v2, f2, _, report = clean_quietly(bubble_v, faces, make_manifold=True)
    assert report.fin_faces == 4
    np.testing.assert_array_equal(f2, f)
    assert is_manifold(f2) and is_watertight(f2)


def test_pinched_vertex_is_split():
    faces = np.r_[TETRA_F, np.where(TETRA_F == 0, 0, TETRA_F + 3)]  # two tets share vertex 0
    v = np.r_[TETRA_V, TETRA_V[1:] - 2.0]
    v2, f2, vertex_map, report = clean_quietly(v, faces, make_manifold=True)
    assert report.split_vertices == 1 and report.fin_faces == 0
    assert len(v2) == 8 and len(f2) == 8
    np.testing.assert_array_equal(np.sort(vertex_map), [0, 0, 1, 2, 3, 4, 5, 6])
    assert vertex_map[-1] == 0  # the copy comes last and maps back to vertex 0
    np.testing.assert_array_equal(v2, v[vertex_map])
    np.testing.assert_array_equal(vertex_map[f2], faces)  # same faces, re-pointed at the copy
    assert is_manifold(f2) and is_watertight(f2)
    assert connected_components(f2)[0] == 2


def test_nothing_left_raises():
    with pytest.raises(ValueError, match=r"no face is left after cleaning \(2 degenerate"):
        clean_mesh(SQUARE_V, [[0, 0, 1], [2, 3, 3]])
    with pytest.raises(ValueError, match="`faces` must index vertices 0..3"):
        clean_mesh(SQUARE_V, [[0, 1, 4]])


def test_report_summary():
    assert CleanReport().summary() == "nothing to clean" and not CleanReport().changed
    assert CleanReport(fin_faces=2).summary() == "removed 2 faces at non-manifold edges"
    assert CleanReport(fin_faces=1, unreferenced_vertices=1).summary() == (
        "removed 1 face at non-manifold edges; removed 1 unreferenced vertex")


def test_man1_cleaned():
    v, f = read_mesh_quietly("man1.ply")
    defects = find_defects(v, f)
    counts = defects.counts()
    assert counts["duplicated_faces"] == 5
    assert counts["non_manifold_edges"] == 6
    assert counts["unreferenced_vertices"] == 1
    assert len(defects.non_manifold_vertices) == 0 and len(defects.degenerate_faces) == 0
    v1, f1, _, report = clean_quietly(v, f)
    assert report.duplicated_faces == 5 and report.unreferenced_vertices == 1 and len(f1) == 987
    assert not is_manifold(f1)  # duplicates alone do not fix the fins
    v2, f2, vertex_map, report = clean_quietly(v, f, make_manifold=True)
    # 6 fins of one face each; their 6 apexes become unused, plus the one unused in the file.
    assert (report.duplicated_faces, report.fin_faces, report.unreferenced_vertices) == (5, 6, 7)
    assert f2.shape == (981, 3) and v2.shape == (493, 3)
    assert is_manifold(f2) and len(misoriented_edges(f2)) == 0
    assert not is_watertight(f2)  # the file has a triangular hole besides the fins
    assert find_defects(v2, f2).is_clean
    np.testing.assert_array_equal(v2, v[vertex_map])


def test_man2_cleaned():
    v, f = read_mesh_quietly("man2.ply")
    v2, f2, vertex_map, report = clean_quietly(v, f, make_manifold=True)
    # 4 one-face fins and a 4-face tetrahedral bubble glued on the edge shared by four faces.
    assert (report.duplicated_faces, report.fin_faces, report.split_vertices) == (3, 8, 0)
    assert is_manifold(f2) and is_watertight(f2)
    assert connected_components(f2)[0] == 1


@pytest.mark.parametrize("name", ["sphero_cyl1.ply", "sphero_cyl2.ply"])
def test_sphero_cylinders_are_clean(name):
    v, f = read_mesh_quietly(name)
    assert find_defects(v, f).is_clean and is_manifold(f) and is_watertight(f)


def test_faust_is_clean():
    v, f = read_mesh(data_file("faust", "tr_reg_000.off"))
    assert find_defects(v, f).is_clean and is_manifold(f) and is_watertight(f)


def read_mesh_quietly(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        return read_mesh(data_file("assignment", name))


@settings(deadline=None, max_examples=20)
@given(st.integers(0, 2**31 - 1), st.integers(0, 10), st.integers(0, 5))
def test_clean_undoes_duplication_and_relabelling(seed, n_duplicates, n_unused):
    # Shuffle an icosphere, append reoriented copies of some faces and unused vertices:
    # cleaning returns a mesh with the original faces and geometry, just relabelled.
    rng = np.random.default_rng(seed)
    v, f = icosphere(1)
    perm = rng.permutation(len(v) + n_unused)
    v_big = np.zeros((len(v) + n_unused, 3))
    v_big[perm[: len(v)]] = v
    faces = perm[f]
    copies = faces[rng.choice(len(f), n_duplicates)][:, ::-1]
    v2, f2, vertex_map, report = clean_quietly(v_big, np.r_[faces, copies], make_manifold=True)
    assert report.duplicated_faces == n_duplicates and report.unreferenced_vertices == n_unused
    np.testing.assert_array_equal(vertex_map[f2], faces)
    assert is_manifold(f2) and is_watertight(f2)


def test_find_defects_counts_and_summary_by_hand():
    # Pinched pair of tetrahedra (vertex 0), one duplicated and one degenerate face, one flipped
    # face on a square elsewhere, two unused vertices.
    tets = np.r_[TETRA_F, np.where(TETRA_F == 0, 0, TETRA_F + 3)]
    square = np.array([[7, 8, 9], [7, 10, 9]])  # second face runs 7 -> ... -> 9 like the first
    faces = np.r_[tets, tets[:1, ::-1], [[1, 1, 2]], square]
    v = np.random.default_rng(0).uniform(size=(13, 3))
    defects = find_defects(v, faces)
    assert defects.counts() == {
        "duplicated_faces": 1, "degenerate_faces": 1, "zero_area_faces": 0, "non_manifold_edges": 0,
        "non_manifold_vertices": 1, "misoriented_edges": 1, "unreferenced_vertices": 2,
    }
    np.testing.assert_array_equal(defects.non_manifold_vertices, [0])
    np.testing.assert_array_equal(defects.misoriented_edges, [[7, 9]])
    assert defects.summary() == (
        "1 duplicated face, 1 degenerate face (repeated vertex), 1 non-manifold vertex, "
        "1 inconsistently oriented edge, 2 unreferenced vertices"
    )
    assert not defects.is_clean
    assert find_defects(*icosphere(0)).summary() == "no defects"


@settings(deadline=None, max_examples=60)
@given(st.integers(3, 9), st.integers(1, 24), st.integers(0, 2**31 - 1))
def test_make_manifold_on_random_triangle_soups(n, m, seed):
    # Random faces on a few vertices: fins, bubbles, pinches, duplicates, degenerate faces of
    # every kind. The result must be manifold and still describe input faces.
    rng = np.random.default_rng(seed)
    faces = rng.integers(0, n, size=(m, 3))
    v = rng.standard_normal((n, 3))
    try:
        v2, f2, vertex_map, report = clean_quietly(v, faces, make_manifold=True)
    except ValueError as exc:
        assert "no face is left" in str(exc)
        return
    assert is_manifold(f2)
    np.testing.assert_array_equal(vertex_map[f2], faces[report.kept_faces])
    np.testing.assert_array_equal(v2, v[vertex_map])
    assert len(f2) + report.duplicated_faces + report.degenerate_faces + report.fin_faces == m


def _cleaned_both_ways(v, f, **kwargs):
    """clean_mesh alone, and given find_defects' findings on the same mesh (``defects=``)."""
    try:
        cold = clean_quietly(v, f, **kwargs)
    except ValueError as exc:
        cold = str(exc)
    defects = find_defects(v, f)
    try:
        warm = clean_quietly(v, f, defects=defects, **kwargs)
    except ValueError as exc:
        warm = str(exc)
    return cold, warm


def _assert_same_cleaning(cold, warm):
    assert type(cold) is type(warm)
    if isinstance(cold, str):
        assert cold == warm
        return
    for a, b in zip(cold[:3], warm[:3]):
        np.testing.assert_array_equal(a, b)
    assert cold[3].counts() == warm[3].counts()
    np.testing.assert_array_equal(cold[3].kept_faces, warm[3].kept_faces)


@settings(deadline=None, max_examples=80)
@given(st.integers(3, 9), st.integers(1, 24), st.integers(0, 2**31 - 1), st.booleans(),
       st.booleans())
def test_clean_after_find_defects_equals_clean_alone(n, m, seed, make_manifold, drop_zero_area):
    # clean_mesh reuses the defects find_defects (read_mesh) found on the same mesh
    rng = np.random.default_rng(seed)
    faces = rng.integers(0, n, size=(m, 3))
    v = rng.standard_normal((n, 3))
    v[rng.integers(0, n)] = v[0]  # a zero-area face now and then
    cold, warm = _cleaned_both_ways(v, faces, make_manifold=make_manifold,
                                    drop_zero_area=drop_zero_area)
    _assert_same_cleaning(cold, warm)


@pytest.mark.parametrize("name", ["man1.ply", "man2.ply"])
def test_clean_of_a_read_mesh_reuses_its_defects_and_equals_clean_alone(name):
    v, f = read_mesh_quietly(name)
    for make_manifold in (False, True):
        _assert_same_cleaning(*_cleaned_both_ways(v, f, make_manifold=make_manifold))


def test_defects_of_another_mesh_are_refused():
    v, f = icosphere(1)
    defects = find_defects(v, f)
    f2 = f.copy()
    f2[3, 1] = f2[3, 0]  # a degenerate face find_defects did not see
    with pytest.raises(ValueError, match="`defects`: its degenerate faces"):
        clean_quietly(v, f2, defects=defects)
    with pytest.raises(ValueError, match="`defects`: duplicated_faces holds indices outside"):
        clean_quietly(v[:12], f[:5] % 12, defects=find_defects(v, np.r_[f, f[:1]]))
    with pytest.raises(TypeError, match="`defects`: expected a MeshDefects"):
        clean_quietly(v, f, defects={"degenerate_faces": []})
    assert clean_quietly(v, f2)[3].degenerate_faces == 1


def test_clean_after_find_defects_splits_pinches_left_by_removed_fins():
    # no pinched vertex before the fins go, one after: the reused defects must not skip the split
    faces = np.array([[3, 3, 0], [2, 2, 2], [2, 0, 3], [3, 2, 4], [1, 2, 0], [0, 4, 3],
                      [0, 3, 1]])
    v = np.random.default_rng(305).standard_normal((5, 3))
    cold, warm = _cleaned_both_ways(v, faces, make_manifold=True)
    assert cold[3].fin_faces and cold[3].split_vertices
    _assert_same_cleaning(cold, warm)


def test_clean_right_after_read_mesh_does_not_search_again(tmp_path, monkeypatch):
    import meshgeo.cleaning as cleaning
    from meshgeo import write_mesh

    v, f = icosphere(3)
    path = write_mesh(tmp_path / "s.ply", v, f)
    v, f, defects = read_mesh(path, return_defects=True)

    def searched(*args, **kwargs):
        raise AssertionError("searched again")

    # degenerate_faces (one pass over the faces) is how `defects` is checked: it runs
    for name in ("_fin_faces", "_split_pinched_vertices", "duplicated_faces"):
        monkeypatch.setattr(cleaning, name, searched)
    v2, f2, vertex_map, report = clean_quietly(v, f, make_manifold=True, defects=defects)
    assert not report.changed and np.array_equal(f2, f) and np.array_equal(v2, v)
    with pytest.raises(AssertionError, match="searched again"):
        clean_quietly(v, f, make_manifold=True)  # no defects given: searched
