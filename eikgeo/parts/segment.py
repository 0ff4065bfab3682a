"""Part 3 — segmentation by the four-pronged geodesic active contour.

The contour is four minimal geodesics of the metric ``g ds`` with the edge-stopping weight
``g = 1 / (1 + λ |∇(K_σ * I)|)`` between four points, the points moved at each iteration to the
midpoints (equal geodesic distance to both ends) of their geodesics, until the energy
``E = Σ_i D_{p_i}(p_{i+1})`` settles.

Contours are judged by what they cover: the region inside the final closed contour is a mask
(:func:`contour_mask`), compared by IoU and by the parts of the object it leaves out
(:func:`coverage`) with a reference for every built-in image: the horse silhouette of
scikit-image, the exact mask of a generated star (`eikgeo.parts.shared.procedural`), and for
scikit-image's other pictures an outline drawn once and kept
(`eikgeo.parts.shared.segment_references`). A contour that collapsed or leaked is flagged
(:func:`contour_check`) and warned about (`ContourWarning`).

Steps: :func:`load_cases`, :func:`segment_case` (cached), :func:`case_numbers`,
:func:`write_outputs` / :func:`draw_figures`, :func:`segment_answers`.
"""

import argparse
import math
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import skimage.data
from scipy import ndimage
from scipy.ndimage import gaussian_gradient_magnitude, map_coordinates
from skimage.color import rgb2gray
from skimage.transform import rescale

import fmm
from eikgeo.parts.shared.plotting import (
    figure_to_rgb,
    image_axes,
    legend_below,
    output_path,
    pixel_axes,
    plot_path,
    save_gif,
    show_field,
    write_mask_png,
    write_xy_csv,
)
from eikgeo.parts.shared.procedural import star_on_texture
from eikgeo.parts.shared.segment_references import REFERENCES
from eikgeo.parts.texts import segment as text
from eikgeo.report.answers import answer, row
from eikgeo.runtime.io import InputError, cached_arrays, load_converted_image, save_figure
from eikgeo.runtime.options import Option, existing_file, positive_float, positive_int
from eikgeo.runtime.print_size import FULL_WIDTH_IN, HALF_WIDTH_IN, figure_record, print_style
from meshgeo import Progress, code_key, content_key, resolve_n_jobs

PART = "segment"
TITLE = "Segmentation by the four-pronged geodesic active contour"

#: Gain λ on the gradient magnitude. Images are grey levels in [0, 1] and ``|∇(K_σ * I)|`` is in
#: grey levels per pixel, so a sharp unit step smoothed at σ = 2 px has |∇| ≈ 1/(σ√(2π)) ≈ 0.2:
#: with λ = 1 (the formula read literally) g would only drop to 0.83 on the strongest edge and
#: every geodesic would cut straight across the object. λ = 100 puts g ≈ 0.05 on such an edge and
#: ≈ 0.25 on a 0.15-contrast edge, i.e. the same as using grey levels 0–255 with λ ≈ 0.4.
DEFAULT_GAIN = 100.0
DEFAULT_SIGMA = 2.0
#: Stop when |E_t − E_{t−1}| < RELATIVE_EPS · E_0.
RELATIVE_EPS = 1e-3
MAX_ITERATIONS = 40
#: Settings tried on the images with a reference (each varied alone around the chosen one).
SWEEP_SIGMAS = (1.0, 2.0, 3.0, 4.0)
SWEEP_GAINS = (10.0, 100.0, 1000.0)
#: A contour enclosing less than this fraction of its box has collapsed. In a loosely drawn box
#: (a margin of a quarter of the object's size on each side, 1.5× its extent each way) a square
#: fills 44% of the box and a disc 35%; below 15% the contour holds less than half of what a
#: compact object would, so it has shrunk onto a part (or the box is far larger than the
#: object). A spiky object fills less (a regular five-pointed star 14.5% of such a box) and
#: needs a tighter box to avoid the warning. A contour at 7.8% of a box drawn around a whole
#: object passed the earlier 5% unflagged.
COLLAPSED_AREA = 0.15
#: A contour lying along the box's sides (within `BOX_NEAR_PX`) or outside the box for this share
#: of its length or more has leaked: an outline that found the object leaves the box except where
#: the object touches it (a disc inscribed in its box comes within 2 px of it along 36% of its
#: length at radius 50 px, 9% at 200 px), so a contour that hugs the box for half its length was
#: shaped by the box (or ran past it), not by the object's edges.
LEAKED_ON_BOX = 0.5
BOX_NEAR_PX = 2.0
#: IoU verdicts, fixed before the references were drawn and not tuned: at least 0.8 the contour
#: succeeds (it follows the outline but for small parts); below 0.5 it fails (0.5 is PASCAL VOC's
#: criterion for a detection to count as finding the object at all); between, it is partial.
IOU_SUCCESS = 0.8
IOU_FAILURE = 0.5
#: Missed parts smaller than this fraction of the object are not listed.
MISSED_PART_MIN = 0.01

#: Built-in test images (scikit-image ships them, or generated): name, kind, box (x0, y0, x1, y1)
#: in the image's own pixels, σ (px, after scaling), scale, and why that σ. Every σ was set by
#: hand per image; the star's was picked from its IoU sweep (`SIGMA_FROM_SWEEP`). None comes from
#: a rule blind to the references, which is why the report shows the sweep over σ and λ.
BUILTIN_IMAGES = (
    ("shepp_logan_phantom", "clear background", (30, 4, 370, 396), 2.0, 1.0,
     "the phantom is noise-free, so the smallest σ that still bridges its thin outer ring"),
    ("retina", "clear background", (14, 14, 1396, 1396), 3.0, 0.3,
     "the vessels inside the disc would otherwise give edges as strong as its rim"),
    ("horse", "clear background", (8, 8, 392, 320), 2.0, 1.0,
     "the silhouette is binary, and a small σ keeps the two edges of each thin leg apart"),
    ("star", "textured background", (40, 16, 280, 224), 1.0, 1.0,
     "the IoU sweep on its known mask (see the tuning answer) prefers it: the noise is weaker than "
     "the star's edge, and larger σ rounds off the arms"),
    ("coffee", "cluttered", (40, 4, 595, 396), 3.0, 1.0,
     "the saucer's and table's texture would otherwise compete with the cup's outline"),
    ("astronaut", "cluttered", (150, 15, 330, 230), 2.0, 1.0,
     "the face and helmet edges are fine; larger σ merges them with the background clutter"),
)
#: Built-in images whose σ was picked from the IoU sweep against their own reference.
SIGMA_FROM_SWEEP = ("star",)


class ContourWarning(UserWarning):
    """A final contour that collapsed or leaked (`contour_check`); the message names the image,
    the area inside the contour as a share of its box and what to try."""


def _box_option(text_):
    try:
        return parse_box(text_)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).replace("--box ", "")) from None


OPTIONS = (
    Option("image", "image to segment (grey, RGB or RGBA; repeat for several); default: the "
           "built-in set (scikit-image's and a generated star)", existing_file, repeat=True,
           metavar="PATH"),
    Option("box", "bounding box X0,Y0,X1,Y1 around the object, in pixels (x = column); once for "
           "all images or once per --image; default: the image inset by 5%", _box_option,
           repeat=True, metavar="X0,Y0,X1,Y1"),
    Option("truth", "ground-truth mask of each --image (white or nonzero = object), of the "
           "image's size, one per --image in the same order; adds the IoU to the numbers",
           existing_file, repeat=True, metavar="PATH"),
    Option("sigma", "Gaussian smoothing σ in pixels for the edge weight (default: per built-in "
           "image, 2 for user images)", positive_float, metavar="S"),
    Option("gain", "gain λ in g = 1/(1 + λ|∇(K_σ*I)|), grey levels in [0, 1] (default "
                   f"{DEFAULT_GAIN:g})",
           positive_float, metavar="LAMBDA"),
    Option("eps", f"stop when |E_t - E_(t-1)| < eps * E_0 (default {RELATIVE_EPS:g})",
           positive_float, metavar="EPS"),
    Option("max_iterations", f"upper bound on the iterations (default {MAX_ITERATIONS})",
           positive_int, metavar="N"),
)


# --------------------------------------------------------------------------- the method
def grey_image(image):
    """Grey levels in [0, 1] from a bool, grey, grey+alpha or RGB(A) image of any real dtype
    (alpha ignored)."""
    image = np.asarray(image)
    if image.dtype == bool:
        return image.astype(float)
    if not (np.issubdtype(image.dtype, np.integer) or np.issubdtype(image.dtype, np.floating)):
        raise TypeError(f"`image` must hold integers or floats; got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 2:
        image = image[..., 0]
    if image.ndim == 3 and image.shape[2] == 4:
        image = image[..., :3]
    if image.ndim == 3 and image.shape[2] == 3:
        if np.issubdtype(image.dtype, np.integer):
            image = image.astype(float) / np.iinfo(image.dtype).max
        return rgb2gray(image)
    if image.ndim != 2:
        raise ValueError(f"`image` must be (h, w), (h, w, 2), (h, w, 3) or (h, w, 4); got shape "
                         f"{image.shape}")
    if np.issubdtype(image.dtype, np.integer):
        return image.astype(float) / np.iinfo(image.dtype).max
    image = image.astype(float)
    lo, hi = float(image.min()), float(image.max())
    return (image - lo) / (hi - lo) if hi > lo else np.zeros_like(image)


def edge_weight(grey, sigma, *, gain=DEFAULT_GAIN):
    """``g = 1 / (1 + gain · |∇(K_σ * I)|)`` for a grey image in [0, 1].

    ``∇(K_σ * I)`` is the convolution with derivatives of a Gaussian of standard deviation
    ``sigma`` pixels (``scipy.ndimage.gaussian_gradient_magnitude``); the magnitude is in grey
    levels per pixel. Values lie in (0, 1].
    """
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"`sigma` must be a finite number > 0; got {sigma}")
    if not (np.isfinite(gain) and gain > 0):
        raise ValueError(f"`gain` must be a finite number > 0; got {gain}")
    return 1.0 / (1.0 + gain * gaussian_gradient_magnitude(np.asarray(grey, float), sigma))


def box_corners(box, shape):
    """The four corners (row, col) of box (x0, y0, x1, y1), clockwise on screen from top-left."""
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    h, w = shape
    if not (0 <= x0 < x1 < w and 0 <= y0 < y1 < h):
        raise ValueError(f"`box` (x0, y0, x1, y1) must satisfy 0 <= x0 < x1 < {w} and "
                         f"0 <= y0 < y1 < {h} for this {w}×{h} image; got {tuple(box)}")
    return np.array([(y0, x0), (y0, x1), (y1, x1), (y1, x0)], np.int64)


def geodesic_midpoint(path, dist_a, dist_b):
    """The point of ``path`` where the two distance maps are equal, and its parameter.

    ``path`` runs from the point b (where ``dist_b = 0``) to the point a (``dist_a = 0``), so
    ``dist_a − dist_b`` goes from ``+D`` to ``−D``; the zero crossing is found on the polyline
    by linear interpolation of the bilinearly sampled maps.
    """
    a = map_coordinates(_finite(dist_a), path.T, order=1, mode="nearest")
    b = map_coordinates(_finite(dist_b), path.T, order=1, mode="nearest")
    diff = a - b
    sign_change = np.nonzero((diff[:-1] > 0) & (diff[1:] <= 0))[0]
    if len(sign_change) == 0:
        return path[len(path) // 2].copy()
    k = int(sign_change[0])
    w = diff[k] / (diff[k] - diff[k + 1])
    return (1 - w) * path[k] + w * path[k + 1]


def _finite(dist):
    """Distance map with inf (cells the march did not reach) replaced by a large finite value, so
    bilinear sampling next to them gives large numbers instead of NaN (0 · inf)."""
    finite = np.isfinite(dist)
    return dist if finite.all() else np.where(finite, dist, 2 * dist[finite].max() + 1)


def four_pronged(g, box, *, eps=RELATIVE_EPS, max_iterations=MAX_ITERATIONS, n_jobs=None,
                 progress=False, label="segment"):
    """Run the four-pronged geodesic segmentation on the weight ``g``.

    Parameters
    ----------
    g : (h, w) float64 array
        Traversal cost (slowness), > 0.
    box : (x0, y0, x1, y1)
        Bounding box around the object; its corners are the initial points.
    eps : float
        Stop when the energy changes by less than ``eps · E_0`` between iterations.
    max_iterations : int
        Upper bound on the number of iterations.
    n_jobs : int, optional
        Threads for the four distance maps of an iteration (None = all cores; at most four used).

    Returns
    -------
    dict with
        ``points`` : (t, 4, 2) int64 — the points at each iteration (row, col);
        ``energy`` : (t,) float64 — ``Σ_i D_{p_i}(p_{i+1})`` at each iteration;
        ``path_integral`` : (t,) float64 — ``Σ_i ∫ g ds`` along the four traced geodesics;
        ``paths`` : list of t lists of four (m, 2) float arrays — the geodesics ``p_{i+1} → p_i``;
        ``converged`` : bool — the energy criterion was met, or the point set repeated;
        ``stop_reason`` : str.

    Notes
    -----
    On a closed contour the midpoint map moves the four points half a side along it, so a settled
    contour can carry two interleaved point sets that alternate forever, with slightly different
    energies (the geodesics between them cut corners differently): |E_t − E_(t−1)| then never drops
    below ε. Such a cycle is detected (the same set of points seen before) and stops the loop
    too, as further iterations only repeat energies already computed.

    Each distance map is marched only until both neighbouring points are accepted (``stop_at``);
    the geodesics and midpoints only use values below those arrival times.
    """
    points = box_corners(box, g.shape)
    history, energies, integrals, all_paths = [], [], [], []
    converged, stop_reason, seen = False, f"iteration cap {max_iterations}", {}
    with ThreadPoolExecutor(max_workers=min(4, resolve_n_jobs(n_jobs))) as pool, \
            Progress(max_iterations, progress=progress, desc=label) as bar:
        for _ in range(max_iterations):
            neighbours = [points[[(i - 1) % 4, (i + 1) % 4]] for i in range(4)]
            maps = list(pool.map(lambda i: fmm.travel_time(g, points[i], stop_at=neighbours[i]),
                                 range(4)))
            energy, integral, paths, new_points = 0.0, 0.0, [], []
            for i in range(4):
                j = (i + 1) % 4
                energy += float(maps[i][tuple(points[j])])
                if (points[i] == points[j]).all():
                    path = points[[i]].astype(float)
                else:
                    path = fmm.trace_path(maps[i], points[j])
                    integral += fmm.path_cost(path, g)
                paths.append(path)
                new_points.append(geodesic_midpoint(path, maps[i], maps[j]))
            history.append(points.copy())
            energies.append(energy)
            integrals.append(integral)
            all_paths.append(paths)
            bar.advance()
            if len(energies) > 1 and abs(energies[-1] - energies[-2]) < eps * energies[0]:
                converged, stop_reason = True, "energy change below ε"
                break
            seen[frozenset(map(tuple, points.tolist()))] = len(history) - 1
            points = np.clip(np.rint(new_points).astype(np.int64), 0, np.array(g.shape) - 1)
            earlier = seen.get(frozenset(map(tuple, points.tolist())))
            if earlier is not None:
                converged = True
                period = len(history) - earlier
                stop_reason = ("points no longer move" if period == 1 else
                               f"point set repeats (cycle of period {period})")
                break
    return {"points": np.array(history), "energy": np.array(energies),
            "path_integral": np.array(integrals), "paths": all_paths, "converged": converged,
            "stop_reason": stop_reason}


# --------------------------------------------------------------------------- contour -> mask
def closed_contour(paths):
    """The closed contour p_0 → p_1 → p_2 → p_3 → p_0 from the four geodesics of one iteration.

    ``paths[i]`` runs from ``p_{i+1}`` to ``p_i`` (as `four_pronged` traces it), so each is
    reversed; the result is an (m, 2) float array of (row, col), first point repeated at the end.
    """
    loop = np.vstack([np.asarray(p, float)[::-1] for p in paths])
    return np.vstack([loop, loop[:1]])


def fill_polygon(rows, cols, shape):
    """Pixels whose centres lie inside the closed polygon (``rows``, ``cols``), even-odd rule.

    A scan line per pixel row: each edge crosses the rows in ``[min(r0, r1), max(r0, r1))``
    (half-open, so a vertex on a row is counted once), the crossings of a row are sorted and the
    pixels between the first and second, third and fourth, ... are filled. Cost
    O(vertices + crossings + pixels filled), where `skimage.draw.polygon` tests every pixel of the
    polygon's bounding box against every edge (4 s for the retina's contour at 1411² px).
    """
    h, w = shape
    mask = np.zeros(shape, bool)
    r0, c0 = np.asarray(rows, float), np.asarray(cols, float)
    r1, c1 = np.roll(r0, -1), np.roll(c0, -1)
    lo, hi = np.minimum(r0, r1), np.maximum(r0, r1)
    first = np.clip(np.ceil(lo), 0, h).astype(np.int64)
    stop = np.clip(np.ceil(hi), 0, h).astype(np.int64)      # rows first..stop-1: lo <= r < hi
    count = np.maximum(stop - first, 0)
    if not count.sum():
        return mask
    edge = np.repeat(np.arange(len(r0)), count)
    row = first[edge] + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
    t = (row - r0[edge]) / (r1[edge] - r0[edge])
    col = c0[edge] + t * (c1[edge] - c0[edge])
    order = np.lexsort((col, row))
    row, col = row[order], col[order]
    starts = np.searchsorted(row, np.arange(h))
    rank = np.arange(len(row)) - starts[row]                 # 0, 1, 2, ... within each row
    enter = np.nonzero(rank[:-1] % 2 == 0)[0]               # a crossing into the interior ...
    enter = enter[row[enter] == row[enter + 1]]             # ... and the next one, out of it
    a = np.clip(np.ceil(col[enter]), 0, w).astype(np.int64)
    b = np.clip(np.floor(col[enter + 1]) + 1, 0, w).astype(np.int64)
    for r, x0, x1 in zip(row[enter], a, b):
        if x1 > x0:
            mask[r, x0:x1] = True
    return mask


def contour_mask(contour, shape):
    """Pixels inside the closed polygon ``contour`` (row, col), boundary pixels included.

    The interior follows the even-odd rule (`fill_polygon`), so a contour that folds onto
    itself encloses (almost) nothing.
    """
    contour = np.asarray(contour, float)
    mask = fill_polygon(contour[:, 0], contour[:, 1], shape)
    edge = np.rint(contour).astype(np.int64)
    edge = edge[(edge[:, 0] >= 0) & (edge[:, 0] < shape[0])
                & (edge[:, 1] >= 0) & (edge[:, 1] < shape[1])]
    mask[edge[:, 0], edge[:, 1]] = True
    return mask


def _where(point, box):
    """'upper left', 'lower centre', ... of ``point`` (row, col) within ``box`` (r0, c0, r1, c1)."""
    r0, c0, r1, c1 = box
    v = ("upper", "middle", "lower")[min(2, int(3 * (point[0] - r0) / max(r1 - r0, 1)))]
    h = ("left", "centre", "right")[min(2, int(3 * (point[1] - c0) / max(c1 - c0, 1)))]
    return f"{v} {h}"


def coverage(mask, truth):
    """IoU of ``mask`` with ``truth``, the covered and extra fractions, and the missed parts.

    Returns
    -------
    dict
        ``iou``, ``covered`` (|mask ∩ truth| / |truth|), ``extra`` (|mask \\ truth| / |mask|),
        ``missed_parts``: the connected pieces of ``truth \\ mask`` grouped by where they lie in
        the object's bounding box (thirds: upper/middle/lower × left/centre/right), those above
        `MISSED_PART_MIN` of the object, largest first: ``{"where", "fraction", "count"}``.
    """
    mask, truth = np.asarray(mask, bool), np.asarray(truth, bool)
    if mask.shape != truth.shape:
        raise ValueError(f"`mask` and `truth` must have one shape; got {mask.shape}, {truth.shape}")
    if not truth.any():
        raise ValueError("`truth` is empty: no object to compare with")
    inter, union = (mask & truth).sum(), (mask | truth).sum()
    rows, cols = np.nonzero(truth)
    box = (rows.min(), cols.min(), rows.max() + 1, cols.max() + 1)
    labels, count = ndimage.label(truth & ~mask)
    groups = {}
    if count:
        sizes = ndimage.sum_labels(np.ones_like(labels), labels, index=np.arange(1, count + 1))
        centres = ndimage.center_of_mass(np.ones_like(labels), labels, np.arange(1, count + 1))
        for size, centre in zip(sizes, centres):
            group = groups.setdefault(_where(centre, box), [0.0, 0])
            group[0] += size / truth.sum()
            group[1] += 1
    parts = [{"where": w, "fraction": float(f), "count": int(n)}
             for w, (f, n) in sorted(groups.items(), key=lambda kv: -kv[1][0])
             if f >= MISSED_PART_MIN]
    return {"iou": float(inter / union), "covered": float(inter / truth.sum()),
            "extra": float((mask & ~truth).sum() / max(mask.sum(), 1)), "missed_parts": parts}


def reference_mask(name, shape):
    """The reference mask of scikit-image picture ``name`` (`segment_references.REFERENCES`):
    its outline rasterised at the picture's own ``shape`` (rows, cols), boundary included."""
    if name not in REFERENCES:
        raise ValueError(f"no reference outline for {name!r}; there are outlines for "
                         f"{', '.join(sorted(REFERENCES))}")
    xy = np.asarray(REFERENCES[name]["vertices_xy"], float)
    return contour_mask(np.vstack([xy, xy[:1]])[:, ::-1], shape)


def reference_tolerance_px(how):
    """How far (px) a reference outline may lie off the object's outline, by how it was made:
    3 px placed by eye, 1 px traced and simplified to 1 px, 0 for an exact mask."""
    how = how.lower()
    return 3.0 if "by eye" in how else 1.0 if "traced" in how else 0.0


def iou_range(mask, truth, tolerance_px):
    """(lowest, highest) IoU of ``mask`` with ``truth`` grown or shrunk by ``tolerance_px``: the
    IoU's spread if the reference outline were off by that much all round."""
    iou = coverage(mask, truth)["iou"]
    if tolerance_px <= 0:
        return iou, iou
    grown = ndimage.distance_transform_edt(~truth) <= tolerance_px
    shrunk = ndimage.distance_transform_edt(truth) > tolerance_px
    values = [iou] + [coverage(mask, t)["iou"] for t in (grown, shrunk) if t.any()]
    return min(values), max(values)


def contour_check(contour, box, area_over_box):
    """Whether a final contour collapsed or leaked.

    Parameters
    ----------
    contour : (m, 2) float array
        The closed contour (row, col) on the grid the method ran on.
    box : (x0, y0, x1, y1)
        Its box on that grid.
    area_over_box : float
        Area inside the contour over the box's area.

    Returns
    -------
    dict
        ``state``: ``"collapsed"`` (area below `COLLAPSED_AREA` of the box), ``"leaked"`` (at
        least `LEAKED_ON_BOX` of the contour's length within `BOX_NEAR_PX` of the box's sides or
        outside the box) or ``"ok"``; ``area_over_box``; ``on_box_share``.
    """
    contour = np.asarray(contour, float)
    x0, y0, x1, y1 = box
    mid = 0.5 * (contour[1:] + contour[:-1])
    length = np.hypot(*np.diff(contour, axis=0).T)
    r, c = mid[:, 0], mid[:, 1]
    inside = (r > y0) & (r < y1) & (c > x0) & (c < x1)
    to_side = np.minimum.reduce([r - y0, y1 - r, c - x0, x1 - c])
    on_box = ~inside | (to_side <= BOX_NEAR_PX)
    share = float(length[on_box].sum() / length.sum()) if length.sum() > 0 else 1.0
    state = ("collapsed" if area_over_box < COLLAPSED_AREA else
             "leaked" if share >= LEAKED_ON_BOX else "ok")
    return {"state": state, "area_over_box": float(area_over_box), "on_box_share": share}


def contour_warning(name, check, *, gain, eps, sigma):
    """The `ContourWarning` message for a flagged `contour_check`, or None when it is ``"ok"``."""
    area = 100 * check["area_over_box"]
    if check["state"] == "collapsed":
        return text.WARN_COLLAPSED.format(name=name, area_pct=area,
                                          limit_pct=100 * COLLAPSED_AREA, gain=gain, eps=eps)
    if check["state"] == "leaked":
        return text.WARN_LEAKED.format(name=name, area_pct=area,
                                       on_box_pct=100 * check["on_box_share"],
                                       limit_pct=100 * LEAKED_ON_BOX, gain=gain, sigma=sigma)
    return None


def iou_verdict(iou):
    """``"succeeds"`` (IoU ≥ `IOU_SUCCESS`), ``"fails"`` (IoU < `IOU_FAILURE`) or ``"partial"``."""
    return "succeeds" if iou >= IOU_SUCCESS else "fails" if iou < IOU_FAILURE else "partial"


# --------------------------------------------------------------------------- inputs
def parse_box(text_):
    """``"X0,Y0,X1,Y1"`` → a tuple of four ints (ValueError naming the option otherwise)."""
    parts = str(text_).replace(" ", "").split(",")
    try:
        values = tuple(int(float(p)) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4:
        raise ValueError(f"--box must be four numbers X0,Y0,X1,Y1; got {text_!r}")
    return values


@dataclass
class Case:
    """One image to segment, on the grid the method runs on (``scale`` grid px per input px)."""

    name: str
    kind: str
    grey: np.ndarray
    box: tuple
    sigma: float
    sigma_reason: str
    description: str
    input_shape: tuple
    scale: float = 1.0
    truth: np.ndarray | None = None   # at the input's size
    truth_source: str = ""            # what the reference is, how it was made
    truth_tolerance_px: float = 0.0   # how far the reference's outline may be off
    sigma_from_sweep: bool = False    # σ picked from the IoU sweep against this reference


def _builtin(name):
    """(grey image, reference mask, what the reference is, its tolerance in px, description) of
    a built-in image."""
    if name == "star":
        grey, truth = star_on_texture()
        return (grey, truth, "the exact mask it was generated with", 0.0,
                "a generated star on texture (its mask known)")
    grey = grey_image(getattr(skimage.data, name)())
    if name == "horse":  # the horse is the dark (False) part
        return (grey, ~skimage.data.horse(), "scikit-image's silhouette itself", 0.0,
                "scikit-image's horse")
    ref = REFERENCES[name]
    how = ref["how"]
    made = "traced by a rule" if "traced" in how else "drawn by eye"
    return (grey, reference_mask(name, grey.shape),
            f"an outline {made} (segment_references.py): {ref['object']}",
            reference_tolerance_px(how), f"scikit-image's {name}")


def _as_list(value):
    if value is None:
        return []
    return list(value) if isinstance(value, (list, tuple)) and value and isinstance(
        value[0], (list, tuple, str, Path)) else [value]


def load_truth(path, shape):
    """A ground-truth mask file (white or nonzero = object) of the given shape, as bool."""
    truth = load_converted_image(path, "ground-truth mask (--truth)", grey_image) > 0.5
    if truth.shape != tuple(shape):
        raise InputError(f"ground-truth mask (--truth) {path} is {truth.shape[1]}×{truth.shape[0]} "
                         f"px; its image is {shape[1]}×{shape[0]} px")
    if not truth.any():
        raise InputError(f"ground-truth mask (--truth) {path} marks no object pixel (all black)")
    return truth


def _check_counts(images, boxes, truths):
    """Raise `InputError` unless the numbers of --image, --box and --truth fit together."""
    if truths and len(truths) != len(images):
        raise InputError(f"give one --truth per --image; got {len(truths)} masks for {len(images)} "
                         f"images")
    if boxes and not images:
        raise InputError("--box needs --image (the built-in images have their own boxes)")
    if images and len(boxes) not in (0, 1, len(images)):
        raise InputError(f"give --box once (for every image) or once per --image; got {len(boxes)} "
                         f"boxes for {len(images)} images")


def missing_inputs(image=None, box=None, truth=None, **_):
    """The command line's check before any work: the counts of --image, --box and --truth."""
    try:
        _check_counts(_as_list(image), _as_list(box), _as_list(truth))
    except InputError as exc:
        return [str(exc)]
    return []


def load_cases(image=None, box=None, sigma=None, quick=False, truth=None):
    """The list of `Case` to segment: the user's images (``image``: a path or a list) or the
    built-in set. ``box``: one box for all images or one per image; ``truth``: one ground-truth
    mask per image."""
    images = [Path(p) for p in _as_list(image)]
    truths = [Path(p) for p in _as_list(truth)]
    boxes = [parse_box(b) if isinstance(b, str) else tuple(b) for b in _as_list(box)]
    _check_counts(images, boxes, truths)
    cases = []
    if images:
        stems = [p.stem for p in images]
        repeated = sorted({s for s in stems if stems.count(s) > 1})
        if repeated:
            raise InputError(f"two --image files share the name {repeated[0]!r}; their outputs "
                             f"({repeated[0]}_mask.png, ...) would overwrite each other")
        for k, path in enumerate(images):
            grey = load_converted_image(path, "segmentation image", grey_image)
            if min(grey.shape) < 8:
                raise InputError(f"segmentation image unusable: {path} is {grey.shape[1]}×"
                                 f"{grey.shape[0]} px; need at least 8×8")
            h, w = grey.shape
            b = boxes[0] if len(boxes) == 1 else boxes[k] if boxes else (
                int(0.05 * w), int(0.05 * h), int(0.95 * w) - 1, int(0.95 * h) - 1)
            cases.append(Case(path.stem, "user image", grey,
                              tuple(b), DEFAULT_SIGMA if sigma is None else sigma,
                              "it is the default for user images" if sigma is None
                              else "it was given", str(path), grey.shape,
                              truth=load_truth(truths[k], grey.shape) if truths else None,
                              truth_source="the mask given with --truth" if truths else ""))
    else:
        for name, kind, b, s, scale, reason in BUILTIN_IMAGES:
            grey, truth, source, tolerance, desc = _builtin(name)
            shape = grey.shape
            if scale != 1.0:
                grey = np.clip(rescale(grey, scale, anti_aliasing=True), 0.0, 1.0)
                b = tuple(int(v * scale) for v in b)
                desc += f" rescaled ×{scale:g}"
            cases.append(Case(name, kind, grey, b, s if sigma is None else sigma,
                              reason if sigma is None else "it was given", desc, shape, scale,
                              truth, source, tolerance,
                              sigma is None and name in SIGMA_FROM_SWEEP))
    if quick:
        for case in cases:
            factor = 96.0 / max(case.grey.shape)
            if factor < 1:
                case.grey = rescale(case.grey, factor, anti_aliasing=True)
                case.box = tuple(int(v * factor) for v in case.box)
                case.sigma = max(1.0, case.sigma * factor)
                case.sigma_reason += " (scaled with the image for --quick)"
                case.scale *= factor
                case.description += f", rescaled ×{factor:.3f} for --quick"
    for case in cases:
        try:
            box_corners(case.box, case.grey.shape)
        except ValueError as exc:
            raise InputError(f"segmentation box unusable for {case.description}: {exc}") from None
    return cases


# --------------------------------------------------------------------------- compute
#: Identity of the method for cache keys: this module's source.
_ALGORITHM = code_key(__name__)


def segment_case(case, *, sigma=None, gain=DEFAULT_GAIN, eps=RELATIVE_EPS,
                 max_iterations=MAX_ITERATIONS, n_jobs=None, cache_dir=None, progress=False):
    """Run `four_pronged` on one case (σ = ``sigma`` or the case's), through the cache.

    Returns
    -------
    g : (h, w) float64 array
        The edge weight.
    result : dict
        As `four_pronged` returns it.
    mask : (H, W) bool array
        The region inside the final contour at the input image's size.
    contour : (m, 2) float array
        The final closed contour (row, col) in input pixels.
    """
    sigma = case.sigma if sigma is None else sigma
    g = edge_weight(case.grey, sigma, gain=gain)
    key = content_key(case.grey, case.box, sigma, gain, eps, max_iterations, _ALGORITHM)
    flat = cached_arrays(cache_dir, f"segment-{case.name}", key[:16],
                         lambda: _flatten(four_pronged(g, case.box, eps=eps,
                                                       max_iterations=max_iterations, n_jobs=n_jobs,
                                                       progress=progress,
                                                       label=f"segment {case.name}")))
    result = _unflatten(flat)
    contour = closed_contour(result["paths"][-1]) / case.scale
    return g, result, contour_mask(contour, case.input_shape), contour


def sweep(case, *, gain, eps, max_iterations, n_jobs, cache_dir, known=None):
    """IoU against the case's truth for each σ of `SWEEP_SIGMAS` (at the case's λ) and each λ of
    `SWEEP_GAINS` (at the case's σ): {"σ=…, λ=…": IoU}. ``known`` holds IoUs already measured.

    σ is in pixels of the grid the method runs on; on a rescaled grid the sweep's σ are scaled
    alike (at least 1 px)."""
    out = dict(known or {})
    settings = ([(s if case.scale == 1 else max(1.0, s * case.scale), gain) for s in SWEEP_SIGMAS]
                + [(case.sigma, lam) for lam in SWEEP_GAINS])
    for s, lam in settings:
        label = f"σ={s:g}, λ={lam:g}"
        if label not in out:
            _, _, mask, _ = segment_case(case, sigma=s, gain=lam, eps=eps,
                                         max_iterations=max_iterations, n_jobs=n_jobs,
                                         cache_dir=cache_dir)
            out[label] = coverage(mask, case.truth)["iou"]
    return out


def case_numbers(case, g, result, mask, gain, cover, iou_sweep, check, spread, warning):
    """The numbers of one image: iterations, energies, the collapse/leak check and, where a
    reference exists, the coverage, IoU, its verdict and its spread over the reference's
    tolerance."""
    energy, integral = result["energy"], result["path_integral"]
    x0, y0, x1, y1 = case.box
    box_area = (x1 - x0 + 1) * (y1 - y0 + 1) / case.scale ** 2
    x = {
        "kind": case.kind, "shape": list(case.grey.shape), "input_shape": list(case.input_shape),
        "box_x0y0x1y1": list(case.box), "sigma": case.sigma, "sigma_reason": case.sigma_reason,
        "sigma_from_sweep": case.sigma_from_sweep, "gain": gain,
        "iterations": int(len(energy)), "converged": bool(result["converged"]),
        "stop_reason": result["stop_reason"],
        "energy_initial": float(energy[0]), "energy_final": float(energy[-1]),
        "energy_reduction": float(1 - energy[-1] / energy[0]),
        "path_integral_final": float(integral[-1]),
        "distance_vs_path_integral_max_rel_diff": float(np.max(np.abs(integral - energy) / energy)),
        "distance_vs_path_integral_final_rel_diff": float(abs(integral[-1] - energy[-1])
                                                          / energy[-1]),
        "g_min": float(g.min()), "g_median": float(np.median(g)),
        "final_points_rc": result["points"][-1].tolist(),
        "contour_area_px": int(mask.sum()),
        "contour_area_over_box": float(mask.sum() / box_area),
        "contour_state": check["state"], "contour_on_box_share": check["on_box_share"],
    }
    state = text.STATE_OK if warning is None else text.STATE_FLAGGED.format(warning=warning)
    x["contour_state_text"] = state
    if cover is None:
        x["coverage"] = text.COVERAGE_NO_TRUTH.format(
            area_pct=100 * x["contour_area_over_box"], state=state)
        return x
    parts = cover["missed_parts"]
    missed = (text.MISSED_PARTS.format(parts="; ".join(
        text.MISSED_PART.format(pct=100 * p["fraction"], count=p["count"], where=p["where"],
                                pieces="piece" if p["count"] == 1 else "pieces")
        for p in parts)) if parts else text.MISSED_NONE)
    verdict = iou_verdict(cover["iou"])
    low, high = spread
    x.update({"iou": cover["iou"], "covered_fraction": cover["covered"],
              "missed_fraction": 1 - cover["covered"], "extra_fraction": cover["extra"],
              "truth_pixels": int(case.truth.sum()), "truth_source": case.truth_source,
              "truth_tolerance_px": case.truth_tolerance_px, "iou_low": low, "iou_high": high,
              "missed_parts": parts, "iou_sweep": iou_sweep, "verdict": verdict,
              "setting": f"σ={case.sigma:g}, λ={gain:g}"})
    x["verdict_holds"] = iou_verdict(low) == iou_verdict(high) == verdict
    x["iou_sweep_best"] = max(iou_sweep, key=iou_sweep.get) if iou_sweep else x["setting"]
    values = list(iou_sweep.values()) or [cover["iou"]]
    x["iou_sweep_min"], x["iou_sweep_max"] = float(min(values)), float(max(values))
    x["why"] = _why(x)
    spread_text = (text.SPREAD.format(low=low, high=high, tol=case.truth_tolerance_px)
                   if case.truth_tolerance_px > 0 else "")
    x["coverage"] = text.COVERAGE_TRUTH.format(
        source=case.truth_source, iou=cover["iou"], spread=spread_text,
        covered_pct=100 * cover["covered"], extra_pct=100 * cover["extra"], missed=missed,
        verdict=text.VERDICT_WORD[verdict], why=x["why"], state=state)
    return x


def _why(x):
    """What the numbers say went wrong (or that nothing did), as a clause."""
    clauses = []
    if x["contour_state"] != "ok":
        clauses.append(text.WHY_STATE.format(state=x["contour_state"]))
    if x["missed_fraction"] > 0.05:
        where = ", ".join(p["where"] for p in x["missed_parts"][:3])
        clauses.append(text.WHY_MISSED.format(pct=100 * x["missed_fraction"],
                                              where=f" (mostly at the {where})" if where else ""))
    if x["extra_fraction"] > 0.05:
        clauses.append(text.WHY_EXTRA.format(pct=100 * x["extra_fraction"]))
    return "; ".join(clauses) if clauses else text.WHY_NONE


def summary_numbers(numbers, names):
    """Numbers over all images: the D = ∫ g ds agreement, the verdicts and sweep summaries."""
    truth = [n for n in names if "iou" in numbers[n]]
    s = {"distance_vs_path_integral_final_max_pct": 100 * max(
             numbers[n]["distance_vs_path_integral_final_rel_diff"] for n in names),
         "distance_vs_path_integral_worst_pct": 100 * max(
             numbers[n]["distance_vs_path_integral_max_rel_diff"] for n in names),
         "images_with_truth": truth,
         "iou_success": IOU_SUCCESS, "iou_failure": IOU_FAILURE,
         "collapsed_area": COLLAPSED_AREA, "leaked_on_box": LEAKED_ON_BOX,
         "flagged": [n for n in names if numbers[n]["contour_state"] != "ok"]}
    for verdict in ("succeeds", "partial", "fails"):
        s[f"images_{verdict}"] = [n for n in truth if numbers[n]["verdict"] == verdict]
    s["verdict_summary"] = " ".join(
        text.VERDICT_GROUP[v].format(names=", ".join(
            f"{n} ({numbers[n]['iou']:.3f})" for n in s[f"images_{v}"]))
        for v in ("succeeds", "partial", "fails") if s[f"images_{v}"]) or text.VERDICT_NONE
    s["verdict_reasons"] = " ".join(
        text.VERDICT_REASON.format(name=n, why=numbers[n]["why"])
        for n in truth if numbers[n]["verdict"] != "succeeds") or text.VERDICT_ALL_SUCCEED
    shaky = [n for n in truth if not numbers[n]["verdict_holds"]]
    s["verdict_shaky"] = (text.VERDICT_SHAKY.format(names=", ".join(
        f"{n} ({numbers[n]['iou_low']:.3f}–{numbers[n]['iou_high']:.3f})" for n in shaky))
        if shaky else text.VERDICT_FIRM if truth else "")
    s["flagged_summary"] = ("; ".join(f"{n} {numbers[n]['contour_state']}" for n in s["flagged"])
                            or text.FLAGGED_NONE)
    s["truth_summary"] = "; ".join(
        text.TRUTH_SUMMARY_ITEM.format(name=n, iou=numbers[n]["iou"],
                                       missed_pct=100 * numbers[n]["missed_fraction"])
        for n in truth) or "no image of this run has one"
    s["sweep_summary"] = "; ".join(
        text.SWEEP_IMAGE.format(name=n, low=numbers[n]["iou_sweep_min"],
                                high=numbers[n]["iou_sweep_max"])
        for n in truth if numbers[n]["iou_sweep"]) or text.SWEEP_NONE
    tuned = [n for n in names if numbers[n].get("sigma_from_sweep")]
    s["sigma_tuned"] = (text.SIGMA_TUNED.format(names=", ".join(tuned)) if tuned
                        else text.SIGMA_NOT_TUNED)
    not_best = [n for n in truth if numbers[n]["iou_sweep"]
                and numbers[n]["iou"] < max(numbers[n]["iou_sweep"].values()) - 1e-12]
    s["sweep_fragility"] = (text.FRAGILITY.format(items="; ".join(
        text.FRAGILE_ITEM.format(name=n, low=sum(v < 0.5 for v in numbers[n]["iou_sweep"].values()),
                                 total=len(numbers[n]["iou_sweep"])) for n in truth
        if numbers[n]["iou_sweep"])) if any(numbers[n]["iou_sweep"] for n in truth) else "")
    s["sweep_verdict"] = (text.SWEEP_NOT_BEST.format(names=", ".join(
        f"{n} (best {numbers[n]['iou_sweep_best']})" for n in not_best)) if not_best
        else text.SWEEP_BEST if truth else "")
    return s


def segment_answers(numbers, names):
    """The answers of item 1.3, filled from the numbers."""
    answers = []
    for n in names:
        answers.append(answer("1.3", text.Q_IMAGE.format(name=n), text.A_IMAGE, numbers,
                              name=[n, "name"], kind=[n, "kind"], sigma=[n, "sigma"],
                              sigma_reason=[n, "sigma_reason"], iterations=[n, "iterations"],
                              stop_reason=[n, "stop_reason"], e0=[n, "energy_initial"],
                              e1=[n, "energy_final"], coverage=[n, "coverage"]))
    answers.append(answer("1.3", text.Q_VERDICT, text.A_VERDICT, numbers,
                          success="iou_success", failure="iou_failure",
                          summary="verdict_summary", reasons="verdict_reasons",
                          shaky="verdict_shaky", flagged="flagged_summary",
                          collapsed="collapsed_area", leaked="leaked_on_box"))
    answers.append(answer("1.3", text.Q_WHY, text.A_WHY, numbers, truth_summary="truth_summary"))
    answers.append(answer("1.3", text.Q_TUNING, text.A_TUNING, numbers, gain="gain",
                          tuned="sigma_tuned", sweep="sweep_summary", verdict="sweep_verdict",
                          fragility="sweep_fragility"))
    answers.append(answer("1.3", text.Q_ENERGY, text.A_ENERGY, numbers,
                          final_pct="distance_vs_path_integral_final_max_pct",
                          worst_pct="distance_vs_path_integral_worst_pct"))
    return answers


def segment_rows(numbers, names):
    """Table rows: per image iterations, energies, area share and (where a reference exists)
    IoU."""
    rows = []
    for n in names:
        rows += [row("1.3", f"{n}: iterations", [n, "iterations"], digits=3),
                 row("1.3", f"{n}: final energy", [n, "energy_final"], digits=4),
                 row("1.3", f"{n}: area inside the contour / box area",
                     [n, "contour_area_over_box"], digits=3)]
        if "iou" in numbers[n]:
            rows += [row("1.3", f"{n}: IoU with the reference", [n, "iou"], digits=3),
                     row("1.3", f"{n}: part of the object outside the contour",
                         [n, "missed_fraction"], digits=3)]
    for n in names:  # the settings tried, after the results: the spread the tuning answer cites
        chosen = numbers[n].get("setting")
        rows += [row("1.3", f"{n}: IoU at {setting}" + (" (chosen)" if setting == chosen else ""),
                     [n, "iou_sweep", setting], digits=3)
                 for setting in numbers[n].get("iou_sweep") or {}]
    return rows


# --------------------------------------------------------------------------- write
def write_outputs(part_dir, case, mask, contour):
    """``<name>_mask.png`` (0/255, the input's size) and ``<name>_contour.csv`` (x,y, input px)."""
    files = [write_mask_png(output_path(part_dir, case.name, "_mask.png",
                                        what="segmentation image"),
                            mask),
             write_xy_csv(output_path(part_dir, case.name, "_contour.csv"), contour)]
    return [Path(f).name for f in files]


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, image=None, box=None,
        truth=None, sigma=None, gain=DEFAULT_GAIN, eps=RELATIVE_EPS, max_iterations=MAX_ITERATIONS):
    """Segment each image; save a GIF, the contour and energy figures, the mask and the contour.

    Parameters
    ----------
    out_dir : path
        Output folder; this part writes into ``out_dir/segment``.
    image : path or list of paths, optional
        The user's images; default the built-in set.
    box : (x0, y0, x1, y1) or list of them, optional
        One for all images or one per image.
    truth : path or list of paths, optional
        A ground-truth mask per image (white = object); adds IoU and the parts cut off.
    sigma, gain, eps, max_iterations : optional
        σ (px), λ, the relative stopping threshold and the iteration bound.
    """
    clock = time.perf_counter()
    for name, value, check in (("sigma", sigma, positive_float), ("gain", gain, positive_float),
                               ("eps", eps, positive_float),
                               ("max-iterations", max_iterations, positive_int)):
        if value is not None:
            try:
                check(str(value))
            except argparse.ArgumentTypeError as exc:
                raise InputError(f"--{name} {exc}") from None
    cases = load_cases(image, box, sigma, quick, truth)
    part_dir = Path(out_dir) / PART
    for case in cases:
        output_path(part_dir, case.name, "_mask.png", what="segmentation image")
    numbers = {"gain": gain, "relative_eps": eps, "max_iterations": max_iterations}
    figures, energies, files = [], [], []
    with Progress(len(cases), progress=progress, desc="segment") as bar:
        for case in cases:
            g, result, mask, contour = segment_case(case, gain=gain, eps=eps,
                                                    max_iterations=max_iterations, n_jobs=n_jobs,
                                                    cache_dir=cache_dir, progress=progress)
            x0, y0, x1, y1 = case.box
            area = mask.sum() / ((x1 - x0 + 1) * (y1 - y0 + 1) / case.scale ** 2)
            check = contour_check(closed_contour(result["paths"][-1]), case.box, area)
            warning = contour_warning(case.name, check, gain=gain, eps=eps, sigma=case.sigma)
            if warning is not None:
                warnings.warn(warning, ContourWarning, stacklevel=2)
            cover, iou_sweep, spread = None, {}, None
            if case.truth is not None:
                cover = coverage(mask, case.truth)
                spread = iou_range(mask, case.truth, case.truth_tolerance_px)
                iou_sweep = sweep(case, gain=gain, eps=eps, max_iterations=max_iterations,
                                  n_jobs=n_jobs, cache_dir=cache_dir,
                                  known={f"σ={case.sigma:g}, λ={gain:g}": cover["iou"]})
            numbers[case.name] = case_numbers(case, g, result, mask, gain, cover, iou_sweep,
                                              check, spread, warning)
            numbers[case.name]["name"] = case.name
            files += write_outputs(part_dir, case, mask, contour)
            drawn = draw_figures(part_dir, case, g, result, mask)
            figures += drawn[:-1]
            energies.append(drawn[-1])  # after every image's figures: half-width ones in pairs
            bar.advance()
    figures += energies
    names = [c.name for c in cases]
    numbers.update(summary_numbers(numbers, names))
    numbers["output_files"] = files
    numbers["seconds"] = round(time.perf_counter() - clock, 3)
    user = bool(_as_list(image))
    return {"part": PART, "title": TITLE, "figures": figures, "numbers": numbers,
            "rows": segment_rows(numbers, names), "answers": segment_answers(numbers, names),
            "data_source": data_source(cases, user=user), "builtin": not user,
            **({} if user else {"data_note": text.DATA_NOTE})}


def data_source(cases, *, user):
    """Where the images come from: the user's files, or the built-in pictures (the result's
    ``data_note`` says why those)."""
    listed = "; ".join(c.description for c in cases)
    return listed if user else text.DATA_BUILTIN.format(images=listed)


def _flatten(result):
    """Arrays for the npz cache (paths stored as one array with offsets)."""
    flat = {k: result[k] for k in ("points", "energy", "path_integral")}
    flat["converged"] = np.array(result["converged"])
    flat["stop_reason"] = np.array(result["stop_reason"])
    paths = [p for step in result["paths"] for p in step]
    flat["path_offsets"] = np.cumsum([0] + [len(p) for p in paths])
    flat["path_points"] = np.concatenate(paths) if paths else np.zeros((0, 2))
    return flat


def _unflatten(flat):
    offsets, pts = flat["path_offsets"], flat["path_points"]
    paths = [pts[offsets[k]:offsets[k + 1]] for k in range(len(offsets) - 1)]
    return {"points": flat["points"], "energy": flat["energy"],
            "path_integral": flat["path_integral"], "converged": bool(flat["converged"]),
            "stop_reason": str(flat["stop_reason"]),
            "paths": [paths[4 * t:4 * t + 4] for t in range(len(flat["energy"]))]}


# --------------------------------------------------------------------------- figures
_PATH_COLOURS = ("#ff2d2d", "#2dff6a", "#2db4ff", "#ffd22d")


def _draw_state(ax, grey, points, paths, title):
    ax.imshow(grey, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for k, path in enumerate(paths):
        plot_path(ax, path, color=_PATH_COLOURS[k], lw=1.8)
    ax.plot(points[:, 1], points[:, 0], "o", color="white", mec="black", ms=5)
    ax.set_xlim(-0.5, grey.shape[1] - 0.5)
    ax.set_ylim(grey.shape[0] - 0.5, -0.5)
    pixel_axes(ax, title)


def _coverage_rgb(mask, truth):
    """Green: object inside the contour; red: object cut off; blue: background inside."""
    rgb = np.full(mask.shape + (3,), 0.93)
    rgb[mask & truth] = (0.30, 0.75, 0.35)
    rgb[truth & ~mask] = (0.90, 0.15, 0.15)
    rgb[mask & ~truth] = (0.25, 0.45, 0.95)
    return rgb


#: Panels per row of the iterations strip (each 1/5 of the text width, 3.4 cm).
STRIP_COLUMNS = 5


def strip_window(case, result, margin=0.08):
    """(r0, r1, c0, c1): the part of the image the strip's panels show: the box and every
    geodesic of every iteration, with a margin of ``margin`` of the box's size, within the
    image."""
    x0, y0, x1, y1 = case.box
    pts = np.vstack([np.asarray(p, float) for step in result["paths"] for p in step]
                    + [box_corners(case.box, case.grey.shape).astype(float)])
    my, mx = margin * (y1 - y0), margin * (x1 - x0)
    h, w = case.grey.shape
    r0, r1 = max(0.0, pts[:, 0].min() - my), min(h - 1.0, pts[:, 0].max() + my)
    c0, c1 = max(0.0, pts[:, 1].min() - mx), min(w - 1.0, pts[:, 1].max() + mx)
    return r0, r1, c0, c1


def draw_strip(part_dir, case, result):
    """``<name>_iterations.png``: one small panel per iteration (all of them, `STRIP_COLUMNS` to a
    row, fewer when there are fewer iterations), the four geodesics and points of each, drawn at
    the text width of the report (so it is printed at the size it is drawn at)."""
    grey, name = case.grey, case.name
    energy, points, paths = result["energy"], result["points"], result["paths"]
    n = len(energy)
    ncols = min(n, STRIP_COLUMNS)
    nrows = math.ceil(n / ncols)
    r0, r1, c0, c1 = strip_window(case, result)
    panel_w = FULL_WIDTH_IN / ncols  # the strip fills the text width at its drawn size
    title_in = 0.2
    height = nrows * (panel_w * (r1 - r0 + 1) / (c1 - c0 + 1) + title_in)
    with print_style():
        fig, axes = plt.subplots(nrows, ncols, figsize=(FULL_WIDTH_IN, height),
                                 squeeze=False, gridspec_kw={"wspace": 0.03})
        fig.subplots_adjust(left=0, right=1, bottom=0, top=1 - title_in / height,
                            hspace=title_in / (height / nrows - title_in))
        for k, ax in enumerate(axes.flat):
            if k >= n:
                ax.set_visible(False)
                continue
            ax.imshow(grey, cmap="gray", vmin=0, vmax=1)
            for i, path in enumerate(paths[k]):
                plot_path(ax, path, color=_PATH_COLOURS[i], lw=1.0)
            ax.plot(points[k][:, 1], points[k][:, 0], "o", color="white", mec="black", ms=3,
                    mew=0.5)
            ax.set_xlim(c0 - 0.5, c1 + 0.5)
            ax.set_ylim(r1 + 0.5, r0 - 0.5)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"t = {k}, E = {energy[k]:.1f}", pad=2)
    png = f"{name}_iterations.png"
    save_figure(fig, Path(part_dir) / png)
    return {"file": f"{PART}/{png}", "item": "1.3",
            "caption": f"{name} ({case.kind}): every iteration t = 0…{n - 1}, the four geodesics "
                       "(colours) and the four points (white) of each, from the box corners "
                       f"(t = 0) to the final contour ({result['stop_reason']}); Eₜ is the "
                       "energy. The panels show the box and the geodesics with a margin."}


#: Resolution of the animation's frames (dots per inch; the HTML shows them at their size).
GIF_DPI = 150


def draw_figures(part_dir, case, g, result, mask):
    """The iterations GIF (report.html only: the strip stands for it in the PDF), the iterations
    strip, the weight + final contour (+ coverage against the truth) and, last, the energy curve
    of one image (item 1.3), each drawn at the width it is printed at."""
    name, grey = case.name, case.grey
    energy, points, paths = result["energy"], result["points"], result["paths"]
    corners = box_corners(case.box, grey.shape)
    out = []
    frames, record = [], None
    with print_style():
        for t in range(len(energy)):
            fig, axes = image_axes(grey.shape, width=HALF_WIDTH_IN, extra_height=0.55)
            fig.set_dpi(GIF_DPI)
            _draw_state(axes[0, 0], grey, points[t], paths[t],
                        f"{name}: t = {t}, E = {energy[t]:.1f}")
            if record is None:
                record = figure_record(fig)
            frames.append(figure_to_rgb(fig))
    gif = f"{name}_iterations.gif"
    save_gif(frames, Path(part_dir) / gif, record=record)
    out.append({"file": f"{PART}/{gif}", "item": "1.3", "html_only": True,
                "caption": f"{name} ({case.kind}): the four geodesics (colours) and points (white) "
                           f"at each of the {len(energy)} iterations, starting from the "
                           "box corners (animated; the PDF shows the iterations side by side)."})
    out.append(draw_strip(part_dir, case, result))
    out.append(draw_contour(part_dir, case, g, result, mask, corners))
    out.append(draw_energy(part_dir, case, result))
    return out


def draw_contour(part_dir, case, g, result, mask, corners):
    """``<name>_contour.png`` at the text width: the edge weight g with the initial box, the final
    contour and, with a reference mask, the region inside the contour against it."""
    name, grey, truth = case.name, case.grey, case.truth
    energy, points, paths = result["energy"], result["points"], result["paths"]
    with print_style():
        fig, axes = image_axes(grey.shape, ncols=2 if truth is None else 3, width=FULL_WIDTH_IN,
                               extra_height=0.5, layout="constrained")
        ax0, ax1 = axes[0][:2]
        show_field(ax0, g, cmap="gray", vmin=0, vmax=1, label="g",
                   title=f"edge weight g, σ = {case.sigma:g} px")
        box = np.vstack([corners, corners[:1]])
        (box_line,) = ax0.plot(box[:, 1], box[:, 0], "--", color="#ffd22d", lw=1.2)
        _draw_state(ax1, grey, points[-1], paths[-1],
                    f"final contour: t = {len(energy) - 1}, E = {energy[-1]:.1f}")
        handles = [box_line]
        labels = ["initial box"]
        caption = (f"{name}: left, the edge weight g = 1/(1 + λ|∇(K_σ * I)|) with the initial "
                   "box; middle, the final contour (four geodesics)")
        if truth is not None:
            ax2 = axes[0][2]
            # drawn in the pixels of the other panels when the reference is at the input's size
            # (the retina runs rescaled): one scale across the row
            rows, cols = grey.shape
            ax2.imshow(_coverage_rgb(mask, truth), interpolation="nearest",
                       extent=(-0.5, cols - 0.5, rows - 0.5, -0.5))
            iou = float((mask & truth).sum() / (mask | truth).sum())
            pixel_axes(ax2, f"against the reference: IoU {iou:.3f}")
            handles += [plt.Rectangle((0, 0), 1, 1, color=c) for c in
                        ((0.30, 0.75, 0.35), (0.90, 0.15, 0.15), (0.25, 0.45, 0.95))]
            labels += ["object inside", "object cut off", "background inside"]
            caption += "; right, the region inside it against the reference (red: parts cut off)"
        else:
            caption = caption.replace("middle", "right")
        fig.legend(handles, labels, loc="outside lower center", ncols=len(handles),
                   frameon=False)
        png = f"{name}_contour.png"
        save_figure(fig, Path(part_dir) / png)
    return {"file": f"{PART}/{png}", "caption": caption + ".", "item": "1.3"}


def draw_energy(part_dir, case, result):
    """``<name>_energy.png`` at half the text width: the energy per iteration, and the path
    integral of g along the traced geodesics."""
    name, energy = case.name, result["energy"]
    with print_style():
        fig, ax = plt.subplots(figsize=(HALF_WIDTH_IN, 2.5), layout="constrained")
        ax.plot(np.arange(len(energy)), energy, "o-", color="#333", ms=3.5,
                label=r"$E_t=\sum_i D_{p_i}(p_{i+1})$ (distance maps)")
        ax.plot(np.arange(len(energy)), result["path_integral"], "x--", color="#d62728", ms=3.5,
                label=r"$\sum_i \int g\,ds$ along the traced geodesics")
        ax.set_xlabel("iteration t")
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_ylabel(r"energy $E_t$")
        ax.set_title(f"{name}: energy per iteration")
        ax.grid(alpha=0.3)
        legend_below(fig, ncols=1)
        png = f"{name}_energy.png"
        save_figure(fig, Path(part_dir) / png)
    return {"file": f"{PART}/{png}", "item": "1.3",
            "caption": f"{name}: energy Eₜ = Σᵢ Dₚᵢ(pᵢ₊₁) per iteration, and the path "
                       "integral of g along the traced geodesics."}
