"""Metric quantities and the shared input checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from meshgeo import (
    angle_defects,
    as_vertex_field,
    as_vertex_indices,
    as_vertices,
    barycentric_vertex_areas,
    capsule,
    corner_angles,
    edge_lengths,
    face_areas,
    face_normals,
    grid_mesh,
    icosphere,
    read_mesh,
    torus,
    vertex_normals,
)
from meshgeo.measures import _face_cross
from tests.conftest import data_file

# Right triangle with legs 3 and 4 in the xy-plane, counter-clockwise.
RIGHT_V = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
RIGHT_F = np.array([[0, 1, 2]])
TETRA_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
SQUARE_V = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def test_one_triangle_by_hand():
    np.testing.assert_allclose(edge_lengths(RIGHT_V, RIGHT_F), [[5.0, 4.0, 3.0]])
    np.testing.assert_allclose(face_areas(RIGHT_V, RIGHT_F), [6.0])
    np.testing.assert_allclose(face_normals(RIGHT_V, RIGHT_F), [[0, 0, 1.0]])
    np.testing.assert_allclose(vertex_normals(RIGHT_V, RIGHT_F), np.tile([0, 0, 1.0], (3, 1)))
    angles = corner_angles(RIGHT_V, RIGHT_F)
    np.testing.assert_allclose(angles, [[np.pi / 2, np.arctan2(4, 3), np.arctan2(3, 4)]])
    np.testing.assert_allclose(barycentric_vertex_areas(RIGHT_V, RIGHT_F), [2.0, 2.0, 2.0])
    # Every vertex is on the boundary: defect π − θ, summing to 2π (χ = 1).
    np.testing.assert_allclose(angle_defects(RIGHT_V, RIGHT_F), np.pi - angles[0])


def test_tetrahedron_by_hand():
    areas = face_areas(TETRA_V, TETRA_F)
    np.testing.assert_allclose(np.sort(areas), [0.5, 0.5, 0.5, np.sqrt(3) / 2])
    # Outward: each face normal points away from the centroid.
    centroid = TETRA_V.mean(axis=0)
    to_face = TETRA_V[TETRA_F].mean(axis=1) - centroid
    assert np.all(np.einsum("ij,ij->i", face_normals(TETRA_V, TETRA_F), to_face) > 0)
    # Corner 0 sees three right angles: defect 2π − 3π/2 = π/2.
    defects = angle_defects(TETRA_V, TETRA_F)
    assert defects[0] == pytest.approx(np.pi / 2)
    assert defects.sum() == pytest.approx(4 * np.pi)
    np.testing.assert_allclose(vertex_normals(TETRA_V, TETRA_F)[0], -np.ones(3) / np.sqrt(3))


def test_square_interior_edge_and_unreferenced_vertex():
    v = np.r_[SQUARE_V, [[5.0, 5.0, 5.0]]]  # vertex 4 in no face
    np.testing.assert_allclose(barycentric_vertex_areas(v, SQUARE_F),
                               [1 / 3, 1 / 6, 1 / 3, 1 / 6, 0])
    np.testing.assert_allclose(angle_defects(v, SQUARE_F), [np.pi / 2] * 4 + [0.0])
    np.testing.assert_array_equal(vertex_normals(v, SQUARE_F)[4], 0.0)


def test_zero_area_face_gives_zero_normal_not_nan():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    f = np.array([[0, 1, 2]])
    assert face_areas(v, f)[0] == 0.0
    np.testing.assert_array_equal(face_normals(v, f), 0.0)
    angles = corner_angles(v, f)
    assert np.isfinite(angles).all()
    np.testing.assert_allclose(np.sort(angles[0]), [0, 0, np.pi], atol=1e-15)


# Float64 sums of a few thousand angles: error ~1e-13; 1e-9 leaves room without hiding a bug.
@pytest.mark.parametrize(
    ("mesh", "chi"),
    [
        (icosphere(3), 2), (torus(3.0, 1.0, 30, 15), 0), (capsule(1.0, 2.0), 2),
        (grid_mesh(7, jitter=0.2, seed=1), 1),
    ],
    ids=["icosphere", "torus", "capsule", "grid"],
)
def test_gauss_bonnet_and_area_partition(mesh, chi):
    v, f = mesh
    assert abs(angle_defects(v, f).sum() - 2 * np.pi * chi) < 1e-9
    np.testing.assert_allclose(barycentric_vertex_areas(v, f).sum(), face_areas(v, f).sum(),
                               rtol=1e-13)


def test_vertex_normals_outward_on_icosphere():
    v, f = icosphere(3)
    n = vertex_normals(v, f)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-14)
    # Area-weighted normals on a sphere deviate from the radial direction by O(h²).
    assert np.einsum("ij,ij->i", n, v).min() > 0.999


rigid = st.tuples(
    st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi), st.floats(-np.pi, np.pi),
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
)


@settings(deadline=None, max_examples=25)
@given(rigid)
def test_intrinsic_measures_invariant_under_rigid_motion(motion):
    *angles, shift = motion
    v, f = torus(2.0, 0.7, 10, 7)
    rotation = Rotation.from_euler("xyz", angles).as_matrix()
    moved = v @ rotation.T + shift
    # Rounding in a rotation of coordinates of size ~10: about 1e-14 absolute.
    np.testing.assert_allclose(edge_lengths(moved, f), edge_lengths(v, f), atol=1e-12)
    np.testing.assert_allclose(face_areas(moved, f), face_areas(v, f), atol=1e-12)
    np.testing.assert_allclose(angle_defects(moved, f), angle_defects(v, f), atol=1e-11)
    np.testing.assert_allclose(face_normals(moved, f), face_normals(v, f) @ rotation.T, atol=1e-11)


@pytest.mark.parametrize(
    ("vertices", "error", "match"),
    [
        (np.zeros((3, 2)), ValueError, r"`vertices` must have shape \(n, 3\); got shape \(3, 2\)"),
        (np.zeros((0, 3)), ValueError, "`vertices` is empty"),
        (np.array([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]), ValueError, "found 1 vertices with NaN"),
        (np.array([["a", "b", "c"]]), TypeError, "`vertices` must be a real array"),
    ],
)
def test_vertex_errors(vertices, error, match):
    with pytest.raises(error, match=match):
        face_areas(vertices, RIGHT_F)


@pytest.mark.parametrize(
    ("faces", "error", "match"),
    [
        (np.array([[0, 1, 3]]), ValueError,
         r"`faces` must index vertices 0..2; found indices in \[0, 3\]"),
        (np.array([[-1, 1, 2]]), ValueError, r"found indices in \[-1, 2\]"),
        (np.array([[0.0, 1.0, 2.0]]), TypeError, r"use faces.astype\(int\)"),
        (np.array([[0.5, 1.0, 2.0]]), TypeError, "`faces` must be an integer array"),
        (np.array([[True, False, True]]), TypeError, "`faces` must be an integer array"),
        (np.zeros((0, 3), dtype=int), ValueError, "`faces` is empty"),
        (np.array([0, 1, 2]), ValueError, r"`faces` must have shape \(m, 3\)"),
    ],
)
def test_face_errors(faces, error, match):
    with pytest.raises(error, match=match):
        edge_lengths(RIGHT_V, faces)


def test_as_vertices_coerces_integers():
    out = as_vertices(np.array([[0, 1, 2]], dtype=np.int32))
    assert out.dtype == np.float64 and out.flags.c_contiguous


def test_vertex_field_and_indices_checks():
    np.testing.assert_array_equal(as_vertex_field([1, 2, 3], 3, "cost", positive=True),
                                  [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"`cost` must have shape \(3,\)"):
        as_vertex_field([1, 2], 3, "cost")
    with pytest.raises(ValueError, match="`cost` contains 1 NaN values"):
        as_vertex_field([1, np.nan, 3], 3, "cost")
    with pytest.raises(ValueError, match="`cost` must be > 0 and finite everywhere"):
        as_vertex_field([1, 0, 3], 3, "cost", positive=True)
    with pytest.raises(TypeError, match="`cost` must be a real array"):
        as_vertex_field(["a", "b", "c"], 3, "cost")
    np.testing.assert_array_equal(as_vertex_indices(2, 3), [2])
    with pytest.raises(ValueError, match=r"`sources` must be in 0..2; found indices in \[0, 3\]"):
        as_vertex_indices([0, 3], 3)
    with pytest.raises(ValueError, match="`sources` is empty"):
        as_vertex_indices([], 3)
    with pytest.raises(TypeError, match="`sources` must be integer vertex indices"):
        as_vertex_indices([0.0], 3)
    with pytest.raises(ValueError, match="`sources` must be an index or a 1-D array"):
        as_vertex_indices([[0]], 3)


# ------------------------------------------------------------------------------ extreme scales
@pytest.mark.parametrize("scale", [1e-150, 1e-100, 1e100, 1e150, 2.0**500])
def test_measures_scale_over_the_float64_range(scale):
    # at 1e150 the areas were inf (squares in the norm overflowed), at 1e-150 zero
    v, f = icosphere(1)
    np.testing.assert_allclose(edge_lengths(v * scale, f), scale * edge_lengths(v, f), rtol=1e-14)
    np.testing.assert_allclose(face_areas(v * scale, f), scale**2 * face_areas(v, f), rtol=1e-14)
    np.testing.assert_allclose(barycentric_vertex_areas(v * scale, f),
                               scale**2 * barycentric_vertex_areas(v, f), rtol=1e-14)


@pytest.mark.parametrize("scale", [1e-200, 1e-150, 1e150, 1e200, 1e300])
def test_scale_free_measures_at_any_scale(scale):
    # at 1e200 normals were zero, angle defects NaN; at 1e-200 the angles were wrong
    v, f = icosphere(1)
    np.testing.assert_allclose(face_normals(v * scale, f), face_normals(v, f), atol=1e-14)
    np.testing.assert_allclose(vertex_normals(v * scale, f), vertex_normals(v, f), atol=1e-14)
    np.testing.assert_allclose(corner_angles(v * scale, f), corner_angles(v, f), atol=1e-14)
    np.testing.assert_allclose(angle_defects(v * scale, f), angle_defects(v, f), atol=1e-13)
    np.testing.assert_allclose(edge_lengths(v * scale, f), scale * edge_lengths(v, f), rtol=1e-14)


@pytest.mark.parametrize(
    ("scale", "match"),
    [(1e200, r"face areas exceed the float64 range \(up to about 2\*\*13\d\d\); rescale"),
     (1e-200, r"face areas fall below the float64 range \(about 2\*\*-13\d\d\); rescale")],
)
def test_areas_beyond_float64_raise_instead_of_inf_or_zero(scale, match):
    v, f = icosphere(1)
    with pytest.raises(ValueError, match=match):
        face_areas(v * scale, f)
    with pytest.raises(ValueError, match=match):
        barycentric_vertex_areas(v * scale, f)


def _old_vertex_normal_sums(v, f):
    """The former ``vertex_normals`` sum: np.cross per face, np.add.at per corner."""
    p = v[f]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    summed = np.zeros_like(v)
    for corner in range(3):
        np.add.at(summed, f[:, corner], cross)
    return cross, summed


def _assert_matches_old(v, f):
    cross, summed = _old_vertex_normal_sums(v, f)
    scale = np.abs(cross).max(initial=0.0)
    np.testing.assert_allclose(_face_cross(v, f), cross, rtol=0, atol=1e-12 * scale)
    norm = np.linalg.norm(summed, axis=1, keepdims=True)
    old = np.divide(summed, norm, out=np.zeros_like(summed), where=norm > 0)
    np.testing.assert_allclose(vertex_normals(v, f), old, rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.integers(1, 80))
def test_vertex_normals_match_add_at_on_random_meshes(seed, n, m):
    """The bincount sums (in np.add.at's corner order) equal the former np.add.at sums up to
    rounding, on random faces with repeated vertices, unused vertices and degenerate faces."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(-1.0, 1.0, (n, 3))
    f = rng.integers(0, n, (m, 3))
    _assert_matches_old(v, f)


def test_vertex_normals_match_add_at_on_faust():
    v, f = read_mesh(data_file("faust", "tr_reg_000.off"))
    _assert_matches_old(v, np.asarray(f, np.int64))
