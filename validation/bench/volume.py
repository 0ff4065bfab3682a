"""Benchmark of the 3-D fast marching (``fmm.volume``) against eikonalfm, scikit-fmm and Dijkstra.

``run(quick=False)`` (suite ``volume``; e.g. ``python -m validation.bench volume --json FILE``
once the suite is registered in ``validation.bench.SUITES``)

Cases:

- uniform ``200^3`` (``64^3`` with ``quick``), centre point source, orders 1 and 2: each solver is
  warmed up, then ours, eikonalfm and scikit-fmm (if installed) are timed alternately in this
  process; medians, ratios ours/theirs and the mean error against the exact ``|x - source|``.
- a generated porous medium with walls (``100^3``, ``48^3`` with ``quick``): our order-2 march
  plus the traced minimal path between two far cells of the main pore space, against a
  26-connected Dijkstra (``scipy.sparse.csgraph.dijkstra``, edge weight ``length * mean cost``)
  on the same volume: times (ours: march + trace; Dijkstra: graph build + search) and the path
  lengths and travel times.

The generators :func:`porous_medium` and :func:`tube_network` are used by the tests and the docs.
"""

import time

import numpy as np

from fmm.volume import path_length_volume, trace_path_volume, travel_time_volume
from validation.bench.grid import _measure
from validation.eikonal_oracle import WALL_SPEED, skfmm_available


# ---------------------------------------------------------------------------------- generators
def porous_medium(shape, porosity=0.65, correlation=2.0, seed=0):
    """A random porous medium: a smoothed Gaussian field thresholded at its ``porosity`` quantile.

    Parameters
    ----------
    shape : (3,) int
    porosity : float
        Fraction of open cells before the isolated pores are closed.
    correlation : float
        Width (cells) of the Gaussian smoothing: the pore size.
    seed : int

    Returns
    -------
    cost : (n0, n1, n2) float64 array
        1 in the pore space (the largest 6-connected open component), ``inf`` elsewhere.
    """
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    field = ndimage.gaussian_filter(rng.standard_normal(shape), correlation, mode="wrap")
    open_ = field <= np.quantile(field, porosity)
    labels, count = ndimage.label(open_)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cost = np.full(shape, np.inf)
    cost[labels == np.argmax(sizes)] = 1.0
    return cost


def _segment_distance(points, a, b):
    """Distance of each of the (n, 3) ``points`` to the segment ``a b``."""
    ab = b - a
    s = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def tube_network(shape, nodes, edges, radius, wall_cost=np.inf, profile=0.0):
    """Straight tubes of ``radius`` cells joining ``nodes`` along ``edges``.

    Parameters
    ----------
    shape : (3,) int
    nodes : (p, 3) array_like of float
        Tube end points in index units.
    edges : sequence of (int, int)
        Pairs of node indices joined by a tube.
    radius : float
        Tube radius in cells.
    wall_cost : float
        Cost outside the tubes (``inf``: walls).
    profile : float
        Cost inside a tube ``1 + profile * (d / radius)^2`` at distance ``d`` from its centre line
        (a vessel-like contrast that keeps minimal paths near the centre line).

    Returns
    -------
    cost : (n0, n1, n2) float64 array
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    points = np.indices(shape).reshape(3, -1).T.astype(np.float64)
    distance = np.full(points.shape[0], np.inf)
    for a, b in edges:
        distance = np.minimum(distance, _segment_distance(points, nodes[a], nodes[b]))
    cost = np.where(distance <= radius, 1.0 + profile * (distance / radius) ** 2, wall_cost)
    return cost.reshape(shape)


# ------------------------------------------------------------------------------------ Dijkstra
def dijkstra_26(cost, source, target):
    """Shortest 26-connected path on the cell graph; edge weight ``|step| (c_a + c_b) / 2``.

    Returns
    -------
    distance : float
        At ``target``.
    length : float
        Euclidean length (cells) of the shortest path from ``source`` to ``target``.
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    shape = cost.shape
    index = np.arange(cost.size).reshape(shape)
    rows, cols, weights = [], [], []
    for d0 in (-1, 0, 1):
        for d1 in (-1, 0, 1):
            for d2 in (-1, 0, 1):
                if (d0, d1, d2) <= (0, 0, 0):
                    continue  # each undirected edge once (13 offsets)
                a = tuple(slice(max(0, -d), n - max(0, d)) for d, n in zip((d0, d1, d2), shape))
                b = tuple(slice(max(0, d), n - max(0, -d)) for d, n in zip((d0, d1, d2), shape))
                w = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) * 0.5 * (cost[a] + cost[b])
                keep = np.isfinite(w)
                rows.append(index[a][keep])
                cols.append(index[b][keep])
                weights.append(w[keep])
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    graph = sp.csr_matrix((np.concatenate(weights), (rows, cols)), shape=(cost.size, cost.size))
    src = int(np.ravel_multi_index(source, shape))
    dst = int(np.ravel_multi_index(target, shape))
    dist, pred = dijkstra(graph, directed=False, indices=src, return_predecessors=True)
    node = dst
    cells = [node]
    while node != src and node >= 0:
        node = pred[node]
        cells.append(node)
    coords = np.stack(np.unravel_index(np.array(cells), shape), axis=1).astype(np.float64)
    return float(dist[dst]), float(np.linalg.norm(np.diff(coords, axis=0), axis=1).sum())


def far_pair(cost):
    """Two open cells of ``cost`` far apart: the open cells nearest two opposite corners."""
    open_cells = np.argwhere(np.isfinite(cost))
    n = np.array(cost.shape) - 1
    a = open_cells[np.argmin(np.linalg.norm(open_cells - 0.1 * n, axis=1))]
    b = open_cells[np.argmin(np.linalg.norm(open_cells - 0.9 * n, axis=1))]
    return tuple(int(v) for v in a), tuple(int(v) for v in b)


# -------------------------------------------------------------------------------------- timing
def _solvers(with_skfmm):
    import eikonalfm

    def eik(cost, source, order):
        walls = np.isinf(cost)
        speed = np.where(walls, WALL_SPEED, 1.0 / np.where(walls, 1.0, cost))
        return eikonalfm.fast_marching(speed, tuple(source), (1.0, 1.0, 1.0), order)

    solvers = {"ours": lambda cost, source, order: travel_time_volume(cost, source, order=order),
               "eikonalfm": eik}
    if with_skfmm:
        import skfmm

        def sk(cost, source, order):
            phi = np.ones(cost.shape)
            phi[tuple(source)] = -1.0
            return skfmm.travel_time(phi, 1.0 / cost, dx=[1.0, 1.0, 1.0], order=order)

        solvers["skfmm"] = sk
    return solvers


def _porous_case(n, repeats):
    cost = porous_medium((n, n, n))
    source, target = far_pair(cost)
    ours, theirs = [], []
    result = {}
    for _ in range(repeats):
        start = time.perf_counter()
        T = travel_time_volume(cost, source, order=2)
        path = trace_path_volume(T, target)
        ours.append(time.perf_counter() - start)
        start = time.perf_counter()
        distance, length = dijkstra_26(cost, source, target)
        theirs.append(time.perf_counter() - start)
        result = {"ours_T": float(T[target]), "ours_length": path_length_volume(path),
                  "dijkstra_distance": distance, "dijkstra_length": length}
    row = {"case": f"porous {n}^3", "order": 2, "cells": int(cost.size),
           "open_fraction": float(np.isfinite(cost).mean()), "source": list(source),
           "target": list(target), "repeats": repeats,
           "ours_s": float(np.median(ours)), "dijkstra26_s": float(np.median(theirs))}
    row.update(result)
    row["ratio_dijkstra26"] = row["ours_s"] / row["dijkstra26_s"]
    row["length_ratio"] = row["ours_length"] / row["dijkstra_length"]
    return row


def run(quick=False):
    """Time the cases, print the table, return ``{"cases": [...], "skfmm": bool}``."""
    with_skfmm = skfmm_available()
    solvers = _solvers(with_skfmm)
    for order in (1, 2):
        for solve in solvers.values():
            solve(np.ones((12, 12, 12)), (6, 6, 6), order)
    trace_path_volume(travel_time_volume(np.ones((8, 8, 8)), (0, 0, 0)), (7, 7, 7))
    n = 64 if quick else 200
    repeats = 3 if quick else 5
    source = (n // 2, n // 2, n // 2)
    exact = np.sqrt(((np.indices((n, n, n)) - n // 2) ** 2).sum(axis=0))
    rows = []
    for order in (1, 2):
        rows.append(_measure(f"uniform {n}^3", np.ones((n, n, n)), source, order, repeats, solvers,
                             exact))
        print(f"  done uniform {n}^3 order {order}", flush=True)
    del exact
    rows.append(_porous_case(48 if quick else 100, 3))
    print()
    for row in rows:
        print(", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
    if not with_skfmm:
        print("scikit-fmm is not installed: its columns are empty")
    return {"cases": rows, "skfmm": with_skfmm}


if __name__ == "__main__":
    run(quick=True)
