"""What a mesh marcher keeps between marches and how it calls the march kernels.

:class:`fmm.MeshMarcher` and :class:`fmm.IntrinsicMarcher` march the same pair table (built by
``fmm._mesh_table`` or ``fmm._intrinsic_table``) with the same kernels (``fmm._mesh_kernels``):
:class:`MarchState` holds the table, its relabelling (``rank``) and unit (``scale``), and each
thread's heap and work array, and makes the kernel calls; the marchers check their arguments
and read the results.
"""

import mmap
import numbers
import threading
from typing import cast

import numpy as np
import numpy.typing as npt

from meshgeo import as_vertex_indices

from . import _mesh_kernels

# Empty placeholders for the kernels' optional arguments (nothing can be written to them; a
# read-only flag would give numba another type, another compilation).
NO_INDEX = np.empty(0, np.int64)
NO_VALUE = np.empty(0)

_HUGE_PAGE = 1 << 21
# Tables from this size on are copied onto huge pages (see _on_huge_pages).
_HUGE_PAGE_MIN_BYTES = 1 << 20

# The scalar types of a source index that `source_rows` takes without the general checks.
_SCALAR_INDEX = (int, np.int64, np.int32, np.intp)

Heap = tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.int64],
             npt.NDArray[np.int32]]


def _on_huge_pages(arrays):
    """Copies of 1-D ``arrays`` in one anonymous mapping backed by transparent huge pages (2 MiB),
    or ``arrays`` themselves where the system has no ``MADV_HUGEPAGE`` or they are small.

    The march reads its update table at scattered vertices' blocks: on 4 KiB pages a 3 MB table
    spans some 800 pages, more than the first-level TLB holds, and the misses sit on the march's
    dependency chains (FAUST, kernel CPU 0.94-0.965x with the table on huge pages, the same
    values). The mapping is rounded up to whole huge pages: at most 2 MiB more memory.
    """
    advice = getattr(mmap, "MADV_HUGEPAGE", None)
    sizes = [-(-a.nbytes // 64) * 64 for a in arrays]  # each array on its own cache lines
    if advice is None or sum(sizes) < _HUGE_PAGE_MIN_BYTES:
        return arrays
    total = -(-sum(sizes) // _HUGE_PAGE) * _HUGE_PAGE
    try:
        # private, not shared: shared anonymous memory is shmem, which has its own huge page policy
        buffer = mmap.mmap(-1, total + _HUGE_PAGE, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
        start = -np.frombuffer(buffer, np.uint8, 1).ctypes.data % _HUGE_PAGE
        buffer.madvise(advice, start, total)
    except (OSError, ValueError, AttributeError):
        return arrays
    copies = []
    for a, size in zip(arrays, sizes):
        copy = np.frombuffer(buffer, a.dtype, a.shape[0], start)  # keeps the mapping alive
        copy[:] = a
        copies.append(copy)
        start += size
    return tuple(copies)


def checked_max_distance(value: object) -> float:
    """``value`` as a float, refused unless a real number ``>= 0`` (``inf``: no limit)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`max_distance` must be a real number; got {type(value).__name__}")
    value = float(value)
    if np.isnan(value) or value < 0:
        raise ValueError(f"`max_distance` must be >= 0 (inf for no limit); got {value}")
    return value


class MarchState:
    """A marcher's update table, relabelling and unit, and its threads' heaps.

    ``table`` is the pair table the kernels read, ``rank[i]`` the table's label of vertex ``i``
    (``len(rank)`` labels: the mesh's vertices, and for :class:`fmm.IntrinsicMarcher` the copies
    of cut vertices after them), ``scale`` the length the table's unit stands for. One state may
    serve several threads: each has its own heap and work array.
    """

    def __init__(self, table, rank: npt.NDArray[np.int32], scale: float) -> None:
        self.table = table
        self.rank = rank
        self.scale = scale
        self._marches, self._table_moved = 0, False  # the table moves onto huge pages (see
        # marching_table) from the second march on
        self._heaps = threading.local()  # heap storage reused by each thread's marches

    def marching_table(self, marches: int = 1):
        """The update table for ``marches`` more marches: from the second march on a copy on huge
        pages (see :func:`_on_huge_pages`; the copy costs a few milliseconds, which a one-off
        march is spared)."""
        self._marches += marches  # concurrent calls may miscount or copy twice: both harmless
        if self._marches >= 2 and not self._table_moved:
            self._table_moved = True
            self.table = _on_huge_pages(self.table)
        return self.table

    def heap(self) -> Heap:
        """This thread's heap storage and the march's work array (``keys``, ``bits``, ``nodes``,
        ``state``; see ``_mesh_kernels.march``), kept between marches: a fresh ``state`` of the
        mesh's size costs page faults at every march (4 % of a march at 655k vertices). The heap
        holds the front, not the mesh: ``heap_capacity`` items at first, the grown arrays a march
        returns kept (:meth:`keep_heap`)."""
        heap = getattr(self._heaps, "arrays", None)
        if heap is None:
            capacity = _mesh_kernels.heap_capacity(self.table)
            keys = np.empty(capacity)
            heap = self._heaps.arrays = (keys, keys.view(np.int64), np.empty(capacity, np.int64),
                                         np.empty(len(self.rank) + 1, np.int32))
        return heap

    def nbytes(self, *more: np.ndarray) -> int:
        """Bytes of the table, the relabelling, the calling thread's heap and work arrays, and the
        marcher's ``more`` arrays (the marchers' ``nbytes``)."""
        keys, _, nodes, state = self.heap()  # the second is a view of the keys
        return int(sum(a.nbytes for a in [*self.table, self.rank, *more, keys, nodes, state]))

    def keep_heap(self, keys, bits, nodes) -> None:
        """Keep the heap storage a march returned (grown if its front outgrew the old)."""
        self._heaps.arrays = (keys, bits, nodes, self._heaps.arrays[3])

    def source_rows(self, sources: npt.ArrayLike, n_vertices: int) -> npt.NDArray[np.int32]:
        """The table labels of ``sources`` (vertex indices ``0 .. n_vertices - 1``, checked by
        :func:`meshgeo.as_vertex_indices`). The common call, one plain index (a Python or numpy
        integer), skips the general checks (6 us, 0.5% of a march on FAUST)."""
        index = cast(int, sources)  # for type checkers only (a no-op)
        if type(index) in _SCALAR_INDEX and 0 <= index < n_vertices:
            return self.rank[index:index + 1]
        return self.rank[as_vertex_indices(sources, n_vertices)]

    def march(self, rows: npt.NDArray[np.integer], max_distance: float = np.inf,
              cost: npt.NDArray[np.float64] = NO_VALUE, weighted: bool = False,
              stop_at: npt.NDArray[np.int64] = NO_INDEX) -> npt.NDArray[np.float64]:
        """One march from the table labels ``rows``; the distances in the mesh's labels
        (``(len(rank),)``, ``inf`` where not reached). ``max_distance`` in the mesh's unit."""
        n = len(self.rank)
        limit = max_distance if max_distance is np.inf else max_distance / self.scale
        out = np.empty(n)
        # a fresh buffer of the distances in the table's labels (reused by the allocator: no page
        # faults from the second march on, measured; 8 B a vertex less held per thread)
        _, *heap = _mesh_kernels.march(self.marching_table(), cost, weighted, rows, limit,
                                       stop_at, NO_VALUE, np.empty(n), *self.heap(), self.rank,
                                       self.scale, out)
        self.keep_heap(*heap)
        return out

    def march_rows(self, table, sources: npt.NDArray[np.int64], out: npt.NDArray[np.float64],
                   stop: npt.NDArray[np.bool_], cost: npt.NDArray[np.float64] = NO_VALUE,
                   weighted: bool = False) -> int:
        """One full march a source (mesh labels) into the rows of ``out`` ((k, c), ``c`` the
        first labels kept); returns the rows filled (fewer once ``stop[0]`` is set). ``table``
        from :meth:`marching_table`, taken once for all the rows of a call."""
        return _mesh_kernels.march_rows(table, self.rank, cost, weighted, sources, out,
                                        self.scale, stop, *self.heap())

    def farthest_points(self, table, eligible: npt.NDArray[np.bool_],
                        points: npt.NDArray[np.int64], radius: npt.NDArray[np.float64],
                        limit: npt.NDArray[np.float64], chosen: npt.NDArray[np.bool_],
                        begin: int, end: int, cost: npt.NDArray[np.float64] = NO_VALUE,
                        weighted: bool = False) -> None:
        """Points ``begin .. end - 1`` of a farthest point sampling (``_mesh_kernels``'s, in
        the table's unit: the caller scales ``radius``); ``limit`` and ``chosen`` carry over
        from one call to the next."""
        _mesh_kernels.farthest_points(table, self.rank, cost, weighted, eligible, points, radius,
                                      limit, chosen, begin, end, *self.heap())
