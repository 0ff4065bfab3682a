"""Fast marching: the weighted Eikonal equation on image grids and geodesics on triangle meshes."""

__all__ = []
