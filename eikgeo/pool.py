"""Part 2 — optical path length in a pool, by fast marching with slowness = index of refraction.

The optical path length (OPL) of a curve is ``∫ n ds``; the light path between two points minimises
it (Fermat), so it is the geodesic of the metric ``n ds`` and the OPL is the eikonal solution
``|∇T| = n``. Snell's law ``n1 sin θ1 = n2 sin θ2`` is this minimisation at an interface, and for a
smoothly layered medium ``n(y) sin θ(y)`` is constant along the ray.
"""

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from eikgeo._io import InputError, load_mat_array, part_result

PART = "pool"
TITLE = "Optical path length and Snell's law in a pool"
#: Points of the assignment, (x, y) = (column, row).
WATER_XY = (399, 499)
AIR_XY = (0, 0)


def load_pool(assets, quick):
    """Index image, water point, air point (row, col) and a description of the data."""
    from eikgeo.procedural import pool_indices

    if assets is None:
        shape = (125, 200) if quick else (500, 800)
        n, water, air = pool_indices(shape)
        return n, water, air, (f"procedural pool {shape[0]}×{shape[1]} (eikgeo.procedural."
                               f"pool_indices: air 1.0, water 1.333, smooth-edged air blocks)")
    path = Path(assets) / "pool.mat"
    n = load_mat_array(path, "n", "pool indices of refraction")
    if n.ndim != 2 or not np.issubdtype(n.dtype, np.number):
        raise InputError(f"pool indices of refraction unreadable: {path} variable 'n' must be a 2-D "
                         f"numeric array; found shape {n.shape}, dtype {n.dtype}")
    n = n.astype(float)
    if not (np.isfinite(n).all() and n.min() > 0):
        raise InputError(f"pool indices of refraction unreadable: {path} variable 'n' must be finite "
                         f"and > 0; found range [{np.nanmin(n)}, {np.nanmax(n)}]")
    water, air = WATER_XY[::-1], AIR_XY[::-1]
    h, w = n.shape
    for name, (r, c) in (("water point", water), ("air point", air)):
        if not (0 <= r < h and 0 <= c < w):
            raise InputError(f"pool indices of refraction unreadable: {path} 'n' is {w}×{h}, the "
                             f"{name} (x, y) = ({c}, {r}) lies outside it")
    description = f"{path} (variable 'n', {h}×{w})"
    if quick:
        n = n[::2, ::2]
        water, air = (water[0] // 2, water[1] // 2), (air[0] // 2, air[1] // 2)
        description += ", subsampled ×2 for --quick (spacing 2 px)"
    return n, water, air, description


def interface_crossing(path, n):
    """Where the path crosses the air–water surface, and the extent of the transition layer there.

    The surface is taken in the column where the path crosses the mid-level ``(n_air + n_water)/2``
    (the first time, walking from the air end): ``top`` is the last row from the top still at
    ``n_air + δ`` or below and ``bottom`` the first row at ``n_water − δ`` or above, with
    ``δ = 1%`` of the contrast, so the layer between them holds 98% of the index change.
    """
    n_air, n_water = float(n.min()), float(n.max())
    delta = 0.01 * (n_water - n_air)
    values = _sample(n, path)
    # the path starts in the air: its first crossing of the mid-level is the water surface
    mid = 0.5 * (n_air + n_water)
    above = np.nonzero(values >= mid)[0]
    k = int(above[0]) if len(above) else len(path) // 2
    row = int(round(np.clip(path[k, 0], 0, n.shape[0] - 1)))
    col = int(round(np.clip(path[k, 1], 0, n.shape[1] - 1)))
    profile, rows = n[:, col], np.arange(n.shape[0])
    in_air = np.nonzero((profile <= n_air + delta) & (rows <= row))[0]
    in_water = np.nonzero((profile >= n_water - delta) & (rows >= row))[0]
    top = int(in_air.max()) if len(in_air) else 0
    bottom = int(in_water.min()) if len(in_water) else n.shape[0] - 1
    return {"column": col, "row": row, "top": top, "bottom": bottom, "n_air": n_air,
            "n_water": n_water}


def snell_check(path, n, crossing, window):
    """Angles of the traced path to the surface normal just above and just below the layer.

    ``path`` runs from the air point to the water point. On each side the chord is taken over the
    contiguous run of path points next to the layer that stay in the uniform medium (n within
    ``δ = 1%`` of the contrast of ``n_air``, resp. ``n_water``), at most ``window`` rows long, and
    its angle is measured against the vertical normal of the horizontal surface.
    """
    values = _sample(n, path)
    rows = path[:, 0]
    delta = 0.01 * (crossing["n_water"] - crossing["n_air"])
    in_air = (values <= crossing["n_air"] + delta) & (rows <= crossing["top"])
    in_water = (values >= crossing["n_water"] - delta) & (rows >= crossing["bottom"])
    out = {}
    for side, mask in (("air", in_air), ("water", in_water)):
        idx = np.nonzero(mask)[0]
        if len(idx) < 2:
            raise ValueError(f"the traced path has no {side} segment next to the surface")
        # the run adjacent to the layer: the last air run before it, the first water run after it
        breaks = np.nonzero(np.diff(idx) > 1)[0]
        if side == "air":
            run = idx[breaks[-1] + 1:] if len(breaks) else idx
            run = run[rows[run] >= rows[run[-1]] - window]
        else:
            run = idx[: breaks[0] + 1] if len(breaks) else idx
            run = run[rows[run] <= rows[run[0]] + window]
        if len(run) < 2:
            raise ValueError(f"the traced path has no {side} segment next to the surface")
        a, b = path[run[0]], path[run[-1]]
        d = b - a
        theta = float(np.arctan2(abs(d[1]), abs(d[0])))
        local_n = float(np.mean(values[run]))
        out[side] = {"theta_deg": float(np.degrees(theta)), "n": local_n,
                     "n_sin_theta": local_n * float(np.sin(theta)), "rows": [float(a[0]), float(b[0])]}
    return out


def snell_invariant(path, n, *, arc=4.0):
    """``n sin θ`` along the path (θ to the vertical), directions over ``arc`` px of arclength."""
    seg = np.diff(path, axis=0)
    s = np.r_[0.0, np.cumsum(np.hypot(*seg.T))]
    k = np.searchsorted(s, s + arc)
    j = np.searchsorted(s, s - arc)
    k = np.clip(k, 0, len(path) - 1)
    j = np.clip(j, 0, len(path) - 1)
    d = path[k] - path[j]
    sin_theta = np.abs(d[:, 1]) / np.maximum(np.hypot(*d.T), 1e-12)
    return _sample(n, path) * sin_theta


def snell_window(snell):
    """Number of rows covered by the water-side chord of `snell_check`."""
    r0, r1 = snell["water"]["rows"]
    return abs(r1 - r0)


def _sample(field, points):
    from scipy.ndimage import map_coordinates

    return map_coordinates(field, np.asarray(points, float).T, order=1, mode="nearest")


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """OPL between the water and air points both ways, paths, and the Snell's-law check."""
    import fmm
    from tqdm import tqdm

    clock = time.perf_counter()
    n, water, air, data_source = load_pool(assets, quick)
    spacing = 2.0 if (quick and assets is not None) else 1.0
    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=3, desc="pool", disable=not progress, leave=False)

    bar.set_postfix_str("fast marching")
    with ThreadPoolExecutor(max_workers=max(1, min(2, jobs or 2))) as pool:
        from_water, from_air = pool.map(lambda p: fmm.travel_time(n, p, spacing=spacing),
                                        (water, air))
    bar.update()
    bar.set_postfix_str("tracing")
    path_air_to_water = fmm.trace_path(from_water, air, spacing=spacing)
    path_water_to_air = fmm.trace_path(from_air, water, spacing=spacing)
    opl_w2a, opl_a2w = float(from_water[air]), float(from_air[water])
    cost_a2w = fmm.path_cost(path_air_to_water, n, spacing=spacing)
    cost_w2a = fmm.path_cost(path_water_to_air, n, spacing=spacing)
    crossing = interface_crossing(path_air_to_water, n)
    window = max(5, int(round(25 / spacing)))
    snell = snell_check(path_air_to_water, n, crossing, window)
    invariant = snell_invariant(path_air_to_water, n, arc=4.0 / spacing)
    pocket_length = _length_in_pockets(path_air_to_water, n, crossing, spacing)
    bar.update()

    bar.set_postfix_str("figures")
    figs = _figures(part_dir, n, from_water, water, air, path_air_to_water, path_water_to_air,
                    crossing, snell, invariant, spacing)
    bar.update()
    bar.close()

    s_air, s_water = snell["air"]["n_sin_theta"], snell["water"]["n_sin_theta"]
    numbers = {
        "image_shape": list(n.shape),
        "spacing_px": spacing,
        "water_point_rc": list(water), "air_point_rc": list(air),
        "n_air": crossing["n_air"], "n_water": crossing["n_water"],
        "opl_water_to_air_fmm": opl_w2a,
        "opl_air_to_water_fmm": opl_a2w,
        "opl_symmetry_rel_diff": abs(opl_w2a - opl_a2w) / opl_w2a,
        "opl_along_traced_path_air_to_water": cost_a2w,
        "opl_along_traced_path_water_to_air": cost_w2a,
        "traced_opl_vs_fmm_rel_diff": abs(cost_a2w - opl_w2a) / opl_w2a,
        "euclidean_length_air_to_water": fmm.path_length(path_air_to_water, spacing=spacing),
        "straight_line_opl": _straight_opl(n, air, water, spacing),
        "interface_column": crossing["column"],
        "interface_layer_rows": [crossing["top"], crossing["bottom"]],
        "snell_theta_air_deg": snell["air"]["theta_deg"],
        "snell_theta_water_deg": snell["water"]["theta_deg"],
        "snell_n_air_sin_theta": s_air,
        "snell_n_water_sin_theta": s_water,
        "snell_rel_diff": abs(s_air - s_water) / max(s_air, s_water),
        "snell_window_rows": window,
        "snell_air_chord_rows": snell["air"]["rows"],
        "snell_water_chord_rows": snell["water"]["rows"],
        "ray_length_in_air_pockets_px": pocket_length,
        "seconds": round(time.perf_counter() - clock, 3),
    }
    return part_result(PART, TITLE, figs, numbers, _answers(numbers),
                       data_source)


def _length_in_pockets(path, n, crossing, spacing):
    """Euclidean length of the ray below the surface layer where n is nearer air than water."""
    mid_points = 0.5 * (path[1:] + path[:-1])
    seg = np.hypot(*np.diff(path, axis=0).T) * spacing
    airy = _sample(n, mid_points) < 0.5 * (crossing["n_air"] + crossing["n_water"])
    below = mid_points[:, 0] > crossing["bottom"]
    return float(seg[airy & below].sum())


def _straight_opl(n, a, b, spacing):
    m = int(np.ceil(np.hypot(b[0] - a[0], b[1] - a[1]) * 4)) + 2
    line = np.linspace(a, b, m)
    return float(_sample(n, 0.5 * (line[1:] + line[:-1])).sum()
                 * np.hypot(b[0] - a[0], b[1] - a[1]) / (m - 1) * spacing)


def _answers(x):
    bend = ("bends towards" if x["snell_theta_water_deg"] < x["snell_theta_air_deg"]
            else "does not bend towards")
    ratio = x["n_air"] * np.sin(np.radians(x["snell_theta_air_deg"])) / x["n_water"]
    predicted = float(np.degrees(np.arcsin(min(1.0, ratio))))
    return [
        {"question": "What is the optical path length between the two points, and is it symmetric?",
         "answer": (f"FMM with slowness n gives OPL {x['opl_water_to_air_fmm']:.2f} from the water "
                    f"point to the air point and {x['opl_air_to_water_fmm']:.2f} the other way "
                    f"({100 * x['opl_symmetry_rel_diff']:.3f}% apart). Integrating n along the traced "
                    f"paths gives {x['opl_along_traced_path_air_to_water']:.2f} and "
                    f"{x['opl_along_traced_path_water_to_air']:.2f}; the straight segment would cost "
                    f"{x['straight_line_opl']:.2f}, so bending the ray saves "
                    f"{100 * (1 - x['opl_water_to_air_fmm'] / x['straight_line_opl']):.1f}% of optical "
                    f"path: the ray is {x['euclidean_length_air_to_water']:.1f} px long, of which "
                    f"{x['ray_length_in_air_pockets_px']:.1f} px run through air pockets below the "
                    f"surface, where light is faster.")},
        {"question": "Does the traced path obey Snell's law at the air–water surface?",
         "answer": (f"Measured on chords of the traced path in uniform air (rows "
                    f"{x['snell_air_chord_rows'][0]:.0f}–{x['snell_air_chord_rows'][1]:.0f}) and "
                    f"uniform water (rows {x['snell_water_chord_rows'][0]:.0f}–"
                    f"{x['snell_water_chord_rows'][1]:.0f}) on either side of the transition layer "
                    f"(rows {x['interface_layer_rows'][0]}–{x['interface_layer_rows'][1]}, 98% of "
                    f"the index change): θ = {x['snell_theta_air_deg']:.2f}° to the "
                    f"normal in air and {x['snell_theta_water_deg']:.2f}° in water, so "
                    f"n₁ sin θ₁ = {x['snell_n_air_sin_theta']:.4f} against n₂ sin θ₂ = "
                    f"{x['snell_n_water_sin_theta']:.4f} ({100 * x['snell_rel_diff']:.2f}% apart). "
                    f"The ray {bend} the normal on entering the slower (denser) medium, and "
                    f"Snell's law predicts θ₂ = {predicted:.2f}° in water from the measured θ₁. "
                    f"In a layered medium n·sin θ is constant along the ray, the continuous form of "
                    f"the same law; the figure shows it along the traced path through the layer.")},
    ]


# --------------------------------------------------------------------------- figures
def _figures(part_dir, n, from_water, water, air, path_a2w, path_w2a, crossing, snell, invariant,
             spacing):
    import matplotlib.pyplot as plt

    from eikgeo._io import save_figure
    from eikgeo._plotting import image_axes, mark_points, pixel_axes, plot_path, show_field

    figures = []
    points, labels = (water, air), ("water (399, 499)", "air (0, 0)")
    fig, axes = image_axes(n.shape, width=10)
    ax = axes[0, 0]
    show_field(ax, n, cmap="viridis", label="index of refraction n",
               title="Optical paths on the indices of refraction (both directions)")
    plot_path(ax, path_a2w, color="#ff3030", lw=2.4, label="air → water (descent on T_water)")
    plot_path(ax, path_w2a, color="white", lw=1.1, ls="--", label="water → air (descent on T_air)")
    mark_points(ax, points, labels, color="#ff3030")
    ax.legend(loc="lower right", fontsize=8)
    figures.append(("pool_paths.png", save_figure(fig, part_dir / "pool_paths.png"),
                    "The least-OPL paths between the water and air points traced both ways over the "
                    "image of indices of refraction."))

    fig, axes = image_axes(n.shape, width=10)
    ax = axes[0, 0]
    show_field(ax, from_water, cmap="magma", label="optical path length from the water point",
               title="OPL map from the water point with wavefronts")
    levels = np.linspace(0, np.nanmax(from_water[np.isfinite(from_water)]), 25)[1:]
    ax.contour(from_water, levels=levels, colors="white", linewidths=0.5, alpha=0.7)
    plot_path(ax, path_a2w, color="#00e0ff", lw=2.0, label="ray")
    mark_points(ax, points, labels, color="#00e0ff")
    ax.legend(loc="lower right", fontsize=8)
    figures.append(("pool_opl_map.png", save_figure(fig, part_dir / "pool_opl_map.png"),
                    "FMM optical distance from the water point; wavefronts (white) bend at the "
                    "surface and run ahead through the air pockets; the ray is orthogonal to them."))

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.2, 1]})
    top, bottom, col = crossing["top"], crossing["bottom"], crossing["column"]
    half = max(30, 2 * (bottom - top))
    ax0.imshow(n, cmap="viridis", interpolation="nearest")
    plot_path(ax0, path_a2w, color="#ff3030", lw=2.0, label="traced ray")
    for side, colour in (("air", "white"), ("water", "orange")):
        r0, r1 = snell[side]["rows"]
        sel = (path_a2w[:, 0] >= min(r0, r1)) & (path_a2w[:, 0] <= max(r0, r1))
        seg = path_a2w[sel]
        if len(seg) > 1:
            plot_path(ax0, seg[[0, -1]], color=colour, lw=3, alpha=0.8,
                      label=f"{side} chord: θ = {snell[side]['theta_deg']:.1f}°")
    ax0.axhline(top, color="white", lw=0.8, ls=":")
    ax0.axhline(bottom, color="white", lw=0.8, ls=":")
    ax0.set_xlim(col - half, col + half)
    ax0.set_ylim(bottom + half, top - half)
    pixel_axes(ax0, "Ray crossing the surface (dotted: transition layer)")
    ax0.legend(loc="lower left", fontsize=8)
    rows = path_a2w[:, 0]
    keep = (rows > top - half) & (rows < bottom + 2 * snell_window(snell))
    ax1.plot(rows[keep], invariant[keep], color="#444", lw=1.2, label="n·sin θ along the ray")
    ax1.axhline(snell["air"]["n_sin_theta"], color="tab:blue", ls="--",
                label=f"air chord: n₁ sin θ₁ = {snell['air']['n_sin_theta']:.4f}")
    ax1.axhline(snell["water"]["n_sin_theta"], color="tab:orange", ls=":",
                label=f"water chord: n₂ sin θ₂ = {snell['water']['n_sin_theta']:.4f}")
    ax1.axvspan(top, bottom, color="0.85", label="transition layer")
    ax1.set_xlabel("y (row, px)")
    ax1.set_ylabel("n · sin θ  (θ to the vertical normal)")
    ax1.set_title("Snell's invariant along the ray", fontsize=10)
    lo, hi = np.percentile(invariant[keep], [2, 98]) if keep.any() else (0, 1)
    pad = max(0.05 * (hi - lo), 0.02 * hi)
    ax1.set_ylim(lo - 3 * pad, hi + 3 * pad)
    ax1.legend(fontsize=8)
    figures.append(("pool_snell.png", save_figure(fig, part_dir / "pool_snell.png"),
                    "Snell's law on the traced ray: the chord angles just above and below the "
                    "surface layer, and n·sin θ along the ray through the layer."))
    return [(name, caption) for name, _, caption in figures]
