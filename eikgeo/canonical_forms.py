"""Part 4 — canonical forms: classical MDS into R³ and spherical MDS onto S² of geodesic distances.

For each of ``man1`` and ``man2`` (cleaned first: the files carry duplicated faces and
non-manifold edges), the all-pairs fast-marching geodesic matrix ``D`` is embedded by classical
MDS in R³ and by spherical MDS on a sphere. ``D̂`` is then recomputed on each embedding in two
ways, and ``‖D − D̂‖_F`` reported for both:

- *mesh geodesics*: fast marching on the embedded mesh (the same faces, the embedded positions) —
  the assignment's "geodesic distance matrix recomputed on the resulting shape";
- *embedding distances*: Euclidean distances in R³, great-circle distances on S² — the distances
  MDS actually fits.
"""

import time
import warnings
from pathlib import Path

import numpy as np

import meshgeo
from eikgeo import _mesh_cache
from eikgeo._io import part_result
from eikgeo.datasets import man_pair

PART = "mds"
TITLE = "Canonical forms: classical MDS (R³) and spherical MDS (S²) of geodesic distances"
#: Version of the figures (bump when the plotting changes, to refresh cached figures).
FIGURE_VERSION = 1
METHODS = ("classical", "spherical")
DISTANCES = ("mesh_geodesic", "embedding")


def largest_component(v, f):
    """The largest connected component of a mesh: ``(v, f, kept vertex indices)``."""
    n_comp, labels = meshgeo.connected_components(f, len(v))
    if n_comp <= 1 and (labels >= 0).all():
        return v, f, np.arange(len(v))
    biggest = np.argmax(np.bincount(labels[labels >= 0]))
    keep = np.flatnonzero(labels == biggest)
    renumber = np.full(len(v), -1, dtype=np.int64)
    renumber[keep] = np.arange(len(keep))
    faces = renumber[f[(labels[f] == biggest).all(axis=1)]]
    return v[keep], faces, keep


def procrustes_rotation(X, target):
    """Orthogonal ``R`` (reflections allowed) minimising ``‖(X − x̄) R − (T − t̄)‖_F``."""
    u, _, wt = np.linalg.svd((X - X.mean(axis=0)).T @ (target - target.mean(axis=0)))
    return u @ wt


def principal_spreads(X):
    """Standard deviations of a point set along its principal axes, descending (rigid-invariant)."""
    centred = X - X.mean(axis=0)
    return np.sqrt(np.linalg.eigvalsh(centred.T @ centred / len(X))[::-1])


#: Iterations of the free-radius spherical MDS probe (it need not converge: see `embed`).
FREE_RADIUS_ITERATIONS = 60


def embed(D, *, probe=True):
    """Classical MDS into R³ and spherical MDS onto S² of ``D``: ``{method: (points, info)}``.

    The sphere's radius is fixed at ``R = max(D) / π``, so the surface's diameter becomes half a
    great circle. ``info`` of the spherical embedding also holds a probe with the radius free:
    for these elongated shapes the optimal radius keeps growing (the sphere flattens towards a
    plane) and the iteration does not converge, so that run is only reported (skipped without
    ``probe``).
    """
    X, eig = meshgeo.classical_mds(D, 3, return_eigenvalues=True)
    S, info = meshgeo.spherical_mds(D, radius=float(D.max()) / np.pi, return_info=True)
    info = {k: info[k] for k in ("radius", "relative_stress", "n_iter", "converged")}
    if probe:
        with warnings.catch_warnings():  # the flattening warning is expected: it is the finding
            warnings.simplefilter("ignore", meshgeo.MeshWarning)
            _, free = meshgeo.spherical_mds(D, radius="fit", max_iter=FREE_RADIUS_ITERATIONS,
                                            return_info=True)
        info.update(free_radius=free["radius"], free_relative_stress=free["relative_stress"],
                    free_converged=free["converged"], free_iterations=free["n_iter"])
    return {"classical": (X, {"eigenvalues": eig}), "spherical": (S, info)}


def cached_embed(D, cache_dir, label, *, probe=True):
    """:func:`embed`, cached on the digest of ``D``."""
    import hashlib

    from eikgeo._io import cache_key, cached_arrays

    key = cache_key(D=hashlib.sha256(np.ascontiguousarray(D).tobytes()).hexdigest()[:24],
                    version=2, free_iterations=FREE_RADIUS_ITERATIONS if probe else 0)

    def compute():
        e = embed(D, probe=probe)
        info = e["spherical"][1]
        return {"classical": e["classical"][0], "eigenvalues": e["classical"][1]["eigenvalues"],
                "spherical": e["spherical"][0],
                **{f"info_{k}": np.asarray(v) for k, v in info.items()}}

    a = cached_arrays(cache_dir, f"mds-{label}", key, compute)
    info = {k[5:]: a[k].item() for k in a if k.startswith("info_")}
    return {"classical": (a["classical"], {"eigenvalues": a["eigenvalues"]}),
            "spherical": (a["spherical"], info)}


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """Embed man1/man2 by classical and spherical MDS; save figures, return the numbers."""
    from scipy.spatial.distance import cdist
    from tqdm.auto import tqdm

    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    meshes = man_pair(assets, quick=quick)
    numbers, timings, shapes = {}, {}, []
    bar = tqdm(total=3 * len(meshes), desc="mds", disable=not progress, leave=False)
    for mesh in meshes:
        v, f, kept = largest_component(mesh.v, mesh.f)
        name = mesh.name
        clock = time.perf_counter()
        bar.set_postfix_str(f"{name}: geodesic matrix")
        D = _mesh_cache.geodesic_matrix(v, f, cache_dir, n_jobs=jobs)
        timings[f"{name}_geodesic_matrix_s"] = time.perf_counter() - clock
        bar.update()

        clock = time.perf_counter()
        bar.set_postfix_str(f"{name}: MDS")
        embeddings = cached_embed(D, cache_dir, name, probe=not quick)
        timings[f"{name}_mds_s"] = time.perf_counter() - clock
        bar.update()

        clock = time.perf_counter()
        bar.set_postfix_str(f"{name}: geodesics on the embeddings")
        d_hat = {}
        for method, (X, _) in embeddings.items():
            with warnings.catch_warnings():  # flipped/degenerate embedded faces are expected
                warnings.simplefilter("ignore", meshgeo.MeshWarning)
                d_hat[method, "mesh_geodesic"] = _mesh_cache.geodesic_matrix(X, f, cache_dir,
                                                                             n_jobs=jobs)
            d_hat[method, "embedding"] = (cdist(X, X) if method == "classical"
                                          else meshgeo.mds.great_circle_distances(X))
        timings[f"{name}_embedded_geodesics_s"] = time.perf_counter() - clock
        bar.update()

        norm_D = float(np.linalg.norm(D))
        x = {"vertices": int(len(v)), "faces": int(len(f)),
             "dropped_to_largest_component": int(len(mesh.v) - len(kept)),
             "norm_D": norm_D, "max_geodesic": float(D.max())}
        for (method, kind), Dh in d_hat.items():
            err = meshgeo.embedding_error(D, Dh)
            x[f"error_{method}_{kind}"] = err
            x[f"relative_error_{method}_{kind}"] = err / norm_D
            finite = np.isfinite(Dh).all()
            x[f"mean_ratio_{method}_{kind}"] = float(np.mean(Dh[D > 0] / D[D > 0])) if finite else None
        eig = embeddings["classical"][1]["eigenvalues"]
        x["classical_top3_eigenvalues"] = [float(e) for e in eig]
        x["classical_principal_spreads"] = [float(s) for s in principal_spreads(embeddings["classical"][0])]
        x["original_principal_spreads"] = [float(s) for s in principal_spreads(v)]
        info = embeddings["spherical"][1]
        x.update(spherical_radius=float(info["radius"]),
                 spherical_relative_stress=float(info["relative_stress"]),
                 spherical_iterations=int(info["n_iter"]), spherical_converged=bool(info["converged"]))
        if "free_radius" in info:
            x.update(free_radius=float(info["free_radius"]),
                     free_radius_relative_stress=float(info["free_relative_stress"]),
                     free_radius_iterations=int(info["free_iterations"]),
                     free_radius_converged=bool(info["free_converged"]))
        numbers[name] = x
        shapes.append((mesh, v, f, D, embeddings, d_hat))
    bar.close()

    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, "; ".join(m.source for m in meshes),
                                  FIGURE_VERSION)
    figures = _mesh_cache.cached_figures(cache_dir, part_dir, key,
                                         lambda: _figures(part_dir, shapes))
    timings["figures_s"] = time.perf_counter() - clock
    numbers["timings_s"] = {k: round(t, 3) for k, t in timings.items()}
    names = [m.name for m in meshes]
    a, b = numbers[names[0]], numbers[names[1]]
    numbers["spread_difference_original"] = _relative_spread_difference(
        a["original_principal_spreads"], b["original_principal_spreads"])
    numbers["spread_difference_canonical"] = _relative_spread_difference(
        a["classical_principal_spreads"], b["classical_principal_spreads"])
    return part_result(PART, TITLE, figures, numbers, _answers(numbers, names),
                       "; ".join(m.source for m in meshes))


def _relative_spread_difference(s, t):
    s, t = np.asarray(s), np.asarray(t)
    return float(np.max(np.abs(s - t) / (0.5 * (s + t))))


# --------------------------------------------------------------------------- answers
def _answers(x, names):
    rows = []
    for name in names:
        y = x[name]
        rows.append(
            f"{name} ({y['vertices']} vertices, ‖D‖_F = {y['norm_D']:.4g}): classical MDS "
            f"‖D − D̂‖_F = {y['error_classical_mesh_geodesic']:.4g} with geodesics recomputed on the "
            f"embedded mesh ({100 * y['relative_error_classical_mesh_geodesic']:.1f}% of ‖D‖_F) and "
            f"{y['error_classical_embedding']:.4g} with Euclidean distances in R³ "
            f"({100 * y['relative_error_classical_embedding']:.1f}%); spherical MDS "
            f"{y['error_spherical_mesh_geodesic']:.4g} with mesh geodesics "
            f"({100 * y['relative_error_spherical_mesh_geodesic']:.1f}%) and "
            f"{y['error_spherical_embedding']:.4g} with great-circle distances "
            f"({100 * y['relative_error_spherical_embedding']:.1f}%) on a sphere of radius "
            f"{y['spherical_radius']:.4g}.")
    a, b = x[names[0]], x[names[1]]
    best = min(("classical", "spherical"),
               key=lambda m: a[f"relative_error_{m}_embedding"] + b[f"relative_error_{m}_embedding"])
    def mean_of(key):
        return 0.5 * (a[key] + b[key])

    ratio = {(m, k): mean_of(f"mean_ratio_{m}_{k}") for m in METHODS for k in DISTANCES}

    def chord_sentence(r):
        if r < 1:
            return (f"its Euclidean distances are on average {r:.3f}× the geodesic ones: straight "
                    f"chords cut across the bends that geodesics must follow")
        return (f"its Euclidean distances are on average {r:.3f}× the geodesic ones: the "
                f"strain weighs squared distances, so the long distances are fitted at the cost of "
                f"stretching short ones")

    def mesh_sentence(r):
        word = "longer" if r > 1 else "shorter"
        return (f"Geodesics recomputed on the embedded mesh are {r:.3f}× the originals ({word}): "
                f"the embedded faces are stretched, sheared or folded wherever the embedding could "
                f"not stay isometric, and a path along the embedded surface pays for that")

    probe = ""
    if "free_radius" in a:
        probe = (f" Letting R free, spherical MDS lowers the stress from "
                 f"{100 * a['spherical_relative_stress']:.1f}% to "
                 f"{100 * a['free_radius_relative_stress']:.1f}% while R grows to "
                 f"{a['free_radius']:.4g} in {a['free_radius_iterations']} iterations "
                 f"({'converged' if a['free_radius_converged'] else 'still growing, not converged'}): "
                 f"the best sphere flattens towards a plane, i.e. these shapes are not spherical.")
    explain = (
        f"Geodesic distances on a bent surface are not the distances of any point set in R³, so no "
        f"embedding reproduces them exactly; MDS finds the configuration whose own distances fit "
        f"them best, the canonical form. It undoes the bending: the principal spreads of "
        f"{names[0]} and {names[1]} differ by up to {100 * x['spread_difference_original']:.0f}% "
        f"in their poses but by {100 * x['spread_difference_canonical']:.0f}% as canonical forms, "
        f"so canonical forms compare shapes regardless of pose (the two meshes are nearly "
        f"isometric). Classical MDS minimises the strain of the double-centred squared distances; "
        f"{chord_sentence(ratio['classical', 'embedding'])}. "
        f"{mesh_sentence(ratio['classical', 'mesh_geodesic'])}. On the sphere of radius "
        f"R = max D / π = {a['spherical_radius']:.4g} ({names[0]}) the great-circle distances are "
        f"{ratio['spherical', 'embedding']:.3f}× and the inscribed mesh's geodesics "
        f"{ratio['spherical', 'mesh_geodesic']:.3f}× the originals. With its own distance, the "
        f"{best} embedding fits better here (relative errors above). A sphere has a constant "
        f"positive curvature and a bounded diameter π R, whereas the body's intrinsic metric is "
        f"nearly flat along the limbs, so the limbs are wrapped around it.{probe}")
    return [
        {"question": "What are the embedding errors ‖D − D̂‖_F for the four cases?",
         "answer": " ".join(rows)},
        {"question": "Explain the results.", "answer": explain},
        {"question": "Why were the meshes cleaned first?",
         "answer": ("The assignment's man1.ply and man2.ply contain duplicated faces and "
                    "non-manifold edges (see the data source line for the counts found and "
                    "removed). Duplicated faces double-count edges and non-manifold edges let the "
                    "front propagate through fins; both are removed with meshgeo.clean_mesh "
                    "(make_manifold=True) before computing geodesics.")},
    ]


# --------------------------------------------------------------------------- figures
def _figures(part_dir, shapes):
    from eikgeo._io import save_figure
    from eikgeo._mesh_plotting import colorbar, mesh_figure, plot_mesh, plot_points, value_norm

    out = []
    fig, axes = mesh_figure(len(shapes), 3, panel=(3.0, 3.4))
    for row, (mesh, v, f, D, embeddings, _) in enumerate(shapes):
        up_axis = {"y": 1, "z": 2}[mesh.up]
        landmark = int(np.argmax(v[:, up_axis]))
        values = D[landmark]
        norm = value_norm(values)
        panels = [("original", v)]
        for method in METHODS:
            X = embeddings[method][0]
            R = procrustes_rotation(X, v)
            panels.append((method, (X - X.mean(axis=0)) @ R + v.mean(axis=0)))
        titles = {"original": f"{mesh.name}: original",
                  "classical": f"{mesh.name}: classical MDS in R³",
                  "spherical": f"{mesh.name}: spherical MDS on S²"}
        for col, (what, points) in enumerate(panels):
            ax = axes[row, col]
            mappable = plot_mesh(ax, points, f, values, cmap="viridis", norm=norm, up=mesh.up,
                                 title=titles[what])
            plot_points(ax, points[[landmark]], up=mesh.up, size=25)
        colorbar(fig, mappable, axes[row], label="geodesic distance from the red vertex")
    fig.suptitle("Canonical forms (embeddings rotated onto the original by Procrustes for display)",
                 fontsize=9)
    out.append((save_figure(fig, part_dir / "canonical_forms.png").name,
                "Originals (left) and their canonical forms: classical MDS of the geodesic matrix "
                "into R³ (middle) and spherical MDS onto S² (right), same faces, coloured by the "
                "geodesic distance on the original from the topmost vertex (red dot). Each embedding "
                "is rotated/reflected onto the original by orthogonal Procrustes, for display only."))

    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(shapes), 2, figsize=(8.4, 3.8 * len(shapes)), squeeze=False)
    rng = np.random.default_rng(0)
    for row, (mesh, v, f, D, _, d_hat) in enumerate(shapes):
        iu = np.triu_indices(len(D), 1)
        pick = rng.choice(len(iu[0]), size=min(20000, len(iu[0])), replace=False)
        i, j = iu[0][pick], iu[1][pick]
        for col, method in enumerate(METHODS):
            ax = axes[row, col]
            ax.scatter(D[i, j], d_hat[method, "embedding"][i, j], s=1, alpha=0.3, color="#1f77b4",
                       label="Euclidean in R³" if method == "classical" else "great-circle on S²",
                       rasterized=True)
            ax.scatter(D[i, j], d_hat[method, "mesh_geodesic"][i, j], s=1, alpha=0.3,
                       color="#d62728", label="geodesic on the embedded mesh", rasterized=True)
            top = D.max()
            ax.plot([0, top], [0, top], color="black", lw=0.8, label="D̂ = D")
            ax.set_xlabel("geodesic distance D on the original")
            ax.set_ylabel("recomputed distance D̂")
            ax.set_title(f"{mesh.name}: {method} MDS", fontsize=9)
            ax.legend(fontsize=7, markerscale=8, loc="upper left")
            ax.set_aspect("equal", adjustable="box")
    fig.tight_layout()
    out.append((save_figure(fig, part_dir / "shepard.png").name,
                "Shepard diagrams (20 000 random vertex pairs): recomputed distances D̂ against the "
                "original geodesic distances D, for the embedding's own distance (blue) and for "
                "geodesics recomputed on the embedded mesh (red); the black line is D̂ = D."))
    return out
