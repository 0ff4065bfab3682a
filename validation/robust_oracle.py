"""robust-laplacian and potpourri3d adapters: the references of the robust Laplacian and of
point-cloud geodesics.

Both are test extras (``pip install -e .[test]``), never dependencies of the library; each is
imported only inside the adapter that calls it, so the package imports without them.
:func:`available` says which are installed, for a caller that states what it could not compare.

- ``robust_laplacian.mesh_laplacian(V, F)`` / ``point_cloud_laplacian(P, n_neighbors=)`` return
  ``(L, M)`` in our sign convention (L positive semi-definite, M the lumped mass), as CSR here.
- ``potpourri3d.PointCloudHeatSolver(P).compute_distance(i)``: the heat method on the cloud's own
  robust Laplacian.
"""

import importlib.util

import numpy as np
import scipy.sparse as sp

#: import name -> package name of each reference
PACKAGES = {"robust_laplacian": "robust-laplacian", "potpourri3d": "potpourri3d"}


def available():
    """``{import name: importable?}`` for the references of :data:`PACKAGES`."""
    return {name: importlib.util.find_spec(name) is not None for name in PACKAGES}


def _points(array):
    return np.ascontiguousarray(array, dtype=np.float64)


def reference_mesh_laplacian(vertices, faces):
    """robust-laplacian's ``mesh_laplacian``: ``(L, M)`` as CSR."""
    import robust_laplacian  # a test extra: imported only where it is used

    L, M = robust_laplacian.mesh_laplacian(_points(vertices),
                                           np.ascontiguousarray(faces, dtype=np.int64))
    return sp.csr_matrix(L), sp.csr_matrix(M)


def reference_cloud_laplacian(points, n_neighbors=30):
    """robust-laplacian's ``point_cloud_laplacian``: ``(L, M)`` as CSR."""
    import robust_laplacian  # a test extra: imported only where it is used

    L, M = robust_laplacian.point_cloud_laplacian(_points(points), n_neighbors=int(n_neighbors))
    return sp.csr_matrix(L), sp.csr_matrix(M)


def reference_cloud_heat_solver(points):
    """potpourri3d's ``PointCloudHeatSolver`` on ``points`` (its ``compute_distance(i)`` gives the
    heat-method distance from point ``i``)."""
    import potpourri3d  # a test extra: imported only where it is used

    return potpourri3d.PointCloudHeatSolver(_points(points))
