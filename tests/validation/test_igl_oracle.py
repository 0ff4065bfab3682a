"""Our Laplacians and mass matrices against libigl: equal to 1e-12 relative."""

import warnings

import numpy as np
import pytest

from meshgeo import MeshWarning, clean_mesh, read_mesh
from spectral import (
    barycenter_vertex_mass_matrix,
    laplacian,
    voronoi_vertex_mass_matrix,
    weighted_adjacency,
)
from tests.conftest import data_file, require_oracle
from validation.igl_oracle import (
    igl_cotmatrix,
    igl_laplacian,
    igl_mass_matrix,
    igl_weighted_adjacency,
    relative_difference,
)

# Both sides evaluate the same closed formulas in float64 (libigl's squared-length cotangents and
# Kahan areas); rounding differences are a few ulps, so 1e-12 leaves three orders of margin.
RTOL = 1e-12


def _random_mesh(rng, n=60, m=120):
    v = rng.standard_normal((n, 3))
    f = rng.integers(0, n, size=(m, 3))
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)  # the soup has unreferenced vertices
        v, f, _ = clean_mesh(v, f)
    return v, f


def _meshes(rng):
    yield "faust_000", read_mesh(data_file("faust", "tr_reg_000.off"))
    yield "faust_042", read_mesh(data_file("faust", "tr_reg_042.off"))
    for name in ("man1.ply", "man2.ply"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MeshWarning)  # their known defects, reported by meshgeo
            raw = read_mesh(data_file("assignment", name))
            # duplicates dropped, non-manifold edges kept (every face's cotangent is summed, as
            # libigl does), then also made manifold
            kept = clean_mesh(*raw, drop_zero_area=True)[:2]
            manifold = clean_mesh(*raw, drop_zero_area=True, make_manifold=True)[:2]
        yield name, kept
        yield name + " manifold", manifold
    for _ in range(3):
        yield "random", _random_mesh(rng)


def test_operators_equal_libigl(rng):
    require_oracle("igl")
    for name, (v, f) in _meshes(rng):
        assert relative_difference(laplacian(v, f), igl_laplacian(v, f)) <= RTOL, name
        assert relative_difference(weighted_adjacency(v, f), igl_weighted_adjacency(v, f)) <= RTOL
        assert relative_difference(
            barycenter_vertex_mass_matrix(v, f), igl_mass_matrix(v, f, "barycentric")
        ) <= RTOL, name
        assert relative_difference(
            voronoi_vertex_mass_matrix(v, f), igl_mass_matrix(v, f, "voronoi")
        ) <= RTOL, name


def test_adapter_conventions(rng):
    require_oracle("igl")
    v, f = _random_mesh(rng)
    cot = igl_cotmatrix(v, f)
    assert (cot.diagonal() <= 0).all()  # libigl's sign: negative semi-definite
    assert np.allclose((igl_laplacian(v, f) + cot).data, 0)
    assert igl_weighted_adjacency(v, f).diagonal().max() == 0
    with pytest.raises(ValueError, match="kind"):
        igl_mass_matrix(v, f, "lumped")
    with pytest.raises(ValueError, match="shapes differ"):
        relative_difference(cot, cot[:3, :3])
