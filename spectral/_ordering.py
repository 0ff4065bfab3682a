"""Fill-reducing ordering of a sparse symmetric pattern by nested dissection (private).

Measurements (fill and flops against SuperLU's orderings): ``docs/library/spectral.md``.
"""

import numpy as np
import scipy.sparse as sp

from . import _ordering_kernels as _k

#: Parts of at most this many vertices are not dissected further (measured on the sphere and
#: FAUST ladders: 16 gives 4 % less fill than 64 and 20 % less than 256 at the same flops).
LEAF_SIZE = 16


def nested_dissection_ordering(pattern, leaf=LEAF_SIZE):
    """``perm`` (n,) int64 of a structurally symmetric sparse ``pattern`` (values ignored, the
    diagonal too), the factored matrix being ``A[perm][:, perm]``: each part of more than ``leaf``
    vertices is cut by a breadth-first level of its graph, separators numbered last; vertices of
    more than ``max(16, 10 √n)`` neighbours are numbered after everything else."""
    graph = sp.csr_matrix(pattern)
    n = graph.shape[0]
    # AMD's rule for dense rows: a vertex with more than 10 √n neighbours (a fan's pole) would
    # make every level of a breadth-first search huge; it is numbered last instead
    dense = max(16, int(10 * np.sqrt(n)))
    return _k.nested_dissection(n, graph.indptr.astype(np.int64), graph.indices.astype(np.int64),
                                int(leaf), dense)
