"""Metric quantities of a triangle mesh: lengths, areas, normals, angles, defects.

All functions take ``vertices`` (n, 3) float64 and ``faces`` (m, 3) int, and never return NaN:
zero-area faces get zero normals and zero angles are reported as such.

Scale. Every function works on the vertices scaled by a power of two (exactly) to coordinates
below 1 and scales lengths and areas back, so any coordinates whose lengths and areas are float64
numbers are measured to full precision (without it, squares overflow or underflow beyond about
``1e±154``: areas at ``1e200`` became inf or NaN, at ``1e-200`` zero). Lengths or areas outside the
float64 range raise a ValueError instead of returning inf or 0.
"""

import numpy as np
import numpy.typing as npt

from ._checks import as_mesh, scaled_back, unit_scaled
from ._typing import FloatArray
from .topology import boundary_edges


def edge_lengths(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """Length of the edge opposite each corner, ``(m, 3)`` float64.

    ``lengths[k, c]`` is the distance between ``faces[k, (c + 1) % 3]`` and
    ``faces[k, (c + 2) % 3]``. This is the intrinsic description of the mesh: functions built on it
    are invariant under rigid motions by construction.
    """
    v, f = as_mesh(vertices, faces)
    v, exponent = unit_scaled(v)
    p = v[f]
    lengths = np.stack(
        [
            np.linalg.norm(p[:, 2] - p[:, 1], axis=1),
            np.linalg.norm(p[:, 0] - p[:, 2], axis=1),
            np.linalg.norm(p[:, 1] - p[:, 0], axis=1),
        ],
        axis=1,
    )
    return scaled_back(lengths, exponent, "edge lengths")


def _face_cross(v, f):
    """Cross products of the edges of every face of the UNIT-SCALED vertices (see module notes)."""
    # By components into one output, the same products and differences as np.cross (bitwise
    # equal): np.cross's (m, 3) temporaries took 0.35-0.55 s CPU at 1.31 million faces, this
    # 0.26-0.31 s.
    a = v[f[:, 0]]
    b = v[f[:, 1]]
    c = v[f[:, 2]]
    b -= a
    c -= a
    out = np.empty_like(a)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.multiply(b[:, j], c[:, k], out=out[:, i])
        out[:, i] -= b[:, k] * c[:, j]
    return out


def face_areas(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """Area of every face, ``(m,)`` float64.

    Raises
    ------
    ValueError
        The areas leave the float64 range (coordinates beyond about ``1e±154`` times the mesh's
        relative size; the message says how far).
    """
    v, f = as_mesh(vertices, faces)
    v, exponent = unit_scaled(v)
    return scaled_back(0.5 * np.linalg.norm(_face_cross(v, f), axis=1), 2 * exponent, "face areas")


def face_normals(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """Unit normal of every face by the right-hand rule, ``(m, 3)``; zero for zero-area faces."""
    v, f = as_mesh(vertices, faces)
    v, _ = unit_scaled(v)
    cross = _face_cross(v, f)
    norm = np.linalg.norm(cross, axis=1, keepdims=True)
    return np.divide(cross, norm, out=np.zeros_like(cross), where=norm > 0)


def vertex_normals(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """Area-weighted unit vertex normals, ``(n, 3)``; zero where the weighted sum vanishes."""
    v, f = as_mesh(vertices, faces)
    v, _ = unit_scaled(v)
    cross = _face_cross(v, f)  # 2 * area * unit normal
    # bincount over the corners in np.add.at's order (corner 0 of every face, then corner 1,
    # then 2) adds each vertex's terms in the same order: bitwise equal to the former
    # np.add.at per corner, 0.07 s instead of 0.55-0.66 s CPU at 1.31 million faces.
    corners = f.T.ravel()
    summed = np.empty_like(v)
    for axis in range(3):
        summed[:, axis] = np.bincount(corners, weights=np.tile(cross[:, axis], 3),
                                      minlength=len(v))
    norm = np.linalg.norm(summed, axis=1, keepdims=True)
    return np.divide(summed, norm, out=np.zeros_like(summed), where=norm > 0)


def corner_angles(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """Interior angle at each corner, ``(m, 3)`` radians; 0 at the corners of degenerate faces.

    Computed as ``atan2(|a x b|, a . b)``, accurate for angles near 0 and π alike.
    """
    v, f = as_mesh(vertices, faces)
    v, _ = unit_scaled(v)
    p = v[f]
    angles = np.empty(f.shape)
    for corner in range(3):
        a = p[:, (corner + 1) % 3] - p[:, corner]
        b = p[:, (corner + 2) % 3] - p[:, corner]
        angles[:, corner] = np.arctan2(
            np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b)
        )
    return angles


def barycentric_vertex_areas(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """One third of the area of the faces around each vertex, ``(n,)``; 0 for unreferenced vertices.

    The areas sum to the total surface area.
    """
    v, f = as_mesh(vertices, faces)
    third = face_areas(v, f) / 3.0
    # float64 already (weights): astype without a copy only tells the type checker
    areas = np.bincount(f.ravel(), weights=np.repeat(third, 3), minlength=len(v))
    return areas.astype(np.float64, copy=False)


def angle_defects(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """Angle defect of each vertex, ``(n,)``: ``2π − Σθ`` inside, ``π − Σθ`` on the boundary.

    By Gauss–Bonnet the defects sum to ``2π χ`` on a closed mesh. Vertices on a boundary edge
    (used by one face only) count as boundary vertices; unreferenced vertices get 0.
    """
    v, f = as_mesh(vertices, faces)
    angle_sum = np.bincount(f.ravel(), weights=corner_angles(v, f).ravel(), minlength=len(v))
    referenced = np.bincount(f.ravel(), minlength=len(v)) > 0
    on_boundary = np.zeros(len(v), dtype=bool)
    on_boundary[boundary_edges(f).ravel()] = True
    full_turn = np.where(on_boundary, np.pi, 2 * np.pi)
    return np.where(referenced, full_turn - angle_sum, 0.0)
