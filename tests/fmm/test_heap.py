import heapq

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fmm._heap import heap_pop, heap_push, make_heap


def _drain(keys, nodes, position, size):
    out = []
    while size > 0:
        node, key, size = heap_pop(keys, nodes, position, size)
        out.append((key, node))
    return out


def test_pop_order_matches_heapq():
    rng = np.random.default_rng(0)
    values = rng.random(500)
    keys, nodes, position = make_heap(len(values))
    size = 0
    for node, value in enumerate(values):
        size = heap_push(keys, nodes, position, size, node, value)
    popped = _drain(keys, nodes, position, size)
    heap = list(zip(values, range(len(values))))
    heapq.heapify(heap)
    reference = [heapq.heappop(heap) for _ in range(len(values))]
    assert [k for k, _ in popped] == [k for k, _ in reference]
    assert (position == -1).all()


@settings(deadline=None, max_examples=60)
@given(st.lists(st.tuples(st.integers(0, 30), st.floats(0, 100)), min_size=1, max_size=200))
def test_decrease_key_keeps_minimum_per_node(operations):
    """Pushing a node again keeps the smaller key, as a lazy heapq with deletion would."""
    keys, nodes, position = make_heap(31)
    size = 0
    best = {}
    for node, key in operations:
        size = heap_push(keys, nodes, position, size, node, key)
        best[node] = min(best.get(node, np.inf), key)
    assert size == len(best)
    popped = _drain(keys, nodes, position, size)
    assert sorted(popped) == sorted((k, n) for n, k in best.items())
    assert [k for k, _ in popped] == sorted(best.values())


def test_interleaved_push_pop():
    rng = np.random.default_rng(1)
    keys, nodes, position = make_heap(100)
    size = 0
    reference = {}
    for step in range(2000):
        if size and rng.random() < 0.4:
            node, key, size = heap_pop(keys, nodes, position, size)
            expected = min(reference.values())
            assert key == expected and reference.pop(node) == key
        else:
            node = int(rng.integers(100))
            key = float(rng.random())
            size = heap_push(keys, nodes, position, size, node, key)
            reference[node] = min(reference.get(node, np.inf), key)
        assert size == len(reference)
