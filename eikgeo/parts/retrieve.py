"""Shape retrieval across triangulations: global spectral descriptors, rankings, SHREC metrics.

``eikgeo retrieve`` ranks a gallery of meshes for every query by the distance between their
descriptors and scores the rankings with the metrics of Shilane et al. (2004) when labels are
known. The meshes may be triangulated differently and have different vertex counts, so only
*global* descriptors are used, functions of the spectrum and of distributions over the surface
(never values at vertex ``j``, which mean nothing across triangulations):

- ``shapedna-taper`` (the default): ShapeDNA with a smooth cut-off,
  ``A λ_i · exp(−(i/50)⁴)``: the eigenvalues past ~60, which a remeshing of a human body changes
  more than the subjects differ, weigh nothing, so the result no longer depends on ``k`` once
  ``k ≳ 80`` (the study of ``docs/retrieval.md``);
- ``shapedna``: ``A λ_1 … A λ_{k-1}`` (Reuter et al. 2006; :func:`spectral.shape_dna`);
- ``shapedna-ratio``: ``λ_i / λ_1``, ``i = 2 … k-1`` (scale-free without the area);
- ``shapedna-weyl``: ``A λ_i / (4π i)`` (Weyl's law makes every entry about 1, so all eigenvalues
  weigh alike instead of the largest dominating);
- ``shapedna-log``: ``log(A λ_i)`` (L2 distance of relative differences);
- ``shapedna-logw``: ``log(A λ_i) / i`` (relative differences weighted by ``1/i``, a soft
  truncation that lets the least accurate high eigenvalues count least);
- ``heat-trace``: ``log Σ_i exp(−A λ_i τ_j)`` at 16 scale-free times ``τ_j`` (the area-weighted
  mean of the HKS over the surface is exactly the heat trace over the area);
- ``hks``: the area-weighted quantiles (5 %, 15 %, …, 95 %) of ``log(A · HKS(x, A τ_j))`` over the
  surface at 8 times ``τ_j`` — the distribution of the HKS, not its values at vertices.

Distances are Euclidean between descriptor vectors. Every mesh is read with
:func:`meshgeo.read_mesh` and cleaned with :func:`meshgeo.clean_mesh`; its spectrum (cotangent
Laplacian, barycentric mass unless ``mass='voronoi'``) and the per-mesh summaries are computed
through :func:`eikgeo.runtime.engine.map_meshes` (local processes or a Dask cluster) and cached
per file.

The study of which descriptor survives remeshing (FAUST, k = 50, 200, 1000) is in
``docs/retrieval.md``; :func:`study` reproduces its tables.
"""

import argparse
import csv
import json
import re
import time
import warnings
from pathlib import Path

import numpy as np

import meshgeo
import spectral
from eikgeo.parts.shared.datasets import LAPLACIANS, is_point_cloud_file
from eikgeo.runtime import engine
from eikgeo.runtime.io import write_json
from eikgeo.runtime.options import Option, choice, existing_dir, existing_file, positive_int
from meshgeo import code_key
from meshgeo.intrinsic import N_NEIGHBORS

PART = "retrieve"
TITLE = "Shape retrieval across triangulations"
MESH_EXTENSIONS = (".ply", ".off", ".obj", ".xyz", ".pts", ".npy")
DESCRIPTORS = ("shapedna-taper", "shapedna", "shapedna-ratio", "shapedna-weyl", "shapedna-log",
               "shapedna-logw", "heat-trace", "hks")
#: The choice of the study in docs/retrieval.md.
DEFAULT_DESCRIPTOR = "shapedna-taper"
#: ``shapedna-taper`` weighs ``A λ_i`` by ``exp(−(i / TAPER_INDEX)^TAPER_POWER)``: about 1 up to
#: i ≈ 35, 0.37 at 50, 0.002 at 80. The index where remeshing FAUST (isotropic, 1–1.6× its mean edge
#: length) changes the eigenvalues by more than the subjects differ (docs/retrieval.md).
TAPER_INDEX = 50
TAPER_POWER = 4
DEFAULT_K = 50
MASSES = ("barycentric", "voronoi")
#: The E-measure looks at this many retrieved items (Shilane et al. 2004).
E_MEASURE_DEPTH = 32
#: Area-weighted quantile levels of the HKS distribution.
HKS_QUANTILES = np.linspace(0.05, 0.95, 10)
HKS_TIMES = 8
HEAT_TRACE_TIMES = 16
_FAUST_NAME = re.compile(r"^tr_reg_(\d{3})$")


# --------------------------------------------------------------------------- per mesh
def scale_free_times(k, count):
    """Times ``τ`` (for an area-normalised spectrum ``A λ``) from ``4 ln 10 / (4π k)`` to ``1``.

    By Weyl's law ``A λ_i ≈ 4π i``, so ``exp(−A λ_{k−1} τ_min) ≈ 10⁻⁴``: below ``τ_min`` the
    truncated sums miss most of their terms (Sun et al. 2009). ``τ = 1`` is beyond the decay of
    every
    non-constant term on the shapes of interest. The same for every shape, as comparisons need.
    """
    return np.exp(np.linspace(np.log(4.0 * np.log(10.0) / (4.0 * np.pi * k)), 0.0, int(count)))


def weighted_quantiles(values, weights, levels):
    """Quantiles of ``values`` (axis 0) under ``weights``: the piecewise-linear weighted CDF.

    Parameters
    ----------
    values : (n,) or (n, c) float64 array
    weights : (n,) float64 array, all >= 0, positive sum
    levels : (q,) float64 array in [0, 1]

    Returns
    -------
    quantiles : (q,) or (q, c) float64 array
    """
    values = np.asarray(values, np.float64)
    weights = np.asarray(weights, np.float64)
    flat = values.ndim == 1
    values = values[:, None] if flat else values
    out = np.empty((len(levels), values.shape[1]))
    for j in range(values.shape[1]):
        order = np.argsort(values[:, j], kind="stable")
        w = weights[order]
        # midpoint rule: item i holds the CDF value at the middle of its weight
        cdf = (np.cumsum(w) - 0.5 * w) / w.sum()
        out[:, j] = np.interp(levels, cdf, values[order, j])
    return out[:, 0] if flat else out


def mesh_summary(path, *, k, mass="barycentric"):
    """Spectrum and HKS distribution of one mesh file: what every descriptor is a function of.

    Parameters
    ----------
    path : str or os.PathLike
        A .ply/.off/.obj mesh; read with :func:`meshgeo.read_mesh`, cleaned with
        :func:`meshgeo.clean_mesh` (defect warnings are not shown).
    k : int
        Eigenpairs of the cotangent Laplacian, ``k < vertices``.
    mass : {'barycentric', 'voronoi'}

    Returns
    -------
    dict
        ``evals (k,)``, ``area ()`` (surface area), ``vertices ()``, ``hks (8, 10)`` =
        ``log`` of the area-weighted quantiles of ``A · HKS(x, A τ_j)`` over the surface.
    """
    if is_point_cloud_file(path):  # its robust Laplacian and that Laplacian's lumped mass
        v = meshgeo.read_point_cloud(path, n_neighbors=N_NEIGHBORS)
        if k >= len(v):
            raise ValueError(f"k = {k} eigenpairs need more than {k} points; the cloud has "
                             f"{len(v)}")
        evals, evecs = spectral.point_cloud_spectrum(v, int(k), n_jobs=1)
        weights = spectral.point_cloud_laplacian(v)[1].diagonal()
        area, laplacian = float(weights.sum()), LAPLACIAN_CODES.index("point_cloud")
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", meshgeo.MeshWarning)
            v, f, defects = meshgeo.read_mesh(path, return_defects=True)
            v, f, _ = meshgeo.clean_mesh(v, f, defects=defects)
        if k >= len(v):
            raise ValueError(f"k = {k} eigenpairs need more than {k} vertices; the mesh has "
                             f"{len(v)}")
        if len(meshgeo.non_manifold_edges(f)):  # kept: the robust Laplacian serves them
            evals, evecs = spectral.laplacian_spectrum(v, f, int(k), "robust", n_jobs=1)
            weights = spectral.robust_laplacian(v, f)[1].diagonal()
            laplacian = LAPLACIAN_CODES.index("robust")
        else:
            evals, evecs = spectral.laplacian_spectrum(v, f, int(k), "half_cotangent", mass=mass,
                                                       n_jobs=1)  # one thread: a worker
            weights = (spectral.voronoi_vertex_mass_matrix(v, f) if mass == "voronoi"
                       else spectral.barycenter_vertex_mass_matrix(v, f)).diagonal()
            laplacian = LAPLACIAN_CODES.index("cotangent")
        area = float(meshgeo.face_areas(v, f).sum())
    hks = spectral.heat_kernel_signature(evals, evecs, area * scale_free_times(k, HKS_TIMES))
    quantiles = weighted_quantiles(area * hks, weights, HKS_QUANTILES)  # (q, t)
    return {"evals": evals, "area": np.array(area), "vertices": np.array(len(v)),
            "hks": np.log(np.maximum(quantiles.T, np.finfo(float).tiny)),
            "laplacian": np.array(laplacian)}


#: The Laplacians of :func:`mesh_summary`, by their code in its ``laplacian`` entry.
LAPLACIAN_CODES = ("cotangent", "robust", "point_cloud")


def laplacian_of(summary):
    """The name of the Laplacian a :func:`mesh_summary` used (:data:`LAPLACIANS`)."""
    code = int(summary["laplacian"]) if "laplacian" in summary else 0
    return LAPLACIANS[LAPLACIAN_CODES[code]]


def summary_identity():
    """What a cached :func:`mesh_summary` is a function of: its code and the spectral solver's.

    A :func:`meshgeo.content_key` of the HKS constants, this module's code, the spectral
    solver's (`spectral.cache.algorithm_key`) and that of the :mod:`spectral` and :mod:`meshgeo`
    modules it calls (:func:`meshgeo.code_key`), so a change of any of them invalidates it.
    """
    from spectral import cache as spectral_cache

    return meshgeo.content_key("eikgeo.parts.retrieve.mesh_summary", HKS_QUANTILES, HKS_TIMES,
                               code_key(__name__, follow_imports=False),
                               spectral_cache.algorithm_key(),
                               code_key("spectral.descriptors", "meshgeo.io", "meshgeo.cleaning",
                                        "meshgeo.cloud_io", "spectral.point_cloud",
                                        "spectral.robust"))


def descriptor(summary, name, k=None):
    """The descriptor vector ``name`` (one of :data:`DESCRIPTORS`) of a :func:`mesh_summary`.

    ``k`` truncates the spectrum to its first ``k`` eigenvalues (default: all of them); ``hks``
    is computed per mesh from the whole spectrum of :func:`mesh_summary` and ignores it.
    """
    if name not in DESCRIPTORS:
        raise ValueError(f"`descriptor` must be one of {', '.join(DESCRIPTORS)}; got {name!r}")
    evals = np.asarray(summary["evals"], np.float64)[: k or None]
    k = len(evals)
    area = float(summary["area"])
    dna = area * evals[1:]  # λ_0 = 0 on a connected mesh carries nothing
    index = np.arange(1, k)
    if name == "shapedna":
        return dna
    if name == "shapedna-taper":
        return dna * np.exp(-((index / TAPER_INDEX) ** TAPER_POWER))
    if name == "shapedna-ratio":
        return dna[1:] / dna[0]
    if name == "shapedna-weyl":
        return dna / (4.0 * np.pi * index)
    if name == "shapedna-log":
        return np.log(dna)
    if name == "shapedna-logw":
        return np.log(dna) / index
    if name == "heat-trace":
        tau = scale_free_times(k, HEAT_TRACE_TIMES)
        return np.log(np.exp(-np.outer(tau, area * np.maximum(evals, 0.0))).sum(axis=1))
    return np.asarray(summary["hks"], np.float64).ravel()


def distance_matrix(queries, gallery):
    """Euclidean distances ``(q, g)`` between descriptor rows."""
    queries, gallery = np.atleast_2d(queries), np.atleast_2d(gallery)
    if queries.shape[1] != gallery.shape[1]:
        raise ValueError(f"descriptors differ in length: {queries.shape[1]} (queries) vs "
                         f"{gallery.shape[1]} (gallery); compute them with the same k")
    d2 = (np.sum(queries**2, 1)[:, None] + np.sum(gallery**2, 1)[None, :]
          - 2.0 * queries @ gallery.T)
    return np.sqrt(np.maximum(d2, 0.0))


# --------------------------------------------------------------------------- rankings and metrics
def rankings(distances, *, exclude=None, names=None):
    """Gallery indices of each query by increasing distance (ties by name, then index).

    Parameters
    ----------
    distances : (q, g) float64 array
    exclude : (q, g) bool array, optional
        Gallery items left out of a query's ranking (the query itself in leave-one-out).
    names : sequence of str, optional
        Gallery names, for a deterministic order of equal distances.

    Returns
    -------
    list of (g',) int64 arrays
    """
    distances = np.asarray(distances, np.float64)
    tiebreak = (np.argsort(np.argsort(np.asarray(names, dtype=str), kind="stable"), kind="stable")
                if names is not None else np.arange(distances.shape[1]))
    out = []
    for i, row in enumerate(distances):
        keep = np.arange(len(row)) if exclude is None else np.flatnonzero(~exclude[i])
        order = np.lexsort((tiebreak[keep], row[keep]))
        out.append(keep[order])
    return out


def query_metrics(relevant):
    """SHREC metrics of one ranking, given which retrieved items share the query's class.

    Parameters
    ----------
    relevant : (g,) bool array
        ``relevant[r]``: the item at rank ``r`` (0-based) is of the query's class. Their count is
        the class size ``|C|`` minus one when the query is in the gallery (leave-one-out; the query
        itself is not in its ranking), ``|C|`` otherwise.

    Returns
    -------
    dict or None
        ``nn`` (top item relevant), ``first_tier`` (fraction of the class in the first ``|C|``
        ranks), ``second_tier`` (in the first ``2|C|``), ``e_measure`` (``2PR/(P+R)`` of the first
        32 retrieved), ``dcg`` (``Σ G_r / log2(r)``, ``r ≥ 2``, plus ``G_1``, over its ideal value),
        with ``|C|`` here the number of relevant items; None when there are none.

    References
    ----------
    P. Shilane, P. Min, M. Kazhdan, T. Funkhouser, "The Princeton Shape Benchmark", SMI 2004.
    """
    relevant = np.asarray(relevant, bool)
    size = int(relevant.sum())
    if size == 0:
        return None
    hits = np.cumsum(relevant)
    depth = min(E_MEASURE_DEPTH, len(relevant))
    found = int(hits[depth - 1])
    precision, recall = found / E_MEASURE_DEPTH, found / size
    e_measure = 0.0 if found == 0 else 2.0 * precision * recall / (precision + recall)
    discount = np.ones(len(relevant))
    discount[1:] = 1.0 / np.log2(np.arange(2, len(relevant) + 1))
    dcg = float(discount[relevant].sum()) / float(discount[:size].sum())
    return {"nn": float(relevant[0]),
            "first_tier": float(hits[size - 1]) / size,
            "second_tier": float(hits[min(2 * size, len(relevant)) - 1]) / size,
            "e_measure": e_measure, "dcg": dcg}


METRICS = ("nn", "first_tier", "second_tier", "e_measure", "dcg")


def mean_metrics(per_query):
    """Mean of each metric over the queries that have any relevant item (None entries skipped)."""
    scored = [m for m in per_query if m is not None]
    if not scored:
        return None
    out = {name: float(np.mean([m[name] for m in scored])) for name in METRICS}
    out["queries"] = len(scored)
    return out


# --------------------------------------------------------------------------- labels and files
def faust_label(name):
    """Subject of a FAUST registration ``tr_reg_XYZ`` (``XYZ // 10``, as text), else None."""
    match = _FAUST_NAME.match(Path(name).stem)
    return None if match is None else str(int(match.group(1)) // 10)


def read_labels(path):
    """``{file name: label}`` from a CSV file with a ``file,label`` header.

    ``file`` is matched against the meshes' file names (``tr_reg_000.ply``) or stems
    (``tr_reg_000``). Blank lines are skipped.

    Raises
    ------
    ValueError
        One line naming the file (and row): unreadable, no ``file,label`` header, a row without
        two fields, an empty field, a file listed twice with different labels.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"labels file {path} cannot be read: "
                         f"{getattr(exc, 'strerror', None) or exc}") from None
    rows = [(number, row) for number, row in enumerate(csv.reader(text.splitlines()), 1)
            if any(cell.strip() for cell in row)]
    if not rows:
        raise ValueError(f"labels file {path} is empty; expected a header file,label and one row "
                         "per mesh")
    number, header = rows[0]
    if [cell.strip().lower() for cell in header] != ["file", "label"]:
        raise ValueError(f"labels file {path} row {number}: expected the header file,label; "
                         f"found {','.join(header)!r}")
    labels = {}
    for number, row in rows[1:]:
        cells = [cell.strip() for cell in row]
        if len(cells) != 2 or not all(cells):
            raise ValueError(f"labels file {path} row {number}: expected two non-empty fields "
                             f"file,label; found {','.join(row)!r}")
        name, label = cells
        if labels.get(name, label) != label:
            raise ValueError(f"labels file {path} row {number}: {name} is labelled both "
                             f"{labels[name]!r} and {label!r}")
        labels[name] = label
    return labels


def label_of(path, labels):
    """A mesh file's label: from ``labels`` (by name, then stem), else FAUST naming, else None."""
    path = Path(path)
    if labels is not None:
        return labels.get(path.name, labels.get(path.stem))
    return faust_label(path.name)


def mesh_files(folder, what):
    """The mesh and point-cloud files (:data:`MESH_EXTENSIONS`) directly in ``folder``, sorted by
    name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{what} folder {folder} is not a directory")
    files = sorted(p for p in folder.iterdir()
                   if p.is_file() and p.suffix.lower() in MESH_EXTENSIONS)
    if not files:
        raise ValueError(f"{what} folder {folder} holds no mesh files "
                         f"({', '.join(MESH_EXTENSIONS)})")
    return files


# --------------------------------------------------------------------------- the command
OPTIONS = (
    Option("gallery", "folder of the meshes (.ply/.off/.obj; non-manifold ones by the robust "
           "Laplacian) and point clouds (.xyz/.pts/.npy, .ply of vertices only) to retrieve "
           "from", existing_dir,
           metavar="DIR"),
    Option("queries", "folder of query meshes; without it, leave-one-out on the gallery (each "
           "mesh against all the others)", existing_dir, metavar="DIR"),
    Option("labels", "CSV file,label of the meshes; without it, FAUST names tr_reg_XYZ give "
           "subject XYZ // 10 (metrics only when every mesh has a label)", existing_file,
           metavar="CSV"),
    Option("descriptor", f"global descriptor: {', '.join(DESCRIPTORS)} (default "
           f"{DEFAULT_DESCRIPTOR})", choice(*DESCRIPTORS)),
    Option("k", f"eigenpairs per mesh (default {DEFAULT_K})", positive_int),
    Option("scheduler", "Dask scheduler address tcp://HOST:8786 to run the per-mesh work on "
           "(default $EIKGEO_SCHEDULER; none: local processes)", str, metavar="ADDRESS"),
)


def run(out_dir, *, cache_dir=None, progress=True, n_jobs=None, gallery, queries=None,
        labels=None, descriptor=DEFAULT_DESCRIPTOR, k=DEFAULT_K, scheduler=None,
        mass="barycentric"):
    """Rank the gallery for every query; write ``out_dir/retrieval.json``; return its summary.

    Parameters
    ----------
    out_dir : path
        Where ``retrieval.json`` is written (created).
    cache_dir : path, optional
        Per-mesh summaries are cached under ``cache_dir/retrieval``.
    progress : bool
    n_jobs : int, optional
        Local worker processes (None: every core).
    gallery : path
        Folder of mesh files.
    queries : path, optional
        Folder of query meshes; None: leave-one-out on the gallery.
    labels : path, optional
        CSV ``file,label``; None: FAUST naming where it applies.
    descriptor : str
        One of :data:`DESCRIPTORS`.
    k : int
        Eigenpairs per mesh.
    scheduler : str, optional
        Dask scheduler address (default ``$EIKGEO_SCHEDULER``).
    mass : {'barycentric', 'voronoi'}

    Returns
    -------
    dict
        ``json`` (the file written), ``metrics`` (None without labels), ``failures`` (list of
        ``"file: reason"``), ``gallery``/``queries`` counts, ``computed``/``cached`` meshes,
        ``seconds``.

    Raises
    ------
    ValueError
        A folder with no mesh files, a bad labels file, an unknown descriptor or mass, or every
        gallery mesh failing.
    """
    clock = time.perf_counter()
    if descriptor not in DESCRIPTORS:
        raise ValueError(f"`descriptor` must be one of {', '.join(DESCRIPTORS)}; "
                         f"got {descriptor!r}")
    if mass not in MASSES:
        raise ValueError(f"`mass` must be one of {MASSES}; got {mass!r}")
    if isinstance(k, bool) or not isinstance(k, int) or k < 3:
        raise ValueError(f"`k` must be an integer >= 3; got {k!r}")
    table = None if labels is None else read_labels(labels)
    gallery_files = mesh_files(gallery, "gallery")
    query_files = gallery_files if queries is None else mesh_files(queries, "queries")
    check_memory([*gallery_files, *query_files], k, n_jobs)
    summaries, failures, counts = summarise(
        [*gallery_files, *query_files], k=k, mass=mass, cache_dir=cache_dir, n_jobs=n_jobs,
        scheduler=scheduler, progress=progress)
    gallery_ok = [p for p in gallery_files if str(p) in summaries]
    query_ok = [p for p in query_files if str(p) in summaries]
    if not gallery_ok:
        raise ValueError(f"no gallery mesh could be processed: {failures[0]}")
    result = retrieve(query_ok, gallery_ok, summaries, descriptor=descriptor, labels=table)
    payload = {"descriptor": descriptor, "k": k, "mass": mass,
               "gallery": str(gallery), "queries": None if queries is None else str(queries),
               "leave_one_out": queries is None, **result,
               "failures": [{"file": f.name, "reason": f.reason} for f in failures],
               "laplacians": {Path(p).name: laplacian_of(summaries[str(p)])
                              for p in dict.fromkeys([*gallery_ok, *query_ok])}}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = write_json(out / "retrieval.json", payload)
    return {"json": str(path), "metrics": result["metrics"], "failures": [str(f) for f in failures],
            "laplacians": sorted(set(payload["laplacians"].values())),
            "gallery": len(gallery_ok), "queries": len(query_ok), **counts,
            "seconds": round(time.perf_counter() - clock, 3)}


#: Memory of one worker (measured, docs/memory.md): bytes a vertex and eigenpair, a per-vertex
#: part and a fixed base (the interpreter, numpy, scipy, numba).
MEMORY_PER_VERTEX_EIGENPAIR = 24
MEMORY_PER_VERTEX = 5_000
MEMORY_BASE = 190 << 20


def memory_needed(n_vertices, k, workers=1):
    """Estimated peak bytes of ``workers`` workers each on a mesh of ``n_vertices``."""
    n = int(n_vertices)
    return int(workers) * (MEMORY_BASE + n * (MEMORY_PER_VERTEX
                                              + MEMORY_PER_VERTEX_EIGENPAIR * int(k)))


def check_memory(files, k, n_jobs=None):
    """Refuse (`ValueError`, one line) when the workers on the largest file (by bytes; read here
    for its vertex count) do not fit in the available memory."""
    unique = list(dict.fromkeys(Path(p) for p in files))
    largest = max(unique, key=lambda p: p.stat().st_size)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", meshgeo.MeshWarning)
            n_vertices = len(meshgeo.read_point_cloud(largest) if is_point_cloud_file(largest)
                             else meshgeo.read_mesh(largest)[0])
    except (OSError, ValueError):
        return  # the worker on it names the problem
    workers = meshgeo.resolve_n_jobs(n_jobs, tasks=len(unique))
    meshgeo.check_memory(memory_needed(n_vertices, k, workers),
                         f"retrieve on {largest.name} ({n_vertices} vertices, {k} eigenpairs, "
                         f"{workers} workers)", error=ValueError)


def summarise(files, *, k, mass="barycentric", cache_dir=None, n_jobs=None, scheduler=None,
              progress=True):
    """:func:`mesh_summary` of each distinct file by the engine: ``(by name, failures, counts)``."""
    unique = list(dict.fromkeys(str(p) for p in files))
    cache = None if cache_dir is None else Path(cache_dir) / "retrieval"
    mapped = engine.map_meshes(mesh_summary, unique, params={"k": int(k), "mass": mass},
                               n_jobs=n_jobs, scheduler=scheduler, progress=progress,
                               cache_dir=cache, name=f"spectra-k{k}", identity=summary_identity())
    return mapped.results, mapped.failures, {"computed": mapped.computed, "cached": mapped.cached}


def retrieve(query_files, gallery_files, summaries, *, descriptor, labels=None, k=None,
             exclude_same_name=False):
    """Rankings and metrics of the queries against the gallery from computed summaries.

    A query whose file is also in the gallery is left out of its own ranking (leave-one-out). With
    ``exclude_same_name``, gallery files with the query's file stem (``tr_reg_011`` for
    ``tr_reg_011.ply``) are left out too, so a remeshed query cannot be matched with the
    registration it was made from.

    Returns
    -------
    dict
        ``queries``: ``[{"file", "label", "ranking": [{"file", "label", "distance"}]}]``;
        ``metrics``: mean SHREC metrics, or None unless every mesh has a label.
    """
    gallery_files = [Path(p) for p in gallery_files]
    query_files = [Path(p) for p in query_files]
    g = np.array([descriptor_of(summaries[str(p)], descriptor, k) for p in gallery_files])
    q = np.array([descriptor_of(summaries[str(p)], descriptor, k) for p in query_files])
    distances = distance_matrix(q, g)
    g_keys = np.array([str(p.resolve()) for p in gallery_files])
    q_keys = np.array([str(p.resolve()) for p in query_files])
    exclude = q_keys[:, None] == g_keys[None, :]
    if exclude_same_name:
        exclude |= (np.array([p.stem for p in query_files])[:, None]
                    == np.array([p.stem for p in gallery_files])[None, :])
    order = rankings(distances, exclude=exclude, names=[p.name for p in gallery_files])
    g_labels = [label_of(p, labels) for p in gallery_files]
    q_labels = [label_of(p, labels) for p in query_files]
    entries, per_query = [], []
    labelled = all(x is not None for x in g_labels + q_labels)
    for i, ranking in enumerate(order):
        entries.append({"file": query_files[i].name, "label": q_labels[i], "ranking": [
            {"file": gallery_files[j].name, "label": g_labels[j],
             "distance": float(distances[i, j])} for j in ranking]})
        if labelled:
            per_query.append(query_metrics([g_labels[j] == q_labels[i] for j in ranking]))
    return {"queries": entries, "metrics": mean_metrics(per_query) if labelled else None}


def descriptor_of(summary, name, k=None):
    """Alias of :func:`descriptor` (a name that does not shadow the ``descriptor`` keyword)."""
    return descriptor(summary, name, k)


# --------------------------------------------------------------------------- the study
def study(gallery, query_sets, *, ks=(50, 200), descriptors=DESCRIPTORS, masses=("barycentric",),
          truncations=(), cache_dir=None, n_jobs=None, scheduler=None, progress=True):
    """The metrics table of ``docs/retrieval.md``: each descriptor, k and mass on each setup.

    Setups: ``faust-loo`` (gallery leave-one-out), and for each ``name: folder`` of
    ``query_sets`` the queries against the gallery (``name``) and the same with each query's own
    source registration (same file stem) left out (``name-nosource``). ``truncations`` adds rows
    of each descriptor computed from the first ``t < k`` eigenpairs of the k-spectrum.

    Returns
    -------
    list of dict
        One row per (setup, mass, k, k_used, descriptor) with the mean metrics.
    """
    gallery_files = mesh_files(gallery, "gallery")
    sets = {name: mesh_files(folder, f"queries {name}") for name, folder in query_sets.items()}
    rows = []
    for mass in masses:
        for k in ks:
            files = [*gallery_files, *(p for fs in sets.values() for p in fs)]
            summaries, failures, _ = summarise(files, k=k, mass=mass, cache_dir=cache_dir,
                                               n_jobs=n_jobs, scheduler=scheduler,
                                               progress=progress)
            for failure in failures:
                warnings.warn(f"study: {failure}", RuntimeWarning, stacklevel=2)
            g_ok = [p for p in gallery_files if str(p) in summaries]
            setups = [("faust-loo", g_ok, False)]
            for name, fs in sets.items():
                ok = [p for p in fs if str(p) in summaries]
                setups += [(name, ok, False), (f"{name}-nosource", ok, True)]
            used = [k, *(t for t in truncations if 3 <= t < k)]
            for setup, queries, nosource in setups:
                for k_used in used:
                    for name in descriptors:
                        if name == "hks" and k_used != k:  # computed from all k pairs per mesh
                            continue
                        result = retrieve(queries, g_ok, summaries, descriptor=name, k=k_used,
                                          exclude_same_name=nosource)
                        rows.append({"setup": setup, "mass": mass, "k": k, "k_used": k_used,
                                     "descriptor": name, **(result["metrics"] or {})})
    return rows


def remeshing_errors(gallery, query_sets, *, k, indices, mass="barycentric", cache_dir=None,
                     n_jobs=None, progress=True):
    """How much remeshing moves ``A λ_i`` compared with how much the subjects differ (percent).

    For each ``i`` of ``indices``: ``within`` = the mean over subjects of the relative standard
    deviation of ``A λ_i`` over the subject's poses; ``between`` = the relative standard deviation
    of the subjects' means; and for each query set the mean and standard deviation over its
    queries of ``(A λ_i(query) − A λ_i(source)) / A λ_i(source)``, with the source the gallery file
    of the same stem. Labels by FAUST naming. Also the mean area ratio query / source.

    Returns
    -------
    dict
    """
    gallery_files = mesh_files(gallery, "gallery")
    sets = {name: mesh_files(folder, f"queries {name}") for name, folder in query_sets.items()}
    summaries, _, _ = summarise([*gallery_files, *(p for fs in sets.values() for p in fs)], k=k,
                                mass=mass, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)
    index = np.asarray(indices)
    dna = {p.stem: descriptor(summaries[str(p)], "shapedna")[index - 1] for p in gallery_files
           if str(p) in summaries}
    labels = {stem: faust_label(stem) for stem in dna}
    classes = sorted(set(labels.values()) - {None})
    by_class = [np.array([dna[s] for s in dna if labels[s] == c]) for c in classes]
    everything = np.array(list(dna.values()))
    out = {"k": k, "indices": index.tolist(),
           "within": (100 * np.mean([c.std(0) for c in by_class], 0) / everything.mean(0)).tolist(),
           "between": (100 * np.array([c.mean(0) for c in by_class]).std(0)
                       / everything.mean(0)).tolist(), "sets": {}}
    for name, files in sets.items():
        pairs = [(p, p.stem) for p in files if str(p) in summaries and p.stem in dna]
        change = np.array([descriptor(summaries[str(p)], "shapedna")[index - 1] / dna[stem] - 1
                           for p, stem in pairs])
        src = {p.stem: p for p in gallery_files}
        area = [float(summaries[str(p)]["area"]) / float(summaries[str(src[stem])]["area"])
                for p, stem in pairs]
        vertices = [int(summaries[str(p)]["vertices"]) for p, _ in pairs]
        out["sets"][name] = {"mean": (100 * change.mean(0)).tolist(),
                             "std": (100 * change.std(0)).tolist(),
                             "area_ratio": float(np.mean(area)),
                             "vertices": [min(vertices), max(vertices)]}
    return out


def markdown_errors(errors):
    """:func:`remeshing_errors` as a Markdown table (percent)."""
    head = "| | " + " | ".join(f"i = {i}" for i in errors["indices"]) + " |"
    lines = [head, "|---|" + "---:|" * len(errors["indices"])]
    fmt = lambda values: " | ".join(f"{v:.2f}" for v in values)  # noqa: E731
    lines.append(f"| poses of a subject (within) | {fmt(errors['within'])} |")
    lines.append(f"| subjects (between) | {fmt(errors['between'])} |")
    for name, entry in errors["sets"].items():
        lines.append(f"| {name}: change | " + " | ".join(
            f"{m:+.2f} ± {s:.2f}" for m, s in zip(entry["mean"], entry["std"])) + " |")
    return "\n".join(lines)


def markdown_table(rows, setup):
    """Rows of :func:`study` for one setup as a Markdown table (NN / FT / ST / E / DCG)."""
    lines = ["| descriptor | mass | k | eigenvalues used | NN | FT | ST | E | DCG |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if r["setup"] == setup and "nn" in r:
            lines.append(f"| {r['descriptor']} | {r['mass']} | {r['k']} | {r['k_used']} | "
                         f"{r['nn']:.3f} | "
                         f"{r['first_tier']:.3f} | {r['second_tier']:.3f} | {r['e_measure']:.3f} | "
                         f"{r['dcg']:.3f} |")
    return "\n".join(lines)


if __name__ == "__main__":  # the study of docs/retrieval.md: python -m eikgeo.parts.retrieve --help
    parser = argparse.ArgumentParser(description="the retrieval study of docs/retrieval.md")
    parser.add_argument("gallery", type=Path)
    parser.add_argument("queries", nargs="*", type=Path, help="query folders (name = folder name)")
    parser.add_argument("--ks", default="50,200")
    parser.add_argument("--masses", default="barycentric")
    parser.add_argument("--truncations", default="", help="e.g. 20,30,100")
    parser.add_argument("--descriptors", default=",".join(DESCRIPTORS))
    parser.add_argument("--cache-dir", type=Path, default=None)
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    parser.add_argument("--errors", default="", help="also the remeshing errors of A λ_i at these "
                        "indices, from the largest k (e.g. 1,5,10,20,30,50,100,150,199)")
    args = parser.parse_args()
    found = study(args.gallery, {p.name: p for p in args.queries},
                  ks=tuple(int(x) for x in args.ks.split(",")),
                  masses=tuple(args.masses.split(",")), cache_dir=args.cache_dir,
                  truncations=tuple(int(x) for x in args.truncations.split(",") if x),
                  descriptors=tuple(args.descriptors.split(",")),
                  n_jobs=args.jobs)
    if args.out:
        args.out.write_text(json.dumps(found, indent=1))
    for setup in dict.fromkeys(r["setup"] for r in found):
        print(f"\n### {setup}\n\n{markdown_table(found, setup)}")
    if args.errors:
        k_max = max(int(x) for x in args.ks.split(","))
        errors = remeshing_errors(args.gallery, {p.name: p for p in args.queries}, k=k_max,
                                  indices=[int(x) for x in args.errors.split(",")],
                                  cache_dir=args.cache_dir, n_jobs=args.jobs)
        print(f"\n### remeshing changes of A λ_i (percent, k = {k_max})\n")
        print(markdown_errors(errors))
        for name, entry in errors["sets"].items():
            print(f"- {name}: {entry['vertices'][0]}–{entry['vertices'][1]} vertices, area "
                  f"{entry['area_ratio']:.4f} of the source's")
