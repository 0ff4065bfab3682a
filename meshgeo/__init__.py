"""Triangle-mesh I/O, topology, measures, synthetic shapes and multidimensional scaling.

The ground floor of eikonal-geometry: it imports no other package of the project.
"""

from ._checks import MeshWarning, as_faces, as_mesh, as_vertices
from .measures import (
    angle_defects,
    barycentric_vertex_areas,
    corner_angles,
    edge_lengths,
    face_areas,
    face_normals,
    vertex_normals,
)
from .shapes import capsule, grid_mesh, icosphere, torus
from .topology import boundary_edges, edge_face_counts, edges, halfedges, vertex_adjacency

__all__ = [
    "MeshWarning",
    "angle_defects",
    "as_faces",
    "as_mesh",
    "as_vertices",
    "barycentric_vertex_areas",
    "boundary_edges",
    "capsule",
    "corner_angles",
    "edge_face_counts",
    "edge_lengths",
    "edges",
    "face_areas",
    "face_normals",
    "grid_mesh",
    "halfedges",
    "icosphere",
    "torus",
    "vertex_adjacency",
    "vertex_normals",
]
