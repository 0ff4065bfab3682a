"""Fast marching: the weighted Eikonal equation on image grids and geodesics on triangle meshes."""

from .mesh import MeshMarcher, geodesic_distance

__all__ = []
__all__ += ["MeshMarcher", "geodesic_distance"]
