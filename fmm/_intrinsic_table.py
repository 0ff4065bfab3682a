"""The update table of :class:`fmm.MeshMarcher` built on an intrinsic triangulation (private).

:func:`meshgeo.tufted_delaunay` gives the intrinsic Delaunay triangulation of a mesh's tufted cover
as faces, per-side lengths and a gluing (``twin``). MeshMarcher's table needs only per-face edge
lengths and the face across each edge (``fmm._mesh_table``: the corner triangles, the virtual
splits of obtuse corners by unfolding, the wide stencil), so the same table and the same march
kernel run on the cover: the neighbours come from the gluing, never from vertex indices (two
sheets and every glued face of a non-manifold edge share their vertex labels), and the vertices
are put in locality order by their input positions.

Both sheets of a manifold part of the cover give the same corner triangles; each distinct one is
kept once (:func:`_distinct_triangles`), so the table of a closed manifold mesh whose cover needs
no flip is MeshMarcher's own.
"""

import numpy as np

from . import _mesh_table as _mt


def cover_arrays(faces, side_lengths, twin):
    """``(lengths, neighbour)`` in :mod:`fmm._mesh_table`'s conventions for a cover.

    ``faces`` (F, 3), ``side_lengths[k, i]`` the side from corner ``i`` to ``i + 1``
    (:attr:`meshgeo.IntrinsicTriangulation.face_lengths`), ``twin`` (3 F,) the glued halfedge
    (halfedge ``3 k + i`` runs from corner ``i`` to ``i + 1``). Returns ``lengths[k, c]``, the
    side opposite corner ``c``, and ``neighbour[k, c]``, the face glued across that side, or -1
    where the glued face is ``k`` itself or either face repeats a vertex label (the unfolding of
    ``_mesh_table`` finds a face's corners by their labels, which must then be distinct).
    """
    m = faces.shape[0]
    side = (np.arange(3) + 1) % 3  # the side opposite corner c runs from corner c + 1
    lengths = np.ascontiguousarray(side_lengths[:, side])
    neighbour = twin.reshape(m, 3)[:, side] // 3
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (
        faces[:, 0] == faces[:, 2])
    bad = (neighbour == np.arange(m)[:, None]) | repeated[:, None] | repeated[neighbour]
    neighbour[bad] = -1
    return lengths, np.ascontiguousarray(neighbour, dtype=np.int64)


def _distinct_triangles(tq, tu, tw, pos):
    """The corner triangles with the repeats of a triangle (same target, same unordered bases,
    the same three side lengths in float32, the precision of the table) dropped, in their order.
    """
    lu = np.hypot(pos[:, 0], pos[:, 1])
    lw = np.hypot(pos[:, 2], pos[:, 3])
    base = np.hypot(pos[:, 2] - pos[:, 0], pos[:, 3] - pos[:, 1])
    swap = tu > tw
    key = np.empty(len(tq), dtype=[("q", np.int32), ("a", np.int32), ("b", np.int32),
                                   ("la", np.float32), ("lb", np.float32), ("base", np.float32)])
    key["q"] = tq
    key["a"] = np.where(swap, tw, tu)
    key["b"] = np.where(swap, tu, tw)
    key["la"] = np.where(swap, lw, lu)
    key["lb"] = np.where(swap, lu, lw)
    key["base"] = base
    _, first = np.unique(key, return_index=True)
    keep = np.sort(first)
    return tq[keep], tu[keep], tw[keep], pos[keep]


def build_cover_table(v, faces, lengths, neighbour, wide_below, rtol):
    """``(table, n_split, order, rank)`` as :func:`fmm._mesh_table.build_update_table`, on the
    faces, lengths and neighbours of a cover (see :func:`cover_arrays`); ``v`` (n, 3) only orders
    the vertices (:func:`fmm._mesh_table.locality_order`).

    The steps of ``_mesh_table._build_update_table`` after its lengths and neighbours, with the
    neighbours carried through the reordering of the faces and the sheets' repeated triangles
    dropped before grouping.
    """
    n = v.shape[0]
    order, rank = _mt.locality_order(v)
    faces = rank[faces]
    ptr, face_of = _mt.vertex_face_csr(faces, n)
    perm, inverse = _mt.faces_by_first_vertex(faces, n)
    repeated = np.flatnonzero((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
                              | (faces[:, 0] == faces[:, 2]))
    faces = np.ascontiguousarray(faces[perm])
    lengths = np.ascontiguousarray(lengths[perm])
    neighbour = neighbour[perm]
    neighbour = np.ascontiguousarray(np.where(neighbour >= 0, inverse[neighbour], -1))
    face_of = inverse[face_of]
    tq, tu, tw, pos, n_split = _mt._corner_triangles(faces, lengths, neighbour, ptr, face_of,
                                                     float(wide_below),
                                                     degenerate=inverse[repeated])
    tq, tu, tw, pos = _distinct_triangles(tq, tu, tw, pos)
    table = _mt._two_entry_table(*_mt._group_table(n, tq, tu, tw, pos, float(rtol)))
    return table, n_split, order.astype(np.int32), rank.astype(np.int32)
