"""Least-child selection shared by the heaps of the grid and volume marches (private numba helpers).

Each march keeps its own heap (keys beside nodes, the slot of a queued item where its kernel keeps
it), but both pick the least child of a node the same way: a branch-free tournament over a full
block of children, a plain scan over the last, partial block. The mesh march has its own copy of
the tournament in unsigned slot arithmetic (fmm/_mesh_kernels.py).
"""

import numpy as np
from numba import njit

#: Array indices are cast to this unsigned type: numba then omits the negative-index wraparound
#: (a compare and an add on every load, on the sift-down's critical path). Only for indices
#: known to be >= 0.
_U = np.uint64


@njit(cache=True, nogil=True, inline="always")
def least_of_four(keys, first):
    """``(index, key)`` of the least of ``keys[first : first + 4]``, by a tournament of selects
    (whether one key beats another is unpredictable, a branch on it would often be wrong)."""
    k0 = keys[_U(first)]
    k1 = keys[_U(first + 1)]
    k2 = keys[_U(first + 2)]
    k3 = keys[_U(first + 3)]
    low = first + 1 if k1 < k0 else first
    low_key = min(k0, k1)
    high = first + 3 if k3 < k2 else first + 2
    high_key = min(k2, k3)
    return (high, high_key) if high_key < low_key else (low, low_key)


@njit(cache=True, nogil=True, inline="always")
def least_of_rest(keys, first, size):
    """``(index, key)`` of the least of ``keys[first:size]`` (a partial block, ``first < size``)."""
    best = first
    best_key = keys[_U(first)]
    for other in range(first + 1, size):
        key = keys[_U(other)]
        if key < best_key:
            best_key = key
            best = other
    return best, best_key
