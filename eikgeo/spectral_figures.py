"""Part 6 — spectral figures on FAUST for both Laplacians (half-cotangent and uniform).

- The first five eigenfunctions on two isometric pairs (same subject, two poses). FAUST's 1:1
  correspondence lets eigenfunctions of the two poses be compared vertex by vertex: the cosine
  matrix ``C_ij = ⟨φ_i^a, φ_j^b⟩ / (‖φ_i^a‖ ‖φ_j^b‖)`` in the inner product of the mean mass
  matrix shows sign flips (``C_ii ≈ −1``), order swaps (the weight off the diagonal) and
  multiplicities (blocks).
- The signed mean curvature ``H = ½ |M⁻¹ L V| · sign(⟨M⁻¹ L V, n⟩)`` on three meshes, with the
  same formula evaluated with the uniform Laplacian for contrast.
- Band-limited approximations ``f̂ = Φ_k Φ_kᵀ M f`` of a delta function and of a geodesic
  distance function for several ``k``, and ``M⁻¹ L f`` of each.

Sign convention: ``L = D − W`` is positive semi-definite, so ``M⁻¹ L f ≈ −Δ f``.
"""

import time
from pathlib import Path

import numpy as np

from eikgeo import _mesh_cache
from eikgeo._io import part_result
from eikgeo.datasets import shape_collection

PART = "spectral"
TITLE = "Spectral geometry: eigenfunctions, mean curvature, band-limited approximations"
#: Version of the figures (bump when the plotting changes, to refresh cached figures).
FIGURE_VERSION = 4
CLASSES = ("half_cotangent", "uniform")
CLASS_LABEL = {"half_cotangent": "cotangent", "uniform": "uniform"}
N_SHOWN = 5
N_COMPARED = 10
BAND_KS = (10, 50, 200, 1000)
QUICK_BAND_KS = (5, 20, 50)
#: FAUST: isometric pairs (subject 0 in poses 0/1, subject 5 in poses 0/8), curvature meshes.
FAUST_PAIRS = ((0, 1), (50, 58))
FAUST_CURVATURE = (0, 37, 81)


def _choose(collection):
    """Isometric pairs, curvature meshes and the band-limited mesh for a collection."""
    n = len(collection)
    if n >= 100:
        return FAUST_PAIRS, FAUST_CURVATURE
    poses = int(collection.poses.max()) + 1
    last = (n // poses - 1) * poses
    return ((0, 1), (last, last + poses - 1)), (0, n // 3 + 1, (2 * n) // 3 + 2)


def cosine_matrix(phi_a, phi_b, mass):
    """``C_ij = ⟨φ_i^a, φ_j^b⟩_M / (‖φ_i^a‖_M ‖φ_j^b‖_M)`` on corresponding vertices."""
    gram = phi_a.T @ (mass[:, None] * phi_b)
    na = np.sqrt(np.einsum("ij,i,ij->j", phi_a, mass, phi_a))
    nb = np.sqrt(np.einsum("ij,i,ij->j", phi_b, mass, phi_b))
    return gram / np.outer(na, nb)


def signed_mean_curvature(v, f, cls):
    """Signed mean curvature ``½ |M⁻¹ L V| · sign(⟨M⁻¹ L V, n⟩)`` by :func:`spectral.mean_curvature`.

    With the cotangent Laplacian this is the mean curvature (``H = (κ1 + κ2) / 2``, positive on
    convex parts with outward normals; Meyer's mixed Voronoi areas as ``M``); with the uniform one
    it is the same formula applied to the umbrella operator, which measures the sampling as much
    as the shape.
    """
    import spectral

    return spectral.mean_curvature(v, f, cls)


def m_norm(values, mass):
    return float(np.sqrt(np.sum(mass * values * values)))


def _chest_vertex(v):
    """A vertex on the front of the torso (largest z among the vertices at 60–80% height)."""
    height = (v[:, 1] - v[:, 1].min()) / np.ptp(v[:, 1])
    band = np.flatnonzero((height > 0.6) & (height < 0.8))
    return int(band[np.argmax(v[band, 2])])


def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """Eigenfunctions, mean curvature and band-limited approximations; figures and numbers."""
    import fmm
    import meshgeo
    import spectral
    from tqdm.auto import tqdm

    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    collection = shape_collection(faust, quick=quick)
    pairs, curvature_meshes = _choose(collection)
    band_ks = QUICK_BAND_KS if quick else BAND_KS
    numbers, timings = {"laplacians": list(CLASSES), "band_ks": list(band_ks)}, {}
    wanted = sorted({i for p in pairs for i in p} | set(curvature_meshes))
    bar = tqdm(total=len(wanted) + 2 * len(CLASSES) * (len({i for p in pairs for i in p}) + 1),
               desc="spectral", disable=not progress, leave=False)
    meshes = {}
    for i in wanted:
        meshes[i] = collection.load(i)
        bar.update()
    names = collection.names

    # ---------------------------------------------------------------- eigenfunctions on pairs
    spectra, masses = {}, {}
    for i in sorted({i for p in pairs for i in p}):
        v, f = meshes[i]
        masses[i] = spectral.barycenter_vertex_mass_matrix(v, f).diagonal()
        for cls in CLASSES:
            clock = time.perf_counter()
            spectra[i, cls] = _mesh_cache.spectrum(v, f, N_COMPARED, cls, cache_dir, n_jobs=jobs)
            timings[f"{names[i]}_{cls}_k{N_COMPARED}_s"] = round(time.perf_counter() - clock, 3)
            bar.update()
    first = {}
    for (i, cls), (evals, evecs) in spectra.items():
        phi0 = evecs[:, 0]
        first[f"{names[i]}_{cls}"] = {"lambda0": float(evals[0]), "lambda1": float(evals[1]),
                                      "phi0_relative_spread": float(np.std(phi0) / abs(phi0.mean()))}
    numbers["first_eigenpair"] = first
    pair_numbers = {}
    cosines = {}
    for a, b in pairs:
        shared = 0.5 * (masses[a] + masses[b])
        for cls in CLASSES:
            ea, pa = spectra[a, cls]
            eb, pb = spectra[b, cls]
            C = cosine_matrix(pa, pb, shared)
            cosines[a, b, cls] = C
            diag = np.diag(C)[:N_SHOWN]
            best = np.argmax(np.abs(C[:N_SHOWN]), axis=1)
            gaps = np.diff(ea[1:N_SHOWN + 1]) / ea[1:N_SHOWN]  # relative gaps λ_{i+1}/λ_i - 1
            close = int(np.argmin(gaps)) + 1
            pair_numbers[f"{names[a]}-{names[b]}_{cls}"] = {
                "cosine_diagonal": [float(c) for c in diag],
                "sign_flips": int(np.sum(diag[1:] < 0)),
                "best_match": [int(j) for j in best],
                "order_swaps": int(np.sum(best != np.arange(N_SHOWN))),
                "eigenvalues_a": [float(e) for e in ea[:N_SHOWN]],
                "eigenvalues_b": [float(e) for e in eb[:N_SHOWN]],
                "eigenvalue_relative_difference": [
                    float(abs(x - y) / (0.5 * (x + y))) for x, y in zip(ea[1:N_SHOWN], eb[1:N_SHOWN])],
                "sign_flips_first10": int(np.sum(np.diag(C)[1:] < -0.5)),
                "order_swaps_first10": int(np.sum(np.argmax(np.abs(C), axis=1) != np.arange(len(C)))),
                "closest_pair": [close, close + 1],
                "closest_relative_gap": float(gaps[close - 1]),
                "abs_cosine_at_closest_pair": [float(abs(C[close, close])),
                                               float(abs(C[close + 1, close + 1]))],
            }
    numbers["pairs"] = pair_numbers
    same_uniform = []
    for a, b in pairs:
        La = spectral.laplacian(*meshes[a], "uniform")
        Lb = spectral.laplacian(*meshes[b], "uniform")
        same_uniform.append(bool(abs(La - Lb).max() == 0.0))
    numbers["uniform_laplacian_identical_within_pairs"] = all(same_uniform)
    ref = pairs[0][0]
    C = cosine_matrix(spectra[ref, "half_cotangent"][1], spectra[ref, "uniform"][1], masses[ref])
    numbers["cotangent_vs_uniform_abs_cosine"] = [float(abs(C[i, i])) for i in range(1, N_SHOWN)]
    numbers["uniform_over_cotangent_eigenvalues"] = [
        float(spectra[ref, "uniform"][0][i] / spectra[ref, "half_cotangent"][0][i]) for i in range(1, N_SHOWN)]

    # ---------------------------------------------------------------- mean curvature
    curvature = {}
    for i in curvature_meshes:
        v, f = meshes[i]
        curvature[i] = {cls: signed_mean_curvature(v, f, cls) for cls in CLASSES}
    hx = {}
    for i in curvature_meshes:
        h = curvature[i]["half_cotangent"]
        hu = curvature[i]["uniform"]
        hx[names[i]] = {"median_abs": float(np.median(np.abs(h))), "positive_share": float(np.mean(h > 0)),
                        "p2": float(np.percentile(h, 2)), "p98": float(np.percentile(h, 98)),
                        "uniform_correlation": float(np.corrcoef(h, hu)[0, 1])}
    a, b = pairs[0]
    if a in curvature and b in curvature:
        ha, hb = curvature[a]["half_cotangent"], curvature[b]["half_cotangent"]
    else:
        ha = signed_mean_curvature(*meshes[a], "half_cotangent")
        hb = signed_mean_curvature(*meshes[b], "half_cotangent")
    numbers["mean_curvature"] = hx
    numbers["mean_curvature_pair_correlation"] = float(np.corrcoef(ha, hb)[0, 1])

    # ---------------------------------------------------------------- band-limited approximations
    band_index = pairs[0][0]
    v, f = meshes[band_index]
    mass = masses[band_index]
    source = _chest_vertex(v) if collection.up == "y" else int(np.argmax(v[:, 2]))
    delta = np.zeros(len(v))
    delta[source] = 1.0
    distance = fmm.geodesic_distance(v, f, [source])
    functions = {"delta": delta, "distance": distance}
    k_max = min(max(band_ks), len(v) - 1)
    band = {}
    for cls in CLASSES:
        clock = time.perf_counter()
        evals, evecs = _mesh_cache.spectrum(v, f, k_max, cls, cache_dir, n_jobs=jobs)
        timings[f"{names[band_index]}_{cls}_k{k_max}_s"] = round(time.perf_counter() - clock, 3)
        L = spectral.laplacian(v, f, cls)
        for fname, values in functions.items():
            approx = {k: spectral.band_limited(values, evecs, mass, k) for k in band_ks if k <= k_max}
            band[cls, fname] = (approx, (L @ values) / mass)
        bar.update()
    bar.close()
    errors = {}
    for (cls, fname), (approx, lap) in band.items():
        values = functions[fname]
        errors[f"{cls}_{fname}"] = {f"k{k}": m_norm(values - a_k, mass) / m_norm(values, mass)
                                    for k, a_k in approx.items()}
    numbers["band_limited_relative_error"] = errors
    # near the source a geodesic distance r on a smooth surface has Δr ≈ 1/r: check -r M⁻¹L r
    h = float(np.median(meshgeo.edge_lengths(v, f)))
    ring = (distance > 3 * h) & (distance < 8 * h)
    for cls in CLASSES:
        lap = band[cls, "distance"][1]
        scaled = -distance[ring] * lap[ring]
        numbers[f"{cls}_minus_r_times_MinvL_distance_near_source"] = float(np.median(scaled))
        numbers[f"{cls}_minus_r_times_MinvL_distance_quartiles"] = [
            float(np.percentile(scaled, 25)), float(np.percentile(scaled, 75))]
        lap_delta = band[cls, "delta"][1]
        numbers[f"{cls}_MinvL_delta_at_source"] = float(lap_delta[source])
        numbers[f"{cls}_MinvL_delta_negative_vertices"] = int(np.sum(lap_delta < 0))
    numbers["band_limited_mesh"] = names[band_index]
    numbers["band_limited_source_vertex"] = source
    numbers["timings_s"] = timings

    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, collection.description, FIGURE_VERSION)
    figures = _mesh_cache.cached_figures(
        cache_dir, part_dir, key,
        lambda: _figures(part_dir, collection, meshes, pairs, spectra, cosines, curvature_meshes,
                         curvature, band_index, functions, band, errors, source))
    timings["figures_s"] = round(time.perf_counter() - clock, 3)
    pair_names = ", ".join(f"{names[a]}/{names[b]}" for a, b in pairs)
    return part_result(PART, TITLE, figures, numbers, _answers(numbers, names, pairs),
                       collection.description + "; pairs " + pair_names)


# --------------------------------------------------------------------------- answers
def _answers(x, names, pairs):
    fmt = lambda values: ", ".join(f"{v:+.2f}" for v in values)  # noqa: E731
    first = x["first_eigenpair"]
    lam0 = max(abs(e["lambda0"]) for e in first.values())
    lam1 = min(e["lambda1"] for e in first.values())
    spread = max(e["phi0_relative_spread"] for e in first.values())
    zero = "λ0 = 0 exactly (after the 12-decimal rounding)" if lam0 == 0 else f"|λ0| ≤ {lam0:.1e}"
    q1 = (f"Yes: over all meshes and both Laplacians {zero} (against λ1 ≥ {lam1:.3g}) and "
          f"φ0 is constant to a relative spread of {spread:.1e}. Both Laplacians have zero row "
          f"sums (L = D − W), so L·1 = 0 exactly; the solver returns that null vector, scaled to "
          f"unit M-norm (1/√area).")
    lines = []
    for a, b in pairs:
        for cls in CLASSES:
            p = x["pairs"][f"{names[a]}-{names[b]}_{cls}"]
            lines.append(f"{names[a]}/{names[b]}, {CLASS_LABEL[cls]}: cos(φ_i^a, φ_i^b) for i = 0..4 = "
                         f"{fmt(p['cosine_diagonal'])} ({p['sign_flips']} sign flips, "
                         f"{p['order_swaps']} of 5 best-matched by another index)")
    closest = min(x["pairs"].items(), key=lambda kv: kv[1]["closest_relative_gap"])
    cname, cp = closest
    flips = sum(p["sign_flips"] for p in x["pairs"].values())
    swaps = sum(p["order_swaps"] for p in x["pairs"].values())
    min_cos = min(abs(c) for p in x["pairs"].values() for c in p["cosine_diagonal"])
    flips10 = sum(p["sign_flips_first10"] for p in x["pairs"].values())
    swaps10 = sum(p["order_swaps_first10"] for p in x["pairs"].values())
    gap_note = (f"The closest pair of eigenvalues among λ1–λ5 is λ{cp['closest_pair'][0]}/"
                f"λ{cp['closest_pair'][1]} in {cname} ({100 * cp['closest_relative_gap']:.2f}% apart; "
                f"|cos| there {cp['abs_cosine_at_closest_pair'][0]:.3f} and "
                f"{cp['abs_cosine_at_closest_pair'][1]:.3f}).")
    causes = ("(1) an eigenfunction is defined up to its sign; spectral orients each one by its "
              "mass-weighted third moment Σ m φ³, which is intrinsic and so agrees between poses, "
              "except where that moment is nearly zero (functions odd under the body's left/right "
              "symmetry), where the rule falls back to the largest entry and can flip; (2) "
              "eigenvalues that are close (near-multiplicities: left/right symmetric limbs give "
              "near-equal pairs) can swap order under the small non-isometric changes between poses, "
              "and within a (near-)degenerate eigenspace any rotation of the basis is as valid, so "
              "single eigenfunctions mix while their span agrees; (3) the poses are only "
              "approximately isometric (stretching at the joints) and discretised differently, "
              "which shifts eigenvalues by the relative amounts listed in the numbers.")
    if flips == 0 and swaps == 0 and min_cos > 0.99:
        q2 = ("; ".join(lines) + f". Yes: on these pairs the first five eigenfunctions of the two "
              f"poses agree vertex by vertex to |cos| ≥ {min_cos:.3f}, with no sign flip and no "
              f"order swap — the Laplace–Beltrami operator depends only on the metric, and the poses "
              f"are nearly isometric. {gap_note} The eigenvalues are well separated here, so none of "
              f"the usual failure modes shows in the first five; among the first {N_COMPARED} the "
              f"pairs have {flips10} sign flips and {swaps10} order swaps in all (more appear "
              f"between subjects, see the classification part). The failure modes are: " + causes)
    else:
        q2 = ("; ".join(lines) + f". In total {flips} sign flips and {swaps} order swaps; the "
              f"smallest |cos| is {min_cos:.3f}. Up to those, corresponding eigenfunctions of two "
              f"poses nearly coincide: the Laplace–Beltrami operator depends only on the metric, "
              f"and the poses are nearly isometric. {gap_note} Where they do not: " + causes)
    hc = x["mean_curvature"]
    first_name = next(iter(hc))
    q3 = (f"M⁻¹LV is the discrete Laplace–Beltrami operator applied to the coordinate functions, "
          f"and on a surface Δ_g x = −2H n (with L = D − W, M⁻¹LV ≈ 2H n): the Laplacian of the "
          f"embedding is normal to the surface and proportional to the mean curvature. The cotangent "
          f"formula is exactly the gradient of the surface area with respect to the vertex "
          f"positions, divided by the vertex area, i.e. the mean curvature flow direction: moving "
          f"vertices against it shrinks the area fastest. Its length is 2|H|; its sign relative to "
          f"the outward normal tells convex (H > 0 here) from saddle or concave (H < 0). On "
          f"{first_name} the median |H| is {hc[first_name]['median_abs']:.3g} (2–98% range "
          f"{hc[first_name]['p2']:.3g} … {hc[first_name]['p98']:.3g}), {100 * hc[first_name]['positive_share']:.0f}% "
          f"of the vertices convex: limbs and head are thin tubes with large H ≈ 1/(2r), "
          f"the trunk is flatter. Mean curvature is extrinsic: between two poses of one subject "
          f"the per-vertex H correlates by {x['mean_curvature_pair_correlation']:.3f}, changing "
          f"at the bent joints. The same formula with the uniform Laplacian correlates with the "
          f"cotangent H by {hc[first_name]['uniform_correlation']:.2f}: the umbrella vector points "
          f"to the mean of the neighbours, which has tangential components wherever the sampling "
          f"is uneven and a length set by edge lengths rather than areas, so it is no curvature.")
    mesh = x["band_limited_mesh"]
    err = x["band_limited_relative_error"]
    ks = x["band_ks"]
    ct = lambda key: ", ".join(f"k={k}: {err[key][f'k{k}']:.3f}" for k in ks if f"k{k}" in err[key])  # noqa: E731
    q4 = (f"On {mesh}, relative M-norm errors ‖f − f̂‖/‖f‖ of the band-limited approximations: delta, "
          f"cotangent {ct('half_cotangent_delta')}; delta, uniform {ct('uniform_delta')}; distance, "
          f"cotangent {ct('half_cotangent_distance')}; distance, uniform {ct('uniform_distance')}. "
          f"The geodesic distance is smooth except for a cone at the source and creases at the cut "
          f"locus, so its energy sits in the low frequencies and a few dozen eigenfunctions "
          f"reproduce it; the delta has a flat spectrum (⟨δ, φ_i⟩_M = m_s φ_i(s) for every i), "
          f"so any truncation leaves most of it out: f̂ is a blurred bump of width about the "
          f"wavelength of φ_k, with Gibbs ringing around it, that sharpens as k grows (it is the "
          f"spectral analogue of a sinc).")
    q_c = x["half_cotangent_minus_r_times_MinvL_distance_quartiles"]
    q_u = x["uniform_minus_r_times_MinvL_distance_quartiles"]
    q5 = (f"M⁻¹Lf ≈ −Δf. For the delta it is a discrete second difference: a spike of "
          f"{x['half_cotangent_MinvL_delta_at_source']:.3g} (cotangent) / "
          f"{x['uniform_MinvL_delta_at_source']:.3g} (uniform) at the source and negative values on "
          f"its one-ring ({x['half_cotangent_MinvL_delta_negative_vertices']} and "
          f"{x['uniform_MinvL_delta_negative_vertices']} negative vertices), zero elsewhere — the "
          f"operator is local. For the distance r from a point, Δr ≈ 1/r on a smooth surface "
          f"(the curvature of the geodesic circles), so −r·M⁻¹Lr should be ≈ 1 near the source: "
          f"its median over the vertices 3–8 edge lengths away is "
          f"{x['half_cotangent_minus_r_times_MinvL_distance_near_source']:.2f} with the cotangent "
          f"Laplacian and {x['uniform_minus_r_times_MinvL_distance_near_source']:.2f} with the "
          f"uniform one (quartiles {q_c[0]:.2f}–{q_c[1]:.2f} and {q_u[0]:.2f}–{q_u[1]:.2f}). Vertex by "
          f"vertex the field is noisy: the fast-marching distance carries O(h) kinks that a "
          f"second difference turns into O(1/h) noise, and the uniform Laplacian adds its "
          f"own sampling bias; it is large at the source and along the cut locus, where geodesic "
          f"fronts meet: r has a ridge there, so Δr is strongly negative and M⁻¹Lr positive.")
    same = x["uniform_laplacian_identical_within_pairs"]
    q6 = ("The cotangent Laplacian discretises the Laplace–Beltrami operator of the surface "
          "(it converges under refinement and sees only the metric: angles and areas); the uniform "
          "(graph) Laplacian ignores edge lengths and angles and sees only the connectivity, so "
          "its eigenfunctions follow the triangulation (dense regions get more of the spectrum, "
          "the same shape with another mesh gives another spectrum) and M⁻¹L_u V is no mean "
          "curvature. "
          + ("On these meshes the triangulation is shared, so the uniform stiffness matrix is "
             "identical for the two poses of a pair (checked: exactly equal) and only the mass "
             "matrix differs; its eigenfunctions are thus as pose-stable as the cotangent ones "
             "here for a reason unrelated to isometry. " if same else "")
          + "On the first mesh the uniform φ1–φ4 have |cos| = "
          + ", ".join(f"{c:.2f}" for c in x["cotangent_vs_uniform_abs_cosine"])
          + " with the cotangent ones, and eigenvalues "
          + ", ".join(f"{r:.2f}" for r in x["uniform_over_cotangent_eigenvalues"])
          + " times theirs: the low frequencies are similar on a fairly regular mesh, the "
          "details and the scale are not (the uniform eigenvalues have no geometric units).")
    return [
        {"question": "Is the first eigenvalue 0 with a constant eigenvector?", "answer": q1},
        {"question": "Are the eigenfunctions approximately isometry invariant? Where not, why?",
         "answer": q2},
        {"question": "How is the mean curvature connected to M⁻¹LV?", "answer": q3},
        {"question": "What do the band-limited approximations show?", "answer": q4},
        {"question": "What does M⁻¹Lf show?", "answer": q5},
        {"question": "How do the two discretisations differ?", "answer": q6},
    ]


# --------------------------------------------------------------------------- figures
def _figures(part_dir, collection, meshes, pairs, spectra, cosines, curvature_meshes, curvature,
             band_index, functions, band, errors, source):
    import matplotlib.pyplot as plt
    import meshgeo

    from eikgeo._io import save_figure
    from eikgeo._mesh_plotting import colorbar, mesh_figure, plot_mesh, plot_points, value_norm

    up, names = collection.up, collection.names
    out = []
    unit = value_norm([-1.0, 1.0], symmetric=True)
    for cls in CLASSES:
        rows = [i for p in pairs for i in p]
        fig, axes = mesh_figure(len(rows), N_SHOWN, panel=(1.9, 2.7))
        for r, i in enumerate(rows):
            v, f = meshes[i]
            evals, evecs = spectra[i, cls]
            partner = next((p for p in pairs if i in p))
            for j in range(N_SHOWN):
                phi = evecs[:, j] / np.abs(evecs[:, j]).max()
                title = f"{names[i]} φ{j}\nλ = {evals[j]:.3g}"
                if i == partner[1]:
                    title += f", cos = {cosines[partner[0], partner[1], cls][j, j]:+.2f}"
                mappable = plot_mesh(axes[r, j], v, f, phi, cmap="RdBu_r", norm=unit, up=up,
                                     title=title)
        colorbar(fig, mappable, axes, label="φ / max|φ| (signs as computed)", shrink=0.4)
        fig.suptitle(f"First 5 eigenfunctions, {CLASS_LABEL[cls]} Laplacian, on two isometric "
                     f"pairs (rows 1–2 and 3–4)", fontsize=9)
        out.append((save_figure(fig, part_dir / f"eigenfunctions_{cls}.png").name,
                    f"φ0–φ4 of the {CLASS_LABEL[cls]} Laplacian (M-orthonormal, each scaled to "
                    f"max |φ| = 1) on two isometric pairs; signs are as the solver returned them, "
                    f"and the second mesh of a pair shows the cosine with its partner's φ_i "
                    f"(−1: a sign flip)."))

    fig, axes = plt.subplots(len(CLASSES), len(pairs), figsize=(3.4 * len(pairs), 3.2 * len(CLASSES)),
                             squeeze=False)
    for r, cls in enumerate(CLASSES):
        for c, (a, b) in enumerate(pairs):
            ax = axes[r, c]
            im = ax.imshow(cosines[a, b, cls], cmap="RdBu_r", vmin=-1, vmax=1)
            ax.set_title(f"{CLASS_LABEL[cls]}: {names[a]} vs {names[b]}", fontsize=8)
            ax.set_xlabel(f"φ_j of {names[b]}")
            ax.set_ylabel(f"φ_i of {names[a]}")
            ax.set_xticks(range(N_COMPARED))
            ax.set_yticks(range(N_COMPARED))
            ax.tick_params(labelsize=7)
    fig.colorbar(im, ax=axes, shrink=0.7, label="cos(φ_i^a, φ_j^b) in the mean M inner product")
    out.append((save_figure(fig, part_dir / "eigenfunction_correspondence.png").name,
                f"Cosines between the first {N_COMPARED} eigenfunctions of the two poses of each "
                f"pair, vertex by vertex through the 1:1 correspondence: red diagonal = same "
                f"function, blue diagonal = sign flip, off-diagonal weight = order swap or mixing "
                f"within a near-degenerate eigenspace."))

    fig, axes = mesh_figure(len(CLASSES), len(curvature_meshes), panel=(2.2, 3.0))
    for c, i in enumerate(curvature_meshes):
        v, f = meshes[i]
        for r, cls in enumerate(CLASSES):
            h = curvature[i][cls]
            clip = float(np.percentile(np.abs(h), 75.0))  # hands and face (dense, thin) would swamp it
            norm = value_norm(h, symmetric=True, vmin=-clip, vmax=clip)
            mappable = plot_mesh(axes[r, c], v, f, h, cmap="RdBu_r", norm=norm, up=up,
                                 title=f"{names[i]}: {CLASS_LABEL[cls]}")
            colorbar(fig, mappable, axes[r, c], label="signed H", shrink=0.5)
    fig.suptitle("Signed mean curvature ½|M⁻¹LV|·sign(⟨M⁻¹LV, n⟩): cotangent (top) and the same "
                 "formula with the uniform Laplacian (bottom)", fontsize=9)
    out.append((save_figure(fig, part_dir / "mean_curvature.png").name,
                "Signed mean curvature from the cotangent Laplacian (top; red convex, blue saddle "
                "or concave; colour range ±the 75th percentile of |H|, so hands, feet, face and creases "
                "saturate) and the same formula with the uniform Laplacian (bottom)."))

    v, f = meshes[band_index]
    ks = sorted(next(iter(band.values()))[0])
    rows = [(cls, fname) for cls in CLASSES for fname in functions]
    fig, axes = mesh_figure(len(rows), len(ks) + 2, panel=(1.8, 2.6))
    label = {"delta": "δ", "distance": "r"}
    for r, (cls, fname) in enumerate(rows):
        approx, lap = band[cls, fname]
        panels = [(f"{label[fname]}", functions[fname])]
        panels += [(f"{CLASS_LABEL[cls]}, k = {k}", approx[k]) for k in ks]
        panels += [(f"{CLASS_LABEL[cls]}: M⁻¹L{label[fname]}", lap)]
        for c, (title, values) in enumerate(panels):
            signed = fname == "delta" or c == len(panels) - 1
            scale = np.abs(values).max() if signed else 1.0
            shown = values / scale if signed else values
            norm = unit if signed else value_norm(functions[fname])
            if c == len(panels) - 1:
                # M⁻¹Lf spikes at the source: scale by the values away from it, clip the spike
                away = np.ones(len(values), dtype=bool)
                away[source] = False
                if fname == "distance":
                    away &= functions["distance"] > 3 * np.median(meshgeo.edge_lengths(v, f))
                clip = np.percentile(np.abs(values[away]), 75.0 if fname == "distance" else 100.0)
                shown = np.clip(values / max(clip, 1e-300), -1, 1)
            mappable = plot_mesh(axes[r, c], v, f, shown, cmap="RdBu_r" if signed else "viridis",
                                 norm=norm, up=up, title=title)
            if fname == "delta" and c == len(panels) - 1:
                # nonzero only on the source's one-ring: draw those vertices large, in their colour
                support = np.flatnonzero(values)
                plot_points(axes[r, c], v[support], up=up, size=14,
                            color=plt.get_cmap("RdBu_r")(unit(shown[support])))
            else:
                plot_points(axes[r, c], v[[source]], up=up, size=8, color="#ffd700")
            if c == 0:
                colorbar(fig, mappable, axes[r, 0], label="δ / max" if signed else "r",
                         shrink=0.5, location="left")
        colorbar(fig, mappable, axes[r, -1], label="clipped, see caption", shrink=0.5)
    fig.suptitle(f"{names[band_index]}: band-limited approximations Φ_kΦ_kᵀMf of a delta and of "
                 f"the geodesic distance from the yellow vertex, and M⁻¹Lf", fontsize=9)
    out.append((save_figure(fig, part_dir / "band_limited.png").name,
                "Rows: delta (δ) and geodesic distance (r) from the yellow vertex, with the "
                "cotangent (top two rows) and the uniform (bottom two) Laplacian. Columns: the "
                "function, its band-limited approximations for increasing k (delta panels each "
                "scaled to their own max |value|, distance panels on the distance's range), and "
                "M⁻¹Lf: for δ only the source and its one-ring are non-zero (drawn as large dots "
                "in their colour, scaled by the largest value off the source); for r scaled by "
                "the 75th percentile of |value| beyond three edge lengths from the source, the "
                "spike at the source clipped."))

    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    for key, values in errors.items():
        cls, fname = key.rsplit("_", 1)
        kk = [int(k[1:]) for k in values]
        ax.plot(kk, list(values.values()), "o-" if fname == "distance" else "s--",
                label=f"{label[fname]}, {CLASS_LABEL[cls]}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("number of eigenfunctions k")
    ax.set_ylabel("‖f − f̂‖_M / ‖f‖_M")
    ax.set_title(f"Band-limited approximation error on {names[band_index]}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append((save_figure(fig, part_dir / "band_limited_error.png").name,
                "Relative M-norm error of the band-limited approximations against k, for both "
                "functions and both Laplacians."))
    return out
