"""Part 1 — maze: fast marching distances, gradient-descent paths, and the graph (Dijkstra) view.

Coordinates: the assignment gives points as ``(x, y)`` with ``x`` the column; arrays are indexed
``(row, col) = (y, x)``. Walls and everything outside the image are impassable (slowness ``inf``).
"""

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from eikgeo._io import InputError, cache_key, cached_arrays, load_image, part_result

PART = "maze"
TITLE = "Maze: fast marching vs. graph shortest paths"
#: Points of the assignment, (x, y) = (column, row).
SOURCE_XY = (814, 383)
TARGET_XY = (8, 233)


# --------------------------------------------------------------------------- image -> walls
def grey_levels(image):
    """Grey levels in [0, 1] of a grey, RGB or RGBA image (alpha ignored; bool: True is free)."""
    image = np.asarray(image)
    if image.dtype == bool:
        return image.astype(float)
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise ValueError(f"`image` must be (h, w), (h, w, 3) or (h, w, 4); got shape {image.shape}")
    scale = float(np.iinfo(image.dtype).max) if np.issubdtype(image.dtype, np.integer) else 1.0
    if image.ndim == 3:
        image = image[..., :3].mean(axis=2)
    return image.astype(float) / scale


def wall_mask(image):
    """Walls of a maze image: pixels darker than Otsu's threshold of its grey levels.

    Returns
    -------
    walls : (h, w) bool array
    threshold : float
        Otsu's threshold in grey levels [0, 1]. The maze is black-on-white with anti-aliased
        edges, so its histogram has two well separated modes and Otsu's between-class variance
        criterion puts the cut between them, without a hand-picked constant.
    """
    from skimage.filters import threshold_otsu

    grey = grey_levels(image)
    if grey.min() == grey.max():
        raise ValueError("`image` is constant: no walls and corridors to separate")
    threshold = float(threshold_otsu(grey))
    return grey <= threshold, threshold


def downsample_grey(grey, factor):
    """Block mean of a grey image (crop to a multiple of ``factor``)."""
    h, w = (s - s % factor for s in grey.shape)
    return grey[:h, :w].reshape(h // factor, factor, w // factor, factor).mean(axis=(1, 3))


def snap_to_free(free, point):
    """The free pixel nearest to ``point`` (row, col) and the distance moved (0 if already free)."""
    r, c = point
    if free[r, c]:
        return (int(r), int(c)), 0.0
    rows, cols = np.nonzero(free)
    k = int(np.argmin((rows - r) ** 2 + (cols - c) ** 2))
    return (int(rows[k]), int(cols[k])), float(np.hypot(rows[k] - r, cols[k] - c))


# --------------------------------------------------------------------------- graph view
def pixel_graph(free):
    """The 8-connected graph of free pixels, edge attribute ``weight`` = Euclidean step (1 or √2).

    Built from a sparse adjacency assembled with numpy (``nx.from_scipy_sparse_array``), which is
    several times faster than adding edges pixel by pixel. The 4-connected graph is the same graph
    with its diagonal edges hidden (see `graph_path`).

    Returns
    -------
    graph : networkx.Graph
        Node ``k`` is the ``k``-th free pixel in row-major order.
    pixels : (n, 2) int64 array
        ``(row, col)`` of each node.
    index : (h, w) int64 array
        Node of each free pixel, -1 on walls.
    """
    import networkx as nx
    import scipy.sparse as sp

    h, w = free.shape
    index = np.full(free.shape, -1, np.int64)
    pixels = np.argwhere(free)
    index[free] = np.arange(len(pixels))
    heads, tails, steps = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = (slice(0, h - dr), slice(max(0, -dc), w - max(0, dc)))
        b = (slice(dr, h), slice(max(0, dc), w - max(0, -dc)))
        both = free[a] & free[b]
        heads.append(index[a][both])
        tails.append(index[b][both])
        steps.append(np.full(both.sum(), np.hypot(dr, dc)))
    adjacency = sp.coo_array((np.concatenate(steps), (np.concatenate(heads), np.concatenate(tails))),
                             shape=(len(pixels),) * 2).tocsr()
    return nx.from_scipy_sparse_array(adjacency), pixels, index


#: Edge weights of the graph variants: 4-connected and 8-connected unweighted (as the assignment
#: asks, every edge counts 1) and 8-connected with Euclidean weights (1 or √2) for comparison.
#: Returning None hides an edge from networkx's Dijkstra.
GRAPH_VARIANTS = {
    "4-connected": lambda u, v, d: 1.0 if d["weight"] == 1.0 else None,
    "8-connected": lambda u, v, d: 1.0,
    "8-connected, √2 weights": lambda u, v, d: d["weight"],
}


def graph_path(graph, pixels, index, start, goal, variant):
    """networkx (bidirectional) Dijkstra between two pixels; returns ((m, 2) positions, graph length)."""
    import networkx as nx

    length, nodes = nx.bidirectional_dijkstra(graph, int(index[start]), int(index[goal]),
                                              weight=GRAPH_VARIANTS[variant])
    return pixels[np.asarray(nodes)].astype(float), float(length)


def polyline_length(path):
    """Euclidean length of a polyline of (row, col) positions, in pixels."""
    return float(np.hypot(*np.diff(np.asarray(path, float), axis=0).T).sum())


# --------------------------------------------------------------------------- the part
def load_maze(assets, quick):
    """Grey image, source, target and a description of where they came from."""
    from eikgeo.procedural import maze_image

    if assets is None:
        cells = (8, 14) if quick else (14, 24)
        image, source, target = maze_image(cells)
        return grey_levels(image), source, target, (
            f"procedural maze {cells[0]}×{cells[1]} cells (eikgeo.procedural.maze_image, seed 0), "
            f"{image.shape[0]}×{image.shape[1]} px")
    path = Path(assets) / "maze.png"
    grey = grey_levels(load_image(path, "maze image"))
    source, target = SOURCE_XY[::-1], TARGET_XY[::-1]
    h, w = grey.shape
    for name, (r, c) in (("source", source), ("target", target)):
        if not (0 <= r < h and 0 <= c < w):
            raise InputError(f"maze image unreadable: {path} is {w}×{h} px, the {name} (x, y) = "
                             f"({c}, {r}) lies outside it")
    description = f"{path} ({h}×{w} px)"
    if quick:
        grey = downsample_grey(grey, 2)
        source, target = tuple(s // 2 for s in source), tuple(t // 2 for t in target)
        description += ", downsampled ×2 (block mean) for --quick"
    return grey, source, target, description


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """Solve the maze by FMM and by Dijkstra on pixel graphs; save figures, return the numbers."""
    import fmm
    from tqdm import tqdm

    timings = {}
    clock = time.perf_counter()
    grey, source0, target0, data_source = load_maze(assets, quick)
    walls, threshold = wall_mask(grey)
    free = ~walls
    source, source_moved = snap_to_free(free, source0)
    target, target_moved = snap_to_free(free, target0)
    cost = np.where(free, 1.0, np.inf)
    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=5, desc="maze", disable=not progress, leave=False)

    bar.set_postfix_str("fast marching")
    with ThreadPoolExecutor(max_workers=max(1, min(2, jobs or 2))) as pool:
        from_source, from_target = pool.map(lambda p: fmm.travel_time(cost, p), (source, target))
    timings["fmm_two_maps_s"] = time.perf_counter() - clock
    bar.update()

    bar.set_postfix_str("tracing paths")
    path_t2s = fmm.trace_path(from_source, target)
    path_s2t = fmm.trace_path(from_target, source)
    fmm_len_t2s, fmm_len_s2t = fmm.path_length(path_t2s), fmm.path_length(path_s2t)
    dist_at_target, dist_at_source = float(from_source[target]), float(from_target[source])
    bar.update()

    bar.set_postfix_str("pixel graph + Dijkstra")
    clock = time.perf_counter()
    key = cache_key(free=_mask_digest(free), source=source, target=target, version=1)
    graph_paths = cached_arrays(cache_dir, "maze-graph", key,
                                lambda: _all_graph_paths(free, source, target, progress))
    timings["graph_build_and_dijkstra_s"] = time.perf_counter() - clock
    bar.update()

    graph = {}
    for variant in GRAPH_VARIANTS:
        for direction in ("s2t", "t2s"):
            path = graph_paths[f"{variant}|{direction}"]
            graph[variant, direction] = (path, float(graph_paths[f"{variant}|{direction}|len"]))

    bar.set_postfix_str("figures")
    clock = time.perf_counter()
    fig_list = _figures(part_dir, grey, walls, from_source, source, target, path_t2s, path_s2t,
                        graph)
    timings["figures_s"] = time.perf_counter() - clock
    bar.update()
    bar.close()

    fmm_len = 0.5 * (fmm_len_t2s + fmm_len_s2t)
    numbers = {
        "image_shape": list(grey.shape),
        "wall_threshold_grey": threshold,
        "free_pixels": int(free.sum()),
        "source_rc": list(source), "target_rc": list(target),
        "points_snapped_px": max(source_moved, target_moved),
        "fmm_distance_at_target": dist_at_target,
        "fmm_distance_at_source_swapped": dist_at_source,
        "fmm_path_length_target_to_source": fmm_len_t2s,
        "fmm_path_length_source_to_target": fmm_len_s2t,
        "fmm_symmetry_rel_diff": abs(fmm_len_t2s - fmm_len_s2t) / fmm_len,
        "fmm_path_vs_distance_rel_diff": abs(fmm_len_t2s - dist_at_target) / dist_at_target,
        "fmm_distance_symmetry_rel_diff": abs(dist_at_target - dist_at_source) / dist_at_target,
    }
    slug = {"4-connected": "graph4", "8-connected": "graph8", "8-connected, √2 weights": "graph8w"}
    for variant in GRAPH_VARIANTS:
        for direction in ("s2t", "t2s"):
            path, glen = graph[variant, direction]
            name = f"{slug[variant]}_{direction}"
            numbers[f"{name}_graph_length"] = glen
            numbers[f"{name}_euclidean_length"] = polyline_length(path)
            numbers[f"{name}_steps"] = int(len(path) - 1)
        numbers[f"{slug[variant]}_euclidean_over_fmm"] = numbers[f"{slug[variant]}_s2t_euclidean_length"] / fmm_len
        numbers[f"{slug[variant]}_graph_length_over_fmm"] = numbers[f"{slug[variant]}_s2t_graph_length"] / fmm_len
    numbers.update({k: round(v, 3) for k, v in timings.items()})
    return part_result(PART, TITLE, fig_list, numbers, _answers(numbers),
                       data_source)


def _mask_digest(mask):
    import hashlib

    return hashlib.sha256(np.packbits(mask).tobytes() + str(mask.shape).encode()).hexdigest()


def _all_graph_paths(free, source, target, progress):
    from tqdm import tqdm

    graph, pixels, index = pixel_graph(free)
    out = {}
    jobs = [(v, d) for v in GRAPH_VARIANTS for d in ("s2t", "t2s")]
    for variant, direction in tqdm(jobs, desc="maze Dijkstra", disable=not progress, leave=False):
        start, goal = (source, target) if direction == "s2t" else (target, source)
        path, length = graph_path(graph, pixels, index, start, goal, variant)
        out[f"{variant}|{direction}"] = path
        out[f"{variant}|{direction}|len"] = np.float64(length)
    return out


def _answers(x):
    f = x["fmm_path_length_target_to_source"]
    b = x["fmm_path_length_source_to_target"]
    d = x["fmm_distance_at_target"]
    g4, g8 = x["graph4_s2t_euclidean_length"], x["graph8_s2t_euclidean_length"]
    h8 = x["graph8_s2t_graph_length"]
    g8w = x["graph8w_s2t_graph_length"]
    return [
        {"question": "What speed/slowness represents walls and the image border?",
         "answer": (f"Slowness 1 (speed 1) on free pixels and slowness ∞ (speed 0) on walls, "
                    f"which are the pixels darker than Otsu's threshold {x['wall_threshold_grey']:.3f} "
                    f"of the grey levels ({x['free_pixels']} free pixels). Fast marching never "
                    f"accepts an infinite-slowness cell and the stencil has no neighbour outside the "
                    f"array, so walls and the image border are both impassable.")},
        {"question": "Is the path length the same when source and target are swapped (symmetry)?",
         "answer": (f"Target→source path {f:.1f} px, source→target path {b:.1f} px: they differ by "
                    f"{100 * x['fmm_symmetry_rel_diff']:.2f}%. The distance map value at the target is "
                    f"{d:.1f} px, {100 * x['fmm_path_vs_distance_rel_diff']:.2f}% from the traced "
                    f"length; swapping the roles gives {x['fmm_distance_at_source_swapped']:.1f} px "
                    f"({100 * x['fmm_distance_symmetry_rel_diff']:.2f}% apart). The geodesic distance "
                    f"is symmetric; the residual differences are discretisation errors of the "
                    f"distance map and of the gradient descent, which start from different ends."
                    + (" The traced curves are shorter than the distance value: the descent slides "
                       "along walls at sub-pixel distance and cuts every corner, while the marching "
                       "front only spreads through free cell centres and turns each wall corner "
                       "with an O(h) first-order error, so the map slightly overestimates the "
                       "corridor length." if f < d else ""))},
        {"question": "How do the graph (Dijkstra) paths compare with FMM, and why?",
         "answer": (f"Measured as Euclidean polylines through pixel centres, the 4-connected path is "
                    f"{g4:.1f} px ({100 * (g4 / f - 1):+.1f}% vs FMM {f:.1f} px) and the 8-connected "
                    f"unweighted path {g8:.1f} px ({100 * (g8 / f - 1):+.1f}%). The 8-connected graph "
                    f"distance itself, counting every edge as 1, is {h8:.0f} "
                    f"({100 * (h8 / f - 1):+.1f}%), and with √2 diagonal weights {g8w:.1f} "
                    f"({100 * (g8w / f - 1):+.1f}%). This is metrication: a graph measures length "
                    f"only along its lattice directions. The 4-neighbour graph measures the L1 "
                    f"(Manhattan) length |dx|+|dy|, up to √2 too long off-axis; the unweighted "
                    f"8-neighbour graph measures max(|dx|,|dy|), which undercounts diagonal steps, "
                    f"so its optimal paths zig-zag freely (many equal-cost paths, one picked by "
                    f"tie-breaking) and are longer as curves; √2 weights bound the error by "
                    f"1/cos(22.5°) ≈ 1.082 but do not remove it. FMM solves the continuous eikonal "
                    f"equation, so its path cuts corners at any angle. The graph paths are longer "
                    f"than the FMM path by {100 * (g4 / f - 1):.1f}% (4-connected) and "
                    f"{100 * (g8 / f - 1):.1f}% (8-connected) although the maze's corridors are "
                    f"axis-aligned; the excess comes from the turns and the diagonal runs across "
                    f"junctions, and would grow in open, diagonal terrain.")},
    ]


# --------------------------------------------------------------------------- figures
_COLOURS = {"fmm": "#d62728", "fmm_back": "#17becf", "4-connected": "#1f77b4",
            "8-connected": "#ff7f0e", "8-connected, √2 weights": "#2ca02c"}


def _figures(part_dir, grey, walls, from_source, source, target, path_t2s, path_s2t, graph):
    from eikgeo._io import save_figure
    from eikgeo._plotting import image_axes, mark_points, pixel_axes, plot_path, show_field

    points, labels = (source, target), ("source", "target")
    figures = []
    len_t2s, len_s2t = polyline_length(path_t2s), polyline_length(path_s2t)

    fig, axes = image_axes(grey.shape, width=10)
    ax = axes[0, 0]
    show_field(ax, np.where(walls, np.nan, from_source), cmap="magma_r", background=grey,
               label="geodesic distance from the source (px)",
               title="FMM distance from the source (walls black) and the path target → source")
    plot_path(ax, path_t2s, color="#00c0ff", lw=1.6, label=f"gradient descent, {len_t2s:.1f} px")
    mark_points(ax, points, labels, color="#00ff66")
    ax.legend(loc="lower right", fontsize=8)
    figures.append(("maze_distance.png", save_figure(fig, part_dir / "maze_distance.png"),
                    "Fast-marching distance map from the source inside the maze (slowness 1 in "
                    "corridors, ∞ on walls), with the shortest path found by descending its "
                    "gradient from the target."))

    fig, axes = image_axes(grey.shape, width=10)
    ax = axes[0, 0]
    ax.imshow(grey, cmap="gray", interpolation="nearest")
    plot_path(ax, path_t2s, color=_COLOURS["fmm"], lw=2.2, label=f"target → source: {len_t2s:.1f} px")
    plot_path(ax, path_s2t, color=_COLOURS["fmm_back"], lw=1.1, ls="--",
              label=f"source → target: {len_s2t:.1f} px")
    mark_points(ax, points, labels)
    pixel_axes(ax, "FMM shortest paths in both directions")
    ax.legend(loc="lower right", fontsize=8)
    figures.append(("maze_fmm_both_directions.png",
                    save_figure(fig, part_dir / "maze_fmm_both_directions.png"),
                    "FMM paths traced from the target on the source's distance map (solid) and from "
                    "the source on the target's map (dashed): symmetry."))

    fig, axes = image_axes(grey.shape, ncols=2, width=14)
    for ax, variant in zip(axes[0], ("4-connected", "8-connected")):
        ax.imshow(grey, cmap="gray", interpolation="nearest")
        plot_path(ax, path_t2s, color=_COLOURS["fmm"], lw=2.0, label=f"FMM: {len_t2s:.1f} px")
        for direction, ls in (("s2t", "-"), ("t2s", ":")):
            path, _ = graph[variant, direction]
            arrow = "source → target" if direction == "s2t" else "target → source"
            plot_path(ax, path, color=_COLOURS[variant], lw=1.1, ls=ls,
                      label=f"Dijkstra {arrow}: {polyline_length(path):.1f} px")
        mark_points(ax, points, labels)
        pixel_axes(ax, f"networkx Dijkstra, {variant} unweighted graph")
        ax.legend(loc="lower right", fontsize=7)
    figures.append(("maze_dijkstra.png", save_figure(fig, part_dir / "maze_dijkstra.png"),
                    "Dijkstra shortest paths on the unweighted 4- and 8-connected pixel graphs, both "
                    "directions, over the FMM path; lengths are Euclidean polyline lengths through "
                    "pixel centres."))

    figures.append(_zoom_figure(part_dir, grey, walls, path_t2s, graph))
    return [(name, caption) for name, _, caption in figures]


def _zoom_figure(part_dir, grey, walls, path_fmm, graph):
    from scipy.spatial import cKDTree

    from eikgeo._io import save_figure
    from eikgeo._plotting import pixel_axes, plot_path
    import matplotlib.pyplot as plt

    reference, _ = graph["8-connected", "s2t"]
    gap, _ = cKDTree(path_fmm).query(reference)
    centre = reference[int(np.argmax(gap))]
    half = max(12, int(min(grey.shape) / 12))
    r0, c0 = (int(max(0, centre[k] - half)) for k in (0, 1))
    r1, c1 = min(grey.shape[0], r0 + 2 * half), min(grey.shape[1], c0 + 2 * half)
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    ax.imshow(~walls, cmap="gray", vmin=-0.6, vmax=1, interpolation="nearest")
    plot_path(ax, path_fmm, color=_COLOURS["fmm"], lw=2.4, label="FMM (gradient descent)")
    for variant in GRAPH_VARIANTS:
        path, _ = graph[variant, "s2t"]
        plot_path(ax, path, color=_COLOURS[variant], lw=1.2, marker=".", ms=4,
                  label=f"Dijkstra {variant}")
    ax.set_xlim(c0 - 0.5, c1 - 0.5)
    ax.set_ylim(r1 - 0.5, r0 - 0.5)
    pixel_axes(ax, f"Zoom where the 8-connected path strays most from FMM ({gap.max():.1f} px)")
    ax.legend(loc="best", fontsize=7, framealpha=0.85)
    name = "maze_metrication_zoom.png"
    return (name, save_figure(fig, part_dir / name),
            "Close-up of the paths over the thresholded walls (dark): dots are pixel centres. Graph "
            "paths move only along lattice directions (metrication); the FMM path cuts corners at "
            "any angle.")
