"""Part 8 — scale invariance: the regular and the scale-invariant Laplacian on two meshes.

The scale-invariant metric is ``g̃ = |K| g`` (``K`` the Gaussian curvature). It is conformal to
``g``, and in two dimensions the Dirichlet energy ``∫ |∇f|² dA`` is conformally invariant, so the
stiffness (cotangent) matrix ``L`` is unchanged; only the area element changes, ``dÃ = |K| dA``,
whose integral over a vertex's area is its angle defect ``|2π − Σθ|``. So ``L φ = λ M̃ φ`` with
``M̃ = diag(|angle defect|)`` (floored, see :func:`spectral.scale_invariant_mass_matrix`).

Default meshes: the assignment's spherocylinders (``--assets``) or built-in capsules of radius 1/3
and 1/10, total length 1, sharing one triangulation, so vertex ``i`` of one corresponds to vertex
``i`` of the other and eigenfunctions can be compared directly. ``--mesh A --mesh B`` takes any two
meshes (compared vertex by vertex only when they share a triangulation). See
``docs/scale-invariance.md``.
"""

import inspect
import time
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import scipy.sparse as sp

import meshgeo
import spectral
from eikgeo.parts.shared.datasets import sphero_pair
from eikgeo.parts.shared.mesh_plotting import (
    LAPLACIANS,
    Margins,
    colorbar,
    mesh_figure,
    plot_user,
    read_user_mesh,
    require_inputs,
    row_label,
    unique_names,
    value_norm,
)
from eikgeo.parts.texts import scale_invariance as texts
from eikgeo.report.answers import answer, row
from eikgeo.runtime import mesh_cache as _mesh_cache
from eikgeo.runtime.io import InputError, part_result, save_figure
from eikgeo.runtime.options import ASSETS, Option, existing_file
from eikgeo.runtime.print_size import HALF_WIDTH_IN, print_style
from meshgeo.intrinsic import N_NEIGHBORS

PART = "scale-invariance"
ITEM = "2.7"
TITLE = "Scale invariance: regular vs scale-invariant Laplace–Beltrami operator"
METRICS = ("regular", "scale_invariant")
MASS = {"regular": "barycentric", "scale_invariant": "scale_invariant"}
N_SHOWN = 5
#: Eigenpairs computed: the 5 shown plus a margin, so an eigenspace cut at the 5th is complete.
N_COMPUTED = 8
#: The floor of the scale-invariant mass on zero-defect vertices is expected (it is counted).
FLOOR_WARNING = r"\d+ of \d+ vertices have \|angle defect\| below"
#: The fraction of the mean |defect| below which spectral raises a vertex's mass (its default).
FLOOR_FRACTION = inspect.signature(spectral.scale_invariant_mass_matrix).parameters["floor"].default

#: Memory of the part on its two meshes (measured, docs/memory.md): bytes a vertex (of the larger
#: mesh) and a fixed base.
MEMORY_PER_VERTEX = 30_000
MEMORY_BASE = 300 << 20


def memory_needed(n_vertices):
    """Estimated peak bytes of the part when its larger mesh has ``n_vertices``."""
    return MEMORY_BASE + MEMORY_PER_VERTEX * int(n_vertices)


OPTIONS = (
    ASSETS,
    Option("mesh", "a mesh or point cloud (.xyz/.pts/.npy, .ply of vertices only) to compare; "
           "give it exactly twice (default: sphero_cyl1.ply and "
           "sphero_cyl2.ply from --assets, or built-in capsules)", existing_file, repeat=True,
           metavar="PATH"),
)


def mass_diagonal(v, f, metric):
    """The diagonal of the mass matrix of ``metric`` (``(n,)``) and the number of floored vertices.

    A vertex is floored when its scale-invariant mass is larger than its own ``|angle defect|``
    (spectral raised it to the floor), not merely when its mass is close to the smallest one.
    """
    if metric == "regular":
        return spectral.barycenter_vertex_mass_matrix(v, f).diagonal(), 0
    with warnings.catch_warnings():  # the floor on flat regions is expected; counted below
        warnings.filterwarnings("ignore", message=FLOOR_WARNING, category=meshgeo.MeshWarning)
        m = spectral.scale_invariant_mass_matrix(v, f).diagonal()
    defect = np.abs(meshgeo.angle_defects(v, f))
    raised = (m > defect) & ~np.isclose(m, defect, rtol=1e-9, atol=0.0)
    return m, int(raised.sum())


def cloud_defects(points, n_neighbors=N_NEIGHBORS):
    """Angle defect ``2π − Σθ`` of every point of a cloud in its own local Delaunay fan.

    :func:`meshgeo.point_cloud_faces` gives each point the triangles of its tangent-plane
    Delaunay triangulation that touch it (rows ``(i, a, b)``); the angles at ``i`` of those
    triangles, measured in space, sum to ``2π − K_i A_i`` as on a mesh's vertex star. A sphere
    sampled by 800 points: the defects sum to 4π to 1e-7, an ellipsoid's to 0.5 %.
    """
    faces = meshgeo.point_cloud_faces(points, n_neighbors)
    u = points[faces[:, 1]] - points[faces[:, 0]]
    w = points[faces[:, 2]] - points[faces[:, 0]]
    angle = np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))
    return 2.0 * np.pi - np.bincount(faces[:, 0], weights=angle, minlength=len(points))


def mesh_defects(mesh):
    """Angle defects of a mesh's vertices, or of a cloud's points (:func:`cloud_defects`)."""
    return cloud_defects(mesh.v) if mesh.is_cloud else meshgeo.angle_defects(mesh.v, mesh.f)


def cloud_spectra(mesh, n_jobs=None):
    """``{metric: ((evals, evecs), (mass, floored))}`` of a point cloud: its point-cloud
    Laplacian with its own lumped mass (regular) or with ``max(|δ|, floor · mean|δ|)`` of
    :func:`cloud_defects` (scale-invariant, the rule of
    :func:`spectral.scale_invariant_mass_matrix`)."""
    L, M = spectral.point_cloud_laplacian(mesh.v)
    magnitude = np.abs(cloud_defects(mesh.v))
    floor = FLOOR_FRACTION * float(magnitude.mean())
    if not floor > 0:
        raise InputError(f"--mesh {mesh.name}: every angle defect of the point cloud is 0 (a flat "
                         "sample): the scale-invariant metric |K| g vanishes")
    si = np.maximum(magnitude, floor)
    out = {}
    for metric, mass in (("regular", M), ("scale_invariant", sp.diags(si).tocsr())):
        evals, evecs, _ = spectral.sparse_spectrum(L, mass, N_COMPUTED, n_jobs=n_jobs)
        out[metric] = ((evals, evecs), (np.asarray(mass.diagonal(), dtype=np.float64),
                                        int((magnitude < floor).sum()) if metric != "regular"
                                        else 0))
    return out


def defect_summary(v, f, defect=None):
    """``{"least_abs_defect", "defect_floor"}``: the smallest ``|angle defect|`` and the floor
    (``defect``: given, for a point cloud)."""
    defect = np.abs(meshgeo.angle_defects(v, f) if defect is None else defect)
    return {"least_abs_defect": float(defect.min()),
            "defect_floor": float(FLOOR_FRACTION * defect.mean())}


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


def _half_mass(v, m):
    """Mass of the upper half (z > 0) of a spherocylinder: one cap and half the cylinder."""
    return float(m[v[:, 2] > 0].sum() + 0.5 * m[v[:, 2] == 0].sum())


# --------------------------------------------------------------------------- inputs
#: Why non-manifold edges are cut here (said in the warning).
NON_MANIFOLD_CUT = ("cut to two faces each: the scale-invariant metric's angle defects need a "
                    "manifold vertex star (a fin's vertices would count its extra angles)")


def select_meshes(mesh=None, assets=None, *, quick=False):
    """Two meshes: ``--mesh`` files (exactly two), the assets' spherocylinders, or built-ins."""
    if mesh:
        paths = [Path(p) for p in mesh]
        if len(paths) != 2:
            raise ValueError(f"--mesh: give exactly two meshes to compare; got {len(paths)}")
        require_inputs(paths, "--mesh")
        meshes = [read_user_mesh(p, "--mesh", clouds=True, cut_because=NON_MANIFOLD_CUT)
                  for p in paths]
    else:
        if assets is not None:
            require_inputs([Path(assets) / f"sphero_cyl{i}.ply" for i in (1, 2)], "assignment mesh")
        meshes = sphero_pair(assets, quick=quick)
    unique_names(meshes)
    return meshes


# --------------------------------------------------------------------------- compute
def compute_spectra(meshes, cache_dir, n_jobs, bar):
    """``{(name, metric): (evals, evecs)}`` and ``{(name, metric): (mass, floored)}``."""
    spectra, masses, timings = {}, {}, {}
    for mesh in meshes:
        if mesh.is_cloud:
            clock = time.perf_counter()
            for metric, (spectrum, mass) in cloud_spectra(mesh, n_jobs).items():
                spectra[mesh.name, metric], masses[mesh.name, metric] = spectrum, mass
            timings[f"{mesh.name}_both"] = round(time.perf_counter() - clock, 3)
            bar.advance()
            continue
        for metric in METRICS:
            clock = time.perf_counter()
            spectra[mesh.name, metric] = _mesh_cache.spectrum(
                mesh.v, mesh.f, N_COMPUTED, "half_cotangent", cache_dir, mass=MASS[metric],
                n_jobs=n_jobs)
            timings[f"{mesh.name}_{metric}"] = round(time.perf_counter() - clock, 3)
            masses[mesh.name, metric] = mass_diagonal(mesh.v, mesh.f, metric)
        bar.advance()
    return spectra, masses, timings


def compare(meshes, spectra, masses, capsules):
    """The numbers: eigenvalues, masses and (on a shared triangulation) eigenfunction overlaps."""
    names = [m.name for m in meshes]
    same_triangulation = (len(meshes[0].v) == len(meshes[1].v)
                          and meshes[0].is_cloud == meshes[1].is_cloud
                          and np.array_equal(meshes[0].f, meshes[1].f))
    numbers = {"meshes": names, "same_triangulation": bool(same_triangulation),
               "spherocylinders": bool(capsules)}
    for mesh in meshes:
        area = (float(masses[mesh.name, "regular"][0].sum()) if mesh.is_cloud
                else float(meshgeo.face_areas(mesh.v, mesh.f).sum()))
        x = {"vertices": int(len(mesh.v)), "area": area,
             "cleaning": dict(getattr(mesh, "cleaning", {}) or {})}
        if mesh.is_cloud:
            x.update(kind="cloud", laplacian=LAPLACIANS["point_cloud"],
                     scale_invariant_mass="|angle defect| of each point's local Delaunay fan")
        for metric in METRICS:
            evals, evecs = spectra[mesh.name, metric]
            m, floored = masses[mesh.name, metric]
            x[f"{metric}_eigenvalues"] = [float(e) for e in evals[:N_SHOWN]]
            x[f"{metric}_phi0_relative_spread"] = float(np.std(evecs[:,
                                                                     0]) / abs(np.mean(evecs[:,
                                                                                             0])))
            x[f"{metric}_total_mass"] = float(m.sum())
            if capsules:
                x[f"{metric}_upper_half_mass"] = _half_mass(mesh.v, m)
            if metric == "scale_invariant":
                x["floored_vertices"] = floored
                x.update(defect_summary(mesh.v, mesh.f,
                                        mesh_defects(mesh) if mesh.is_cloud else None))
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
            numbers[f"{metric}_overlap_diagonal"] = [float(abs(cosines[i, i]))
                                                     for i in range(N_SHOWN)]
            # the part of each of the first 5 functions of one mesh inside the first 8 of the other
            numbers[f"{metric}_overlap_in_span"] = [float(s) for s in in_span]
            numbers[f"{metric}_best_match"] = [int(np.argmax(np.abs(cosines[i])))
                                               for i in range(N_SHOWN)]
    return numbers


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, assets=None,
        mesh=None):
    """Eigenfunctions of the regular and scale-invariant Laplacians on two meshes.

    ``n_jobs`` threads for the eigensolver (None: all cores).
    """
    meshes = select_meshes(mesh, assets, quick=quick)
    big = max(meshes, key=lambda m: len(m.v))
    meshgeo.check_memory(memory_needed(len(big.v)),
                         f"scale-invariance on {big.name} ({len(big.v)} vertices)",
                         error=InputError)
    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    with meshgeo.Progress(len(meshes), progress=progress, desc="scale-invariance") as bar:
        spectra, masses, timings = compute_spectra(meshes, cache_dir, n_jobs, bar)
    numbers = compare(meshes, spectra, masses, capsules=not mesh)
    numbers["words"] = words(numbers)
    source = "; ".join(m.source for m in meshes)
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, source, __name__, texts.__name__)
    figures = _mesh_cache.cached_figures(cache_dir, part_dir, key,
                                         lambda: _figures(part_dir, meshes, spectra, masses))
    timings["figures"] = round(time.perf_counter() - clock, 3)
    numbers["timings_s"] = timings
    return part_result(PART, TITLE, figures, numbers, answers(numbers), source,
                       item=ITEM, rows=rows(numbers))


# --------------------------------------------------------------------------- answers
def words(x):
    """Run-dependent words and sentences of the answers, chosen and filled from the numbers."""
    a, b = x["meshes"]
    fmt = lambda values: ", ".join(f"{v:.3g}" for v in values)  # noqa: E731
    si = x["scale_invariant_eigenvalue_relative_difference"]
    si_mean = x["scale_invariant_eigenvalue_relative_difference_mean"]
    reg_mean = x["regular_eigenvalue_relative_difference_mean"]
    lam0 = max(abs(x[n][f"{m}_eigenvalues"][0]) for n in (a, b) for m in METRICS)
    out = {
        "verdict": (texts.VERDICT_YES if si_mean < 0.05 else
                    texts.VERDICT_CLOSER if si_mean < reg_mean else texts.VERDICT_NO),
        "best_i": int(np.argmin(si)) + 1, "worst_i": int(np.argmax(si)) + 1,
        "best": float(min(si)), "worst": float(max(si)),
        "zero": "λ0 = 0 exactly (after rounding)" if lam0 == 0 else f"|λ0| ≤ {lam0:.1e}",
        "spread0": max(x[n][f"{m}_phi0_relative_spread"] for n in (a, b) for m in METRICS),
        "reg_a": fmt(x[a]["regular_eigenvalues"][1:]),
        "reg_b": fmt(x[b]["regular_eigenvalues"][1:]),
        "si_a": fmt(x[a]["scale_invariant_eigenvalues"][1:]),
        "si_b": fmt(x[b]["scale_invariant_eigenvalues"][1:]),
        "reg_diff": fmt(x["regular_eigenvalue_relative_difference"]), "si_diff": fmt(si),
        "alike": "more" if si_mean < reg_mean else "not more",
    }
    floored = [x[n]["floored_vertices"] for n in (a, b)]
    out["floor_sentence"] = (texts.FLOORED if any(floored) else texts.NONE_FLOORED).format(
        a=a, b=b, floored_a=floored[0], floored_b=floored[1],
        least_a=x[a]["least_abs_defect"], least_b=x[b]["least_abs_defect"],
        floor_a=x[a]["defect_floor"], floor_b=x[b]["defect_floor"], fraction=FLOOR_FRACTION)
    out["floor_effect"] = texts.FLOOR_EFFECT if any(floored) else ""
    out["overlap"] = texts.OVERLAP.format(
        reg_cos=fmt(x["regular_overlap_diagonal"]),
        si_cos=fmt(x["scale_invariant_overlap_diagonal"]),
        reg_span=fmt(x["regular_overlap_in_span"]),
        si_span=fmt(x["scale_invariant_overlap_in_span"]),
        computed=N_COMPUTED) if x["same_triangulation"] else texts.NO_OVERLAP
    if x["spherocylinders"]:
        out["discrepancy"] = texts.DISCREPANCY_CAPSULES.format(
            alike=out["alike"], a=a, b=b, half_a=x[a]["scale_invariant_upper_half_mass"],
            half_b=x[b]["scale_invariant_upper_half_mass"], area_a=x[a]["regular_upper_half_mass"],
            area_b=x[b]["regular_upper_half_mass"], floor_sentence=out["floor_sentence"],
            floor_effect=out["floor_effect"])
    else:
        out["discrepancy"] = texts.DISCREPANCY_GENERAL.format(
            alike=out["alike"], a=a, b=b, total_a=x[a]["scale_invariant_total_mass"],
            total_b=x[b]["scale_invariant_total_mass"], area_a=x[a]["area"], area_b=x[b]["area"],
            floor_sentence=out["floor_sentence"])
    return out


def answers(x):
    """The answers of item 2.7, filled from the numbers."""
    w = lambda name: ["words", name]  # noqa: E731
    fields = {k: w(k) for k in ("verdict", "best_i", "worst_i", "best", "worst", "zero", "spread0",
                                "reg_a", "reg_b", "si_a", "si_b", "reg_diff", "si_diff", "overlap")}
    return [
        answer(ITEM, texts.Q_INVARIANCE, texts.A_INVARIANCE, x, a=["meshes", 0], b=["meshes", 1],
               si_mean=["scale_invariant_eigenvalue_relative_difference_mean"],
               reg_mean=["regular_eigenvalue_relative_difference_mean"], **fields),
        answer(ITEM, texts.Q_DISCREPANCY, texts.A_DISCREPANCY, x, text=w("discrepancy")),
        answer(ITEM, texts.Q_WHY_M, texts.A_WHY_M, x),
    ]


def rows(x):
    """Table rows: the mean relative eigenvalue difference in each metric, the total masses."""
    out = [row(ITEM, "mean relative difference of λ1–λ4, regular metric",
               ["regular_eigenvalue_relative_difference_mean"], digits=2),
           row(ITEM, "mean relative difference of λ1–λ4, scale-invariant metric",
               ["scale_invariant_eigenvalue_relative_difference_mean"], digits=2)]
    for name in x["meshes"]:
        out.append(row(ITEM, f"{name}: total scale-invariant mass (Σ |angle defect|)",
                       [name, "scale_invariant_total_mass"], digits=4))
    return out


# --------------------------------------------------------------------------- figures
def _figures(part_dir, meshes, spectra, masses):
    with print_style():
        return [_eigenfunction_figure(part_dir, meshes, spectra),
                _mass_figure(part_dir, meshes, masses), _spectra_figure(part_dir, meshes, spectra)]


LABEL = {"regular": "regular", "scale_invariant": "scale-inv."}


def _view(mesh):
    return (10.0, -60.0) if mesh.up == "z" else None


def _eigenfunction_figure(part_dir, meshes, spectra):
    """φ0..φ4 (columns) per metric and mesh (rows), full width."""
    rows = [(mesh, metric) for metric in METRICS for mesh in meshes]
    fig, axes = mesh_figure(len(rows), N_SHOWN, aspect=1.0,
                            margins=Margins(left=0.4, right=0.75, top=0.17, row_gap=0.17))
    norm = value_norm([-1.0, 1.0], symmetric=True)
    for r, (mesh, metric) in enumerate(rows):
        evals, evecs = spectra[mesh.name, metric]
        ref = spectra[meshes[0].name, metric][1]
        for i in range(N_SHOWN):
            phi = evecs[:, i]
            if len(ref) == len(phi) and r % 2 == 1 and phi @ ref[:, i] < 0:
                phi = -phi  # sign chosen to match the first mesh (shared triangulation)
            phi = phi / np.abs(phi).max()
            mappable = plot_user(axes[r, i], mesh, phi, cmap="RdBu_r", norm=norm,
                                 view=_view(mesh), title=f"φ{i}: λ = {evals[i]:.3g}")
        row_label(fig, axes[r], (f"{mesh.name} (cloud)" if mesh.is_cloud else mesh.name)
                  + f"\n{LABEL[metric]}")
    colorbar(fig, mappable, axes, label="φ / max|φ|", shrink=0.5)
    return (save_figure(fig, part_dir / "eigenfunctions.png", bbox_inches=None).name,
            texts.CAPTION_EIGENFUNCTIONS.format(
                sign="; the sign of the second mesh's is matched to the first"
                if len(meshes[0].v) == len(meshes[1].v) else ""))


def _mass_figure(part_dir, meshes, masses):
    """Vertex masses: both metrics on each mesh in one row, full width."""
    fig, axes = mesh_figure(1, 2 * len(meshes), aspect=1.0,
                            margins=Margins(right=0.75, top=0.34))
    for j, mesh in enumerate(meshes):
        for k, metric in enumerate(METRICS):
            m = masses[mesh.name, metric][0]
            mappable = plot_user(axes[0, 2 * j + k], mesh, m / m.max(), cmap="viridis",
                                 norm=value_norm([0.0, 1.0]), view=_view(mesh),
                                 title=f"{mesh.name}\n{LABEL[metric]} mass")
    colorbar(fig, mappable, axes, label="vertex mass / max", shrink=0.8)
    return save_figure(fig, part_dir / "mass.png", bbox_inches=None).name, texts.CAPTION_MASS


def _spectra_figure(part_dir, meshes, spectra):
    """Eigenvalues of both meshes in both metrics, half width; distinct lines and markers, the
    legend below the axes."""
    fig, ax = plt.subplots(figsize=(HALF_WIDTH_IN, 2.8), layout="constrained")
    styles = {"regular": dict(ls="-"), "scale_invariant": dict(ls=(0, (4, 2)))}
    markers = [dict(marker="o", ms=3.5), dict(marker="s", ms=6.5, mfc="none", mew=1.0)]
    for metric, colour in zip(METRICS, ("#1f77b4", "#d62728")):
        for mesh, marker in zip(meshes, markers):
            evals = spectra[mesh.name, metric][0]
            ax.plot(np.arange(1, len(evals)), evals[1:], color=colour, lw=1.2,
                    **styles[metric], **marker, label=f"{mesh.name}, {LABEL[metric]}")
    ax.set_yscale("log")
    ax.set_xlabel("index i")
    ax.set_ylabel(r"eigenvalue $\lambda_i$")
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(loc="outside lower center", ncols=2, frameon=False)
    return (save_figure(fig, part_dir / "spectra.png", bbox_inches=None).name,
            texts.CAPTION_SPECTRA.format(last=N_COMPUTED - 1))
