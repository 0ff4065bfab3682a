"""Fast marching: the weighted Eikonal equation on image grids and geodesics on triangle meshes."""

from .geodesic_matrix import geodesic_matrix
from .grid import travel_time
from .paths import path_cost, path_length, trace_path
from .mesh import MeshMarcher, geodesic_distance
from .mesh_paths import trace_mesh_path
from .sampling import farthest_point_sampling

__all__ = []
__all__ += ["MeshMarcher", "farthest_point_sampling", "geodesic_distance", "geodesic_matrix", "trace_mesh_path"]
__all__ += ["path_cost", "path_length", "trace_path", "travel_time"]
