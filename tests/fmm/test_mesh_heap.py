"""The mesh march's 4-ary indexed heap (push = insert or decrease-key, pop) against heapq."""

import heapq

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmm._mesh_kernels import _pop, _push


def _pop_root(keys, nodes, pos, size):
    """The march's pop: read the root, then sift down on the keys' int64 bit patterns."""
    node, key = int(nodes[0]), float(keys[0])
    return node, key, _pop(keys.view(np.int64), nodes, pos, size)


class Reference:
    """heapq with lazy deletion: the obviously correct model of an indexed min-heap."""

    def __init__(self):
        self.heap, self.key = [], {}

    def push(self, node, key):
        self.key[node] = key
        heapq.heappush(self.heap, (key, node))

    def pop(self):
        while True:
            key, node = heapq.heappop(self.heap)
            if self.key.get(node) == key:
                del self.key[node]
                return node, key


def _run(operations, n_nodes):
    """Apply ``("push", node, key)`` / ``("pop",)`` to both heaps and compare every pop."""
    keys, nodes = np.empty(n_nodes), np.empty(n_nodes, np.int64)
    pos = np.full(n_nodes, -1, np.int32)
    size = 0
    reference = Reference()
    for op in operations:
        if op[0] == "push":
            _, node, key = op
            if node in reference.key and key >= reference.key[node]:
                continue  # the march only ever lowers a queued key
            size = _push(keys, nodes, pos, size, node, key)
            reference.push(node, key)
        elif size:
            node, key, size = _pop_root(keys, nodes, pos, size)
            want_node, want_key = reference.pop()
            assert key == want_key
            if node != want_node:  # a tie: the other node of that key must still be queued
                assert reference.key.pop(node) == key
                reference.push(want_node, want_key)
            assert pos[node] == -1
        assert size == len(reference.key)
        queued = nodes[:size]
        np.testing.assert_array_equal(pos[queued], np.arange(size))
        np.testing.assert_array_equal(keys[:size], [reference.key[i] for i in queued])
        for child in range(1, size):  # the heap order of a 4-ary tree
            assert keys[(child - 1) >> 2] <= keys[child]
    return size


def _random_operations(rng, n_nodes, length, tie_values):
    operations = []
    for _ in range(length):
        if rng.random() < 0.35:
            operations.append(("pop",))
        else:
            key = float(rng.integers(tie_values)) if tie_values else float(rng.random())
            operations.append(("push", int(rng.integers(n_nodes)), key))
    return operations


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("tie_values", [0, 5])
def test_random_push_decrease_pop_sequences_match_heapq(seed, tie_values):
    rng = np.random.default_rng(seed)
    n_nodes = int(rng.integers(1, 200))
    _run(_random_operations(rng, n_nodes, 1500, tie_values), n_nodes)


def test_draining_gives_sorted_keys():
    rng = np.random.default_rng(1)
    n = 500
    keys, nodes, pos = np.empty(n), np.empty(n, np.int64), np.full(n, -1, np.int32)
    values = rng.random(n)
    size = 0
    for node in rng.permutation(n):
        size = _push(keys, nodes, pos, size, node, values[node] + 1.0)
    for node in range(n):  # lower every key once: decrease-key on a full heap
        size = _push(keys, nodes, pos, size, node, values[node])
    assert size == n
    popped = []
    while size:
        node, key, size = _pop_root(keys, nodes, pos, size)
        assert key == values[node]
        popped.append(key)
    np.testing.assert_array_equal(popped, np.sort(values))


@settings(deadline=None, max_examples=60)
@given(st.lists(st.one_of(st.tuples(st.just("push"), st.integers(0, 15), st.floats(0, 10)),
                          st.tuples(st.just("pop"))), max_size=120))
def test_any_sequence_matches_heapq(operations):
    _run(operations, 16)
