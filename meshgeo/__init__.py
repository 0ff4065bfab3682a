"""Triangle-mesh I/O, topology, measures, synthetic shapes and multidimensional scaling.

The ground floor of eikonal-geometry: it imports no other package of the project.
"""

from . import intrinsic, tolerances
from ._checks import (
    MeshWarning,
    as_faces,
    as_mesh,
    as_vertex_field,
    as_vertex_indices,
    as_vertices,
    is_real_dtype,
)
from ._code_key import code_key
from .array_store import (
    atomic_write,
    bytes_digest,
    content_key,
    file_digest,
    load_arrays,
    new_digest,
    save_arrays,
)
from .cleaning import CleanReport, MeshDefects, clean_mesh, find_defects, zero_area_faces
from .intrinsic import (
    IntrinsicTriangulation,
    point_cloud_faces,
    point_cloud_normals,
    tufted_delaunay,
)
from .io import MeshFileError, read_mesh, write_mesh
from .mds import classical_mds, embedding_error, great_circle_distances, spherical_mds
from .measures import (
    angle_defects,
    barycentric_vertex_areas,
    corner_angles,
    edge_lengths,
    face_areas,
    face_normals,
    vertex_normals,
)
from .shapes import capsule, grid_mesh, icosphere, subdivide, torus
from .topology import (
    boundary_edges,
    connected_components,
    degenerate_faces,
    duplicated_faces,
    edge_face_counts,
    edges,
    halfedges,
    is_manifold,
    is_watertight,
    misoriented_edges,
    non_manifold_edges,
    non_manifold_vertices,
    unreferenced_vertices,
    vertex_adjacency,
)
from .work import Progress, as_cache_dir, available_cores, limited_threads, resolve_n_jobs

__all__ = [
    "angle_defects",
    "as_cache_dir",
    "as_faces",
    "as_mesh",
    "as_vertex_field",
    "as_vertex_indices",
    "as_vertices",
    "atomic_write",
    "available_cores",
    "barycentric_vertex_areas",
    "boundary_edges",
    "bytes_digest",
    "capsule",
    "classical_mds",
    "clean_mesh",
    "CleanReport",
    "code_key",
    "connected_components",
    "content_key",
    "corner_angles",
    "degenerate_faces",
    "duplicated_faces",
    "edge_face_counts",
    "edge_lengths",
    "edges",
    "embedding_error",
    "face_areas",
    "face_normals",
    "file_digest",
    "find_defects",
    "great_circle_distances",
    "grid_mesh",
    "halfedges",
    "intrinsic",
    "IntrinsicTriangulation",
    "icosphere",
    "is_manifold",
    "is_real_dtype",
    "is_watertight",
    "limited_threads",
    "load_arrays",
    "MeshDefects",
    "MeshFileError",
    "MeshWarning",
    "misoriented_edges",
    "new_digest",
    "point_cloud_faces",
    "point_cloud_normals",
    "non_manifold_edges",
    "non_manifold_vertices",
    "Progress",
    "read_mesh",
    "resolve_n_jobs",
    "save_arrays",
    "spherical_mds",
    "tolerances",
    "subdivide",
    "torus",
    "tufted_delaunay",
    "unreferenced_vertices",
    "vertex_adjacency",
    "vertex_normals",
    "write_mesh",
    "zero_area_faces",
]
