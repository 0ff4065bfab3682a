"""Synthetic shapes: counts, closure, orientation, exact geometry and Gauss–Bonnet."""

import numpy as np
import pytest

from meshgeo import (
    angle_defects,
    edge_face_counts,
    edges,
    face_areas,
    face_normals,
    is_manifold,
    is_watertight,
)
from meshgeo.shapes import capsule, grid_mesh, icosphere, subdivide, torus


def euler_characteristic(v, f):
    return len(v) - len(edge_face_counts(f)[0]) + len(f)


def assert_closed_manifold(v, f):
    _, counts = edge_face_counts(f)
    assert np.all(counts == 2), "every edge of a closed manifold mesh has exactly two faces"
    assert np.array_equal(np.unique(f), np.arange(len(v))), "no unreferenced vertices"
    assert np.all(face_areas(v, f) > 0)
    assert len(np.unique(np.sort(f, axis=1), axis=0)) == len(f), "no duplicated faces"


def assert_consistently_oriented(f):
    # Each directed edge appears once: neighbours traverse their shared edge in opposite directions.
    directed = f[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    assert len(np.unique(directed, axis=0)) == len(directed)


# Float64 rounding over a few hundred angles: sums accurate to ~1e-12 relative; 1e-9 is generous.
GAUSS_BONNET_TOL = 1e-9


@pytest.mark.parametrize("level", [0, 1, 2, 3])
def test_icosphere_counts_radius_orientation(level):
    v, f = icosphere(level, radius=2.5)
    assert v.shape == (10 * 4**level + 2, 3) and f.shape == (20 * 4**level, 3)
    assert v.dtype == np.float64 and f.dtype == np.int64
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 2.5, rtol=1e-14)
    assert_closed_manifold(v, f)
    assert_consistently_oriented(f)
    centroids = v[f].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", face_normals(v, f), centroids) > 0), "normals point outward"
    assert euler_characteristic(v, f) == 2
    assert abs(angle_defects(v, f).sum() - 4 * np.pi) < GAUSS_BONNET_TOL


def test_icosphere_area_converges_to_sphere():
    # Inscribed polyhedron: area error O(h^2), so it shrinks about 4x per level.
    errors = [4 * np.pi - face_areas(*icosphere(level)).sum() for level in (2, 3, 4)]
    assert all(e > 0 for e in errors)
    assert 3.5 < errors[0] / errors[1] < 4.5 and 3.5 < errors[1] / errors[2] < 4.5


def test_icosphere_level0_is_regular():
    v, f = icosphere(0)
    sides = np.linalg.norm(v[f] - v[np.roll(f, 1, axis=1)], axis=2)
    # Icosahedron inscribed in the unit sphere: edge a = 4 / sqrt(10 + 2 sqrt 5).
    np.testing.assert_allclose(sides, 4 / np.sqrt(10 + 2 * np.sqrt(5)), rtol=1e-14)


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        ((-1,), ValueError, "`level` must be >= 0"),
        ((10,), ValueError, "`level` must be <= 9"),
        ((1.5,), TypeError, "`level` must be an integer"),
        ((True,), TypeError, "`level` must be an integer"),
        ((1, 0.0), ValueError, "`radius` must be > 0"),
        ((1, np.inf), ValueError, "`radius` must be > 0 and finite"),
        ((1, "2"), TypeError, "`radius` must be a real number"),
    ],
)
def test_icosphere_errors(args, error, match):
    with pytest.raises(error, match=match):
        icosphere(*args)


def test_grid_mesh_hand_case():
    v, f = grid_mesh(2, 3, size=(2.0, 1.0))
    np.testing.assert_array_equal(
        v, [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]]
    )
    np.testing.assert_array_equal(np.sort(f, axis=1), [[0, 1, 4], [1, 2, 5], [0, 3, 4], [1, 4, 5]])
    np.testing.assert_allclose(face_normals(v, f), np.tile([0.0, 0.0, 1.0], (4, 1)))


@pytest.mark.parametrize("jitter", [0.0, 0.1, 0.249])
def test_grid_mesh_jitter_keeps_boundary_and_orientation(jitter):
    n_rows, n_cols, width, height = 9, 13, 3.0, 2.0
    v, f = grid_mesh(n_rows, n_cols, size=(width, height), jitter=jitter, seed=3)
    dx, dy = width / (n_cols - 1), height / (n_rows - 1)
    assert f.shape == (2 * (n_rows - 1) * (n_cols - 1), 3)
    assert np.all(v[:, 2] == 0)
    # Flat, counter-clockwise: twice the signed area is the z of the cross product.
    p = v[f]
    signed = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2] / 2
    assert signed.min() >= (1 - 4 * jitter) * dx * dy / 2 * (1 - 1e-12)
    np.testing.assert_allclose(signed.sum(), width * height, rtol=1e-12)  # tiles the rectangle
    start = np.stack(np.meshgrid(np.arange(n_cols) * dx, np.arange(n_rows) * dy), -1).reshape(-1, 2)
    shift = np.abs(v[:, :2] - start)
    assert np.all(shift[:, 0] <= jitter * dx * (1 + 1e-12) + 1e-15)
    assert np.all(shift[:, 1] <= jitter * dy * (1 + 1e-12) + 1e-15)
    on_boundary = ((start[:, 0] == 0) | (start[:, 1] == 0) | np.isclose(start[:, 0], width)
                   | np.isclose(start[:, 1], height))
    assert np.all(shift[on_boundary] < 1e-15)
    if jitter > 0:
        assert shift[~on_boundary].max() > jitter * min(dx, dy) / 2  # it did move


def test_grid_mesh_seed_reproducible_and_defaults():
    a = grid_mesh(6, jitter=0.2, seed=7)
    b = grid_mesh(6, jitter=0.2, seed=np.random.default_rng(7))
    np.testing.assert_array_equal(a[0], b[0])
    v, f = grid_mesh(4)
    assert v.shape == (16, 3) and v[:, :2].max() == 1.0
    assert abs(angle_defects(v, f).sum() - 2 * np.pi) < GAUSS_BONNET_TOL  # disk: χ = 1


@pytest.mark.parametrize(
    ("args", "kwargs", "error", "match"),
    [
        ((1,), {}, ValueError, "`n_rows` must be >= 2"),
        ((3, 1), {}, ValueError, "`n_cols` must be >= 2"),
        ((3.0,), {}, TypeError, "`n_rows` must be an integer"),
        ((3,), {"size": -1.0}, ValueError, "`size` must be > 0"),
        ((3,), {"size": (1.0, 2.0, 3.0)}, ValueError,
         r"`size` must be a number or \(width, height\)"),
        ((3,), {"size": (1.0, 0.0)}, ValueError, r"`size\[1\] \(height\)` must be > 0"),
        ((3,), {"jitter": 0.25}, ValueError, r"`jitter` must be in \[0, 0.25\)"),
        ((3,), {"jitter": -0.1}, ValueError, r"`jitter` must be in \[0, 0.25\)"),
        ((3,), {"jitter": "x"}, TypeError, "`jitter` must be a real number"),
    ],
)
def test_grid_mesh_errors(args, kwargs, error, match):
    with pytest.raises(error, match=match):
        grid_mesh(*args, **kwargs)


def test_capsule_hand_counts_and_geometry():
    radius, length = 1.5, 2.0
    v, f = capsule(radius, length, n_around=8, n_along=2, n_cap=2)
    rings = 2 * 2 + 2 - 1
    assert v.shape == (2 + 8 * rings, 3) and f.shape == (2 * 8 * rings, 3)
    assert_closed_manifold(v, f)
    assert_consistently_oriented(f)
    np.testing.assert_allclose(v[[0, -1], 2], [-(length / 2 + radius), length / 2 + radius])
    # Every vertex lies on the exact surface: distance to the axis segment equals the radius.
    z_clamped = np.clip(v[:, 2], -length / 2, length / 2)
    distance = np.hypot(np.hypot(v[:, 0], v[:, 1]), v[:, 2] - z_clamped)
    np.testing.assert_allclose(distance, radius, rtol=1e-14)


def test_capsule_closed_outward_and_gauss_bonnet():
    v, f = capsule(1.0, 3.0, n_around=24)
    assert_closed_manifold(v, f)
    assert_consistently_oriented(f)
    centroids = v[f].mean(axis=1)  # convex and centred at 0: outward means away from the origin
    assert np.all(np.einsum("ij,ij->i", face_normals(v, f), centroids) > 0)
    assert euler_characteristic(v, f) == 2
    assert abs(angle_defects(v, f).sum() - 4 * np.pi) < GAUSS_BONNET_TOL
    exact = 4 * np.pi + 2 * np.pi * 3.0
    # Inscribed in the exact surface, area error O((2π/24)²) ≈ 7 % at most, relatively.
    area = face_areas(v, f).sum()
    assert exact * (1 - (2 * np.pi / 24) ** 2) < area < exact


@pytest.mark.parametrize(
    ("args", "kwargs", "error", "match"),
    [
        ((0.0, 1.0), {}, ValueError, "`radius` must be > 0"),
        ((1.0, 0.0), {}, ValueError, "`length` must be > 0"),
        ((1.0, 1.0), {"n_around": 2}, ValueError, "`n_around` must be >= 3"),
        ((1.0, 1.0), {"n_along": 0}, ValueError, "`n_along` must be >= 1"),
        ((1.0, 1.0), {"n_cap": 1}, ValueError, "`n_cap` must be >= 2"),
    ],
)
def test_capsule_errors(args, kwargs, error, match):
    with pytest.raises(error, match=match):
        capsule(*args, **kwargs)


def test_torus_counts_orientation_and_gauss_bonnet():
    major, minor = 2.0, 0.5
    v, f = torus(major, minor, 16, 10)
    assert v.shape == (160, 3) and f.shape == (320, 3)
    assert_closed_manifold(v, f)
    assert_consistently_oriented(f)
    assert euler_characteristic(v, f) == 0
    assert abs(angle_defects(v, f).sum()) < GAUSS_BONNET_TOL
    # Outward: the normal points away from the nearest point of the centre circle.
    c = v[f].mean(axis=1)
    core = major * c[:, :2] / np.linalg.norm(c[:, :2], axis=1, keepdims=True)
    away = c - np.column_stack([core, np.zeros(len(c))])
    assert np.all(np.einsum("ij,ij->i", face_normals(v, f), away) > 0)
    # Vertices on the exact surface: (sqrt(x² + y²) - R)² + z² = r².
    np.testing.assert_allclose(np.hypot(np.hypot(v[:, 0], v[:, 1]) - major, v[:, 2]), minor)


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        ((1.0, 1.0), ValueError, "`minor` must be < `major`"),
        ((1.0, -0.5), ValueError, "`minor` must be > 0"),
        ((2.0, 0.5, 2, 8), ValueError, "`n_major` must be >= 3"),
        ((2.0, 0.5, 8, 2), ValueError, "`n_minor` must be >= 3"),
    ],
)
def test_torus_errors(args, error, match):
    with pytest.raises(error, match=match):
        torus(*args)


def test_subdivide_keeps_the_surface_and_counts():
    v, f = torus(3.0, 1.0, 12, 8)
    sv, sf = subdivide(v, f, times=2)
    n_edges = len(edges(f))
    assert len(sf) == 16 * len(f)
    assert len(sv) == len(v) + n_edges + len(edges(subdivide(v, f)[1]))
    np.testing.assert_array_equal(sv[: len(v)], v)  # old vertices first, unmoved
    np.testing.assert_allclose(face_areas(sv, sf).sum(), face_areas(v, f).sum(), rtol=1e-13)
    assert is_watertight(sf) and is_manifold(sf)
    assert subdivide(v, f, times=0)[1].shape == f.shape


@pytest.mark.parametrize("times, error", [(-1, ValueError), (7, ValueError), (1.5, TypeError)])
def test_subdivide_refuses_bad_times(times, error):
    with pytest.raises(error, match="`times`"):
        subdivide(*icosphere(0), times=times)
