"""Indexed binary min-heap with decrease-key, for numba kernels.

The heap is three arrays owned by the caller:

- ``heap_keys`` (capacity,) float64 and ``heap_nodes`` (capacity,) int64 hold the heap itself, keys
  beside their nodes so that sifting touches contiguous memory;
- ``position`` (n_nodes,) int64 gives each node's slot in the heap, or -1 when it is not in it.

A node is in the heap at most once, so ``capacity = n_nodes`` always suffices. The functions return
the new heap size; the caller keeps it.
"""

import numpy as np
from numba import njit


def make_heap(n_nodes):
    """Allocate an empty heap for node ids ``0 .. n_nodes - 1``: (keys, nodes, position)."""
    return (
        np.full(n_nodes, np.inf),
        np.full(n_nodes, -1, dtype=np.int64),
        np.full(n_nodes, -1, dtype=np.int64),
    )


@njit(cache=True, nogil=True)
def heap_push(heap_keys, heap_nodes, position, size, node, key):
    """Insert ``node`` with ``key``, or lower its key if it is already queued; returns the size.

    A key that is not lower than the queued one leaves the heap unchanged.
    """
    slot = position[node]
    if slot < 0:
        slot = size
        size += 1
    elif key >= heap_keys[slot]:
        return size
    while slot > 0:
        parent = (slot - 1) >> 1
        if heap_keys[parent] <= key:
            break
        heap_keys[slot] = heap_keys[parent]
        moved = heap_nodes[parent]
        heap_nodes[slot] = moved
        position[moved] = slot
        slot = parent
    heap_keys[slot] = key
    heap_nodes[slot] = node
    position[node] = slot
    return size


@njit(cache=True, nogil=True)
def heap_pop(heap_keys, heap_nodes, position, size):
    """Remove the node of smallest key; returns ``(node, key, size)``. ``size`` must be > 0."""
    node = heap_nodes[0]
    key = heap_keys[0]
    position[node] = -1
    size -= 1
    if size == 0:
        return node, key, size
    last_key = heap_keys[size]
    last_node = heap_nodes[size]
    slot = 0
    while True:
        child = 2 * slot + 1
        if child >= size:
            break
        if child + 1 < size and heap_keys[child + 1] < heap_keys[child]:
            child += 1
        if heap_keys[child] >= last_key:
            break
        heap_keys[slot] = heap_keys[child]
        moved = heap_nodes[child]
        heap_nodes[slot] = moved
        position[moved] = slot
        slot = child
    heap_keys[slot] = last_key
    heap_nodes[slot] = last_node
    position[last_node] = slot
    return node, key, size
