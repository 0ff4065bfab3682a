"""Finding and repairing the defects of real triangle meshes.

:func:`find_defects` lists what is wrong without changing anything; :func:`clean_mesh` removes
duplicated, degenerate and zero-area faces and unreferenced vertices, and with
``make_manifold=True`` also cuts fins off non-manifold edges and splits pinched vertices, so that
:func:`meshgeo.is_manifold` holds afterwards. Both say what they found or removed.
"""

import warnings
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _csgraph_components

from ._checks import MeshWarning, as_mesh, unit_scaled
from ._typing import FloatArray, IntArray
from .tolerances import ZERO_AREA_RTOL  # noqa: F401  (also meshgeo.cleaning.ZERO_AREA_RTOL)
from .topology import (
    _corner_fans,
    _edge_defects,
    _unique_rows,
    degenerate_faces,
    duplicated_faces,
    unreferenced_vertices,
)


def zero_area_faces(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> IntArray:
    """Indices of faces with distinct vertex indices but (numerically) zero area, ``(z,)`` int64.

    The rule is ``2 * area <= ZERO_AREA_RTOL * (longest edge)**2`` with ``ZERO_AREA_RTOL = 1e-12``;
    faces with a repeated index are *degenerate* (:func:`meshgeo.degenerate_faces`), not listed
    here. The rule is scale-invariant and so is the test: it runs on the vertices scaled by a power
    of two to coordinates below 1 (at ``1e200`` or ``1e-200`` the squares would overflow or
    underflow and every face would count). A face whose three vertices coincide has area 0 and
    counts too.
    """
    v, f = as_mesh(vertices, faces)
    v, _ = unit_scaled(v)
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
    misoriented_edges : (o, 2) edges whose two faces traverse them in the same direction.
    unreferenced_vertices : (u,) vertices used by no face.
    """

    duplicated_faces: np.ndarray
    degenerate_faces: np.ndarray
    zero_area_faces: np.ndarray
    non_manifold_edges: np.ndarray
    non_manifold_vertices: np.ndarray
    misoriented_edges: np.ndarray
    unreferenced_vertices: np.ndarray

    def counts(self) -> dict[str, int]:
        """``{defect name: count}`` for every field, in the field order."""
        return {name: int(len(getattr(self, name))) for name in self.__dataclass_fields__}

    @property
    def is_clean(self) -> bool:
        """True when no defect of any kind was found."""
        return not any(self.counts().values())

    def summary(self) -> str:
        """One line naming the non-zero counts, e.g.
        ``'5 duplicated faces, 1 unreferenced vertex'``."""
        words = {
            "duplicated_faces": "duplicated face",
            "degenerate_faces": "degenerate face (repeated vertex)",
            "zero_area_faces": "zero-area face",
            "non_manifold_edges": "non-manifold edge",
            "non_manifold_vertices": "non-manifold vertex",
            "misoriented_edges": "inconsistently oriented edge",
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


def _checked_defects(defects, v, f):
    """``defects`` (a :func:`find_defects` result the caller passed) if it can be of ``(v, f)``:
    every index in range and the degenerate faces those of ``f`` (cheap to recompute); else
    ValueError naming the argument."""
    if not isinstance(defects, MeshDefects):
        raise TypeError(f"`defects`: expected a MeshDefects from meshgeo.find_defects, found "
                        f"{type(defects).__name__}")
    n, m = len(v), len(f)
    for name, size in (("duplicated_faces", m), ("degenerate_faces", m), ("zero_area_faces", m),
                       ("non_manifold_edges", n), ("non_manifold_vertices", n),
                       ("misoriented_edges", n), ("unreferenced_vertices", n)):
        index = np.asarray(getattr(defects, name))
        if index.size and (index.min() < 0 or index.max() >= size):
            raise ValueError(f"`defects`: {name} holds indices outside 0..{size - 1}: not the "
                             f"defects of this mesh ({n} vertices, {m} faces)")
    if not np.array_equal(defects.degenerate_faces, degenerate_faces(f)):
        raise ValueError("`defects`: its degenerate faces are not this mesh's: not the defects "
                         "of these arrays (call meshgeo.find_defects(vertices, faces))")
    return defects


def find_defects(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> MeshDefects:
    """List the defects of a triangle mesh without changing it.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array

    Returns
    -------
    defects : MeshDefects
        Duplicated, degenerate and zero-area faces, non-manifold edges and vertices, inconsistently
        oriented edges, unreferenced vertices. Edges and vertices are judged on the faces left
        after dropping duplicated and degenerate ones, so each problem is counted under one name.
    """
    v, f = as_mesh(vertices, faces)
    duplicated = duplicated_faces(f)
    degenerate = degenerate_faces(f)
    proper = np.delete(f, np.union1d(duplicated, degenerate), axis=0)
    if len(proper):  # the rules of non_manifold_edges, _vertices and misoriented_edges, one sort
        nm_edges, misoriented, fans = _edge_defects(proper)
        nm_vertices = np.flatnonzero(fans > 1)
    else:
        nm_edges, nm_vertices = np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
        misoriented = nm_edges
    defects = MeshDefects(
        duplicated_faces=duplicated,
        degenerate_faces=degenerate,
        zero_area_faces=zero_area_faces(v, f),
        non_manifold_edges=nm_edges,
        non_manifold_vertices=nm_vertices,
        misoriented_edges=misoriented,
        unreferenced_vertices=unreferenced_vertices(f, len(v)),
    )
    return defects


@dataclass(frozen=True)
class CleanReport:
    """What :func:`clean_mesh` removed or changed; counts refer to the input mesh.

    Attributes
    ----------
    duplicated_faces : int
        Faces removed because an earlier face has the same vertex set (any order/orientation).
    degenerate_faces : int
        Faces removed because they repeat a vertex index.
    zero_area_faces : int
        Faces with distinct indices and zero area removed (only with ``drop_zero_area``).
    fin_faces : int
        Faces removed to make every edge manifold (only with ``make_manifold``).
    split_vertices : int
        Vertex copies added to separate the fans of pinched vertices (only with ``make_manifold``).
    unreferenced_vertices : int
        Vertices dropped because no kept face uses them (unused in the input, or orphaned).
    kept_faces : (m_new,) int64 array
        For each output face, its index in the input ``faces``.
    """

    duplicated_faces: int = 0
    degenerate_faces: int = 0
    zero_area_faces: int = 0
    fin_faces: int = 0
    split_vertices: int = 0
    unreferenced_vertices: int = 0
    kept_faces: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False)

    def counts(self) -> dict[str, int]:
        """``{name: count}`` of every change, in the field order."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__
                if name != "kept_faces"}

    @property
    def changed(self) -> bool:
        """True when anything was removed or split."""
        return any(self.counts().values())

    def summary(self) -> str:
        """One line naming the non-zero changes, e.g. ``'removed 5 duplicated faces, ...'``."""
        words = {  # (one, several)
            "duplicated_faces": ("removed {} duplicated face", "removed {} duplicated faces"),
            "degenerate_faces": ("removed {} degenerate face", "removed {} degenerate faces"),
            "zero_area_faces": ("removed {} zero-area face", "removed {} zero-area faces"),
            "fin_faces": ("removed {} face at non-manifold edges",
                          "removed {} faces at non-manifold edges"),
            "split_vertices": ("split pinched vertices into {} extra copy",
                               "split pinched vertices into {} extra copies"),
            "unreferenced_vertices": ("removed {} unreferenced vertex",
                                      "removed {} unreferenced vertices"),
        }
        parts = [words[name][n != 1].format(n) for name, n in self.counts().items() if n]
        return "; ".join(parts) if parts else "nothing to clean"


def _face_patches(f):
    """Label faces by patch: components of faces connected across edges shared by exactly two
    faces."""
    m = len(f)
    pairs = np.sort(f[:, [[1, 2], [2, 0], [0, 1]]], axis=2).reshape(-1, 2)
    _, inverse, counts = _unique_rows(pairs, return_inverse=True, return_counts=True)
    face_of = np.repeat(np.arange(m), 3)
    manifold = np.flatnonzero(counts[inverse] == 2)
    order = manifold[np.argsort(inverse[manifold], kind="stable")]
    a, b = face_of[order[0::2]], face_of[order[1::2]]
    graph = sp.csr_matrix((np.ones(len(a)), (a, b)), shape=(m, m))
    _, labels = _csgraph_components(graph, directed=False)
    return labels, pairs, inverse, counts


def _fin_faces(v, f):
    """Faces to drop so that no edge has more than two faces; see :func:`clean_mesh`, Notes."""
    labels, pairs, inverse, counts = _face_patches(f)
    non_manifold = np.flatnonzero(counts > 2)
    if not len(non_manifold):
        return np.zeros(0, dtype=np.int64)
    patch_size = np.bincount(labels)
    p = v[f]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    halfedge_start = f[:, [1, 2, 0]].reshape(-1)  # edge c of face k starts at f[k, (c + 1) % 3]
    alive = np.ones(len(f), dtype=bool)
    by_edge = np.argsort(inverse, kind="stable")
    first = np.searchsorted(inverse[by_edge], non_manifold)
    for edge_id, start in zip(non_manifold, first):
        halfedge = by_edge[start : start + counts[edge_id]]
        halfedge = halfedge[alive[halfedge // 3]]
        if len(halfedge) <= 2:
            continue
        face = halfedge // 3
        forward = halfedge_start[halfedge] == pairs[halfedge, 0]  # runs low -> high index
        size = patch_size[labels[face]]
        top = np.lexsort((-area[face], -size))[0]
        # Second face: biggest patch, then the orientation that continues the first face, then area.
        continues = forward != forward[top]
        rest = np.array([i for i in range(len(face)) if i != top])
        second = rest[np.lexsort((-area[face[rest]], ~continues[rest], -size[rest]))[0]]
        for i in range(len(face)):
            if i in (top, second):
                continue
            if size[i] < size[second]:  # a smaller patch hanging off the edge: a fin, all of it
                alive[labels == labels[face[i]]] = False
            else:
                alive[face[i]] = False
    return np.flatnonzero(~alive)


def _split_pinched_vertices(f):
    """New vertex id of every corner so that each vertex keeps a single fan:
    ``(ids (m, 3), n_extra)``.

    The fan with the most corners keeps the vertex; every other fan gets a new copy, numbered
    after ``f.max()`` in the order of (vertex, fan size descending, fan label).
    """
    fans = _corner_fans(f)
    corner_vertex, corner_fan = f.ravel(), fans.ravel()
    unique, inverse, size = _unique_rows(
        np.stack([corner_vertex, corner_fan], axis=1), return_inverse=True, return_counts=True
    )
    order = np.lexsort((unique[:, 1], -size, unique[:, 0]))
    ordered_vertex = unique[order, 0]
    is_primary = np.r_[True, ordered_vertex[1:] != ordered_vertex[:-1]]
    new_id = np.empty(len(unique), dtype=np.int64)
    new_id[order[is_primary]] = ordered_vertex[is_primary]
    n_extra = int((~is_primary).sum())
    new_id[order[~is_primary]] = int(f.max()) + 1 + np.arange(n_extra)
    return new_id[inverse].reshape(f.shape), n_extra


def clean_mesh(vertices: npt.ArrayLike, faces: npt.ArrayLike, *, make_manifold: bool = False,
               drop_zero_area: bool = False, return_report: bool = False,
               defects: MeshDefects | None = None
               ) -> (tuple[FloatArray, IntArray, IntArray]
                     | tuple[FloatArray, IntArray, IntArray, CleanReport]):
    """Remove duplicated and degenerate faces and unreferenced vertices; optionally make manifold.

    Parameters
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    make_manifold : bool, optional
        Also cut every non-manifold edge down to two faces and split pinched vertices, so that
        :func:`meshgeo.is_manifold` holds for the result (see Notes).
    drop_zero_area : bool, optional
        Also remove faces with distinct indices but zero area, by the rule of
        :func:`zero_area_faces` (``2 * area <= 1e-12 * longest_edge**2``). Off by default: such
        faces still connect their neighbours, and removing them can open cracks.
    return_report : bool, optional
        Also return a :class:`CleanReport`.
    defects : MeshDefects, optional
        What :func:`find_defects` found on these very arrays (``meshgeo.read_mesh(path,
        return_defects=True)`` returns it), so that it is not searched for again: on a mesh it
        found clean, cleaning then costs little more than a pass over the faces
        (``docs/library/mesh.md``). Checked before it is trusted as far as is cheap (indices in
        range, the same degenerate faces); the defects of other arrays are refused there or give
        a wrong cleaning.

    Returns
    -------
    v : (n_new, 3) float64 array
    f : (m_new, 3) int64 array
        Kept faces in their input order, with their orientation unchanged.
    vertex_map : (n_new,) int64 array
        For each new vertex, its index in the input: ``v == vertices[vertex_map]``. Referenced
        input vertices keep their relative order; the copies made by splitting pinched vertices
        come last (so ``vertex_map`` is not injective when ``make_manifold`` split something).
        To carry a per-vertex field over, index it: ``field_new = field[vertex_map]``.
    report : CleanReport
        Only with ``return_report``; ``report.kept_faces`` maps new faces to input faces.

    Raises
    ------
    ValueError
        Invalid mesh (see :func:`meshgeo.as_mesh`), nothing left after cleaning, or ``defects``
        that cannot be this mesh's.
    TypeError
        ``defects`` is not a :class:`MeshDefects`.

    Warns
    -----
    MeshWarning
        When anything was removed or split, with the counts (the report's ``summary()``).

    Notes
    -----
    Order of operations: degenerate faces (a repeated index), then duplicates among the rest (the
    first face of each vertex set is kept), then zero-area faces if asked, then with
    ``make_manifold``:

    1. *Fins.* Faces are grouped into patches, connected across edges shared by exactly two faces.
       At each edge with three or more faces, the face of the largest patch is kept, then a second
       face (largest patch, then the orientation consistent with the first, then the largest area).
       Every other face is removed together with its whole patch when that patch is smaller than
       the second kept face's (a dangling fin, or a bubble glued on by one edge), alone otherwise.
    2. *Pinched vertices.* Where the faces around a vertex form several fans (surfaces touching at
       a point), the largest fan keeps the vertex and each other fan gets its own copy.

    Finally unreferenced vertices are dropped. The cost is a few sorts of the ``3 m`` half-edges.
    """
    v, f = as_mesh(vertices, faces)
    # What find_defects found on this very mesh (the caller's `defects`) is not found again: its
    # degenerate faces, its duplicates (the same rule: the first face of a vertex set is kept,
    # degenerate faces aside), and whether any edge or vertex is non-manifold.
    known = None if defects is None else _checked_defects(defects, v, f)
    keep = np.ones(len(f), dtype=bool)
    if known is None:
        degenerate = degenerate_faces(f)
    else:
        degenerate = known.degenerate_faces
    keep[degenerate] = False
    candidates = np.flatnonzero(keep)
    if known is not None:
        duplicated = np.setdiff1d(known.duplicated_faces, degenerate)
    else:
        duplicated = candidates[duplicated_faces(f[candidates])] if len(candidates) else candidates
    keep[duplicated] = False
    zero = np.zeros(0, dtype=np.int64)
    if drop_zero_area:
        zero = known.zero_area_faces if known is not None else zero_area_faces(v, f)
        zero = zero[keep[zero]]
        keep[zero] = False
    fins = np.zeros(0, dtype=np.int64)
    # removing faces never adds a face to an edge: no non-manifold edge found, no fin to cut
    if make_manifold and keep.any() and (known is None or len(known.non_manifold_edges)):
        candidates = np.flatnonzero(keep)
        fins = candidates[_fin_faces(v, f[candidates])]
        keep[fins] = False
    kept = np.flatnonzero(keep)
    if not len(kept):
        raise ValueError(
            f"`faces`: no face is left after cleaning ({len(degenerate)} degenerate, "
            f"{len(zero)} zero-area, {len(duplicated)} duplicated, {len(fins)} fins of {len(f)})"
        )
    g = f[kept]
    n_extra = 0
    # the kept faces are those find_defects judged, and it found no pinched vertex: none to split
    judged = (known is not None and not len(fins) and not len(zero)
              and not len(known.non_manifold_vertices))
    if make_manifold and not judged:
        g, n_extra = _split_pinched_vertices(g)
    n_ids = max(len(v), int(g.max()) + 1)
    used = np.zeros(n_ids, dtype=bool)
    used[g.ravel()] = True
    old_of_id = np.r_[np.arange(len(v)), np.zeros(n_ids - len(v), dtype=np.int64)]
    if n_extra:  # copies map back to the vertex they were split from
        copy_ids, copy_first = np.unique(g.ravel(), return_index=True)
        source = f[kept].ravel()[copy_first]
        old_of_id[copy_ids] = source
    new_of_id = np.cumsum(used) - 1
    vertex_map = old_of_id[used]
    f_new = np.ascontiguousarray(new_of_id[g], dtype=np.int64)
    v_new = np.ascontiguousarray(v[vertex_map])

    report = CleanReport(
        duplicated_faces=len(duplicated),
        degenerate_faces=len(degenerate),
        zero_area_faces=len(zero),
        fin_faces=len(fins),
        split_vertices=n_extra,
        unreferenced_vertices=len(v) - int(used[: len(v)].sum()),
        kept_faces=kept,
    )
    if report.changed:
        warnings.warn(f"clean_mesh: {report.summary()}", MeshWarning, stacklevel=2)
    if return_report:
        return v_new, f_new, vertex_map, report
    return v_new, f_new, vertex_map
