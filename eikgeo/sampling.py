"""Part 5 — farthest point sampling on FAUST meshes, uniform and weighted by mean curvature.

Greedy farthest point sampling (FPS) picks each point as the vertex farthest, geodesically, from
all earlier ones. It is incremental: the first ``n`` points of a run for ``N > n`` points are the
run for ``n``, so one run of 1000 points gives the samplings for n = 10, 50, 200 and 1000.

The weighted (anisotropic) variant measures distances with the slowness
``cost = 1 + |H| / mean |H|`` (``|H|`` the unsigned mean curvature, clipped at its 95th percentile
so a few crease vertices do not dominate): travel is slower where the surface is curved, so the
samples' geodesic spacing there shrinks like ``1 / cost`` and their density grows like ``cost²``.
"""

import time
from pathlib import Path

import numpy as np

from eikgeo import _mesh_cache
from eikgeo._io import part_result
from eikgeo.datasets import shape_collection

PART = "fps"
TITLE = "Farthest point sampling: uniform and curvature-weighted"
#: Version of the figures (bump when the plotting changes, to refresh cached figures).
FIGURE_VERSION = 1
SAMPLE_COUNTS = (10, 50, 200, 1000)
QUICK_SAMPLE_COUNTS = (10, 50, 200)
#: FAUST meshes shown (different subjects and poses): tr_reg_000, tr_reg_037, tr_reg_081.
MESH_INDICES = (0, 37, 81)
#: Percentile at which |H| is clipped before it becomes a cost.
CURVATURE_CLIP_PERCENTILE = 95.0


def curvature_cost(v, f):
    """Slowness ``1 + |H| / mean |H|`` with ``|H|`` clipped at its 95th percentile, ``(n,)``."""
    import spectral

    magnitude = np.abs(spectral.mean_curvature(v, f))
    magnitude = np.minimum(magnitude, np.percentile(magnitude, CURVATURE_CLIP_PERCENTILE))
    return 1.0 + magnitude / magnitude.mean()


def hexagonal_covering_radius(area, n):
    """Covering radius of ``n`` points in a regular hexagonal arrangement over ``area``.

    Kershner: the thinnest covering of the plane by equal discs is hexagonal; each disc of radius
    ``r`` then covers a hexagon of area ``3√3 r² / 2``, so ``r = sqrt(2 A / (3√3 n))``.
    """
    return float(np.sqrt(2.0 * area / (3.0 * np.sqrt(3.0) * n)))


def sample(v, f, n, *, first, cost=None):
    """``(points (n + 1,), radius (n + 1,))``: FPS with one extra point, whose radius is the
    covering radius of the first ``n``."""
    import fmm

    return fmm.farthest_point_sampling(v, f, n + 1, first=first, cost=cost, return_radius=True)


def _pick(collection, quick):
    n = len(collection)
    if n >= 100:
        return list(MESH_INDICES)
    return sorted({0, n // 3 + 1, (2 * n) // 3 + 2} & set(range(n)))[:3]


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """Uniform and curvature-weighted FPS on three meshes; save figures, return the numbers."""
    import meshgeo
    from tqdm.auto import tqdm

    from eikgeo._io import cache_key, cached_arrays
    from eikgeo._mesh_cache import mesh_digest

    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    collection = shape_collection(faust, quick=quick)
    picked = _pick(collection, quick)
    counts = QUICK_SAMPLE_COUNTS if quick else SAMPLE_COUNTS
    numbers, shown, timings = {"sample_counts": list(counts)}, [], {}
    for i in tqdm(picked, desc="fps", disable=not progress, leave=False):
        v, f = collection.load(i)
        name = collection.names[i]
        n_max = min(max(counts), len(v) - 1)
        top = int(np.argmax(v[:, {"y": 1, "z": 2}[collection.up]]))  # first point: the top vertex
        clock = time.perf_counter()
        key = cache_key(mesh=mesh_digest(v, f), n=n_max, first=top, version=1,
                        clip=CURVATURE_CLIP_PERCENTILE)

        def compute():
            cost = curvature_cost(v, f)
            t0 = time.perf_counter()
            p_u, r_u = sample(v, f, n_max, first=top)
            t1 = time.perf_counter()
            p_w, r_w = sample(v, f, n_max, first=top, cost=cost)
            t2 = time.perf_counter()
            return {"uniform": p_u, "uniform_radius": r_u, "weighted": p_w, "weighted_radius": r_w,
                    "cost": cost, "seconds": np.array([t1 - t0, t2 - t1])}

        s = cached_arrays(cache_dir, f"fps-{name}", key, compute)
        timings[name] = round(time.perf_counter() - clock, 3)
        area = float(meshgeo.face_areas(v, f).sum())
        x = {"vertices": int(len(v)), "area": area, "first_point": top,
             "fps_seconds_uniform": float(s["seconds"][0]), "fps_seconds_weighted": float(s["seconds"][1])}
        for n in counts:
            if n > n_max:
                continue
            r = float(s["uniform_radius"][n])
            x[f"covering_radius_n{n}"] = r
            x[f"covering_over_hexagonal_n{n}"] = r / hexagonal_covering_radius(area, n)
            x[f"weighted_covering_radius_n{n}"] = float(s["weighted_radius"][n])
        # where do the weighted samples go? share of samples on the most curved 25% of the area
        cost = s["cost"]
        mass = meshgeo.barycentric_vertex_areas(v, f)
        order = np.argsort(-cost)
        curved = np.zeros(len(v), dtype=bool)
        curved[order[: np.searchsorted(np.cumsum(mass[order]), 0.25 * area) + 1]] = True
        n_ref = max(c for c in counts if c <= n_max)
        x["curved_quarter_share_uniform"] = float(curved[s["uniform"][:n_ref]].mean())
        x["curved_quarter_share_weighted"] = float(curved[s["weighted"][:n_ref]].mean())
        x["share_reference_n"] = int(n_ref)
        x["cost_range"] = [float(cost.min()), float(cost.max())]
        numbers[name] = x
        shown.append((name, v, f, s))
    numbers["timings_s"] = timings
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, collection.description, FIGURE_VERSION)
    figures = _mesh_cache.cached_figures(cache_dir, part_dir, key,
                                         lambda: _figures(part_dir, shown, counts, collection.up))
    numbers["timings_s"]["figures"] = round(time.perf_counter() - clock, 3)
    return part_result(PART, TITLE, figures, numbers, _answers(numbers, [s[0] for s in shown], counts),
                       collection.description + "; meshes " + ", ".join(s[0] for s in shown))


# --------------------------------------------------------------------------- answers
def _answers(x, names, counts):
    per_mesh = []
    for name in names:
        y = x[name]
        radii = ", ".join(f"n={n}: {y[f'covering_radius_n{n}']:.3g}" for n in counts
                          if f"covering_radius_n{n}" in y)
        ratios = [y[f"covering_over_hexagonal_n{n}"] for n in counts if f"covering_over_hexagonal_n{n}" in y]
        per_mesh.append(f"{name}: covering radius {radii} (×{min(ratios):.2f}–{max(ratios):.2f} "
                        f"the hexagonal covering radius of its area)")
    y = x[names[0]]
    n_ref = y["share_reference_n"]
    return [
        {"question": "How well does farthest point sampling cover the shapes as n grows?",
         "answer": ("; ".join(per_mesh) + ". The covering radius (the largest geodesic distance "
                    "from any vertex to its nearest sample, i.e. the distance of the next point FPS "
                    "would pick) falls like 1/√n, as for an even spread over the area, and stays "
                    "within a small factor of the thinnest possible covering (hexagonal discs), as "
                    "the 2-approximation guarantee of FPS for the k-centre problem predicts: the "
                    "samples are at least one covering radius apart, so discs of half that radius "
                    "around them are disjoint.")},
        {"question": "What does the weighted (anisotropic) variant do?",
         "answer": (f"With slowness 1 + |H|/mean|H| (|H| clipped at its {CURVATURE_CLIP_PERCENTILE:.0f}th "
                    f"percentile; range {y['cost_range'][0]:.2f}–{y['cost_range'][1]:.2f} on {names[0]}), "
                    f"the most curved quarter of {names[0]}'s area receives "
                    f"{100 * y['curved_quarter_share_weighted']:.0f}% of the first {n_ref} weighted "
                    f"samples versus {100 * y['curved_quarter_share_uniform']:.0f}% of the uniform "
                    f"ones: the weighted metric stretches curved regions (hands, feet, face, creases), "
                    f"so FPS, which spreads points evenly in the metric it is given, puts more points "
                    f"there and fewer on the flat trunk and thighs.")},
    ]


# --------------------------------------------------------------------------- figures
def _figures(part_dir, shown, counts, up):
    import meshgeo

    from eikgeo._io import save_figure
    from eikgeo._mesh_plotting import colorbar, mesh_figure, plot_mesh, plot_points, value_norm

    out = []
    fig, axes = mesh_figure(len(shown), len(counts), panel=(2.2, 3.0))
    for row, (name, v, f, s) in enumerate(shown):
        normals = meshgeo.vertex_normals(v, f)
        for col, n in enumerate(counts):
            ax = axes[row, col]
            picked = s["uniform"][:n]
            plot_mesh(ax, v, f, up=up, title=f"{name}: n = {len(picked)}")
            plot_points(ax, v[picked], up=up, size=max(3.0, 60.0 / np.sqrt(n)),
                        normals=normals[picked])
    fig.suptitle("Farthest point sampling (geodesic, fast marching), first point = topmost vertex",
                 fontsize=9)
    out.append((save_figure(fig, part_dir / "fps_uniform.png").name,
                "Farthest point sampling on three meshes with increasing n (red dots over the grey "
                "mesh); each row is one greedy run, so the points of a smaller n are the first "
                "points of the larger ones."))

    n_show = [c for c in counts if c >= 50][:2] or list(counts[-1:])
    fig, axes = mesh_figure(len(shown), 1 + 2 * len(n_show), panel=(2.2, 3.0))
    for row, (name, v, f, s) in enumerate(shown):
        normals = meshgeo.vertex_normals(v, f)
        mappable = plot_mesh(axes[row, 0], v, f, s["cost"], cmap="magma",
                             norm=value_norm(s["cost"]), up=up, title=f"{name}: slowness")
        colorbar(fig, mappable, axes[row, 0], label="1 + |H| / mean|H|", shrink=0.6)
        for j, n in enumerate(n_show):
            for k, kind in enumerate(("uniform", "weighted")):
                ax = axes[row, 1 + 2 * j + k]
                plot_mesh(ax, v, f, up=up, title=f"{kind}, n = {n}")
                picked = s[kind][:n]
                plot_points(ax, v[picked], up=up, size=max(3.0, 60.0 / np.sqrt(n)),
                            color="#d62728" if kind == "uniform" else "#1f77b4",
                            normals=normals[picked])
    fig.suptitle("Weighted FPS: slowness from the mean curvature (left) concentrates samples on "
                 "curved parts", fontsize=9)
    out.append((save_figure(fig, part_dir / "fps_weighted.png").name,
                "Anisotropic FPS: the slowness 1 + |H|/mean|H| (left, |H| the unsigned mean "
                "curvature clipped at its 95th percentile) and the samplings it gives (blue) next "
                "to uniform FPS (red) for the same n."))
    return out
