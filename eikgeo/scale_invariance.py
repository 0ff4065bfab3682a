"""Part 8 — scale invariance: the regular and the scale-invariant Laplacian on two spherocylinders.

The scale-invariant metric is ``g̃ = |K| g`` (``K`` the Gaussian curvature). It is conformal to
``g``, and in two dimensions the Dirichlet energy ``∫ |∇f|² dA`` is conformally invariant, so the
stiffness (cotangent) matrix ``L`` is unchanged; only the area element changes, ``dÃ = |K| dA``,
whose integral over a vertex's area is its angle defect ``|2π − Σθ|``. So ``L φ = λ M̃ φ`` with
``M̃ = diag(|angle defect|)`` (floored, see :func:`spectral.scale_invariant_mass_matrix`).

Both spherocylinders (radius 1/3 and 1/10, total length 1) share one triangulation, so vertex
``i`` of one corresponds to vertex ``i`` of the other and eigenfunctions can be compared directly.
"""

import time
import warnings
from pathlib import Path

import numpy as np

from eikgeo import _mesh_cache
from eikgeo._io import part_result
from eikgeo.datasets import sphero_pair

PART = "scale-invariance"
TITLE = "Scale invariance: regular vs scale-invariant Laplace–Beltrami operator"
#: Version of the figures (bump when the plotting changes, to refresh cached figures).
FIGURE_VERSION = 1
METRICS = ("regular", "scale_invariant")
MASS = {"regular": "barycentric", "scale_invariant": "scale_invariant"}
N_SHOWN = 5
#: Eigenpairs computed: the 5 shown plus a margin, so an eigenspace cut at the 5th is complete.
N_COMPUTED = 8


def mass_diagonal(v, f, metric):
    """The diagonal of the mass matrix of ``metric`` (``(n,)``) and the number of floored vertices."""
    import meshgeo
    import spectral

    if metric == "regular":
        return spectral.barycenter_vertex_mass_matrix(v, f).diagonal(), 0
    with warnings.catch_warnings():  # the floor on the flat cylinder is expected; counted below
        warnings.simplefilter("ignore", meshgeo.MeshWarning)
        m = spectral.scale_invariant_mass_matrix(v, f).diagonal()
    return m, int(np.sum(np.isclose(m, m.min())))


def correspondence_overlap(phi_a, phi_b, mass):
    """How well each column of ``phi_a`` is matched by ``phi_b`` on corresponding vertices.

    Both are compared in one inner product ``⟨f, h⟩ = Σ_i mass_i f_i h_i``. Returns
    ``(cosines (k_a, k_b), in_span (k_a,))``: ``|cosines[i, j]| = 1`` when ``φ_i^a = ±c φ_j^b``,
    and ``in_span[i]`` is the norm of the projection of ``φ_i^a`` onto the span of all the
    ``φ^b``, relative to its own norm (1 when it lies in that span, whatever the basis).
    """
    gram_ab = phi_a.T @ (mass[:, None] * phi_b)
    norm_a = np.sqrt(np.einsum("ij,i,ij->j", phi_a, mass, phi_a))
    norm_b = np.sqrt(np.einsum("ij,i,ij->j", phi_b, mass, phi_b))
    cosines = gram_ab / np.outer(norm_a, norm_b)
    gram_bb = phi_b.T @ (mass[:, None] * phi_b)
    coefficients = np.linalg.solve(gram_bb, gram_ab.T)  # projection of each φ^a onto span(φ^b)
    projected_sq = np.einsum("ji,jk,ki->i", coefficients, gram_bb, coefficients)
    return cosines, np.sqrt(np.maximum(projected_sq, 0.0)) / norm_a


def _half_mass(mesh, m):
    """Mass of the upper half (z > 0) of a spherocylinder: one cap and half the cylinder."""
    return float(m[mesh.v[:, 2] > 0].sum() + 0.5 * m[mesh.v[:, 2] == 0].sum())


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """Eigenfunctions of the regular and scale-invariant Laplacians; figures and numbers."""
    from tqdm.auto import tqdm

    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    meshes = sphero_pair(assets, quick=quick)
    same_triangulation = len(meshes[0].v) == len(meshes[1].v) and np.array_equal(meshes[0].f, meshes[1].f)
    spectra, masses, numbers, timings = {}, {}, {}, {}
    for mesh in tqdm(meshes, desc="scale-invariance", disable=not progress, leave=False):
        for metric in METRICS:
            clock = time.perf_counter()
            evals, evecs = _mesh_cache.spectrum(mesh.v, mesh.f, N_COMPUTED, "half_cotangent",
                                                cache_dir, mass=MASS[metric], n_jobs=jobs)
            timings[f"{mesh.name}_{metric}_s"] = round(time.perf_counter() - clock, 3)
            spectra[mesh.name, metric] = (evals, evecs)
            masses[mesh.name, metric] = mass_diagonal(mesh.v, mesh.f, metric)
    names = [m.name for m in meshes]
    import meshgeo

    for mesh in meshes:
        x = {"vertices": int(len(mesh.v)), "area": float(meshgeo.face_areas(mesh.v, mesh.f).sum())}
        for metric in METRICS:
            evals = spectra[mesh.name, metric][0]
            m, floored = masses[mesh.name, metric]
            x[f"{metric}_eigenvalues"] = [float(e) for e in evals[:N_SHOWN]]
            phi0 = spectra[mesh.name, metric][1][:, 0]
            x[f"{metric}_phi0_relative_spread"] = float(np.std(phi0) / abs(np.mean(phi0)))
            x[f"{metric}_total_mass"] = float(m.sum())
            x[f"{metric}_upper_half_mass"] = _half_mass(mesh, m)
            if metric == "scale_invariant":
                x["floored_vertices"] = floored
        numbers[mesh.name] = x
    a, b = names
    for metric in METRICS:
        ea, eb = (np.asarray(numbers[n][f"{metric}_eigenvalues"]) for n in names)
        rel = np.abs(ea[1:] - eb[1:]) / (0.5 * (ea[1:] + eb[1:]))
        numbers[f"{metric}_eigenvalue_relative_difference"] = [float(r) for r in rel]
        numbers[f"{metric}_eigenvalue_relative_difference_mean"] = float(rel.mean())
        if same_triangulation:
            shared = 0.5 * (masses[a, metric][0] + masses[b, metric][0])
            cosines, in_span = correspondence_overlap(spectra[a, metric][1][:, :N_SHOWN],
                                                      spectra[b, metric][1], shared)
            numbers[f"{metric}_overlap_diagonal"] = [float(abs(cosines[i, i])) for i in range(N_SHOWN)]
            # the part of each of the first 5 functions of one mesh inside the first 8 of the other
            numbers[f"{metric}_overlap_in_span"] = [float(s) for s in in_span]
            numbers[f"{metric}_best_match"] = [int(np.argmax(np.abs(cosines[i]))) for i in range(N_SHOWN)]
    numbers["same_triangulation"] = bool(same_triangulation)
    numbers["timings_s"] = timings
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, "; ".join(m.source for m in meshes),
                                  FIGURE_VERSION)
    figures = _mesh_cache.cached_figures(cache_dir, part_dir, key,
                                         lambda: _figures(part_dir, meshes, spectra, masses))
    timings["figures_s"] = round(time.perf_counter() - clock, 3)
    return part_result(PART, TITLE, figures, numbers, _answers(numbers, names),
                       "; ".join(m.source for m in meshes))


# --------------------------------------------------------------------------- answers
def _answers(x, names):
    a, b = names
    reg = x["regular_eigenvalue_relative_difference"]
    si = x["scale_invariant_eigenvalue_relative_difference"]
    fmt = lambda values: ", ".join(f"{v:.3g}" for v in values)  # noqa: E731
    lam0 = max(abs(x[n][f"{m}_eigenvalues"][0]) for n in names for m in METRICS)
    spread0 = max(x[n][f"{m}_phi0_relative_spread"] for n in names for m in METRICS)
    si_mean = x["scale_invariant_eigenvalue_relative_difference_mean"]
    reg_mean = x["regular_eigenvalue_relative_difference_mean"]
    best_i = int(np.argmin(si)) + 1
    worst_i = int(np.argmax(si)) + 1
    verdict = ("Yes, approximately" if si_mean < 0.05 else
               "Closer, but not invariant" if si_mean < reg_mean else "No")
    zero = "λ0 = 0 exactly (after rounding to 12 decimals)" if lam0 == 0 else f"|λ0| ≤ {lam0:.1e}"
    invariance = (
        f"{verdict}: the scale-invariant eigenvalues of the two shapes differ by "
        f"{100 * si_mean:.0f}% on average against {100 * reg_mean:.0f}% for the regular ones; "
        f"λ{best_i} agrees best ({100 * si[best_i - 1]:.0f}%), λ{worst_i} worst "
        f"({100 * si[worst_i - 1]:.0f}%). In both metrics {zero}, with an eigenfunction constant "
        f"to a relative "
        f"spread of {spread0:.1e} (L·1 = 0 whatever M). Eigenvalues λ1–λ4: regular "
        f"{a}: {fmt(x[a]['regular_eigenvalues'][1:])}, {b}: {fmt(x[b]['regular_eigenvalues'][1:])} "
        f"(relative differences {fmt(reg)}, mean {100 * x['regular_eigenvalue_relative_difference_mean']:.0f}%); "
        f"scale-invariant {a}: {fmt(x[a]['scale_invariant_eigenvalues'][1:])}, {b}: "
        f"{fmt(x[b]['scale_invariant_eigenvalues'][1:])} (relative differences {fmt(si)}, mean "
        f"{100 * x['scale_invariant_eigenvalue_relative_difference_mean']:.0f}%).")
    if x.get("same_triangulation"):
        invariance += (
            f" The two meshes share their triangulation, so the eigenfunctions can be compared "
            f"vertex by vertex (in the inner product of the mean of their two mass matrices): "
            f"|cos(φ_i^{a}, φ_i^{b})| for i = 0..4 is "
            f"{fmt(x['regular_overlap_diagonal'])} for the regular Laplacian and "
            f"{fmt(x['scale_invariant_overlap_diagonal'])} for the scale-invariant one; the part "
            f"of each inside the span of the other mesh's first {N_COMPUTED} eigenfunctions is "
            f"{fmt(x['regular_overlap_in_span'])} (regular) and "
            f"{fmt(x['scale_invariant_overlap_in_span'])} (scale-invariant). Values below 1 on the "
            f"diagonal with a full span mean the same eigenspace in another basis: the capsules "
            f"are rotationally symmetric, so eigenvalues come in pairs (cos/sin modes) whose "
            f"eigenvectors are any rotation within the pair.")
    verdict = ("more" if x["scale_invariant_eigenvalue_relative_difference_mean"]
               < x["regular_eigenvalue_relative_difference_mean"] else "not more")
    discrepancy = (
        f"Under the scale-invariant metric the two shapes are {verdict} alike than under the "
        f"regular one. In the scale-invariant metric each half of a spherocylinder (one cap and "
        f"half the cylinder) has mass {x[a]['scale_invariant_upper_half_mass']:.3f} ({a}) and "
        f"{x[b]['scale_invariant_upper_half_mass']:.3f} ({b}), 2π = {2 * np.pi:.3f} by Gauss–Bonnet, "
        f"against areas {x[a]['regular_upper_half_mass']:.3f} and {x[b]['regular_upper_half_mass']:.3f} "
        f"in the regular one: each cap becomes a unit hemisphere whatever its "
        f"radius, and the cylinder (K = 0) shrinks to nothing — {x[a]['floored_vertices']} and "
        f"{x[b]['floored_vertices']} vertices have a zero defect and get the floor mass. What "
        f"remains different is the cylinder's conformal shape: it has no area, but its stiffness "
        f"still couples the caps, with a strength set by its circumference over its length "
        f"(2π r / ℓ), which differs between the two; eigenfunctions that differ between the caps "
        f"(odd across the cylinder) feel it, those concentrated inside one cap much less. The "
        f"discretisation adds a little more: the long cylinder faces and the floor.")
    why_m = (
        "The scale-invariant metric g̃ = |K| g is a conformal change of g (it rescales lengths by "
        "√|K| equally in every direction). For a conformal factor e^{2u} on a surface, the "
        "Laplace–Beltrami operator becomes Δ_g̃ = e^{−2u} Δ_g, and the weak form ∫⟨∇f, ∇h⟩ dA "
        "is unchanged: gradients grow by e^{−u} in each of two directions while the area element "
        "grows by e^{2u}. The cotangent weights discretise exactly this energy (they depend only on "
        "angles, which a conformal change keeps), so the stiffness matrix L stays; the only "
        "change is the area element in the mass matrix, dÃ = |K| dA, whose integral over a "
        "vertex's area is its angle defect |2π − Σθ|. Hence L φ = λ M̃ φ with M̃ = diag(|defect|).")
    return [
        {"question": "Are the eigenfunctions approximately isometry invariant under the scale-invariant metric?",
         "answer": invariance},
        {"question": "Where are the discrepancies, and why?", "answer": discrepancy},
        {"question": "Why is the mass matrix the only change?", "answer": why_m},
    ]


# --------------------------------------------------------------------------- figures
def _figures(part_dir, meshes, spectra, masses):
    import matplotlib.pyplot as plt

    from eikgeo._io import save_figure
    from eikgeo._mesh_plotting import colorbar, mesh_figure, plot_mesh, value_norm

    out = []
    rows = [(mesh, metric) for metric in METRICS for mesh in meshes]
    fig, axes = mesh_figure(len(rows), N_SHOWN, panel=(1.7, 2.4))
    norm = value_norm([-1.0, 1.0], symmetric=True)
    label = {"regular": "regular", "scale_invariant": "scale-inv."}
    for r, (mesh, metric) in enumerate(rows):
        evals, evecs = spectra[mesh.name, metric]
        ref = spectra[meshes[0].name, metric][1]
        for i in range(N_SHOWN):
            phi = evecs[:, i]
            if len(ref) == len(phi) and r % 2 == 1 and phi @ ref[:, i] < 0:
                phi = -phi  # sign chosen to match the first mesh (shared triangulation)
            phi = phi / np.abs(phi).max()
            mappable = plot_mesh(axes[r, i], mesh.v, mesh.f, phi, cmap="RdBu_r", norm=norm,
                                 up="z", view=(10.0, -60.0),
                                 title=f"{mesh.name} {label[metric]}\nφ{i}, λ = {evals[i]:.3g}")
    colorbar(fig, mappable, axes, label="φ / max|φ|", shrink=0.5)
    fig.suptitle("First 5 eigenfunctions: regular (top two rows) and scale-invariant (bottom two) "
                 "Laplacian", fontsize=9)
    out.append((save_figure(fig, part_dir / "eigenfunctions.png").name,
                "The first five eigenfunctions φ0–φ4 of the cotangent Laplacian with the regular "
                "(barycentric) mass matrix (top rows) and with the scale-invariant mass "
                "matrix of angle defects (bottom rows), on both spherocylinders. Each function is "
                "scaled to max |φ| = 1; the sign of the second mesh's is matched to the first."))

    fig, axes = mesh_figure(1, 2 * len(meshes), panel=(2.0, 2.6))
    for j, mesh in enumerate(meshes):
        for k, metric in enumerate(METRICS):
            m = masses[mesh.name, metric][0]
            ax = axes[0, 2 * j + k]
            mappable = plot_mesh(ax, mesh.v, mesh.f, m / m.max(), cmap="viridis",
                                 norm=value_norm([0.0, 1.0]), up="z", view=(10.0, -60.0),
                                 title=f"{mesh.name}\n{label[metric]} mass")
    colorbar(fig, mappable, axes, label="vertex mass / max", shrink=0.6)
    out.append((save_figure(fig, part_dir / "mass.png").name,
                "Vertex masses: barycentric areas (regular) and |angle defects| (scale-invariant), "
                "each divided by its maximum. The scale-invariant mass is concentrated on the caps; "
                "the flat cylinder only gets the regularisation floor."))

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    styles = {"regular": "-", "scale_invariant": "--"}
    for metric in METRICS:
        for mesh, marker in zip(meshes, ("o", "s")):
            evals = spectra[mesh.name, metric][0]
            ax.plot(np.arange(1, len(evals)), evals[1:], styles[metric], marker=marker,
                    label=f"{mesh.name}, {label[metric]}")
    ax.set_yscale("log")
    ax.set_xlabel("index i")
    ax.set_ylabel("eigenvalue λ_i")
    ax.set_title("Spectra of both spherocylinders in both metrics", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out.append((save_figure(fig, part_dir / "spectra.png").name,
                f"Eigenvalues λ1…λ{N_COMPUTED - 1} (log scale) of both meshes with the regular "
                f"(solid) and scale-invariant (dashed) mass matrix: the curves of the two meshes "
                f"come together under the scale-invariant metric where the shapes agree in it."))
    return out
