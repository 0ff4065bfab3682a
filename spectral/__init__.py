"""Spectral geometry: Laplace–Beltrami operators, their spectra and spectral shape descriptors.

Examples
--------
>>> import numpy as np
>>> from meshgeo import icosphere
>>> v, f = icosphere(3)
>>> evals, evecs = laplacian_spectrum(v, f, 4)  # the unit sphere: 0, then l(l+1) = 2 three times
>>> np.round(evals, 2)
array([0., 2., 2., 2.])
>>> heat_kernel_signature(evals, evecs, [0.1, 1.0]).shape  # one row a vertex, one column a time
(642, 2)
"""

from ._slicing import SlicingError
from .curvature import mean_curvature
from .descriptors import (
    band_limited,
    expspace,
    global_point_signature,
    heat_kernel_signature,
    shape_dna,
)
from .eigen import laplacian_spectrum, orient_eigenvectors, sparse_spectrum
from .operators import (
    LAPLACIAN_CLASSES,
    barycenter_vertex_mass_matrix,
    laplacian,
    scale_invariant_mass_matrix,
    voronoi_vertex_mass_matrix,
    weighted_adjacency,
)
from .point_cloud import point_cloud_laplacian, point_cloud_spectrum
from .robust import robust_laplacian

__all__ = [
    "LAPLACIAN_CLASSES",
    "SlicingError",
    "band_limited",
    "barycenter_vertex_mass_matrix",
    "expspace",
    "global_point_signature",
    "heat_kernel_signature",
    "laplacian",
    "laplacian_spectrum",
    "mean_curvature",
    "orient_eigenvectors",
    "point_cloud_laplacian",
    "point_cloud_spectrum",
    "robust_laplacian",
    "scale_invariant_mass_matrix",
    "shape_dna",
    "sparse_spectrum",
    "voronoi_vertex_mass_matrix",
    "weighted_adjacency",
]
