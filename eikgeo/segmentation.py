"""Part 3 — segmentation by the four-pronged geodesic active contour.

The contour is four minimal geodesics of the metric ``g ds`` with the edge-stopping weight
``g = 1 / (1 + λ |∇(K_σ * I)|)`` between four points, the points moved at each iteration to the
midpoints (equal geodesic distance to both ends) of their geodesics, until the energy
``E = Σ_i D_{p_i}(p_{i+1})`` settles.
"""

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from eikgeo._io import InputError, cache_key, cached_arrays, load_image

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

#: Built-in test images (all shipped inside scikit-image, no download): name, kind, box
#: (x0, y0, x1, y1) around the object in the image's own pixels, σ (px, after scaling), scale.
BUILTIN_IMAGES = (
    ("shepp_logan_phantom", "clear background", (30, 4, 370, 396), 2.0, 1.0),
    ("retina", "clear background", (14, 14, 1396, 1396), 3.0, 0.3),
    ("horse", "clear background", (8, 8, 392, 320), 2.0, 1.0),
    ("coffee", "cluttered", (40, 4, 595, 396), 3.0, 1.0),
    ("astronaut", "cluttered", (150, 15, 330, 230), 2.0, 1.0),
)


# --------------------------------------------------------------------------- the method
def grey_image(image):
    """Grey levels in [0, 1] from a bool, grey or RGB(A) image of any numeric dtype."""
    from skimage.color import rgb2gray

    image = np.asarray(image)
    if image.dtype == bool:
        return image.astype(float)
    if image.ndim == 3 and image.shape[2] == 4:
        image = image[..., :3]
    if image.ndim == 3 and image.shape[2] == 3:
        if np.issubdtype(image.dtype, np.integer):
            image = image.astype(float) / np.iinfo(image.dtype).max
        return rgb2gray(image)
    if image.ndim != 2:
        raise ValueError(f"`image` must be (h, w), (h, w, 3) or (h, w, 4); got shape {image.shape}")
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
    from scipy.ndimage import gaussian_gradient_magnitude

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
    from scipy.ndimage import map_coordinates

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


def four_pronged(g, box, *, eps=RELATIVE_EPS, max_iterations=MAX_ITERATIONS, jobs=2,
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
    import fmm
    from tqdm import tqdm

    points = box_corners(box, g.shape)
    history, energies, integrals, all_paths = [], [], [], []
    converged, stop_reason, seen = False, f"iteration cap {max_iterations}", {}
    workers = max(1, min(4, jobs or 2))
    with ThreadPoolExecutor(max_workers=workers) as pool, \
            tqdm(total=max_iterations, desc=label, disable=not progress, leave=False) as bar:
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
            bar.update()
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


# --------------------------------------------------------------------------- inputs
def parse_box(text):
    """``"X0,Y0,X1,Y1"`` → a tuple of four ints (ValueError naming the option otherwise)."""
    parts = str(text).replace(" ", "").split(",")
    try:
        values = tuple(int(float(p)) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4:
        raise ValueError(f"--box must be four numbers X0,Y0,X1,Y1; got {text!r}")
    return values


def load_cases(image, box, sigma, quick):
    """The list of (name, kind, grey image, box, σ, description) to segment."""
    import skimage.data
    from skimage.transform import rescale

    if image is not None:
        grey = grey_image(load_image(image, "segmentation image"))
        if box is None:
            h, w = grey.shape
            box = (int(0.05 * w), int(0.05 * h), int(0.95 * w) - 1, int(0.95 * h) - 1)
        cases = [(Path(image).stem, "user image", grey, tuple(box),
                  DEFAULT_SIGMA if sigma is None else sigma, str(image))]
    else:
        if box is not None:
            raise ValueError("--box needs --image (the built-in images have their own boxes)")
        cases = []
        for name, kind, b, s, scale in BUILTIN_IMAGES:
            grey, desc = grey_image(getattr(skimage.data, name)()), f"skimage.data.{name}()"
            if scale != 1.0:
                grey = np.clip(rescale(grey, scale, anti_aliasing=True), 0.0, 1.0)
                b = tuple(int(v * scale) for v in b)
                desc += f" rescaled ×{scale:g}"
            cases.append((name, kind, grey, b, s if sigma is None else sigma, desc))
    if quick:
        scaled = []
        for name, kind, grey, b, s, desc in cases:
            factor = 96.0 / max(grey.shape)
            if factor < 1:
                grey = rescale(grey, factor, anti_aliasing=True)
                b = tuple(int(v * factor) for v in b)
                s = max(1.0, s * factor)
                desc += f", rescaled ×{factor:.3f} for --quick"
            scaled.append((name, kind, grey, b, s, desc))
        cases = scaled
    return cases


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None,
        image=None, box=None, sigma=None, gain=DEFAULT_GAIN):
    """Segment each image; save a GIF, the final contour and the energy curve of each."""
    clock = time.perf_counter()
    if isinstance(box, str):
        box = parse_box(box)
    cases = load_cases(image, box, sigma, quick)
    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    figures, numbers, sources = [], {"gain": gain, "relative_eps": RELATIVE_EPS,
                                     "max_iterations": MAX_ITERATIONS}, []
    for name, kind, grey, b, s, desc in cases:
        try:
            corners = box_corners(b, grey.shape)
        except ValueError as exc:
            raise InputError(f"segmentation box unusable for {desc}: {exc}") from None
        g = edge_weight(grey, s, gain=gain)
        key = cache_key(name=name, grey=_digest(grey), box=list(b), sigma=s, gain=gain,
                        eps=RELATIVE_EPS, iters=MAX_ITERATIONS, version=2)
        result = cached_arrays(cache_dir, f"segment-{name}", key,
                               lambda: _flatten(four_pronged(g, b, jobs=jobs, progress=progress,
                                                             label=f"segment {name}")))
        result = _unflatten(result)
        figures += _figures(part_dir, name, kind, grey, g, corners, result, s)
        energy = result["energy"]
        numbers[name] = {
            "kind": kind, "shape": list(grey.shape), "box_x0y0x1y1": list(b), "sigma": s,
            "iterations": int(len(energy)), "converged": bool(result["converged"]),
            "stop_reason": result["stop_reason"],
            "energy_initial": float(energy[0]), "energy_final": float(energy[-1]),
            "energy_reduction": float(1 - energy[-1] / energy[0]),
            "path_integral_final": float(result["path_integral"][-1]),
            "distance_vs_path_integral_max_rel_diff": float(np.max(
                np.abs(result["path_integral"] - energy) / energy)),
            "distance_vs_path_integral_final_rel_diff": float(
                abs(result["path_integral"][-1] - energy[-1]) / energy[-1]),
            "g_min": float(g.min()), "g_median": float(np.median(g)),
            "final_points_rc": result["points"][-1].tolist(),
            "final_extent_over_box": _extent(result["paths"][-1], result["points"][-1]) / float(
                np.hypot(b[2] - b[0], b[3] - b[1])),
        }
        sources.append(desc)
    numbers["seconds"] = round(time.perf_counter() - clock, 3)
    return {"part": PART, "title": TITLE, "figures": figures, "numbers": numbers,
            "answers": _answers(numbers, [c[0] for c in cases]),
            "data_source": "; ".join(sources)}


def _extent(paths, points):
    """Diagonal of the bounding box of the final contour (its geodesics and points), in px."""
    pts = np.vstack([np.asarray(points, float)] + [np.asarray(p, float) for p in paths])
    return float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))


#: A final contour smaller than this fraction of the box diagonal has collapsed.
COLLAPSE_FRACTION = 0.2


def _digest(array):
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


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


def _answers(x, names):
    def verdict(n):
        r = x[n]["final_extent_over_box"]
        return (f"collapsed (final contour spans {100 * r:.0f}% of the box diagonal)"
                if r < COLLAPSE_FRACTION else f"a contour spanning {100 * r:.0f}% of the box diagonal")

    rows = "; ".join(
        f"{n} ({x[n]['kind']}): {x[n]['iterations']} iterations, stopped because "
        f"{x[n]['stop_reason']}, E {x[n]['energy_initial']:.1f} → {x[n]['energy_final']:.1f}, "
        f"{verdict(n)}" for n in names)
    collapsed = [n for n in names if x[n]["final_extent_over_box"] < COLLAPSE_FRACTION]
    worst = max(x[n]["distance_vs_path_integral_max_rel_diff"] for n in names)
    final = max(x[n]["distance_vs_path_integral_final_rel_diff"] for n in names)
    why = ("" if not collapsed else
           f" Collapsed: {', '.join(collapsed)}. Nothing in E = Σ D(p_i, p_(i+1)) resists shrinking "
           f"(four coincident points give E = 0, and there is no area or balloon term), and the "
           f"equal-distance midpoint of a geodesic that crosses a long stretch of background "
           f"(g ≈ 1) lies close to the end it enters the cheap edges from, so the points bunch up; "
           f"once two pairs bunch, both long geodesics take the same cheapest route and the "
           f"contour folds onto itself. Thin parts and deep concavities (legs, gaps) make it "
           f"worse, because a short cut through the object is cheaper than following its edge.")
    return [
        {"question": "How did the segmentation behave on each image?",
         "answer": (f"{rows}. Stopping rule |E_t − E_(t−1)| < {x['relative_eps']:g}·E_0, or a "
                    f"repeated point set (on a settled contour the midpoint map moves the points "
                    f"half a side along it, so two interleaved sets can alternate for ever); "
                    f"weight g = 1/(1 + λ|∇(K_σ * I)|) on grey levels in [0, 1] with "
                    f"λ = {x['gain']:g}.{why}")},
        {"question": "Why does D_{p_i}(p_j) equal ∫ g ds along the geodesic from p_i to p_j?",
         "answer": (f"D_(p_i) solves the eikonal equation |∇D| = g with D(p_i) = 0, so it is the "
                    f"minimal weighted length min_C ∫_C g ds over curves from p_i (the value "
                    f"function of the minimisation; FMM computes it). Along the minimiser, which is "
                    f"the curve of steepest descent of D (the characteristic, dC/ds = −∇D/|∇D|), "
                    f"dD/ds = ∇D · dC/ds = |∇D| = g, and integrating from p_j back to p_i gives "
                    f"D_(p_i)(p_j) − 0 = ∫ g ds. Measured here: the sum of the four ∫ g ds along the "
                    f"traced geodesics matches the energy read off the distance maps to within "
                    f"{100 * final:.2f}% at the last iteration of every image and {100 * worst:.2f}% "
                    f"at worst over all iterations (the residual is the FMM and path-tracing "
                    f"discretisation, relatively largest when points are close together).")},
    ]


# --------------------------------------------------------------------------- figures
_PATH_COLOURS = ("#ff2d2d", "#2dff6a", "#2db4ff", "#ffd22d")


def _draw_state(ax, grey, points, paths, title):
    from eikgeo._plotting import pixel_axes, plot_path

    ax.imshow(grey, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    for k, path in enumerate(paths):
        plot_path(ax, path, color=_PATH_COLOURS[k], lw=1.8)
    ax.plot(points[:, 1], points[:, 0], "o", color="white", mec="black", ms=5)
    ax.set_xlim(-0.5, grey.shape[1] - 0.5)
    ax.set_ylim(grey.shape[0] - 0.5, -0.5)
    pixel_axes(ax, title)


def _figures(part_dir, name, kind, grey, g, corners, result, sigma):
    import matplotlib.pyplot as plt

    from eikgeo._io import save_figure
    from eikgeo._plotting import figure_to_rgb, image_axes, pixel_axes, save_gif, show_field

    energy, points, paths = result["energy"], result["points"], result["paths"]
    out = []
    frames = []
    for t in range(len(energy)):
        fig, axes = image_axes(grey.shape, width=4.6)
        fig.set_dpi(80)
        _draw_state(axes[0, 0], grey, points[t], paths[t],
                    f"{name}: iteration {t}, E = {energy[t]:.1f}")
        frames.append(figure_to_rgb(fig))
    gif = f"{name}_iterations.gif"
    save_gif(frames, part_dir / gif)
    out.append({"file": f"{PART}/{gif}",
                "caption": f"{name} ({kind}): the four geodesics (colours) and points (white) at "
                           f"each of the {len(energy)} iterations, starting from the box corners."})

    fig, axes = image_axes(grey.shape, ncols=2, width=11)
    ax0, ax1 = axes[0]
    show_field(ax0, g, cmap="gray", vmin=0, vmax=1, label="g",
               title=f"g = 1/(1 + λ|∇(K_σ * I)|), σ = {sigma:g} px")
    box = np.vstack([corners, corners[:1]])
    ax0.plot(box[:, 1], box[:, 0], "--", color="#ffd22d", lw=1.2, label="initial box")
    ax0.legend(loc="lower right", fontsize=7)
    _draw_state(ax1, grey, points[-1], paths[-1],
                f"final contour (iteration {len(energy) - 1}, E = {energy[-1]:.1f})")
    png = f"{name}_contour.png"
    save_figure(fig, part_dir / png)
    out.append({"file": f"{PART}/{png}",
                "caption": f"{name}: the edge weight g with the initial box, and the final contour "
                           f"(four geodesics)."})

    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    ax.plot(np.arange(len(energy)), energy, "o-", color="#333", ms=4,
            label=r"$E_t=\sum_i D_{p_i}(p_{i+1})$ (distance maps)")
    ax.plot(np.arange(len(energy)), result["path_integral"], "x--", color="#d62728", ms=4,
            label=r"$\sum_i \int g\,ds$ along the traced geodesics")
    ax.set_xlabel("iteration t")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_ylabel("energy E_t")
    ax.set_title(f"{name}: energy per iteration", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    png = f"{name}_energy.png"
    save_figure(fig, part_dir / png)
    out.append({"file": f"{PART}/{png}",
                "caption": f"{name}: energy E_t = Σ D_(p_i)(p_(i+1)) per iteration, with the "
                           f"path integral of g along the traced geodesics for comparison."})
    return out
