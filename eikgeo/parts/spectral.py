"""Part 6 — spectral geometry for both Laplacians (half-cotangent and uniform).

- The first five eigenfunctions on isometric pairs (same subject, two poses; or ``--pair A,B``
  of the user's meshes with one vertex count). The 1:1 correspondence lets eigenfunctions of the two
  poses be compared vertex by vertex: the cosine matrix
  ``C_ij = ⟨φ_i^a, φ_j^b⟩ / (‖φ_i^a‖ ‖φ_j^b‖)`` in the inner product of the mean mass matrix
  shows sign flips (``C_ii ≈ −1``), order swaps (the weight off the diagonal) and multiplicities.
- The signed mean curvature ``H = ½ |M⁻¹ L V| · sign(⟨M⁻¹ L V, n⟩)``, with the same formula
  evaluated with the uniform Laplacian for contrast.
- Band-limited approximations ``f̂ = Φ_k Φ_kᵀ M f`` of a delta function and of a geodesic
  distance function for several ``k``, and ``M⁻¹ L f`` of each.

Outputs beside the figures, for each ``--mesh``: ``<mesh>_spectrum.npz`` (``evals (k,)``,
``evecs (n, k)``, M-orthonormal; with ``--cls both`` also ``evals_uniform``/``evecs_uniform``) and
``<mesh>_fields.ply`` (per-vertex ``phi0`` … ``phi4``, ``mean_curvature``, ``geodesic_distance``);
on FAUST and the built-in family only the fields of the band-limited mesh (its spectra would
outgrow the report). See ``docs/spectral.md``.

Sign convention: ``L = D − W`` is positive semi-definite, so ``M⁻¹ L f ≈ −Δ f``.
"""

import argparse
import ctypes
import threading
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors
from matplotlib.ticker import NullLocator
from scipy.sparse.csgraph import connected_components

import fmm
import meshgeo
import spectral
from eikgeo.parts.fps import display_copy
from eikgeo.parts.shared.datasets import faust_file, load_mesh_file, shape_collection
from eikgeo.parts.shared.mesh_plotting import (
    GEODESICS,
    LAPLACIANS,
    Margins,
    UserMesh,
    aligned_for_display,
    colorbar,
    column_titles,
    mesh_figure,
    output_file,
    plot_mesh,
    plot_points,
    plot_user,
    read_user_mesh,
    require_inputs,
    row_label,
    unique_names,
    user_laplacian,
    user_marcher,
    user_spectrum,
    value_norm,
)
from eikgeo.parts.texts import spectral as texts
from eikgeo.report.answers import answer, row
from eikgeo.runtime import mesh_cache as _mesh_cache
from eikgeo.runtime.io import InputError, part_folder, part_result, save_figure
from eikgeo.runtime.options import FAUST, Option, choice, existing_file, int_list
from eikgeo.runtime.print_size import FULL_WIDTH_IN, HALF_WIDTH_IN, print_style

PART = "spectral"
ITEMS = ("2.2", "2.3", "2.4", "2.5")
TITLE = "Spectral geometry: eigenfunctions, mean curvature, band-limited approximations"
CLASSES = ("half_cotangent", "uniform")
CLASS_LABEL = {"half_cotangent": "cotangent", "uniform": "uniform"}
N_SHOWN = 5
N_COMPARED = 10
BAND_KS = (10, 50, 200, 1000)
QUICK_BAND_KS = (5, 20, 50)
#: FAUST: isometric pairs (subject 0 in poses 0/1, subject 5 in poses 0/8), curvature meshes.
FAUST_PAIRS = ((0, 1), (50, 58))
FAUST_CURVATURE = (0, 37, 81)
#: Percentile of |H| that sets the symmetric colour range of the mean-curvature maps (the scale
#: is linear up to the median |H| and logarithmic beyond).
CURVATURE_PERCENTILE = 98.0


def name_pair(text):
    """``A,B``: two mesh names (file stems) for ``--pair``."""
    items = [item.strip() for item in text.split(",")]
    if len(items) != 2 or not all(items) or items[0] == items[1]:
        raise argparse.ArgumentTypeError("must be two different mesh names A,B (file stems); "
                                         f"got {text!r}")
    return tuple(items)


#: Memory of the part on one mesh (measured, docs/memory.md): bytes a vertex and eigenpair (the
#: eigenvectors, the solver's basis, the band-limited reconstructions), a per-vertex part (the
#: two Laplacians, their factorizations, the curvature) and a fixed base (the interpreter and
#: the figures, drawn from a copy of at most about 15 000 faces)
MEMORY_PER_VERTEX_EIGENPAIR = 100
MEMORY_PER_VERTEX = 5_000
MEMORY_BASE = 480 << 20


def memory_needed(n_vertices, k):
    """Estimated peak bytes of the part on a mesh of ``n_vertices`` with ``k`` eigenpairs."""
    n = int(n_vertices)
    return MEMORY_BASE + n * (MEMORY_PER_VERTEX + MEMORY_PER_VERTEX_EIGENPAIR * int(k))


OPTIONS = (
    Option("mesh", "a mesh (.ply/.off/.obj; cleaned, non-manifold edges kept: robust Laplacian) "
           "or a point cloud (.xyz/.pts/.npy, .ply of vertices only); repeatable",
           existing_file, repeat=True, metavar="PATH"),
    Option("pair", "two --mesh names (file stems) with one vertex count to compare as an "
           "isometric pair; repeatable", name_pair, repeat=True, metavar="A,B"),
    FAUST,
    Option("k", "bandwidths of the band-limited approximations, ascending; the largest is the "
           "number of eigenpairs written (default 10,50,200,1000)", int_list, metavar="K1,K2,..."),
    Option("cls", "Laplacian: half_cotangent, uniform or both (default both)",
           choice("half_cotangent", "uniform", "both"), metavar="CLS"),
)


# --------------------------------------------------------------------------- numerics
def cosine_matrix(phi_a, phi_b, mass):
    """``C_ij = ⟨φ_i^a, φ_j^b⟩_M / (‖φ_i^a‖_M ‖φ_j^b‖_M)`` on corresponding vertices."""
    gram = phi_a.T @ (mass[:, None] * phi_b)
    na = np.sqrt(np.einsum("ij,i,ij->j", phi_a, mass, phi_a))
    nb = np.sqrt(np.einsum("ij,i,ij->j", phi_b, mass, phi_b))
    return gram / np.outer(na, nb)


def signed_mean_curvature(v, f, cls):
    """Signed mean curvature ``½ |M⁻¹ L V| · sign(⟨M⁻¹ L V, n⟩)`` by
    :func:`spectral.mean_curvature`.

    With the cotangent Laplacian this is the mean curvature (``H = (κ1 + κ2) / 2``, positive on
    convex parts with outward normals; Meyer's mixed Voronoi areas as ``M``); with the uniform one
    it is the same formula applied to the umbrella operator, which measures the sampling as much
    as the shape.
    """
    return spectral.mean_curvature(v, f, cls)


def cotangent_curvature(c, meshes, i):
    """The half-cotangent mean curvature of mesh ``i``: the one ``compute`` found (curvature
    meshes) or a new one (computed once: 1.8 s at 655k vertices)."""
    if i not in c["curvature"]:
        m = meshes[i]
        c["curvature"][i] = {"half_cotangent": signed_mean_curvature(m.v, m.f, "half_cotangent")}
    return c["curvature"][i]["half_cotangent"]


def correlation(a, b):
    """Pearson correlation of two fields, defined for constant ones too.

    A constant field (a flat mesh's mean curvature is 0 everywhere) has no spread to correlate:
    two equal fields count as 1 (they agree exactly), a constant one against another as 0.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return 1.0 if np.allclose(a, b, rtol=0.0, atol=1e-12 * max(1.0, np.abs(a).max())) else 0.0
    return float(np.corrcoef(a, b)[0, 1])


def m_norm(values, mass):
    return float(np.sqrt(np.sum(mass * values * values)))


def source_vertex(v, up):
    """A vertex on the front of the body for y-up meshes (largest z at 60–80% height), else the
    top."""
    if up != "y":
        return int(np.argmax(v[:, 2]))
    height = (v[:, 1] - v[:, 1].min()) / np.ptp(v[:, 1])
    band = np.flatnonzero((height > 0.6) & (height < 0.8))
    return int(band[np.argmax(v[band, 2])]) if len(band) else int(np.argmax(v[:, 1]))


# --------------------------------------------------------------------------- inputs
def require_connected(m, path, laplacian=None):
    """Refuse (`InputError`) a mesh or point cloud in several connected pieces, naming them.

    Its Laplacian has one zero eigenvalue per piece (the indicator of each), so "the first
    eigenfunction", band limits and the geodesic distance from one source (infinite on the other
    pieces) are not defined for the whole input. A cloud's pieces are those of the graph of its
    ``laplacian`` (its local triangulations; the caller's, which it needs anyway).
    """
    if m.is_cloud:
        count, labels = connected_components(laplacian, directed=False)
        what, unit = "a point cloud whose local triangulations fall into", "points from point"
        advice = "give each piece as a file of its own, or sample the gaps more densely"
    else:
        count, labels = meshgeo.connected_components(m.f, len(m.v))
        what, unit = "", "vertices from vertex"
        advice = "give each component as a file of its own"
    if count > 1:
        sizes = np.bincount(labels[labels >= 0], minlength=count)
        firsts = [int(np.flatnonzero(labels == c)[0]) for c in range(count)]
        listed = ", ".join(f"{int(n)} {unit} {i}" for n, i in
                           zip(sizes[:5], firsts[:5])) + (" ..." if count > 5 else "")
        pieces = "pieces" if m.is_cloud else "connected components"
        raise InputError(f"--mesh {path}: {what + ' ' if what else ''}{count} {pieces} "
                         f"({listed}); its Laplacian has {count} zero eigenvalues, one per "
                         f"{'piece' if m.is_cloud else 'component'}, and no single spectrum: "
                         + advice)


def select_meshes(mesh=None, pair=None, faust=None, *, quick=False):
    """``(meshes, pairs, curvature, band)``: meshes and the indices of each role.

    User meshes (``--mesh``): every one gets curvature and band-limited outputs; ``--pair`` names
    two of them. FAUST: the six registrations of the fixed pairs and curvature meshes (all named
    if missing). Otherwise the built-in family.
    """
    if pair and not mesh:
        raise InputError("--pair names --mesh inputs; give the meshes with --mesh")
    if mesh:
        paths = [Path(p) for p in mesh]
        require_inputs(paths, "--mesh")
        meshes = [read_user_mesh(p, "--mesh", non_manifold=NON_MANIFOLD_SERVED, clouds=True)
                  for p in paths]
        for path, m in zip(paths, meshes):
            if not m.is_cloud:  # a cloud's pieces: in run_surfaces, on the Laplacian it builds
                require_connected(m, path)
        surfaces = [m.name for m in meshes if m.is_cloud or m.non_manifold]
        if surfaces and pair:
            raise InputError("--pair compares the eigenfunctions of corresponding manifold "
                             "meshes with the cotangent and uniform Laplacians; "
                             + (f"{surfaces[0]} is a point cloud or non-manifold mesh (its "
                                "spectrum is the robust Laplacian's): give --pair without it"
                                if len(surfaces) == 1 else
                                f"{', '.join(surfaces)} are point clouds or non-manifold meshes "
                                "(their spectra are the robust Laplacian's): give --pair without "
                                "them"))
        unique_names(meshes)
        index = {m.name: i for i, m in enumerate(meshes)}
        pairs = []
        for a, b in pair or ():
            unknown = [n for n in (a, b) if n not in index]
            if unknown:
                raise InputError(f"--pair {a},{b}: {', '.join(unknown)} is not the name of a "
                                 f"--mesh (names: {', '.join(index)})")
            if len(meshes[index[a]].v) != len(meshes[index[b]].v):
                raise InputError(f"--pair {a},{b}: the meshes have {len(meshes[index[a]].v)} and "
                                 f"{len(meshes[index[b]].v)} vertices; a pair needs one vertex "
                                 "count (vertex i of one corresponds to vertex i of the other)")
            pairs.append((index[a], index[b]))
        return meshes, pairs, list(range(len(meshes))), list(range(len(meshes)))
    if faust is not None:
        wanted = sorted({i for p in FAUST_PAIRS for i in p} | set(FAUST_CURVATURE))
        paths = {i: faust_file(faust, i) for i in wanted}
        missing = [f"tr_reg_{i:03d}" for i, p in paths.items() if p is None]
        if missing:
            raise InputError(f"FAUST mesh not found: {', '.join(missing)} (.off or .ply) missing "
                             f"in {faust}; the spectral part needs "
                             f"{', '.join(f'tr_reg_{i:03d}' for i in wanted)}")
        meshes = []
        for i in wanted:
            v, f, _ = load_mesh_file(paths[i], "FAUST mesh")
            meshes.append(UserMesh(paths[i].stem, v, f, f"{paths[i]} ({len(v)} vertices)", "y", {}))
        at = {i: k for k, i in enumerate(wanted)}
        return (meshes, [(at[a], at[b]) for a, b in FAUST_PAIRS], [at[i] for i in FAUST_CURVATURE],
                [at[FAUST_PAIRS[0][0]]])
    collection = shape_collection(None, quick=quick)
    n = len(collection)
    poses = int(collection.poses.max()) + 1
    last = (n // poses - 1) * poses
    fam_pairs = ((0, 1), (last, last + poses - 1))
    fam_curv = (0, n // 3 + 1, (2 * n) // 3 + 2)
    wanted = sorted({i for p in fam_pairs for i in p} | set(fam_curv))
    meshes = []
    for i in wanted:
        v, f = collection.load(i)
        meshes.append(UserMesh(collection.names[i], v, f, f"built-in {collection.names[i]}",
                               collection.up, {}))
    at = {i: k for k, i in enumerate(wanted)}
    return meshes, [(at[a], at[b]) for a, b in fam_pairs], [at[i] for i in fam_curv], [at[0]]


# --------------------------------------------------------------------------- compute
def pair_numbers(ea, pa, eb, pb, C):
    """How the eigenpairs of a pair correspond (cosines, flips, swaps, closest eigenvalues)."""
    diag = np.diag(C)[:N_SHOWN]
    best = np.argmax(np.abs(C[:N_SHOWN]), axis=1)
    gaps = np.diff(ea[1:N_SHOWN + 1]) / ea[1:N_SHOWN]  # relative gaps λ_{i+1}/λ_i - 1
    close = int(np.argmin(gaps)) + 1
    return {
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


def compute_band(m, classes, band_ks, k_max, cache_dir, n_jobs, spectra, timings):
    """Band-limited approximations and ``M⁻¹Lf`` of a delta and a distance on mesh ``m``."""
    v, f = m.v, m.f
    mass = spectral.barycenter_vertex_mass_matrix(v, f).diagonal()
    source = source_vertex(v, m.up)
    delta = np.zeros(len(v))
    delta[source] = 1.0
    functions = {"delta": delta, "distance": fmm.geodesic_distance(v, f, [source])}
    band = {}
    found = class_spectra(v, f, k_max, classes, cache_dir, n_jobs)
    for cls in classes:
        (evals, evecs), seconds = found[cls]
        timings[f"{m.name}_{cls}_k{k_max}"] = seconds
        spectra[m.name, cls, "full"] = (evals, evecs)
        L = spectral.laplacian(v, f, cls)
        for fname, values in functions.items():
            approx = {k: spectral.band_limited(values, evecs, mass, k) for k in band_ks}
            band[cls, fname] = (approx, (L @ values) / mass)
    return {"mesh": m, "mass": mass, "source": source, "functions": functions, "band": band}


def class_spectra(v, f, k, classes, cache_dir, n_jobs):
    """``{cls: ((evals, evecs), seconds)}``: the first ``k`` eigenpairs of each Laplacian of
    ``classes`` (:func:`eikgeo.runtime.mesh_cache.spectrum`) and the wall seconds each took.

    Two Laplacians and ``n_jobs`` ≥ 2: the two spectra are computed side by side, on threads of
    their own with ``n_jobs // 2`` solver threads each (the solver's kernels release the GIL). A
    spectrum of fewer than about 90 pairs is one slice, solved on one thread whatever ``n_jobs``:
    side by side, the 655k-vertex icosphere's two k = 50 spectra take the wall time of one
    (``docs/library/spectral.md``, session 12). As many slices run at once as one after the
    other (``n_jobs``), so the memory held by the Krylov bases is that of ``n_jobs`` slices
    either way. The results do not depend on ``n_jobs`` (to the last bit).
    """
    n_jobs = meshgeo.resolve_n_jobs(n_jobs)

    def one(cls, jobs):
        clock = time.perf_counter()
        spectrum = _mesh_cache.spectrum(v, f, k, cls, cache_dir, n_jobs=jobs)
        return spectrum, round(time.perf_counter() - clock, 3)

    if len(classes) < 2 or n_jobs < 2:
        return {cls: one(cls, n_jobs) for cls in classes}
    jobs = max(1, n_jobs // len(classes))
    # one BLAS thread throughout (the solver asks for it inside anyway): the solver's own
    # threadpool_limits, entered and left on two threads at once, would otherwise restore each
    # other's settings in the wrong order
    with meshgeo.limited_threads(1):
        found = side_by_side([lambda cls=cls: one(cls, jobs) for cls in classes])
    return dict(zip(classes, found))


class _Call(threading.Thread):
    """A thread running ``call()``; keeps its result or the exception it raised."""

    def __init__(self, call):
        super().__init__(daemon=True, name="eikgeo-spectrum")
        self.call, self.result, self.error = call, None, None

    def run(self):
        try:
            self.result = self.call()
        except BaseException as exc:  # handed to the waiting thread, which raises it
            self.error = exc

    def interrupt(self):
        """Raise ``KeyboardInterrupt`` in the thread at its next Python step (a numba kernel
        call, such as a factorization, finishes first): what Ctrl-C does to the main thread."""
        if self.is_alive() and self.ident is not None:
            ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self.ident),
                                                       ctypes.py_object(KeyboardInterrupt))


def side_by_side(calls):
    """The results of the zero-argument ``calls``, each run on a thread of its own, in order.

    Ctrl-C (a ``KeyboardInterrupt`` of the waiting thread) is passed on to the threads still
    running, so that a spectrum stops as promptly as it does when computed in the main thread
    (the solver checks at every factorization and block step), and raised once they have
    stopped. The first exception of a call is raised once every call has ended.
    """
    threads = [_Call(call) for call in calls]
    for thread in threads:
        thread.start()
    try:
        for thread in threads:
            while thread.is_alive():
                thread.join(0.2)
    except BaseException:
        for thread in threads:
            thread.interrupt()
        for thread in threads:
            thread.join()
        raise
    for thread in threads:
        if thread.error is not None:
            raise thread.error
    return [thread.result for thread in threads]


def band_numbers(b, classes):
    """Errors of the approximations and the checks of ``M⁻¹Lf`` near the source."""
    m, mass, functions, source = b["mesh"], b["mass"], b["functions"], b["source"]
    x = {"mesh": m.name, "source_vertex": int(source), "relative_error": {}}
    for (cls, fname), (approx, _) in b["band"].items():
        values = functions[fname]
        x["relative_error"][f"{cls}_{fname}"] = {
            f"k{k}": m_norm(values - a_k, mass) / m_norm(values, mass) for k, a_k in approx.items()}
    distance = functions["distance"]
    h = float(np.median(meshgeo.edge_lengths(m.v, m.f)))
    ring = (distance > 3 * h) & (distance < 8 * h)
    for cls in classes:
        lap = b["band"][cls, "distance"][1]
        scaled = -distance[ring] * lap[ring] if ring.any() else np.array([np.nan])
        x[f"{cls}_minus_r_times_MinvL_distance_near_source"] = float(np.median(scaled))
        x[f"{cls}_minus_r_times_MinvL_distance_quartiles"] = [
            float(np.percentile(scaled, 25)), float(np.percentile(scaled, 75))]
        lap_delta = b["band"][cls, "delta"][1]
        x[f"{cls}_MinvL_delta_at_source"] = float(lap_delta[source])
        x[f"{cls}_MinvL_delta_negative_vertices"] = int(np.sum(lap_delta < 0))
    return x


def compute(meshes, pairs, curvature_idx, band_idx, classes, band_ks, cache_dir, n_jobs, bar):
    """Everything the figures and the numbers need (pure numerics, spectra cached)."""
    timings, spectra, masses = {}, {}, {}
    paired = sorted({i for p in pairs for i in p})
    for i in paired:
        m = meshes[i]
        masses[i] = spectral.barycenter_vertex_mass_matrix(m.v, m.f).diagonal()
        found = class_spectra(m.v, m.f, N_COMPARED, classes, cache_dir, n_jobs)
        for cls, (spectrum, seconds) in found.items():
            spectra[m.name, cls, "pair"] = spectrum
            timings[f"{m.name}_{cls}_k{N_COMPARED}"] = seconds
        bar.advance()
    cosines = {}
    for a, b in pairs:
        shared = 0.5 * (masses[a] + masses[b])
        for cls in classes:
            cosines[a, b, cls] = cosine_matrix(spectra[meshes[a].name, cls, "pair"][1],
                                               spectra[meshes[b].name, cls, "pair"][1], shared)
    curvature = {}
    for i in curvature_idx:
        m = meshes[i]
        curvature[i] = {cls: signed_mean_curvature(m.v, m.f, cls) for cls in CLASSES}
    bands = {}
    for i in band_idx:
        m = meshes[i]
        k_max = min(max(band_ks), len(m.v) - 1)
        ks = [k for k in band_ks if k <= k_max]
        bands[i] = compute_band(m, classes, ks, k_max, cache_dir, n_jobs, spectra, timings)
        bar.advance()
    return {"spectra": spectra, "masses": masses, "cosines": cosines, "curvature": curvature,
            "bands": bands, "timings": timings}


def summarise(meshes, pairs, curvature_idx, band_idx, classes, band_ks, c):
    """The part's numbers from the computed arrays."""
    names = [m.name for m in meshes]
    numbers = {"laplacians": list(classes), "band_ks": list(band_ks), "meshes": names,
               "pairs_shown": [[names[a], names[b]] for a, b in pairs]}
    first = {}
    for (name, cls, _), (evals, evecs) in c["spectra"].items():
        phi0 = evecs[:, 0]
        entry = {"lambda0": float(evals[0]), "lambda1": float(evals[1]),
                 "phi0_relative_spread": float(np.std(phi0) / abs(phi0.mean()))}
        first.setdefault(f"{name}_{cls}", entry)
    numbers["first_eigenpair"] = first
    numbers["pairs"] = {}
    for a, b in pairs:
        for cls in classes:
            ea, pa = c["spectra"][names[a], cls, "pair"]
            eb, pb = c["spectra"][names[b], cls, "pair"]
            numbers["pairs"][f"{names[a]}-{names[b]}_{cls}"] = dict(
                pair_numbers(ea, pa, eb, pb, c["cosines"][a, b, cls]), a=names[a], b=names[b],
                cls=cls)
    if pairs and "uniform" in classes:
        same = [abs(spectral.laplacian(meshes[a].v, meshes[a].f, "uniform")
                    - spectral.laplacian(meshes[b].v, meshes[b].f, "uniform")).max() == 0.0
                for a, b in pairs]
        numbers["uniform_laplacian_identical_within_pairs"] = bool(all(same))
    if len(classes) == 2:
        ref = band_idx[0]
        m = meshes[ref]
        ec, pc = c["spectra"][m.name, "half_cotangent", "full"]
        eu, pu = c["spectra"][m.name, "uniform", "full"]
        shown = min(N_SHOWN, len(ec), len(eu))  # --k below N_SHOWN computes fewer eigenpairs
        C = cosine_matrix(pc[:, :shown], pu[:, :shown], c["bands"][ref]["mass"])
        numbers["comparison_mesh"] = m.name
        numbers["cotangent_vs_uniform_abs_cosine"] = [float(abs(C[i, i]))
                                                      for i in range(1, shown)]
        numbers["uniform_over_cotangent_eigenvalues"] = [float(eu[i] / ec[i])
                                                         for i in range(1, shown)]
    hx = {}
    for i in curvature_idx:
        h, hu = c["curvature"][i]["half_cotangent"], c["curvature"][i]["uniform"]
        hx[names[i]] = {"median_abs": float(np.median(np.abs(h))),
                        "positive_share": float(np.mean(h > 0)),
                        "p2": float(np.percentile(h, 2)), "p98": float(np.percentile(h, 98)),
                        "colour_scale": float(np.percentile(np.abs(h), CURVATURE_PERCENTILE)),
                        "uniform_correlation": correlation(h, hu)}
    numbers["mean_curvature"] = hx
    numbers["curvature_percentile"] = CURVATURE_PERCENTILE
    if pairs:
        a, b = pairs[0]
        numbers["mean_curvature_pair_correlation"] = correlation(
            cotangent_curvature(c, meshes, a), cotangent_curvature(c, meshes, b))
    numbers["band_limited"] = {meshes[i].name: band_numbers(b, classes)
                               for i, b in c["bands"].items()}
    return numbers


# --------------------------------------------------------------------------- outputs
def write_outputs(part_dir, c, classes, meshes, *, spectra=True):
    """``<mesh>_fields.ply`` and (with ``spectra``) ``<mesh>_spectrum.npz`` of every band-limited
    mesh.

    The spectra are written for the user's meshes only: on FAUST at k = 1000 each would be 55 MB
    a Laplacian, more than the whole report may take.
    """
    written = []
    for i, b in c["bands"].items():
        m = b["mesh"]
        arrays = {}
        for j, cls in enumerate(classes):
            evals, evecs = c["spectra"][m.name, cls, "full"]
            suffix = "" if j == 0 else f"_{cls}"
            arrays[f"evals{suffix}"], arrays[f"evecs{suffix}"] = evals, evecs
        arrays["cls"] = np.array(list(classes))
        if spectra:
            path = output_file(part_dir, m.name, "_spectrum.npz")

            def save(tmp, arrays=arrays):
                with open(tmp, "wb") as fh:
                    np.savez(fh, **arrays)

            meshgeo.atomic_write(path, save)
            written.append(path.name)
        evecs = arrays["evecs"]
        fields = {f"phi{i}": evecs[:, i] for i in range(min(N_SHOWN, evecs.shape[1]))}
        fields["mean_curvature"] = cotangent_curvature(c, meshes, i)
        fields["geodesic_distance"] = b["functions"]["distance"]
        path = output_file(part_dir, m.name, "_fields.ply")
        meshgeo.write_mesh(path, m.v, m.f, fields)
        written.append(path.name)
    return written


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, mesh=None, pair=None,
        faust=None, k=None, cls="both"):
    """Eigenfunctions, mean curvature and band-limited approximations; figures, files, numbers.

    ``n_jobs`` threads for the eigensolver (None: all cores).
    """
    if cls not in ("half_cotangent", "uniform", "both"):
        raise InputError(f"--cls must be half_cotangent, uniform or both; got {cls!r}")
    classes = CLASSES if cls == "both" else (cls,)
    band_ks = list(k or (QUICK_BAND_KS if quick else BAND_KS))
    meshes, pairs, curvature_idx, band_idx = select_meshes(mesh, pair, faust, quick=quick)
    if any(m.is_cloud or m.non_manifold for m in meshes):
        if cls != "both":
            raise InputError(f"--cls {cls} chooses a Laplacian of a manifold mesh; point clouds "
                             "and non-manifold meshes use their robust Laplacian (leave --cls "
                             "out)")
        return run_surfaces(out_dir, meshes, [Path(p) for p in mesh], band_ks,
                            explicit_k=k is not None, cache_dir=cache_dir, progress=progress,
                            n_jobs=n_jobs)
    smallest = min(len(meshes[i].v) for i in band_idx)
    if k is not None and max(band_ks) >= smallest:
        raise InputError(f"--k {max(band_ks)} needs more than {max(band_ks)} vertices; the "
                         f"smallest mesh has {smallest}")
    band_ks = [kk for kk in band_ks if kk < smallest] or [smallest - 1]
    for i, m in enumerate(meshes):
        k_used = max(band_ks) if i in band_idx else N_COMPARED
        meshgeo.check_memory(memory_needed(len(m.v), k_used),
                             f"spectral on {m.name} ({len(m.v)} vertices, {k_used} eigenpairs)",
                             error=InputError)
    part_dir = part_folder(out_dir, PART, create=False)
    part_dir.mkdir(parents=True, exist_ok=True)
    total = len({i for p in pairs for i in p}) + len(band_idx)
    with meshgeo.Progress(total, progress=progress, desc="spectral") as bar:
        c = compute(meshes, pairs, curvature_idx, band_idx, classes, band_ks, cache_dir, n_jobs,
                    bar)
    numbers = summarise(meshes, pairs, curvature_idx, band_idx, classes, band_ks, c)
    numbers["outputs"] = write_outputs(part_dir, c, classes, meshes, spectra=bool(mesh))
    numbers["words"] = words(numbers)
    source = "; ".join(m.source for m in meshes)
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, source, __name__, texts.__name__)
    figures = _mesh_cache.cached_figures(
        cache_dir, part_dir, key,
        lambda: _figures(part_dir, meshes, pairs, curvature_idx, classes, c, numbers))
    c["timings"]["figures"] = round(time.perf_counter() - clock, 3)
    numbers["timings_s"] = c["timings"]
    return part_result(PART, TITLE, figures, numbers, answers(numbers), source,
                       item=figure_item, rows=rows(numbers))


# ------------------------------------------------------- point clouds and non-manifold meshes
#: How a non-manifold mesh is served, said in the warning.
NON_MANIFOLD_SERVED = ("spectra from the robust Laplacian (tufted intrinsic Delaunay cover); "
                       "geodesics by fast marching on the mesh as it is")
SURFACES_TITLE = ("Spectral geometry of point clouds and non-manifold meshes: the robust "
                  "Laplacian")


def surface_numbers(m, evals, evecs, mass, functions, band_ks):
    """The numbers of one cloud or mesh of the robust flow: its Laplacian, first eigenvalues,
    band-limited errors of a delta and a geodesic distance."""
    x = {"kind": m.kind, "vertices": int(len(m.v)), "faces": int(len(m.f)),
         "non_manifold_edges_kept": int(m.non_manifold),
         "laplacian": LAPLACIANS[m.laplacian], "geodesics": GEODESICS[m.geodesics],
         "area": float(mass.sum()), "eigenvalues": [float(e) for e in evals[:N_COMPARED]],
         "lambda0": float(evals[0]), "relative_error": {}}
    for fname, values in functions.items():
        x["relative_error"][fname] = {
            f"k{k}": m_norm(values - spectral.band_limited(values, evecs, mass, k), mass)
            / m_norm(values, mass) for k in band_ks}
    return x


def run_surfaces(out_dir, meshes, paths, band_ks, *, explicit_k, cache_dir, progress, n_jobs):
    """The part on ``--mesh`` inputs among which a point cloud or a non-manifold mesh: each
    input's own Laplacian (cotangent, robust or point-cloud, named in the outputs), its first
    eigenpairs, the band-limited approximations of a delta and of the geodesic distance from one
    point, written as ``<name>_spectrum.npz`` and ``<name>_spectrum.csv`` and drawn (clouds as
    points)."""
    smallest = min(len(m.v) for m in meshes)
    if explicit_k and max(band_ks) >= smallest:
        raise InputError(f"--k {max(band_ks)} needs more than {max(band_ks)} points; the "
                         f"smallest input has {smallest}")
    band_ks = [kk for kk in band_ks if kk < smallest] or [smallest - 1]
    k_max = max(max(band_ks), min(N_COMPARED, smallest - 1))
    for m in meshes:
        meshgeo.check_memory(memory_needed(len(m.v), k_max),
                             f"spectral on {m.name} ({len(m.v)} points, {k_max} eigenpairs)",
                             error=InputError)
    laplacians = [user_laplacian(m) for m in meshes]
    for path, m, (L, _) in zip(paths, meshes, laplacians):
        if m.is_cloud:
            require_connected(m, path, L)
    part_dir = part_folder(out_dir, PART, create=False)
    part_dir.mkdir(parents=True, exist_ok=True)
    numbers = {"meshes": [m.name for m in meshes], "band_ks": band_ks, "timings_s": {}}
    shown, outputs = [], []
    with meshgeo.Progress(len(meshes), progress=progress, desc="spectral") as bar:
        for m, (_, mass) in zip(meshes, laplacians):
            clock = time.perf_counter()
            evals, evecs = user_spectrum(m, k_max, cache_dir, n_jobs=n_jobs)
            source = source_vertex(m.v, m.up)
            delta = np.zeros(len(m.v))
            delta[source] = 1.0
            distance = user_marcher(m).distance(source)
            functions = {"delta": delta, "distance": distance}
            numbers[m.name] = surface_numbers(m, evals, evecs, mass, functions, band_ks)
            numbers[m.name]["source_vertex"] = int(source)
            numbers["timings_s"][m.name] = round(time.perf_counter() - clock, 3)
            outputs += write_surface_spectrum(part_dir, m, evals, evecs)
            shown.append((m, evecs, distance))
            bar.advance()
    numbers["outputs"] = outputs
    numbers["laplacians"] = {m.name: LAPLACIANS[m.laplacian] for m in meshes}
    source = "; ".join(m.source for m in meshes)
    with print_style():
        figures = [_surfaces_figure(part_dir, shown)]
    return part_result(PART, SURFACES_TITLE, figures, numbers, [], source, item="2.3")


def write_surface_spectrum(part_dir, m, evals, evecs):
    """``<name>_spectrum.npz`` (``evals``, ``evecs``, ``laplacian``) and ``<name>_spectrum.csv``
    (``index,eigenvalue,laplacian``)."""
    label = LAPLACIANS[m.laplacian]
    npz = output_file(part_dir, m.name, "_spectrum.npz")

    def save(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, evals=evals, evecs=evecs, laplacian=np.array(label))

    meshgeo.atomic_write(npz, save)
    csv = output_file(part_dir, m.name, "_spectrum.csv")
    lines = ["index,eigenvalue,laplacian\n"] + [f"{i},{e:.12g},{label}\n"
                                                 for i, e in enumerate(evals)]
    meshgeo.atomic_write(csv, lambda tmp: Path(tmp).write_text("".join(lines)))
    return [npz.name, csv.name]


def _surfaces_figure(part_dir, shown):
    """Rows: the inputs; columns: φ1 … φ4 and the geodesic distance from the source; the row
    label names the Laplacian."""
    n_phi = min(N_SHOWN - 1, min(e.shape[1] for _, e, _ in shown) - 1)
    fig, axes = mesh_figure(len(shown), n_phi + 1, aspect=1.0,
                            margins=Margins(left=0.34, top=0.2, row_gap=0.05))
    column_titles(axes[0], [f"φ{i}" for i in range(1, n_phi + 1)] + ["geodesic distance"])
    for r, (m, evecs, distance) in enumerate(shown):
        for j in range(n_phi):
            phi = evecs[:, j + 1]
            unit = value_norm(phi, symmetric=True)
            plot_user(axes[r, j], m, phi, cmap="RdBu_r", norm=unit)
        finite = np.where(np.isfinite(distance), distance, np.nan)
        plot_user(axes[r, -1], m, finite, cmap="viridis")
        kind = "point cloud" if m.is_cloud else ("non-manifold" if m.non_manifold else "mesh")
        row_label(fig, axes[r], f"{m.name} ({kind})\n{LAPLACIAN_SHORT[m.laplacian]}",
                  fontsize=plt.rcParams["font.size"])
    name = "eigenfunctions_robust.png"
    caption = ("First eigenfunctions (red positive, blue negative) and the geodesic distance "
               "from one point, for each input with its own Laplacian: " + "; ".join(
                   f"{m.name}: {LAPLACIANS[m.laplacian]}, geodesics by "
                   f"{GEODESICS[m.geodesics]}" for m, _, _ in shown)
               + ". Point clouds are drawn as their points.")
    return save_figure(fig, part_dir / name, bbox_inches=None).name, caption


#: The Laplacian in a row label (two short lines).
LAPLACIAN_SHORT = {"cotangent": "cotangent Laplacian", "robust": "robust Laplacian",
                   "point_cloud": "point-cloud Laplacian"}


def figure_item(file):
    """The assignment item a figure of this part illustrates, from its file name."""
    name = Path(file).name
    if name.startswith("eigenfunction"):
        return "2.3"
    if name.startswith("mean_curvature"):
        return "2.4"
    return "2.5"


# --------------------------------------------------------------------------- answers
def words(x):
    """Run-dependent words and sentences of the answers, chosen and filled from the numbers."""
    fmt = lambda values: ", ".join(f"{v:+.2f}" for v in values)  # noqa: E731
    out = {}
    first = x["first_eigenpair"]
    lam0 = max(abs(e["lambda0"]) for e in first.values())
    out["lam1"] = min(e["lambda1"] for e in first.values())
    out["spread"] = max(e["phi0_relative_spread"] for e in first.values())
    out["zero"] = ("λ0 = 0 exactly (after the 12-decimal rounding)" if lam0 == 0
                   else f"|λ0| ≤ {lam0:.1e}")
    out["zero_verdict"] = (texts.ZERO_YES if lam0 <= 1e-8 * out["lam1"] and out["spread"] < 1e-6
                           else texts.ZERO_NO)
    p = x["pairs"]
    if p:
        lines = []
        for q in p.values():
            lines.append(texts.PER_PAIR.format(a=q["a"], b=q["b"], cls=CLASS_LABEL[q["cls"]],
                                               cosines=fmt(q["cosine_diagonal"]),
                                               flips=q["sign_flips"], swaps=q["order_swaps"]))
        out["per_pair"] = "; ".join(lines)
        flips = sum(q["sign_flips"] for q in p.values())
        swaps = sum(q["order_swaps"] for q in p.values())
        min_cos = min(abs(cc) for q in p.values() for cc in q["cosine_diagonal"])
        if flips == 0 and swaps == 0 and min_cos > 0.99:
            out["isometry"] = texts.AGREE.format(
                min_cos=min_cos, compared=N_COMPARED,
                flips10=sum(q["sign_flips_first10"] for q in p.values()),
                swaps10=sum(q["order_swaps_first10"] for q in p.values()))
        else:
            out["isometry"] = texts.DISAGREE.format(flips=flips, swaps=swaps, min_cos=min_cos)
        name, q = min(p.items(), key=lambda kv: kv[1]["closest_relative_gap"])
        out["gap"] = texts.GAP.format(i=q["closest_pair"][0], j=q["closest_pair"][1], pair=name,
                                      gap=q["closest_relative_gap"],
                                      c1=q["abs_cosine_at_closest_pair"][0],
                                      c2=q["abs_cosine_at_closest_pair"][1])
        out["causes"] = texts.CAUSES
    else:
        out.update(per_pair="No pair", isometry=texts.NO_PAIRS, gap="", causes="")
    hc = x["mean_curvature"]
    out["curvature_mesh"] = next(iter(hc))
    out["pair_sentence"] = (texts.PAIR_CORRELATION.format(corr=x["mean_curvature_pair_correlation"])
                            if "mean_curvature_pair_correlation" in x
                            else texts.NO_PAIR_CORRELATION)
    band_mesh, bx = next(iter(x["band_limited"].items()))
    out["band_mesh"] = band_mesh
    err = bx["relative_error"]
    out["errors"] = "; ".join(
        f"{fname}, {CLASS_LABEL[cls]}: "
        + ", ".join(f"k={k[1:]}: {e:.3f}" for k, e in err[f"{cls}_{fname}"].items())
        for cls in x["laplacians"] for fname in ("delta", "distance"))
    dist = err[f"{x['laplacians'][0]}_distance"]
    good = [int(k[1:]) for k, e in dist.items() if e < 0.05]
    out["few"] = f"k = {good[0]}" if good else f"more than {max(int(k[1:]) for k in dist)}"
    out["delta"] = "; ".join(texts.DELTA_ONE.format(
        spike=bx[f"{cls}_MinvL_delta_at_source"], cls=CLASS_LABEL[cls],
        negative=bx[f"{cls}_MinvL_delta_negative_vertices"]) for cls in x["laplacians"])
    out["ring"] = "; ".join(texts.RING_ONE.format(
        value=bx[f"{cls}_minus_r_times_MinvL_distance_near_source"], cls=CLASS_LABEL[cls],
        q1=bx[f"{cls}_minus_r_times_MinvL_distance_quartiles"][0],
        q3=bx[f"{cls}_minus_r_times_MinvL_distance_quartiles"][1]) for cls in x["laplacians"])
    out["shared"] = (texts.SHARED_TRIANGULATION if x.get("uniform_laplacian_identical_within_pairs")
                     else "")
    if "comparison_mesh" in x:
        out["comparison"] = texts.COMPARISON.format(
            mesh=x["comparison_mesh"],
            cosines=", ".join(f"{v:.2f}" for v in x["cotangent_vs_uniform_abs_cosine"]),
            ratios=", ".join(f"{v:.2f}" for v in x["uniform_over_cotangent_eigenvalues"]))
    else:
        out["comparison"] = texts.ONE_CLASS.format(cls=CLASS_LABEL[x["laplacians"][0]])
    return out


def answers(x):
    """The answers of items 2.2–2.5, filled from the numbers."""
    w = lambda name: ["words", name]  # noqa: E731
    cm = w("curvature_mesh")
    hc = ["mean_curvature", x["words"]["curvature_mesh"]]
    return [
        answer("2.2", texts.Q_ZERO, texts.A_ZERO, x, verdict=w("zero_verdict"), zero=w("zero"),
               lam1=w("lam1"), spread=w("spread")),
        answer("2.3", texts.Q_ISOMETRY, texts.A_ISOMETRY, x, per_pair=w("per_pair"),
               verdict=w("isometry"), gap=w("gap"), causes=w("causes")),
        answer("2.4", texts.Q_CURVATURE, texts.A_CURVATURE, x, mesh=cm, median=hc + ["median_abs"],
               p2=hc + ["p2"], p98=hc + ["p98"], positive=hc + ["positive_share"],
               pair_sentence=w("pair_sentence"), uniform_corr=hc + ["uniform_correlation"]),
        answer("2.5", texts.Q_BAND, texts.A_BAND, x, mesh=w("band_mesh"), errors=w("errors"),
               few=w("few")),
        answer("2.5", texts.Q_LAPLACIAN, texts.A_LAPLACIAN, x, delta=w("delta"), ring=w("ring")),
        answer("2.5", texts.Q_DISCRETISATIONS, texts.A_DISCRETISATIONS, x, shared=w("shared"),
               comparison=w("comparison")),
    ]


def rows(x):
    """Table rows: λ0 and λ1 of each mesh, the band-limited errors at each k."""
    out = []
    for key in x["first_eigenpair"]:
        out.append(row("2.2", f"{key.replace('_', ' ')}: λ0", ["first_eigenpair", key, "lambda0"],
                       digits=3))
        out.append(row("2.2", f"{key.replace('_', ' ')}: λ1", ["first_eigenpair", key, "lambda1"],
                       digits=4))
    for mesh, bx in x["band_limited"].items():
        for fkey, errors in bx["relative_error"].items():
            for k in errors:
                out.append(row("2.5", f"{mesh}: {fkey.replace('_', ' ')}, relative error "
                                      f"at k = {k[1:]}",
                               ["band_limited", mesh, "relative_error", fkey, k], digits=3))
    return out


# --------------------------------------------------------------------------- figures
def _figures(part_dir, meshes, pairs, curvature_idx, classes, c, numbers):
    with print_style():
        out = []
        if pairs:
            out += [_eigenfunction_figure(part_dir, meshes, pairs, cls, c) for cls in classes]
            out.append(_correspondence_figure(part_dir, meshes, pairs, classes, c))
        out.append(_curvature_figure(part_dir, meshes, curvature_idx, c))
        for b in c["bands"].values():
            out += _band_figures(part_dir, b, classes, c, numbers)
        return out


def _plot(ax, copy, values, **style):
    """:func:`plot_mesh` of ``values`` on ``copy``, the display copy of a mesh
    (:func:`eikgeo.parts.fps.display_copy`, made once a mesh: a mesh of more than
    ``fps.DISPLAY_FACES`` faces is simplified, smaller ones drawn as they are): matplotlib draws
    and depth-sorts every face (1.31 million faces: 14 s CPU and 0.7 GB a panel)."""
    return plot_mesh(ax, copy.v, copy.f, copy.values(values), **style)


def _eigenfunction_figure(part_dir, meshes, pairs, cls, c):
    """φ0..φ4 (columns) on each mesh of the pairs (rows), full width."""
    unit = value_norm([-1.0, 1.0], symmetric=True)
    spectra, cosines = c["spectra"], c["cosines"]
    rows_ = [i for p in pairs for i in p]
    fig, axes = mesh_figure(len(rows_), N_SHOWN, aspect=1.5,
                            margins=Margins(left=0.22, right=0.8, top=0.17, row_gap=0.3))
    for r, i in enumerate(rows_):
        m = meshes[i]
        evals, evecs = spectra[m.name, cls, "pair"]
        partner = next(p for p in pairs if i in p)
        # the second of a pair is turned onto the first (a pose may face elsewhere, as
        # tr_reg_058 does): one rigid rotation through the correspondence
        shown = m.v if i == partner[0] else aligned_for_display(m.v, meshes[partner[0]].v)
        copy = display_copy(shown, m.f)
        for j in range(N_SHOWN):
            phi = evecs[:, j] / np.abs(evecs[:, j]).max()
            title = f"φ{j}: λ = {evals[j]:.3g}"
            if i == partner[1]:
                title += f"\ncos = {cosines[partner[0], partner[1], cls][j, j]:+.2f}"
            mappable = _plot(axes[r, j], copy, phi, cmap="RdBu_r", norm=unit, up=m.up,
                             title=title)
        row_label(fig, axes[r], m.name)
    colorbar(fig, mappable, axes, label="φ / max|φ| (signs as computed)", shrink=0.4)
    return (save_figure(fig, part_dir / f"eigenfunctions_{cls}.png", bbox_inches=None).name,
            texts.CAPTION_EIGENFUNCTIONS.format(
                cls=CLASS_LABEL[cls],
                pairs=" on " + ", ".join(f"{meshes[a].name}/{meshes[b].name}" for a, b in pairs)))


def _correspondence_figure(part_dir, meshes, pairs, classes, c):
    """The cosine matrix of every (Laplacian, pair), up to four in a row, full width."""
    cosines = c["cosines"]
    panels = [(cls, a, b) for cls in classes for a, b in pairs]
    n_cols = min(len(panels), 4)
    n_rows = -(-len(panels) // n_cols)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(FULL_WIDTH_IN, 2.05 * n_rows + 0.2),
                             squeeze=False, layout="constrained")
    for ax, (cls, a, b) in zip(axes.ravel(), panels):
        im = ax.imshow(cosines[a, b, cls], cmap="RdBu_r", vmin=-1, vmax=1)
        ax.set_title(f"{CLASS_LABEL[cls]}\n{meshes[a].name} vs\n{meshes[b].name}")  # no overlap
        ax.set_xlabel(f"j ({meshes[b].name})")
        ax.set_ylabel(f"i ({meshes[a].name})")
        ax.set_xticks(range(0, N_COMPARED, 3))
        ax.set_yticks(range(0, N_COMPARED, 3))
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    fig.colorbar(im, ax=axes, shrink=0.8, label=r"$\cos(\varphi_i, \varphi_j)$, mean M")
    return (save_figure(fig, part_dir / "eigenfunction_correspondence.png",
                        bbox_inches=None).name,
            texts.CAPTION_CORRESPONDENCE.format(k=N_COMPARED))


def _curvature_figure(part_dir, meshes, curvature_idx, c):
    """Signed mean curvature: one row per Laplacian, one column per mesh, each panel with its
    colour bar, full width."""
    shown_classes = CLASSES  # the uniform row is the contrast the assignment's discussion needs
    fig, axes = mesh_figure(len(shown_classes), len(curvature_idx), aspect=1.5,
                            margins=Margins(left=0.22, right=0.72, top=0.17, row_gap=0.05,
                                            col_gap=0.72))
    column_titles(axes[0], [meshes[i].name for i in curvature_idx])
    scales = []
    for col, i in enumerate(curvature_idx):
        m = meshes[i]
        copy = display_copy(m.v, m.f)
        for r, cls in enumerate(shown_classes):
            h = c["curvature"][i][cls]
            clip = float(np.percentile(np.abs(h), CURVATURE_PERCENTILE))
            linear = max(float(np.median(np.abs(h))), 1e-12 * clip, 1e-300)
            if r == 0:
                scales.append(f"{linear:.3g} / {clip:.3g}")
            # symmetric about 0; linear up to the median |H|, logarithmic beyond: thin parts
            # (fingers) have H tens of times the trunk's, and a linear scale shows only them
            norm = colors.SymLogNorm(linthresh=linear, linscale=1.0, vmin=-clip, vmax=clip, base=10)
            mappable = _plot(axes[r, col], copy, h, cmap="RdBu_r", norm=norm, up=m.up)
            bar = colorbar(fig, mappable, axes[r, col], label="signed H", shrink=0.6)
            # the symmetric-log bar's own ticks crowd about 0: ±median, ±percentile and 0
            bar.set_ticks([-clip, -linear, 0.0, linear, clip],
                          labels=[f"{t:.3g}".replace("-", "−")
                                  for t in (-clip, -linear, 0.0, linear, clip)])
    for r, cls in enumerate(shown_classes):
        row_label(fig, axes[r], CLASS_LABEL[cls])
    return (save_figure(fig, part_dir / "mean_curvature.png", bbox_inches=None).name,
            texts.CAPTION_CURVATURE.format(
                uniform=" (top) and the same formula with the uniform Laplacian (bottom)",
                pct=CURVATURE_PERCENTILE, scales=", ".join(scales)))


def _band_figures(part_dir, b, classes, c, numbers):
    """The band-limited approximations of one mesh (full width) and their errors (half)."""
    out = []
    unit = value_norm([-1.0, 1.0], symmetric=True)
    label = {"delta": "δ", "distance": "r"}
    m, band, functions, source = b["mesh"], b["band"], b["functions"], b["source"]
    v, f = m.v, m.f
    copy = display_copy(v, f)
    ks = sorted(next(iter(band.values()))[0])
    rows_ = [(cls, fname) for cls in classes for fname in functions]
    fig, axes = mesh_figure(len(rows_), len(ks) + 2, aspect=1.6,
                            margins=Margins(left=0.78, right=0.7, top=0.17, row_gap=0.05))
    column_titles(axes[0], ["f"] + [f"k = {k}" for k in ks] + ["M⁻¹Lf"])
    for r, (cls, fname) in enumerate(rows_):
        approx, lap = band[cls, fname]
        panels = [functions[fname]] + [approx[k] for k in ks] + [lap]
        for col, values in enumerate(panels):
            signed = fname == "delta" or col == len(panels) - 1
            scale = np.abs(values).max() if signed else 1.0
            shown = values / scale if signed else values
            norm = unit if signed else value_norm(functions[fname])
            if col == len(panels) - 1:
                # M⁻¹Lf spikes at the source: scale by the values away from it, clip the spike
                away = np.ones(len(values), dtype=bool)
                away[source] = False
                if fname == "distance":
                    away &= functions["distance"] > 3 * np.median(meshgeo.edge_lengths(v, f))
                clip = np.percentile(np.abs(values[away]), 75.0 if fname == "distance" else 100.0)
                shown = np.clip(values / max(clip, 1e-300), -1, 1)
            mappable = _plot(axes[r, col], copy, shown, cmap="RdBu_r" if signed else "viridis",
                             norm=norm, up=m.up)
            if fname == "delta" and col == len(panels) - 1:
                # nonzero only on the source's one-ring: draw those vertices large, in their colour
                support = np.flatnonzero(values)
                plot_points(axes[r, col], v[support], up=m.up, size=14,
                            color=plt.get_cmap("RdBu_r")(unit(shown[support])))
            else:
                plot_points(axes[r, col], v[[source]], up=m.up, size=8, color="#ffd700")
            if col == 0:
                colorbar(fig, mappable, axes[r, 0], label="δ / max" if signed else "r",
                         shrink=0.6, side="left", ticks=[-1, 0, 1] if signed else None)
        colorbar(fig, mappable, axes[r, -1], label="clipped", shrink=0.6, ticks=[-1, 0, 1])
        row_label(fig, axes[r], f"{CLASS_LABEL[cls]}, {label[fname]}")
    stem = "band_limited" if len(c["bands"]) == 1 else f"band_limited_{m.name}"
    out.append((save_figure(fig, output_file(part_dir, stem, ".png"), bbox_inches=None).name,
                texts.CAPTION_BAND))

    # colour: the function; line and marker: the Laplacian, so that curves that coincide (δ with
    # either Laplacian at small k) both stay visible: a dashed line with hollow squares over a
    # solid one with dots
    errors = numbers["band_limited"][m.name]["relative_error"]
    fig, ax = plt.subplots(figsize=(HALF_WIDTH_IN, 2.6), layout="constrained")
    colour = {"delta": "#1f77b4", "distance": "#d62728"}
    style = {"half_cotangent": dict(ls="-", marker="o", ms=3.5, lw=1.2),
             "uniform": dict(ls=(0, (4, 2)), marker="s", ms=6.5, mfc="none", mew=1.0, lw=1.2)}
    for key, values in errors.items():
        cls, fname = key.rsplit("_", 1)
        kk = [int(k[1:]) for k in values]
        ax.plot(kk, list(values.values()), color=colour[fname], **style[cls],
                label=f"{label[fname]}, {CLASS_LABEL[cls]}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(kk, labels=[str(k) for k in kk])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xlabel("number of eigenfunctions k")
    ax.set_ylabel(r"$\Vert f - \hat{f}\Vert_M \,/\, \Vert f\Vert_M$")
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(loc="outside lower center", ncols=2, frameon=False)
    stem = "band_limited_error" if len(c["bands"]) == 1 else f"band_limited_error_{m.name}"
    out.append((save_figure(fig, output_file(part_dir, stem, ".png"), bbox_inches=None).name,
                texts.CAPTION_BAND_ERROR))
    return out
