"""Part 7 — non-rigid shape classification with ShapeDNA, GPS, HKS and mean curvature.

Each mesh's cotangent spectrum is computed once, up to ``k = 1000`` (``spectral.laplacian_spectrum``,
certified slicing), in worker processes with one BLAS thread each; the descriptors for
``k = 50, 200, 1000`` are taken from prefixes of it, and only the descriptors are cached per
mesh (``cache_dir/classify``), so a second run reads 100 small files.

Shape-level vectors (FAUST's 1:1 correspondence makes vertex-wise comparison meaningful):

- ShapeDNA: ``area · λ_1 … λ_{k−1}`` (scale-normalised eigenvalues), a vector of ``k − 1``.
- GPS: the per-vertex signature ``φ_j / √λ_j`` (``j = 1 … k−1``) at 300 common vertices (farthest
  point samples of the first mesh, carried to every mesh by the correspondence), concatenated.
  Also a sign-aligned variant: each eigenfunction's sign flipped to agree with the first mesh's on
  those vertices — it shows how much of GPS's failure is the sign ambiguity alone.
- HKS: the per-vertex ``Σ_j exp(−λ_j t) φ_j²`` at 10 times ``expspace(t_min, t_max)`` at every
  vertex, concatenated. ``t_min = 4 ln 10 / λ_{k−1}`` and ``t_max = 4 ln 10 / λ_1`` of the first
  mesh (Sun et al.: below ``t_min`` the truncated sum is inaccurate, beyond ``t_max`` the signature
  is nearly constant), so the range depends on ``k``.
- Mean curvature: the per-vertex signed ``H`` concatenated.

Distances are Euclidean (L2) between those vectors; each distance matrix is embedded in R² by
classical MDS; leave-one-out nearest-neighbour accuracy for subject and pose scores them.

The worker processes are started with ``spawn`` (no fork of a process whose BLAS or numba threads
are running), so a script calling :func:`run` with ``jobs > 1`` needs the usual
``if __name__ == "__main__":`` guard; the ``eikgeo`` command has it.
"""

import os
import time
from pathlib import Path

import numpy as np

from eikgeo import _mesh_cache
from eikgeo._io import part_result
from eikgeo.datasets import shape_collection

PART = "classify"
TITLE = "Shape classification: ShapeDNA, GPS, HKS and mean curvature"
KS = (50, 200, 1000)
QUICK_KS = (10, 20, 50)
N_TIMES = 10
GPS_SAMPLES = 300
QUICK_GPS_SAMPLES = 60
#: Eigenvectors kept per mesh (at every vertex) to study signs and order across meshes.
N_TRACKED = 10
#: Version of the per-mesh bundle, part of its cache key.
BUNDLE_VERSION = 1
#: Version of the figures (bump when the plotting changes, to refresh cached figures).
FIGURE_VERSION = 2
#: HKS time ranges compared at the largest k (factors on Sun et al.'s range [t_min, t_max]).
HKS_RANGES = {"sun": (1.0, 1.0), "early": (1.0, 0.01), "late": (100.0, 10.0)}
LN10x4 = 4.0 * np.log(10.0)


def hks_times(evals, k, factors=(1.0, 1.0)):
    """``expspace(a · 4 ln10 / λ_{k−1}, b · 4 ln10 / λ_1, 10)`` for the first ``k`` eigenvalues."""
    import spectral

    t_min = factors[0] * LN10x4 / evals[k - 1]
    t_max = factors[1] * LN10x4 / evals[1]
    if t_min >= t_max:
        t_max = t_min * 10.0
    return spectral.expspace(t_min, t_max, N_TIMES)


# --------------------------------------------------------------------------- per-mesh work
def mesh_bundle(v, f, *, k_max, ks, gps_vertices, times, workers=1):
    """Spectrum up to ``k_max`` and every descriptor derived from it, for one mesh.

    ``times`` maps ``'k<k>'`` and ``'range_<name>'`` to HKS times, or is ``None`` (the reference
    mesh: its own eigenvalues set the times, returned as ``times_*`` arrays).
    """
    import spectral

    clock, cpu = time.perf_counter(), time.process_time()
    method = "slicing" if len(v) >= 700 else "auto"  # slicing beats dense LAPACK from ~700 vertices
    evals, evecs = spectral.laplacian_spectrum(v, f, k_max, "half_cotangent", method=method,
                                               workers=workers)
    spectrum_seconds = time.perf_counter() - clock
    spectrum_cpu = time.process_time() - cpu
    mass = spectral.barycenter_vertex_mass_matrix(v, f).diagonal()
    area = float(mass.sum())
    out = {"evals": evals, "area": np.float64(area)}
    if times is None:
        times = {f"k{k}": hks_times(evals, k) for k in ks}
        times.update({f"range_{name}": hks_times(evals, k_max, fac) for name, fac in HKS_RANGES.items()})
        out.update({f"times_{key}": t for key, t in times.items()})
    for k in ks:
        out[f"hks_k{k}"] = spectral.heat_kernel_signature(evals[:k], evecs[:, :k], times[f"k{k}"]).astype(np.float32)
    for name in HKS_RANGES:
        out[f"hks_range_{name}"] = spectral.heat_kernel_signature(evals, evecs, times[f"range_{name}"]).astype(np.float32)
    out["gps"] = spectral.global_point_signature(evals, evecs)[gps_vertices].astype(np.float32)
    out["phi"] = evecs[:, :N_TRACKED].astype(np.float32)
    out["mass"] = mass.astype(np.float32)
    out["mean_curvature"] = spectral.mean_curvature(v, f).astype(np.float32)
    # wall and CPU seconds of the solve, wall seconds of the whole bundle (CPU time of this
    # process: on a loaded machine it is the better estimate of the quiet-machine cost)
    out["seconds"] = np.array([spectrum_seconds, time.perf_counter() - clock, spectrum_cpu])
    return out


def _worker_init():
    """Cap every thread pool of a worker process at one thread (the pool uses the cores)."""
    from threadpoolctl import threadpool_limits

    global _LIMITS
    _LIMITS = threadpool_limits(1)
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # pragma: no cover - numba missing or already fixed
        pass


def _task(args):
    """Worker entry: load one mesh, compute its bundle, cache it; return ``(index, bundle)``."""
    index, source, cache_dir, name, key, params, workers = args
    from eikgeo._io import cached_arrays

    def compute():
        if source[0] == "file":
            from eikgeo.datasets import load_mesh_file

            v, f, _ = load_mesh_file(source[1], "FAUST mesh")
        else:
            v, f = source[1], source[2]
        return mesh_bundle(v, f, workers=workers, **params)

    return index, cached_arrays(cache_dir, name, key, compute)


def _bundle_key(collection, i, params):
    from eikgeo._io import cache_key

    times = params["times"]
    return cache_key(mesh=collection.keys[i], k_max=params["k_max"], ks=list(params["ks"]),
                     gps=hash_array(params["gps_vertices"]), version=BUNDLE_VERSION,
                     times=None if times is None else {k: [float(x) for x in t] for k, t in times.items()})


def hash_array(a):
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]


def compute_bundles(collection, *, k_max, ks, cache_dir, jobs, progress, gps_count, in_process=False):
    """Bundles of every mesh (index order) and the reference information."""
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing

    from tqdm.auto import tqdm

    from eikgeo._io import cache_key, cached_arrays

    bundle_dir = None if cache_dir is None else Path(cache_dir) / "classify"
    reference = 0
    ref_v, ref_f = collection.load(reference)
    k_max = min(k_max, len(ref_v) - 1)

    def fps():
        import fmm

        return {"points": fmm.farthest_point_sampling(ref_v, ref_f, gps_count, first=0)}

    gps_vertices = cached_arrays(bundle_dir, "gps-vertices",
                                 cache_key(mesh=collection.keys[reference], n=gps_count), fps)["points"]
    params = {"k_max": k_max, "ks": tuple(ks), "gps_vertices": gps_vertices, "times": None}
    bundles = [None] * len(collection)

    def source(i):
        if collection.paths:
            return ("file", collection.paths[i])
        v, f = collection.load(i)
        return ("arrays", v, f)

    clock = time.perf_counter()
    cores = max(1, min(int(jobs or os.cpu_count() or 1), 2))
    _, bundles[reference] = _task((reference, ("arrays", ref_v, ref_f), bundle_dir, "bundle",
                                   _bundle_key(collection, reference, params), params, cores))
    times = {k[6:]: bundles[reference][k] for k in bundles[reference] if k.startswith("times_")}
    params = dict(params, times=times)
    rest = [i for i in range(len(collection)) if i != reference]
    bar = tqdm(total=len(collection), initial=1, desc="classify: spectra", disable=not progress,
               leave=False)
    tasks = [(i, source(i), bundle_dir, "bundle", _bundle_key(collection, i, params), params, 1)
             for i in rest]
    workers = 1 if in_process else max(1, min(cores, len(tasks)))
    if workers == 1:  # here, one mesh at a time, each solve on up to two threads
        tasks = [t[:-1] + (cores,) for t in tasks]
        for task in tasks:
            i, b = _task(task)
            bundles[i] = b
            bar.update()
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init) as pool:
            for i, b in pool.map(_task, tasks, chunksize=1):
                bundles[i] = b
                bar.update()
    bar.close()
    wall = time.perf_counter() - clock
    return bundles, {"reference": reference, "gps_vertices": gps_vertices, "times": times,
                     "k_max": k_max, "workers": workers, "wall_seconds": wall}


# --------------------------------------------------------------------------- descriptors → distances
def pairwise_distances(X):
    """Euclidean distance matrix of the rows of ``X`` (n, d), through the float64 Gram matrix.

    ``‖a − b‖² = ‖a‖² + ‖b‖² − 2⟨a, b⟩``; the cancellation costs about ``1e-16 ‖a‖²`` in the
    squared distance, far below the distances between different shapes here.
    """
    X = np.asarray(X, dtype=np.float64).reshape(len(X), -1)
    return _gram_to_distances(X @ X.T)


def _gram_to_distances(G):
    sq = np.diag(G)
    D2 = np.maximum(sq[:, None] + sq[None, :] - 2.0 * G, 0.0)
    np.fill_diagonal(D2, 0.0)
    return np.sqrt(D2)


def prefix_distances(blocks, ks):
    """Distances of ``blocks[:, :, :k − 1]`` flattened, for every ``k`` in ``ks``, in one pass.

    ``blocks`` is ``(n_shapes, m, K)``; the Gram matrix of the first ``j`` columns is the sum of
    the per-column Gram matrices, so all prefixes cost one sweep over the columns.
    """
    blocks = np.asarray(blocks)
    n, _, width = blocks.shape
    G = np.zeros((n, n))
    out, start = {}, 0
    for k in sorted(ks):
        stop = min(k - 1, width)
        chunk = blocks[:, :, start:stop].astype(np.float64)
        G += np.einsum("amj,bmj->ab", chunk, chunk, optimize=True)
        out[k] = _gram_to_distances(G.copy())
        start = stop
    return out


def loo_nearest_neighbour_accuracy(D, labels):
    """Share of shapes whose nearest other shape (in ``D``) has the same label."""
    D = np.array(D, dtype=np.float64)
    np.fill_diagonal(D, np.inf)
    nearest = np.argmin(D, axis=1)
    return float(np.mean(np.asarray(labels)[nearest] == np.asarray(labels)))


def sign_aligned(gps, reference):
    """GPS columns flipped to agree in sign with ``reference``'s on the same vertices."""
    signs = np.sign(np.einsum("ij,ij->j", gps.astype(np.float64), reference.astype(np.float64)))
    signs[signs == 0] = 1.0
    return gps * signs.astype(gps.dtype)


def descriptor_distances(bundles, ks, k_max):
    """``{(descriptor, k): (n_shapes, n_shapes) L2 distance matrix}`` for every descriptor and k."""
    ks = [k for k in ks if k <= k_max]
    out = {}
    for k in ks:
        out["ShapeDNA", k] = pairwise_distances([b["area"] * b["evals"][1:k] for b in bundles])
        out["HKS", k] = pairwise_distances([b[f"hks_k{k}"] for b in bundles])
    gps = np.array([b["gps"] for b in bundles])  # (n_shapes, m, K − 1)
    aligned = np.array([sign_aligned(g, gps[0]) for g in gps])
    for name, blocks in (("GPS", gps), ("GPS sign-aligned", aligned)):
        for k, D in prefix_distances(blocks, ks).items():
            out[name, k] = D
    order = ["ShapeDNA", "GPS", "GPS sign-aligned", "HKS"]
    out = {key: out[key] for key in sorted(out, key=lambda key: (key[1], order.index(key[0])))}
    out["mean curvature", None] = pairwise_distances([b["mean_curvature"] for b in bundles])
    return out


def sign_order_statistics(bundles, subjects):
    """How eigenvectors of each mesh match the reference's (mesh 0) through the correspondence."""
    ref = bundles[0]["phi"].astype(np.float64)
    same, other = [], []
    for i, b in enumerate(bundles[1:], start=1):
        phi = b["phi"].astype(np.float64)
        mass = 0.5 * (bundles[0]["mass"].astype(np.float64) + b["mass"].astype(np.float64))
        gram = ref.T @ (mass[:, None] * phi)
        norms = np.outer(np.sqrt(np.einsum("ij,i,ij->j", ref, mass, ref)),
                         np.sqrt(np.einsum("ij,i,ij->j", phi, mass, phi)))
        C = gram / norms
        diag = np.diag(C)[1:]
        best = np.argmax(np.abs(C), axis=1)[1:]
        row = {"flips": int(np.sum(diag < -0.5)), "swaps": int(np.sum(best != np.arange(1, len(C)))),
               "abs_diag": float(np.mean(np.abs(diag)))}
        (same if subjects[i] == subjects[0] else other).append(row)

    def summary(rows):
        if not rows:
            return {}
        return {"meshes": len(rows), "mean_sign_flips": float(np.mean([r["flips"] for r in rows])),
                "mean_order_swaps": float(np.mean([r["swaps"] for r in rows])),
                "mean_abs_cosine": float(np.mean([r["abs_diag"] for r in rows]))}

    return {"same_subject_as_reference": summary(same), "other_subjects": summary(other),
            "tracked_eigenfunctions": int(ref.shape[1] - 1)}


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, assets=None, faust=None, jobs=None):
    """Descriptors of every mesh, distance matrices, MDS plots and nearest-neighbour accuracy."""
    import meshgeo

    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    collection = shape_collection(faust, quick=quick)
    ks = QUICK_KS if quick else KS
    bundles, info = compute_bundles(collection, k_max=max(ks), ks=ks, cache_dir=cache_dir,
                                    jobs=jobs, progress=progress,
                                    gps_count=QUICK_GPS_SAMPLES if quick else GPS_SAMPLES,
                                    in_process=quick)
    subjects, poses = collection.subjects, collection.poses
    clock = time.perf_counter()
    distances = descriptor_distances(bundles, ks, info["k_max"])
    accuracy = {}
    for (name, k), D in distances.items():
        label = name if k is None else f"{name} k={k}"
        accuracy[label] = {"subject": loo_nearest_neighbour_accuracy(D, subjects),
                           "pose": loo_nearest_neighbour_accuracy(D, poses)}
    hks_ranges = {}
    k_max = info["k_max"]
    iu = np.triu_indices(len(collection), 1)
    stability = {}
    for (name, k), D in distances.items():
        if k is not None and k != k_max and (name, k_max) in distances:
            stability[f"{name} k={k}"] = float(np.corrcoef(D[iu], distances[name, k_max][iu])[0, 1])
    for name in HKS_RANGES:
        D = pairwise_distances([b[f"hks_range_{name}"] for b in bundles])
        t = info["times"][f"range_{name}"]
        hks_ranges[name] = {"t_min": float(t[0]), "t_max": float(t[-1]),
                            "subject": loo_nearest_neighbour_accuracy(D, subjects),
                            "pose": loo_nearest_neighbour_accuracy(D, poses)}
    embeddings = {}
    for key, D in distances.items():
        if np.ptp(D) > 0:
            embeddings[key] = meshgeo.classical_mds(D, 2)
    analysis_seconds = time.perf_counter() - clock
    spectrum_seconds = np.array([b["seconds"][0] for b in bundles])
    spectrum_cpu = np.array([b["seconds"][-1] for b in bundles])
    numbers = {
        "meshes": len(collection),
        "classes": int(max(len(np.unique(subjects)), len(np.unique(poses)))),
        "vertices": int(len(bundles[0]["mass"])),
        "ks": [k for k in ks if k <= k_max],
        "laplacian": "half_cotangent, barycentric mass",
        "gps_sample_vertices": int(len(info["gps_vertices"])),
        "hks_times": {key: [float(x) for x in t] for key, t in info["times"].items() if key.startswith("k")},
        "hks_time_ranges_at_kmax": hks_ranges,
        "accuracy": accuracy,
        "distance_correlation_with_kmax": stability,
        "sign_and_order": sign_order_statistics(bundles, subjects),
        "spectrum_seconds_per_mesh_median": float(np.median(spectrum_seconds)),
        "spectrum_seconds_per_mesh_max": float(np.max(spectrum_seconds)),
        "spectrum_cpu_seconds_per_mesh_median": float(np.median(spectrum_cpu)),
        "descriptor_wall_seconds": round(info["wall_seconds"], 3),
        "analysis_seconds": round(analysis_seconds, 3),
        "workers": info["workers"],
    }
    if faust is None:
        numbers["geodesic_distortion"] = family_distortion(collection, cache_dir, jobs)
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, collection.description, FIGURE_VERSION)
    figures = _mesh_cache.cached_figures(
        cache_dir, part_dir, key,
        lambda: _figures(part_dir, collection, bundles, info, embeddings, distances, accuracy))
    numbers["figures_seconds"] = round(time.perf_counter() - clock, 3)
    return part_result(PART, TITLE, figures, numbers, _answers(numbers),
                       collection.description)


def family_distortion(collection, cache_dir, jobs, n_sources=40):
    """Within- vs between-subject geodesic distortion of the built-in family (cached)."""
    from eikgeo._io import cache_key, cached_arrays
    from eikgeo.shape_family import geodesic_distortion

    def compute():
        import fmm

        v0, _ = collection.load(0)
        sources = np.linspace(0, len(v0) - 1, n_sources).astype(np.int64)
        d = np.array([fmm.geodesic_matrix(*collection.load(i), sources, n_jobs=jobs)
                      for i in range(len(collection))], dtype=np.float32)
        return {"d": d}

    directory = None if cache_dir is None else Path(cache_dir) / "classify"
    d = cached_arrays(directory, "family-geodesics", cache_key(keys=list(collection.keys), n=n_sources),
                      compute)["d"]
    out = geodesic_distortion(d, collection.subjects, collection.poses)
    out["sources"] = n_sources
    return out


# --------------------------------------------------------------------------- answers
def _best(accuracy, what, prefix=None):
    items = [(k, v[what]) for k, v in accuracy.items() if prefix is None or k.startswith(prefix)]
    return max(items, key=lambda kv: kv[1])


def _answers(x):
    acc = x["accuracy"]
    table = "; ".join(f"{name}: subject {100 * a['subject']:.0f}%, pose {100 * a['pose']:.0f}%"
                      for name, a in acc.items())
    best_subject = _best(acc, "subject")
    best_pose = _best(acc, "pose")
    intrinsic = [a for name, a in acc.items() if name.startswith(("ShapeDNA", "HKS"))]
    intrinsic_pose = max(a["pose"] for a in intrinsic)
    intrinsic_subject = max(a["subject"] for a in intrinsic)
    gps = [a for name, a in acc.items() if name.startswith("GPS k")]
    gpsa = [a for name, a in acc.items() if name.startswith("GPS sign-aligned")]
    gps_pose, gps_subject = max(a["pose"] for a in gps), max(a["subject"] for a in gps)
    gpsa_pose, gpsa_subject = max(a["pose"] for a in gpsa), max(a["subject"] for a in gpsa)
    if gpsa_subject > gps_subject:
        gps_verdict = ("the sign ambiguity alone costs GPS that much subject accuracy; what it keeps "
                       "of pose is the eigenvectors' order and mixing, which depend on the pose, "
                       "rather than geometry the pose would change.")
    else:
        gps_verdict = ("sign alignment does not help here, so GPS's errors come from order swaps and "
                       "mixing of near-degenerate eigenfunctions rather than from signs.")
    ks = x["ks"]
    bandwidth = []
    for name in ("ShapeDNA", "GPS", "HKS"):
        row = ", ".join(f"k={k}: {100 * acc[f'{name} k={k}']['subject']:.0f}/{100 * acc[f'{name} k={k}']['pose']:.0f}%"
                        for k in ks if f"{name} k={k}" in acc)
        bandwidth.append(f"{name} (subject/pose) {row}")
    so = x["sign_and_order"]
    same, other = so["same_subject_as_reference"], so["other_subjects"]
    chance = 1.0 / x["classes"]
    r = x["hks_time_ranges_at_kmax"]
    hk = x["hks_times"]
    kmax = ks[-1]
    distortion = ""
    if "geodesic_distortion" in x:
        g = x["geodesic_distortion"]
        distortion = (f" On this built-in family the poses of a subject change geodesic distances by "
                      f"{100 * g['within_subject']:.1f}% on average (at most {100 * g['within_subject_max']:.1f}%), "
                      f"different subjects in one pose by {100 * g['between_subjects']:.1f}% (at least "
                      f"{100 * g['between_subjects_min']:.1f}%).")
    return [
        {"question": "Leave-one-out nearest-neighbour accuracy per descriptor and k",
         "answer": table + f". Chance is about {100 * chance:.0f}% for either label."},
        {"question": "Which descriptor is most useful for shape (subject) classification, which for pose?",
         "answer": (f"Subject: {best_subject[0]} ({100 * best_subject[1]:.0f}%). Pose: {best_pose[0]} "
                    f"({100 * best_pose[1]:.0f}%), against a chance level of {100 * chance:.0f}%. "
                    f"ShapeDNA and HKS, functions of the Laplace–Beltrami spectrum that an isometry "
                    f"leaves unchanged (HKS through squares of eigenfunctions, blind to their signs), "
                    f"reach at most {100 * intrinsic_pose:.0f}% on pose and "
                    f"{100 * intrinsic_subject:.0f}% on subject: they describe the body, not its "
                    f"posture. Mean curvature is extrinsic — it changes where the body bends — and "
                    f"scores {100 * acc['mean curvature']['subject']:.0f}% on subject, "
                    f"{100 * acc['mean curvature']['pose']:.0f}% on pose: per-vertex curvature is "
                    f"dominated by the body's own thickness and shape, the bends touch few vertices. "
                    f"Plain GPS reaches {100 * gps_pose:.0f}% on pose and {100 * gps_subject:.0f}% on "
                    f"subject; aligning its eigenvector signs to the first mesh gives "
                    f"{100 * gpsa_pose:.0f}% and {100 * gpsa_subject:.0f}%: {gps_verdict}{distortion}")},
        {"question": "What is the effect of the bandwidth k?",
         "answer": ("; ".join(bandwidth) + ". Correlation of each distance matrix with the one at "
                    f"k = {ks[-1]}: " + ", ".join(f"{name} {c:.3f}" for name, c in
                                                 x["distance_correlation_with_kmax"].items())
                    + ". Larger k adds finer geometric detail (higher eigenvalues, shorter HKS "
                    "times) but also more of the spectrum that is sensitive to the triangulation "
                    "and to non-isometric deformation, and — for GPS — more eigenvectors with "
                    "unstable signs and order. ShapeDNA's distance is dominated by its largest "
                    "entries (λ grows about linearly with the index), so its high end weighs most; "
                    "GPS damps high frequencies by 1/√λ, so its distances are set by the first "
                    "eigenfunctions.")},
        {"question": "HKS: which time range, and why is small t local and large t global?",
         "answer": (f"Per k the times are expspace(4 ln10/λ_(k−1), 4 ln10/λ_1, 10) of the first mesh "
                    f"(k={kmax}: {hk[f'k{kmax}'][0]:.3g} … {hk[f'k{kmax}'][-1]:.3g}). Alternatives at "
                    f"k={kmax}: early range {r['early']['t_min']:.3g}–{r['early']['t_max']:.3g} gives "
                    f"subject/pose {100 * r['early']['subject']:.0f}/{100 * r['early']['pose']:.0f}%, "
                    f"the standard range {100 * r['sun']['subject']:.0f}/{100 * r['sun']['pose']:.0f}%, "
                    f"late range {r['late']['t_min']:.3g}–{r['late']['t_max']:.3g} "
                    f"{100 * r['late']['subject']:.0f}/{100 * r['late']['pose']:.0f}%. HKS(x, t) is the "
                    f"heat remaining at x after time t from a unit of heat put at x; heat spreads a "
                    f"distance ~√t, so for small t it only feels a neighbourhood of x (HKS ≈ "
                    f"1/(4πt) + K(x)/(12π) + …, the Gaussian curvature) — a local descriptor — while "
                    f"for large t it has explored the whole shape and is dominated by the first "
                    f"eigenfunctions (global), tending to 1/area for t → ∞. Below t_min the "
                    f"truncated sum misses the eigenvalues it would need; beyond t_max every vertex "
                    f"has the same value.")},
        {"question": "Problems: eigenvector signs and ordering",
         "answer": (f"Compared vertex by vertex with the first mesh through the correspondence, its "
                    f"first {so['tracked_eigenfunctions']} non-constant eigenfunctions on the other "
                    f"poses of the same subject show on average {same.get('mean_sign_flips', 0):.1f} sign "
                    f"flips and {same.get('mean_order_swaps', 0):.1f} order swaps (mean |cos| "
                    f"{same.get('mean_abs_cosine', float('nan')):.2f}); on other subjects "
                    f"{other.get('mean_sign_flips', 0):.1f} flips and {other.get('mean_order_swaps', 0):.1f} "
                    f"swaps (mean |cos| {other.get('mean_abs_cosine', float('nan')):.2f}). GPS uses "
                    f"the eigenvectors themselves, so each flip negates a coordinate and each swap "
                    f"exchanges two: the concatenated GPS vectors of isometric shapes end up far apart. "
                    f"Aligning signs to the first mesh (GPS sign-aligned) removes the first problem "
                    f"only; order swaps between nearly equal eigenvalues (and rotations within "
                    f"repeated ones) remain. ShapeDNA (eigenvalues only) and HKS (squares, summed over "
                    f"all eigenvectors) are immune to both. Without FAUST's correspondence GPS would "
                    f"have to be compared through distributions (e.g. histograms of GPS distances), "
                    f"and per-vertex HKS and curvature too.")},
    ]


# --------------------------------------------------------------------------- figures
def _figures(part_dir, collection, bundles, info, embeddings, distances, accuracy):
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from eikgeo._io import save_figure
    from eikgeo._mesh_plotting import colorbar, mesh_figure, plot_mesh, value_norm

    out = []
    subjects, poses = collection.subjects, collection.poses
    names = sorted({name for name, _ in embeddings}, key=["ShapeDNA", "GPS", "GPS sign-aligned", "HKS",
                                                          "mean curvature"].index)
    for name in names:
        keys = [key for key in embeddings if key[0] == name]
        fig, axes = plt.subplots(len(keys), 2, figsize=(8.0, 3.4 * len(keys)), squeeze=False)
        for r, key in enumerate(keys):
            X = embeddings[key]
            label = name if key[1] is None else f"{name} k={key[1]}"
            for c, (labels, what) in enumerate(((subjects, "subject"), (poses, "pose"))):
                ax = axes[r, c]
                n_labels = int(labels.max()) + 1
                sc = ax.scatter(X[:, 0], X[:, 1], c=labels, cmap="tab10", vmin=-0.5, vmax=9.5,
                                s=22, edgecolors="black", linewidths=0.3)
                ax.set_title(f"{label}: coloured by {what} (1-NN {100 * accuracy[label][what]:.0f}%)",
                             fontsize=8)
                ax.set_xlabel("MDS axis 1")
                ax.set_ylabel("MDS axis 2")
                ax.set_aspect("equal", adjustable="datalim")
                bar = fig.colorbar(sc, ax=ax, ticks=range(n_labels), fraction=0.046,
                                   boundaries=np.arange(n_labels + 1) - 0.5)
                bar.set_label(f"{what} id", fontsize=8)
                bar.ax.tick_params(labelsize=7)
        fig.tight_layout()
        slug = name.lower().replace(" ", "_").replace("-", "_")
        out.append((save_figure(fig, part_dir / f"mds_{slug}.png").name,
                    f"{name}: the pairwise L2 distance matrix of the {len(bundles)} shapes embedded in "
                    f"R² by classical MDS, coloured by subject (left) and by pose (right)"
                    + ("" if name == "mean curvature" else ", one row per bandwidth k") + "."))

    keys = [key for key in distances if key[1] in (None, info["k_max"]) and key[0] != "GPS sign-aligned"]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.3 * len(keys), 3.3), squeeze=False)
    for ax, key in zip(axes[0], keys):
        im = ax.imshow(distances[key], cmap="viridis")
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.set_title(key[0] if key[1] is None else f"{key[0]} k={key[1]}", fontsize=8)
        ax.set_xlabel("shape index (subject-major)")
        ax.set_ylabel("shape index")
        fig.colorbar(im, ax=ax, fraction=0.046).ax.tick_params(labelsize=7)
    fig.tight_layout()
    out.append((save_figure(fig, part_dir / "distance_matrices.png").name,
                "L2 distance matrices (shapes ordered subject by subject, poses within): blocks on "
                "the diagonal mean a descriptor groups the poses of a subject."))

    # HKS at each time on an isometric pair (the first two poses of the first subject)
    pair = [0, 1]
    k_max = info["k_max"]
    times = info["times"][f"k{k_max}"]
    fig, axes = mesh_figure(2, N_TIMES, panel=(1.5, 2.4))
    meshes = [collection.load(i) for i in pair]
    for c in range(N_TIMES):
        # HKS relative to its mean over the surface: at large t it tends to 1/area everywhere,
        # and the pair's small area difference would otherwise fill the whole colour range
        values = []
        for i in pair:
            h = bundles[i][f"hks_k{k_max}"][:, c].astype(np.float64)
            m = bundles[i]["mass"].astype(np.float64)
            values.append(np.log10(np.maximum(h / (np.sum(m * h) / m.sum()), 1e-300)))
        norm = value_norm(np.concatenate(values), robust=1.0)  # shared by the pair at this time
        for r, i in enumerate(pair):
            v, f = meshes[r]
            mappable = plot_mesh(axes[r, c], v, f, values[r], cmap="inferno", norm=norm,
                                 up=collection.up, title=f"{collection.names[i]}\nt = {times[c]:.3g}")
        bar = colorbar(fig, mappable, axes[:, c], label="log10 HKS/mean", shrink=0.5,
                       orientation="horizontal")
        bar.ax.xaxis.set_major_locator(MaxNLocator(nbins=2))
    fig.suptitle(f"HKS (k = {k_max}) at the 10 times expspace(4 ln10/λ_(k−1), 4 ln10/λ_1) on an "
                 f"isometric pair: local detail at small t, global at large t", fontsize=9)
    out.append((save_figure(fig, part_dir / "hks_times.png").name,
                f"Heat kernel signature at each of the 10 log-spaced times (columns) on two poses of "
                f"one subject (rows), k = {k_max}; colour log10 of HKS divided by its area-weighted "
                f"mean over the surface, with a scale shared by the pair in each column."))

    fig, ax = plt.subplots(figsize=(7.5, 0.32 * len(accuracy) + 1.0))
    labels = list(accuracy)
    y = np.arange(len(labels))
    ax.barh(y - 0.2, [accuracy[k]["subject"] for k in labels], height=0.4, label="subject")
    ax.barh(y + 0.2, [accuracy[k]["pose"] for k in labels], height=0.4, label="pose")
    ax.set_yticks(y)
    ax.set_yticklabels(labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    n_classes = int(max(subjects.max(), poses.max())) + 1
    ax.axvline(1.0 / n_classes, color="grey", lw=0.8, ls="--", label=f"chance ({n_classes} classes)")
    ax.set_xlabel("leave-one-out 1-NN accuracy")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    out.append((save_figure(fig, part_dir / "accuracy.png").name,
                "Leave-one-out nearest-neighbour accuracy for subject and pose, per descriptor and k."))
    return out
