"""Fast marching: the weighted Eikonal equation on image grids and geodesics on triangle meshes.

The public names are imported lazily, on first access (PEP 562), so that ``fmm.travel_time``
does not pay for loading the mesh modules.
"""

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names' types for type checkers; at run time they load on first access
    from .exact import ExactGeodesics
    from .grid import travel_time
    from .intrinsic import IntrinsicMarcher
    from .mesh import (
        MeshMarcher,
        farthest_point_sampling,
        geodesic_distance,
        geodesic_matrix,
        trace_mesh_path,
    )
    from .paths import path_cost, path_length, trace_path
    from .point_cloud import PointCloudMarcher

#: public name -> submodule that defines it
_EXPORTS = {
    "travel_time": "grid",
    "ExactGeodesics": "exact",
    "IntrinsicMarcher": "intrinsic",
    "path_cost": "paths",
    "path_length": "paths",
    "trace_path": "paths",
    "MeshMarcher": "mesh",
    "farthest_point_sampling": "mesh",
    "geodesic_distance": "mesh",
    "geodesic_matrix": "mesh",
    "trace_mesh_path": "mesh",
    "PointCloudMarcher": "point_cloud",
    "verify_matrix": "_matrix_journal",
}

__all__ = ["ExactGeodesics", "IntrinsicMarcher", "MeshMarcher", "farthest_point_sampling",
           "geodesic_distance", "geodesic_matrix", "path_cost", "path_length", "PointCloudMarcher",
           "trace_mesh_path", "trace_path", "travel_time", "verify_matrix"]


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
