"""Finding and repairing the defects of real triangle meshes.

:func:`find_defects` lists what is wrong without changing anything; :func:`clean_mesh` removes
duplicated, degenerate and zero-area faces and unreferenced vertices, and with
``make_manifold=True`` also cuts fins off non-manifold edges and splits pinched vertices, so that
:func:`meshgeo.is_manifold` holds afterwards. Both say what they found or removed.
"""

import warnings
from dataclasses import dataclass, field

import numpy as np

from ._checks import MeshWarning, as_mesh
from .topology import (
    _corner_fans,
    degenerate_faces,
    duplicated_faces,
    edge_face_counts,
    non_manifold_edges,
    non_manifold_vertices,
    unreferenced_vertices,
)

ZERO_AREA_RTOL = 1e-12
"""A face is zero-area when ``2 * area <= ZERO_AREA_RTOL * (longest edge)**2``.

That is, its height is below ``1e-12`` of its longest edge: far above the rounding error of the
cross product (about ``1e-16``) and far below anything a mesh file stores on purpose (float32
coordinates carry 7 digits). A face whose three vertices coincide has area 0 and counts too.
"""


def zero_area_faces(vertices, faces):
    """Indices of faces with distinct vertex indices but (numerically) zero area, ``(z,)`` int64.

    The rule is ``2 * area <= ZERO_AREA_RTOL * (longest edge)**2`` with ``ZERO_AREA_RTOL = 1e-12``;
    faces with a repeated index are *degenerate* (:func:`meshgeo.degenerate_faces`), not listed here.
    """
    v, f = as_mesh(vertices, faces)
    p = v[f]
    twice_area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    longest_sq = np.max(np.sum((p - np.roll(p, 1, axis=1)) ** 2, axis=2), axis=1)
    proper = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    return np.flatnonzero(proper & (twice_area <= ZERO_AREA_RTOL * longest_sq))



@dataclass(frozen=True)
class MeshDefects:
    """What :func:`find_defects` found; every field is an ascending int64 index array.

    Attributes
    ----------
    duplicated_faces : (d,) faces on the same vertex set as an earlier face.
    degenerate_faces : (g,) faces with a repeated vertex index.
    zero_area_faces : (z,) faces with distinct indices but zero area (``ZERO_AREA_RTOL``).
    non_manifold_edges : (e, 2) edges (sorted pairs) in three or more distinct faces.
    non_manifold_vertices : (p,) vertices whose faces form several fans (pinch points).
    unreferenced_vertices : (u,) vertices used by no face.
    """

    duplicated_faces: np.ndarray
    degenerate_faces: np.ndarray
    zero_area_faces: np.ndarray
    non_manifold_edges: np.ndarray
    non_manifold_vertices: np.ndarray
    unreferenced_vertices: np.ndarray

    def counts(self):
        """``{defect name: count}`` for every field, in the field order."""
        return {name: int(len(getattr(self, name))) for name in self.__dataclass_fields__}

    @property
    def is_clean(self):
        """True when no defect of any kind was found."""
        return not any(self.counts().values())

    def summary(self):
        """One line naming the non-zero counts, e.g. ``'5 duplicated faces, 1 unreferenced vertex'``."""
        words = {
            "duplicated_faces": "duplicated face",
            "degenerate_faces": "degenerate face (repeated vertex)",
            "zero_area_faces": "zero-area face",
            "non_manifold_edges": "non-manifold edge",
            "non_manifold_vertices": "non-manifold vertex",
            "unreferenced_vertices": "unreferenced vertex",
        }
        parts = []
        for name, count in self.counts().items():
            if count:
                word = words[name]
                if count != 1:
                    head, _, tail = word.partition(" (")
                    head = head[:-2] + "ices" if head.endswith("vertex") else head + "s"
                    word = head + (f" ({tail}" if tail else "")
                parts.append(f"{count} {word}")
        return ", ".join(parts) if parts else "no defects"


def find_defects(vertices, faces):
    """List the defects of a triangle mesh without changing it.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array

    Returns
    -------
    defects : MeshDefects
        Duplicated, degenerate and zero-area faces, non-manifold edges and vertices, unreferenced
        vertices. Non-manifold edges and vertices are judged on the faces left after dropping
        duplicated and degenerate ones, so each problem is counted under one name.
    """
    v, f = as_mesh(vertices, faces)
    duplicated = duplicated_faces(f)
    degenerate = degenerate_faces(f)
    proper = np.delete(f, np.union1d(duplicated, degenerate), axis=0)
    if len(proper):
        nm_edges = non_manifold_edges(proper)
        nm_vertices = non_manifold_vertices(proper)
    else:
        nm_edges, nm_vertices = np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    return MeshDefects(
        duplicated_faces=duplicated,
        degenerate_faces=degenerate,
        zero_area_faces=zero_area_faces(v, f),
        non_manifold_edges=nm_edges,
        non_manifold_vertices=nm_vertices,
        unreferenced_vertices=unreferenced_vertices(f, len(v)),
    )
