"""Part 7 — non-rigid shape classification with ShapeDNA, GPS, HKS and mean curvature.

Each mesh's cotangent spectrum is computed once, up to the largest ``k`` (1000 by default),
through the per-mesh front door :func:`eikgeo.runtime.engine.map_meshes` (local worker processes
with one
thread each, ``min(n_jobs, meshes)`` of them, or a Dask cluster with ``scheduler``); the
descriptors for every ``k`` are taken from prefixes of it. Only the descriptors are kept (per mesh,
in ``cache_dir/classify``), so a second run reads small files.

Shape-level vectors (the meshes must correspond vertex by vertex, as FAUST's registrations do):

- ShapeDNA: ``area · λ_1 … λ_{k−1}`` (scale-normalised eigenvalues).
- GPS: the per-vertex signature ``φ_l / √λ_l`` (``l = 1 … k−1``) at **every** vertex,
  concatenated. The pairwise distances are streamed: each mesh's float32 signature is written to
  disk by its worker (one row per eigenfunction), and ``c_l^{ij} = Σ_v gps_i[l, v] gps_j[l, v]``
  is computed from memory-mapped files by blocks of eigenfunctions (one BLAS product over every
  vertex per eigenfunction, each file read once), so ``‖gps_i − gps_j‖²`` for every prefix ``k``
(and the sign-aligned variant, each
  eigenfunction's sign flipped to agree with the first mesh's) follows without ever holding all
  signatures (100 × 6890 × 999 floats for FAUST) at once; the distance matrices are cached
  (the GPS files are scratch).
- HKS: ``Σ_j exp(−λ_j t) φ_j²`` at 10 times ``expspace(start, stop, 10)`` at every vertex,
  concatenated. Tried ranges: thirds of Sun et al.'s ``[4 ln10/λ_(k−1), 4 ln10/λ_1]`` of the first
  mesh (local, middle, global) and the whole of it; the range with the best leave-one-out subject
  accuracy at the largest ``k`` is chosen (or ``--hks-times`` is used) and used in the tables.
- Mean curvature: the per-vertex signed ``H`` concatenated.

Distances are Euclidean (L2) between those vectors; each distance matrix is embedded in R² by
classical MDS; leave-one-out nearest-neighbour accuracy for subject and pose scores them.

Inputs: ``--faust DIR`` (the registrations present), ``--meshes DIR`` with ``--labels CSV``
(columns ``file,label[,pose]``; files named ``tr_reg_XYZ`` need no CSV: subject ``XYZ // 10``,
pose ``XYZ % 10``), or the built-in family. Ids are shown 1-based. See ``docs/classify.md``.

The local worker processes are joblib's ``loky`` processes (started fresh, not forked), so a
script calling :func:`run` with ``n_jobs > 1`` needs the usual ``if __name__ == "__main__":``
guard; the ``eikgeo`` command has it. With a scheduler, the mesh files and the cache folder must
be readable (and the cache writable) by every worker at the same paths.
"""

import contextlib
import csv
import re
import tempfile
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, MaxNLocator
from matplotlib.transforms import Bbox
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from threadpoolctl import threadpool_limits

import fmm
import meshgeo
import spectral
from eikgeo.parts.shared.datasets import (
    FAUST_COUNT,
    FAUST_POSES,
    MeshCollection,
    collection_files,
    faust_collection,
    faust_file,
    load_mesh_file,
    shape_collection,
)
from eikgeo.parts.shared.mesh_plotting import (
    LAPLACIANS,
    Margins,
    colorbar,
    mesh_figure,
    plot_cloud,
    plot_mesh,
    read_user_mesh,
    row_label,
    unsigned_mean_curvature,
    user_laplacian,
    user_spectrum,
    value_norm,
)
from eikgeo.parts.shared.shape_family import geodesic_distortion
from eikgeo.parts.texts import classify as texts
from eikgeo.report.answers import answer, row
from eikgeo.runtime import engine
from eikgeo.runtime import io as _io
from eikgeo.runtime import mesh_cache as _mesh_cache
from eikgeo.runtime.io import InputError, cache_key, cached_arrays, part_result, save_figure
from eikgeo.runtime.options import FAUST, Option, existing_dir, existing_file, float_pair, int_list
from eikgeo.runtime.print_size import FULL_WIDTH_IN, HALF_WIDTH_IN, print_style
from meshgeo import code_key, file_digest

PART = "classify"
ITEM = "2.6"
TITLE = "Shape classification: ShapeDNA, GPS, HKS and mean curvature"
KS = (50, 200, 1000)
QUICK_KS = (10, 20, 50)
N_TIMES = 10
#: Eigenvectors kept per mesh (at every vertex) to study signs and order across meshes.
N_TRACKED = 10
LN10x4 = 4.0 * np.log(10.0)
#: Tried HKS ranges as slices of a 28-point log grid over Sun's [t_min, t_max]: each slice of 10
#: consecutive points (or every third point) is itself expspace(start, stop, 10).
GRID_POINTS = 28
HKS_RANGES = {"local": slice(0, 10), "middle": slice(9, 19), "global": slice(18, 28),
              "full": slice(0, 28, 3)}
MESH_SUFFIXES = (".ply", ".off", ".obj", ".xyz", ".pts", ".npy")
#: How a non-manifold mesh of --meshes is served, said in the warning.
NON_MANIFOLD_SERVED = "descriptors from the robust Laplacian (tufted intrinsic Delaunay cover)"
FAUST_NAME = re.compile(r"tr_reg_(\d{3})$")

OPTIONS = (
    FAUST,
    Option("meshes", "a folder of meshes or point clouds to classify (.ply/.off/.obj, "
           ".xyz/.pts/.npy; one vertex count, vertex i corresponding); labels from --labels, or "
           "from tr_reg_XYZ names", existing_dir,
           metavar="DIR"),
    Option("labels", "CSV with columns file,label[,pose] for --meshes (file names relative to it)",
           existing_file, metavar="CSV"),
    Option("k", "bandwidths k, ascending (default 50,200,1000)", int_list, metavar="K1,K2,..."),
    Option("hks_times", "HKS time range START,STOP (10 log-spaced times; default: chosen among "
           "local/middle/global/full ranges by subject accuracy)", float_pair,
           metavar="START,STOP"),
    Option("scheduler", "Dask scheduler address tcp://HOST:8786 to run the per-mesh work on "
           "(default $EIKGEO_SCHEDULER; none: local processes)", str, metavar="ADDRESS"),
)


# --------------------------------------------------------------------------- inputs
def read_labels(csv_path, folder):
    """``{path: (label, pose or None)}`` from a CSV with columns ``file,label[,pose]``.

    Raises
    ------
    InputError
        Missing columns, empty labels, duplicated files, or files that do not exist (all named).
    """
    csv_path = Path(csv_path)
    try:
        with open(csv_path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            fields = [c.strip() for c in (reader.fieldnames or [])]
            if "file" not in fields or "label" not in fields:
                raise InputError(f"--labels {csv_path}: needs columns file,label[,pose]; found "
                                 f"{','.join(fields) or 'no header'}")
            rows_ = [{k.strip(): (v or "").strip() for k, v in r.items() if k} for r in reader]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"--labels {csv_path} unreadable: {exc}") from None
    out, missing = {}, []
    for number, r in enumerate(rows_, start=2):
        if not r.get("file") or not r.get("label"):
            raise InputError(f"--labels {csv_path}: line {number} has an empty file or label")
        path = Path(folder) / r["file"]
        if path in out:
            raise InputError(f"--labels {csv_path}: {r['file']} is listed twice")
        if not path.is_file():
            missing.append(str(path))
        out[path] = (r["label"], r.get("pose") or None)
    if missing:
        raise InputError(f"--labels {csv_path}: mesh not found: {', '.join(missing)}")
    if not out:
        raise InputError(f"--labels {csv_path}: no rows")
    return out


def faust_labels(folder):
    """``{path: (subject, pose)}`` for the files of ``folder`` named ``tr_reg_XYZ``."""
    out = {}
    for path in sorted(Path(folder).iterdir()):
        match = FAUST_NAME.match(path.stem)
        if match and path.suffix.lower() in MESH_SUFFIXES and path.is_file():
            i = int(match.group(1))
            if not any(p.stem == path.stem for p in out):
                out[path] = (str(i // FAUST_POSES), str(i % FAUST_POSES))
    return out


def _ids(values):
    """0-based integer ids of label strings (numeric labels in numeric order), and the names."""
    names = sorted(set(values), key=lambda s: (0, int(s)) if s.isdigit() else (1, s))
    index = {name: i for i, name in enumerate(names)}
    return np.array([index[v] for v in values], dtype=np.int64), names


def folder_collection(folder, labels=None):
    """A :class:`MeshCollection` of the meshes in ``folder``, labelled by ``labels`` or FAUST
    names."""
    entries = read_labels(labels, folder) if labels is not None else faust_labels(folder)
    if not entries:
        raise InputError(f"--meshes {folder}: no file named tr_reg_XYZ (.ply/.off/.obj); give the "
                         f"labels with --labels CSV (columns file,label[,pose])")
    paths = sorted(entries)
    subjects, subject_names = _ids([entries[p][0] for p in paths])
    has_pose = all(entries[p][1] is not None for p in paths)
    poses, pose_names = _ids([entries[p][1] for p in paths]) if has_pose else (
        np.zeros(len(paths), dtype=np.int64), [])

    def loader(j):
        with warnings.catch_warnings():  # said once, by the worker's read (mesh_task)
            warnings.simplefilter("ignore", meshgeo.MeshWarning)
            m = read_user_mesh(paths[j], "--meshes", non_manifold=NON_MANIFOLD_SERVED,
                               clouds=True)
        return m.v, m.f

    collection = MeshCollection(
        names=tuple(p.stem for p in paths), subjects=subjects, poses=poses,
        description=f"{len(paths)} meshes from {folder}" + (f", labels from {labels}" if labels else
                                                            ", labels from their tr_reg_XYZ names"),
        up="y", loader=loader, keys=tuple(file_digest(p)[:24] for p in paths),
        paths=tuple(paths))
    return collection, has_pose, subject_names, pose_names


def select_collection(meshes=None, labels=None, faust=None, *, quick=False):
    """``(collection, has_pose, subject names, pose names)`` for the inputs given."""
    if labels is not None and meshes is None:
        raise ValueError("--labels labels the files of --meshes DIR; give --meshes too")
    if meshes is not None:
        return folder_collection(meshes, labels)
    if faust is not None:
        present = [i for i in range(FAUST_COUNT) if faust_file(faust, i) is not None]
        if quick:
            present = [i for i in present if i // FAUST_POSES < 4 and i % FAUST_POSES < 4]
        if len(present) < 2:
            raise InputError(f"--faust {faust}: classification needs at least two registrations "
                             f"tr_reg_XYZ (.off or .ply); found {len(present)}")
        c = faust_collection(faust, indices=present)
        return c, True, [str(i) for i in range(10)], [str(i) for i in range(10)]
    c = shape_collection(None, quick=quick)
    return c, True, [str(i) for i in range(int(c.subjects.max()) + 1)], \
        [str(i) for i in range(int(c.poses.max()) + 1)]


# --------------------------------------------------------------------------- per-mesh work
def time_grid(evals, k_max, given=None):
    """The HKS times: a log grid over Sun's range ``[4 ln10/λ_(k−1), 4 ln10/λ_1]`` of ``evals``.

    With ``given = (start, stop)`` its 10 times are appended (range ``'given'``).
    """
    t_min = LN10x4 / evals[k_max - 1]
    t_max = LN10x4 / evals[1]
    if not t_min < t_max:
        t_max = 10.0 * t_min
    grid = spectral.expspace(t_min, t_max, GRID_POINTS)
    if given is not None:
        grid = np.concatenate([grid, spectral.expspace(given[0], given[1], N_TIMES)])
    return grid


def grid_ranges(given=None):
    """``{range name: indices into the time grid}`` of every tried range."""
    ranges = {name: np.arange(GRID_POINTS)[s] for name, s in HKS_RANGES.items()}
    if given is not None:
        ranges["given"] = np.arange(GRID_POINTS, GRID_POINTS + N_TIMES)
    return ranges


def hks_blocks(evals, evecs, ks, times):
    """``(len(ks), n, t)`` float32: the HKS sums over eigenpairs ``[k_{b−1}, k_b)`` per block."""
    out, start = [], 0
    for k in ks:
        out.append(spectral.heat_kernel_signature(evals[start:k], evecs[:, start:k], times)
                   if k > start else np.zeros((len(evecs), len(times))))
        start = k
    return np.array(out, dtype=np.float32)


def mesh_bundle(v, f, *, k_max, ks, times, given, gps_path, n_jobs=1, surface=None):
    """Spectrum up to ``k_max`` and every descriptor derived from it, for one mesh.

    ``times`` are the HKS times, or ``None`` for the reference mesh, whose own eigenvalues set them
    (:func:`time_grid`; returned as ``"times"``). The GPS at every vertex, transposed (float32,
    ``(k_max − 1, n)``: one row per eigenfunction), goes to ``gps_path`` (``.npy``); the bundle
    keeps its content key. ``surface``: the ``UserMesh`` read, when it is a point cloud or a
    non-manifold mesh (its own Laplacian then, and the unsigned mean curvature).
    """
    clock, cpu = time.perf_counter(), time.process_time()
    robust = surface is not None and (surface.is_cloud or surface.non_manifold)
    if robust:
        evals, evecs = user_spectrum(surface, k_max, None, n_jobs=n_jobs)
    else:
        evals, evecs = _mesh_cache.spectrum(v, f, k_max, "half_cotangent", None, n_jobs=n_jobs)
    spectrum_seconds = time.perf_counter() - clock
    spectrum_cpu = time.process_time() - cpu
    mass = (user_laplacian(surface)[1] if robust
            else spectral.barycenter_vertex_mass_matrix(v, f).diagonal())
    if times is None:
        times = time_grid(evals, k_max, given)
    # stored transposed, (k_max − 1, n): column_products reads blocks of eigenfunctions whole
    gps = np.ascontiguousarray(spectral.global_point_signature(evals, evecs).T, dtype=np.float32)
    gps_path = Path(gps_path)
    meshgeo.atomic_write(gps_path, lambda tmp: np.save(open(tmp, "wb"), gps))
    return {"evals": evals, "area": np.float64(mass.sum()), "times": np.asarray(times),
            "hks": hks_blocks(evals, evecs, ks, times),
            "gps_key": np.array(meshgeo.content_key(gps)), "gps_shape": np.array(gps.shape),
            "phi": evecs[:, :N_TRACKED].astype(np.float32), "mass": mass.astype(np.float32),
            "mean_curvature": (unsigned_mean_curvature(surface) if robust
                               else spectral.mean_curvature(v, f)).astype(np.float32),
            "laplacian": np.array(LAPLACIAN_CODES.index(surface.laplacian if robust
                                                        else "cotangent")),
            "seconds": np.array([spectrum_seconds, time.perf_counter() - clock, spectrum_cpu])}


def mesh_task(path, *, loader, k_max, ks, times, given, gps_dir, threads=1):
    """One mesh file's bundle (:func:`mesh_bundle`), for :func:`eikgeo.runtime.engine.map_meshes`.

    ``loader``: ``'user'`` (read and cleaned like every user mesh) or ``'file'`` (read as is:
    FAUST, or the built-in family written to disk). ``times`` is a tuple of floats, or None for
    the reference mesh. The GPS goes to ``gps_dir/`` :func:`gps_file_name`.
    """
    m = None
    if loader == "user":
        m = read_user_mesh(path, "--meshes", non_manifold=NON_MANIFOLD_SERVED, clouds=True)
        v, f = m.v, m.f
    else:
        v, f, _ = load_mesh_file(path, "mesh")
    return mesh_bundle(v, f, k_max=k_max, ks=ks, times=None if times is None else np.array(times),
                       given=given, gps_path=Path(gps_dir) / gps_file_name(path, k_max),
                       n_jobs=threads, surface=m)


#: The Laplacians of a bundle, by their code in its ``laplacian`` entry.
LAPLACIAN_CODES = ("cotangent", "robust", "point_cloud")


def bundle_laplacians(names, bundles):
    """The Laplacian of every bundle: the report's one line when all are cotangent, else
    ``{mesh: name}`` (:data:`LAPLACIANS`)."""
    codes = [int(b["laplacian"]) if "laplacian" in b else 0 for b in bundles]
    if not any(codes):
        return "half_cotangent, barycentric mass"
    return {name: LAPLACIANS[LAPLACIAN_CODES[c]] for name, c in zip(names, codes)}


def gps_file_name(path, k_max):
    """The GPS file of a mesh file: named by the file's content and ``k_max``."""
    return f"gps-{file_digest(path)[:32]}-k{int(k_max)}.npy"


def bundle_identity():
    """What a cached bundle is a function of besides its file and parameters: this module's code
    (:func:`mesh_task` and its helpers, their constants), the spectral solver's
    (`spectral.cache.algorithm_key`) and that of the :mod:`spectral` and :mod:`meshgeo` modules
    it calls, by :func:`meshgeo.code_key`."""
    from spectral import cache as spectral_cache

    return meshgeo.content_key(
        "eikgeo.parts.classify.mesh_task", GRID_POINTS, N_TIMES, N_TRACKED,
        code_key(__name__, follow_imports=False), spectral_cache.algorithm_key(),
        code_key("spectral.descriptors", "spectral.curvature", "meshgeo.io", "meshgeo.cleaning"))



def _gps_intact(path, bundle):
    try:
        gps = np.load(path, mmap_mode="r")
        return (tuple(gps.shape) == tuple(bundle["gps_shape"])
                and meshgeo.content_key(np.asarray(gps)) == str(bundle["gps_key"]))
    except (OSError, ValueError):
        return False


def mesh_files(collection, folder, clean):
    """``(files, loader)``: the collection's files, or its meshes written to ``folder`` as binary
    PLY (exact coordinates) when they are built in, so that worker processes read files."""
    if collection.paths:
        return [Path(p) for p in collection.paths], "user" if clean else "file"
    return collection_files(collection, folder), "file"  # each verified by its digest


def _count_cache_use(mapped):
    """Count the engine's reads and computations like `cached_arrays`' ones (the report labels a
    part "from the cache" only when nothing was computed)."""
    _io._CACHE_USE["read"] += mapped.cached
    _io._CACHE_USE["computed"] += mapped.computed


def compute_bundles(collection, *, ks, k_max, given, cache_dir, work_dir, n_jobs, progress, quick,
                    clean, scheduler=None, gps_dir=None):
    """Bundles of the meshes through the engine, the HKS time grid, and where the GPS files are.

    The reference (mesh 0) goes first, its eigenvalues set the HKS times of every mesh; then the
    others, in ``min(n_jobs, meshes − 1)`` local worker processes with one thread each (one
    in-process worker with ``n_jobs`` solver threads in ``quick`` mode), or on the Dask cluster
    at ``scheduler``; one progress bar counts every mesh (``progress``: True, or a
    :class:`meshgeo.Progress` to advance). Bundles are cached in ``cache_dir/classify``; the GPS
    files go to ``gps_dir`` (default ``work_dir/gps``; not part of the bundles' key: a scratch
    folder, as they are large and only read once) and built-in meshes to ``work_dir/meshes``.

    Returns ``(collection, bundles, info)``: a mesh whose work fails is left out (named in
    ``info["failures"]``, with a warning), so ``collection`` may be a subset of the one given.

    Raises
    ------
    InputError
        The reference mesh fails, or fewer than two meshes are left.
    ValueError
        The meshes do not share one vertex count.
    """
    engine_dir = None if cache_dir is None else Path(cache_dir) / "classify"
    gps_dir = Path(work_dir) / "gps" if gps_dir is None else Path(gps_dir)
    gps_dir.mkdir(parents=True, exist_ok=True)
    cores = meshgeo.resolve_n_jobs(n_jobs)
    files, loader = mesh_files(collection, Path(work_dir) / "meshes", clean)
    n_vertices = len(collection.load(0)[0])
    k_max = min(k_max, n_vertices - 1)
    ks = [k for k in ks if k <= k_max] or [k_max]
    workers = 1 if quick else max(1, min(cores, len(collection) - 1,
                                         memory_workers(n_vertices, k_max)))
    threads = cores if workers == 1 else 1
    base = {"loader": loader, "k_max": int(k_max), "ks": tuple(int(k) for k in ks),
            "given": None if given is None else tuple(float(t) for t in given)}
    common = {"scheduler": scheduler, "cache_dir": engine_dir, "name": "classify-bundle",
              "identity": bundle_identity(), "unkeyed": {"gps_dir": str(gps_dir.resolve())}}
    clock = time.perf_counter()
    with _mesh_bar(len(files), progress) as bar:
        # the reference first, with every core: its eigenvalues set the HKS times of every mesh
        first = engine.map_meshes(mesh_task, files[:1], params=dict(base, times=None,
                                                                      threads=cores),
                                  n_jobs=1, progress=bar, **common)
        _count_cache_use(first)
        if first.failures:
            raise InputError(f"classification: the reference mesh {collection.names[0]} failed: "
                             f"{first.failures[0].reason}")
        times = first.results[str(files[0])]["times"]
        params = dict(base, times=tuple(float(t) for t in times), threads=threads)
        rest = engine.map_meshes(mesh_task, files[1:], params=params, n_jobs=workers,
                                 progress=bar, **common)
        _count_cache_use(rest)
    results = {**first.results, **rest.results}
    failures = {failure.name: failure.reason for failure in rest.failures}
    kept = [i for i, p in enumerate(files) if str(p) in results]
    if failures:
        warnings.warn("classification leaves out the meshes that failed: " + "; ".join(
            f"{collection.names[i]}: {failures[str(p)]}" for i, p in enumerate(files)
            if str(p) in failures), meshgeo.MeshWarning, stacklevel=2)
    if len(kept) < 2:
        raise InputError(f"classification needs at least two meshes; {len(failures)} of "
                         f"{len(files)} failed ({'; '.join(map(str, rest.failures))})")
    bundles = [results[str(files[i])] for i in kept]
    bad = [collection.names[i] for i, b in zip(kept, bundles) if len(b["mass"]) != n_vertices]
    if bad:
        raise ValueError(f"the meshes must correspond vertex by vertex (one vertex count); "
                         f"{collection.names[0]} has {n_vertices} vertices but "
                         f"{', '.join(bad[:5])} differ")
    info = {"times": times, "ranges": grid_ranges(given), "k_max": k_max, "ks": ks,
            "files": [files[i] for i in kept], "gps_dir": gps_dir, "params": params,
            "reference_params": dict(base, times=None, threads=cores), "common": common,
            "workers": workers, "solver_threads": threads, "cores": cores, "backend": rest.backend,
            "failures": [{"mesh": collection.names[i], "reason": failures[str(p)]}
                         for i, p in enumerate(files) if str(p) in failures],
            "wall_seconds": time.perf_counter() - clock}
    if len(kept) < len(files):
        collection = collection.subset(kept)
    return collection, bundles, info


#: A worker's resident memory besides its spectrum (the interpreter, numpy, scipy, numba).
WORKER_BASE_BYTES = 150 << 20


def worker_bytes(n_vertices, k_max):
    """About the peak memory of one worker: its eigenvectors, the solver's basis of about as
    many, the float32 GPS and the HKS blocks (measured 330–350 MB for FAUST, 6890 × 1000)."""
    return WORKER_BASE_BYTES + 8 * int(n_vertices) * int(k_max) * 3


#: The part's peak beyond one worker's spectrum (measured on a ladder, docs/memory.md): bytes a
#: vertex and a fixed base (the main process's distance matrices, plots and the solver's work).
MEMORY_PER_VERTEX = 30_000
MEMORY_BASE = 365 << 20


def check_memory(collection, k_max):
    """Refuse (`InputError`, one line) a collection of which one worker (one mesh, ``k_max``
    eigenpairs) does not fit in the available memory; the workers are then as many as fit
    (:func:`memory_workers`)."""
    n_vertices = len(collection.load(0)[0])
    k = min(int(k_max), n_vertices - 1)
    need = MEMORY_BASE + MEMORY_PER_VERTEX * n_vertices + worker_bytes(n_vertices, k)
    meshgeo.check_memory(need - WORKER_BASE_BYTES,
                         f"classify on {collection.names[0]} ({n_vertices} vertices, {k} "
                         "eigenpairs a worker)", error=InputError)


def memory_workers(n_vertices, k_max):
    """How many workers fit in the available memory, keeping a quarter of it free (at least 1;
    a large number where the memory is unknown)."""
    free = meshgeo.work.available_memory()
    if free is None:
        return 1 << 16
    return max(1, int(0.75 * free) // worker_bytes(n_vertices, k_max))


def _mesh_bar(total, progress):
    """One bar over every mesh of the part: ``progress`` itself when it is a
    :class:`meshgeo.Progress` (the caller's), else a new one (shown when ``progress`` is True)."""
    if isinstance(progress, meshgeo.Progress):
        return contextlib.nullcontext(progress)
    return engine.mesh_progress(total, progress=bool(progress), desc="classify: meshes")


def gps_files(bundles, info):
    """The GPS file of every bundle, each checked against the content key in its bundle; the
    missing or damaged ones are computed again (the engine recomputes their bundles)."""
    paths = [info["gps_dir"] / gps_file_name(p, info["k_max"]) for p in info["files"]]
    lost = [j for j, (path, b) in enumerate(zip(paths, bundles)) if not _gps_intact(path, b)]
    for start, params in ((0, info["reference_params"]), (1, info["params"])):
        items = [info["files"][j] for j in lost if (j == 0) == (start == 0)]
        if not items:
            continue
        again = engine.map_meshes(mesh_task, items, params=params, n_jobs=info["workers"],
                                  progress=False, recompute=items, **info["common"])
        _count_cache_use(again)
        if again.failures:
            raise InputError("classification: recomputing the lost GPS files failed: "
                             + "; ".join(map(str, again.failures)))
        for j in lost:
            if str(info["files"][j]) in again.results:
                bundles[j] = again.results[str(info["files"][j])]
    return paths


# -------------------------------------------------------------------------- descriptors → distances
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


def column_products(files, *, block_bytes=64 << 20, n_jobs=None):
    """``c[i, j, l] = Σ_v gps_i[l, v] gps_j[l, v]`` for the GPS files, streamed by blocks of rows.

    Each file is a float32 ``(K, n)`` ``.npy`` (one row per eigenfunction ``l``); rows
    ``[r, r + b)`` of every file are read (one contiguous read per file, into a small float32
    buffer, not memory-mapped: the pages of 100 mapped FAUST files would all stay resident, 2.7 GB)
    and gathered into one float64 ``(b, files, n)`` block (about ``block_bytes``, at least one
    row); ``c[:, :, l] = X_l X_lᵀ`` is one BLAS product with inner dimension ``n`` per row ``l``
    (each file read once; only one block is held besides ``c``). Products are accumulated in
    float64. ``n_jobs`` threads (None: every core) share the rows of a block, each with one BLAS
    thread (threaded BLAS on these small products collapses when another process keeps a core
    busy).
    """
    headers = [_npy_layout(path) for path in files]
    (width, n), _ = headers[0]
    if any(shape != (width, n) for shape, _ in headers):
        raise ValueError(f"the GPS files must share one shape; {files[0]} has {(width, n)}")
    count = len(files)
    rows = max(1, min(width, block_bytes // (8 * n * count)))
    c = np.empty((width, count, count))
    block = np.empty((rows, count, n))
    buffer = np.empty((rows, n), dtype=np.float32)
    threads = max(1, min(meshgeo.resolve_n_jobs(n_jobs), rows))

    def products(start, x, part):
        for j in range(part, len(x), threads):
            c[start + j] = x[j] @ x[j].T  # a symmetric rank-n update (BLAS syrk)

    handles = [open(path, "rb") for path in files]
    try:
        with threadpool_limits(limits=1), ThreadPoolExecutor(threads) as pool:
            for start in range(0, width, rows):
                stop = min(width, start + rows)
                x = block[: stop - start]
                for i, (fh, (_, offset)) in enumerate(zip(handles, headers)):
                    part = buffer[: stop - start]
                    fh.seek(offset + start * n * 4)
                    if fh.readinto(memoryview(part).cast("B")) != part.nbytes:
                        raise ValueError(f"{files[i]} is shorter than its header says")
                    x[:, i, :] = part
                list(pool.map(products, [start] * threads, [x] * threads, range(threads)))
    finally:
        for fh in handles:
            fh.close()
    return np.ascontiguousarray(c.transpose(1, 2, 0))


def _npy_layout(path):
    """``(shape, data offset)`` of a C-ordered little-endian float32 ``.npy`` file."""
    with open(path, "rb") as fh:
        version = np.lib.format.read_magic(fh)
        read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                else np.lib.format.read_array_header_2_0)
        shape, fortran, dtype = read(fh)
        offset = fh.tell()
    if fortran or dtype != np.dtype("<f4") or len(shape) != 2:
        raise ValueError(f"{path}: expected a C-ordered float32 (K, n) array; found "
                         f"{dtype}{' Fortran-ordered' if fortran else ''} of shape {shape}")
    return tuple(shape), offset


def gps_distance_matrices(bundles, info, cache_dir):
    """``{(name, k): distance matrix}`` of ``'GPS'`` and ``'GPS sign-aligned'`` for every ``k``,
    from :func:`column_products` of the meshes' GPS files (:func:`gps_distances`); cached by the
    files' content keys and the ``k`` s (``meshes²`` floats per matrix: a rerun needs neither
    the GPS files nor the ``(meshes, meshes, K)`` products, 80 MB for FAUST)."""
    directory = None if cache_dir is None else Path(cache_dir) / "classify"
    ks = [int(k) for k in info["ks"]]
    key = cache_key(gps=[str(b["gps_key"]) for b in bundles], ks=ks)

    def compute():
        c = column_products(gps_files(bundles, info), n_jobs=info.get("cores"))
        out = {f"plain-{k}": d for k, d in gps_distances(c, ks).items()}
        out.update({f"aligned-{k}": d for k, d in gps_distances(c, ks, aligned=True).items()})
        return out

    arrays = cached_arrays(directory, "gps-distances", key, compute)
    return {(name, k): arrays[f"{tag}-{k}"] for k in ks
            for name, tag in (("GPS", "plain"), ("GPS sign-aligned", "aligned"))}


def gps_distances(c, ks, *, aligned=False):
    """``{k: GPS distance matrix}`` of prefixes ``k`` (columns ``1 … k−1``) from
    :func:`column_products`.

    With ``aligned``, each mesh's columns are first flipped to agree in sign with mesh 0's:
    ``s_l^i = sign(c[i, 0, l])``, so ``c → s^i s^j c``.
    """
    if aligned:
        s = np.sign(c[:, 0, :])
        s[s == 0] = 1.0
        c = c * s[:, None, :] * s[None, :, :]
    cumulative = np.cumsum(c, axis=2)
    return {k: _gram_to_distances(cumulative[:, :, min(k - 1, c.shape[2]) - 1]) for k in ks}


def loo_nearest_neighbour_accuracy(D, labels):
    """Share of shapes whose nearest other shape (in ``D``) has the same label."""
    D = np.array(D, dtype=np.float64)
    np.fill_diagonal(D, np.inf)
    nearest = np.argmin(D, axis=1)
    return float(np.mean(np.asarray(labels)[nearest] == np.asarray(labels)))


def separation_ratio(D, labels):
    """Mean over shapes of (nearest other-label distance) / (nearest same-label distance).

    Above 1 when shapes lie nearer their own class; shapes alone in their class are skipped.
    """
    D = np.array(D, dtype=np.float64)
    labels = np.asarray(labels)
    np.fill_diagonal(D, np.inf)
    ratios = []
    for i in range(len(D)):
        same = labels == labels[i]
        same[i] = False
        if same.any() and (~same).sum() > 1:
            other = ~same
            other[i] = False
            ratios.append(D[i, other].min() / max(D[i, same].min(), 1e-300))
    return float(np.mean(ratios)) if ratios else 0.0


def hks_matrix(bundles, k_index, columns):
    """HKS distance matrix with eigenpairs up to block ``k_index`` at the grid ``columns``."""
    return pairwise_distances([b["hks"][:k_index + 1, :, columns].astype(np.float64).sum(axis=0)
                               for b in bundles])


def choose_hks_range(bundles, info, subjects, poses):
    """Score every tried HKS range at the largest k; the chosen one (given, or best subject)."""
    last = len(info["ks"]) - 1
    scores = {}
    for name, columns in info["ranges"].items():
        D = hks_matrix(bundles, last, columns)
        t = info["times"][columns]
        scores[name] = {"start": float(t[0]), "stop": float(t[-1]),
                        "subject": loo_nearest_neighbour_accuracy(D, subjects),
                        "pose": loo_nearest_neighbour_accuracy(D, poses),
                        "separation": separation_ratio(D, subjects)}
    if "given" in scores:
        chosen = "given"
    else:
        chosen = max((n for n in scores),
                     key=lambda n: (scores[n]["subject"], scores[n]["separation"]))
    return scores, chosen


def descriptor_distances(bundles, info, chosen, gps):
    """``{(descriptor, k): (n_shapes, n_shapes) L2 distance matrix}`` for every descriptor and k;
    ``gps``: :func:`gps_distance_matrices`."""
    ks = info["ks"]
    columns = info["ranges"][chosen]
    out = {}
    for b_index, k in enumerate(ks):
        out["ShapeDNA", k] = pairwise_distances([b["area"] * b["evals"][1:k] for b in bundles])
        out["GPS", k] = gps["GPS", k]
        out["GPS sign-aligned", k] = gps["GPS sign-aligned", k]
        out["HKS", k] = hks_matrix(bundles, b_index, columns)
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
        entry = {"flips": int(np.sum(diag < -0.5)),
                 "swaps": int(np.sum(best != np.arange(1, len(C)))),
                 "abs_diag": float(np.mean(np.abs(diag)))}
        (same if subjects[i] == subjects[0] else other).append(entry)

    def summary(entries):
        if not entries:
            return {"meshes": 0, "mean_sign_flips": 0.0, "mean_order_swaps": 0.0,
                    "mean_abs_cosine": 0.0}
        return {"meshes": len(entries),
                "mean_sign_flips": float(np.mean([r["flips"] for r in entries])),
                "mean_order_swaps": float(np.mean([r["swaps"] for r in entries])),
                "mean_abs_cosine": float(np.mean([r["abs_diag"] for r in entries]))}

    return {"same_subject_as_reference": summary(same), "other_subjects": summary(other),
            "tracked_eigenfunctions": int(ref.shape[1] - 1)}


def family_distortion(collection, cache_dir, n_jobs, n_sources=40):
    """Within- vs between-subject geodesic distortion of the built-in family (cached)."""
    def compute():
        v0, _ = collection.load(0)
        sources = np.linspace(0, len(v0) - 1, n_sources).astype(np.int64)
        d = np.array([fmm.geodesic_matrix(*collection.load(i), sources, n_jobs=n_jobs)
                      for i in range(len(collection))], dtype=np.float32)
        return {"d": d}

    directory = None if cache_dir is None else Path(cache_dir) / "classify"
    d = cached_arrays(directory, "family-geodesics",
                      cache_key(keys=list(collection.keys), n=n_sources), compute)["d"]
    out = geodesic_distortion(d, collection.subjects, collection.poses)
    out["sources"] = n_sources
    return out


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, faust=None,
        meshes=None, labels=None, k=None, hks_times=None, scheduler=None):
    """Descriptors of every mesh, distance matrices, MDS plots and nearest-neighbour accuracy.

    The per-mesh work runs through :func:`eikgeo.runtime.engine.map_meshes`: ``n_jobs`` local worker
    processes (None: all cores), at most one per mesh, each on one thread (in ``quick`` mode one
    in-process worker whose eigensolver uses ``n_jobs`` threads), or the Dask cluster at
    ``scheduler`` (default ``$EIKGEO_SCHEDULER``). A mesh whose work fails is named in a warning
    and in ``numbers["failures"]`` and left out.
    """
    collection, has_pose, subject_names, pose_names = select_collection(meshes, labels, faust,
                                                                        quick=quick)
    ks = list(k or (QUICK_KS if quick else KS))
    check_memory(collection, max(ks))
    part_dir = Path(out_dir) / PART
    part_dir.mkdir(parents=True, exist_ok=True)
    # the GPS files (27.5 MB per FAUST mesh) live only as long as the run: what is kept are the
    # distance matrices made from them
    with tempfile.TemporaryDirectory(prefix="eikgeo-classify-") as scratch:
        work_dir = Path(scratch) if cache_dir is None else Path(cache_dir) / "classify"
        if scheduler is not None and cache_dir is not None:
            gps_dir = Path(cache_dir) / "classify" / "gps"  # a shared folder the workers can reach
        else:
            gps_dir = Path(scratch) / "gps"
        collection, bundles, info = compute_bundles(
            collection, ks=ks, k_max=max(ks), given=hks_times, cache_dir=cache_dir,
            work_dir=work_dir, n_jobs=n_jobs, progress=progress, quick=quick,
            clean=meshes is not None, scheduler=scheduler, gps_dir=gps_dir)
        clock = time.perf_counter()
        gps = gps_distance_matrices(bundles, info, cache_dir)  # reads the GPS files if needed
        gps_seconds = time.perf_counter() - clock
        for path in gps_dir.glob("gps-*.npy"):  # not left in the cache (the scheduler's case)
            path.unlink(missing_ok=True)
    subjects, poses = collection.subjects, collection.poses
    hks_scores, chosen = choose_hks_range(bundles, info, subjects, poses)
    distances = descriptor_distances(bundles, info, chosen, gps)
    numbers = summarise(collection, bundles, info, distances, hks_scores, chosen, has_pose,
                        subject_names, pose_names)
    numbers["analysis_seconds"] = round(time.perf_counter() - clock, 3)
    numbers["gps_products_seconds"] = round(gps_seconds, 3)
    numbers["failures"] = info["failures"]
    if faust is None and meshes is None:
        numbers["geodesic_distortion"] = family_distortion(collection, cache_dir, n_jobs)
    numbers["words"] = words(numbers)
    embeddings = {key: meshgeo.classical_mds(D, 2) for key, D in distances.items() if np.ptp(D) > 0}
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, collection.description, __name__, texts.__name__)
    figures = _mesh_cache.cached_figures(
        cache_dir, part_dir, key,
        lambda: _figures(part_dir, collection, bundles, info, embeddings, distances, numbers))
    numbers["figures_seconds"] = round(time.perf_counter() - clock, 3)
    return part_result(PART, TITLE, figures, numbers, answers(numbers), collection.description,
                       item=ITEM, rows=rows(numbers))


def summarise(collection, bundles, info, distances, hks_scores, chosen, has_pose, subject_names,
              pose_names):
    """The part's numbers from the distance matrices."""
    subjects, poses = collection.subjects, collection.poses
    accuracy = {}
    for (name, k), D in distances.items():
        label = name if k is None else f"{name} k={k}"
        accuracy[label] = {"subject": loo_nearest_neighbour_accuracy(D, subjects)}
        if has_pose:
            accuracy[label]["pose"] = loo_nearest_neighbour_accuracy(D, poses)
    k_max = info["ks"][-1]
    iu = np.triu_indices(len(collection), 1)
    stability = {}
    for (name, k), D in distances.items():
        if k is not None and k != k_max and len(iu[0]) > 1:
            stability[f"{name} k={k}"] = float(np.corrcoef(D[iu], distances[name, k_max][iu])[0, 1])
    spectrum_seconds = np.array([b["seconds"][0] for b in bundles])
    return {
        "meshes": len(collection), "mesh_names": list(collection.names),
        "has_pose": bool(has_pose),
        "subject_ids": [int(s) + 1 for s in subjects], "pose_ids": [int(p) + 1 for p in poses],
        "subject_names": subject_names, "pose_names": pose_names,
        "classes": int(max(len(np.unique(subjects)), len(np.unique(poses)) if has_pose else 1)),
        "vertices": int(len(bundles[0]["mass"])), "ks": info["ks"],
        "laplacian": bundle_laplacians(collection.names, bundles),
        "gps_vertices": int(len(bundles[0]["mass"])),
        "hks_ranges": hks_scores, "hks_chosen": chosen,
        "hks_chosen_times": [float(t) for t in info["times"][info["ranges"][chosen]]],
        "accuracy": accuracy, "distance_correlation_with_kmax": stability,
        "sign_and_order": sign_order_statistics(bundles, subjects),
        "spectrum_seconds_per_mesh_median": float(np.median(spectrum_seconds)),
        "descriptor_wall_seconds": round(info["wall_seconds"], 3),
        "workers": info["workers"], "solver_threads": info["solver_threads"],
    }


# --------------------------------------------------------------------------- answers
def _best(accuracy, what, prefix=None):
    items = [(k, v[what]) for k, v in accuracy.items()
             if what in v and (prefix is None or k.startswith(prefix))]
    return max(items, key=lambda kv: kv[1])


def words(x):
    """Run-dependent words and sentences of the answers, chosen and filled from the numbers."""
    acc, ks, has_pose = x["accuracy"], x["ks"], x["has_pose"]
    pct = lambda a: f"{100 * a:.0f}%"  # noqa: E731
    kmax = ks[-1]
    out = {"kmax": kmax, "chance": 1.0 / x["classes"]}
    out["table"] = "; ".join(
        f"{name}: subject {pct(a['subject'])}" + (f", pose {pct(a['pose'])}" if has_pose else "")
        for name, a in acc.items())
    best_subject = _best(acc, "subject")
    out["best_subject"], out["best_subject_acc"] = best_subject
    if has_pose:
        name, value = _best(acc, "pose")
        out["pose_best"] = texts.POSE_BEST.format(
            name=name, acc=value, chance=out["chance"],
            relation="" if value > out["chance"] else texts.POSE_AT_CHANCE)
    else:
        out["pose_best"] = texts.NO_POSE

    def top(prefixes, what):
        """The label (one descriptor at one k) of the best ``what`` accuracy, and its scores."""
        items = [(n, a) for n, a in acc.items() if n.startswith(prefixes) and what in a]
        return max(items, key=lambda na: na[1][what])

    def score(label, scores, template=texts.SCORE):
        pose = texts.SCORE_POSE.format(pose=scores["pose"]) if has_pose else ""
        return template.format(label=label, subject=scores["subject"], pose=pose)

    label, scores = top(("ShapeDNA", "HKS"), "subject")
    out["intrinsic"], out["intrinsic_subject"] = score(label, scores), scores["subject"]
    out["intrinsic_pose"] = ""
    if has_pose:
        pose_label, pose_scores = top(("ShapeDNA", "HKS"), "pose")
        out["intrinsic_pose"] = texts.INTRINSIC_POSE_BEST.format(
            score=score(pose_label, pose_scores))
    out["intrinsic_verdict"] = (texts.INTRINSIC_POSE
                                if has_pose and pose_scores["pose"] >= out["intrinsic_subject"]
                                else texts.INTRINSIC_BODY)
    out["curv"] = score("mean curvature", acc["mean curvature"], texts.SCORE_CURVATURE)
    gps, gpsa = top(("GPS k",), "subject"), top(("GPS sign-aligned",), "subject")
    out["gps"], out["gpsa"] = score(*gps), score(*gpsa)
    out["gps_subject"], out["gpsa_subject"] = gps[1]["subject"], gpsa[1]["subject"]
    out["gps_verdict"] = (
        texts.GPS_SIGNS_MATTER.format(lost=100 * (out["gpsa_subject"] - out["gps_subject"]))
        if out["gpsa_subject"] > out["gps_subject"] else texts.GPS_SIGNS_DO_NOT)
    g = x.get("geodesic_distortion")
    out["distortion"] = "" if g is None else texts.DISTORTION.format(
        within=g["within_subject"], within_max=g["within_subject_max"],
        between=g["between_subjects"], between_min=g["between_subjects_min"])
    bandwidth = []
    for name in ("ShapeDNA", "GPS", "HKS"):
        bandwidth.append(f"{name} (subject" + ("/pose" if has_pose else "") + ") " + ", ".join(
            f"k={k}: {pct(acc[f'{name} k={k}']['subject'])}"
            + (f"/{pct(acc[f'{name} k={k}']['pose'])}" if has_pose else "") for k in ks))
    out["bandwidth"] = "; ".join(bandwidth)
    stab = x["distance_correlation_with_kmax"]
    out["stability"] = ", ".join(f"{n} {v:.3f}" for n, v in stab.items()) or "only one k"
    gps_corr = [v for n, v in stab.items() if n.startswith("GPS k")]
    lowest = min(gps_corr) if gps_corr else 1.0
    out["gps_change"] = (texts.GPS_STABLE if lowest > 0.95 else texts.GPS_CHANGES).format(
        corr=lowest, kmax=kmax)
    r = x["hks_ranges"]
    out["ranges"] = "; ".join(texts.RANGE_ONE.format(
        name=name, start=s["start"], stop=s["stop"], subject=s["subject"],
        pose=pct(s["pose"]) if has_pose else "not scored", sep=s["separation"])
                              for name, s in r.items())
    chosen = x["hks_chosen"]
    out["chosen"] = chosen
    out["chosen_start"], out["chosen_stop"] = r[chosen]["start"], r[chosen]["stop"]
    out["why"] = texts.WHY_GIVEN if chosen == "given" else texts.WHY_CRITERION
    so = x["sign_and_order"]
    same, other = so["same_subject_as_reference"], so["other_subjects"]
    out.update(tracked=so["tracked_eigenfunctions"], same_flips=same["mean_sign_flips"],
               same_swaps=same["mean_order_swaps"], same_cos=same["mean_abs_cosine"],
               other_flips=other["mean_sign_flips"], other_swaps=other["mean_order_swaps"],
               other_cos=other["mean_abs_cosine"])
    return out


def answers(x):
    """The answers of item 2.6, filled from the numbers."""
    def fields(*names):
        return {n: ["words", n] for n in names}

    return [
        answer(ITEM, texts.Q_TABLE, texts.A_TABLE, x, **fields("table", "chance")),
        answer(ITEM, texts.Q_BEST, texts.A_BEST, x, **fields(
            "best_subject", "best_subject_acc", "pose_best", "intrinsic", "intrinsic_pose",
            "intrinsic_verdict", "curv", "gps", "gpsa", "gps_verdict", "distortion")),
        answer(ITEM, texts.Q_BANDWIDTH, texts.A_BANDWIDTH, x,
               **fields("bandwidth", "kmax", "stability", "gps_change")),
        answer(ITEM, texts.Q_HKS, texts.A_HKS, x,
               **fields("kmax", "ranges", "chosen", "chosen_start", "chosen_stop", "why")),
        answer(ITEM, texts.Q_PROBLEMS, texts.A_PROBLEMS, x, vertices=["gps_vertices"], **fields(
            "tracked", "same_flips", "same_swaps", "same_cos", "other_flips", "other_swaps",
            "other_cos")),
    ]


def rows(x):
    """Table rows: the accuracy of every descriptor and k, and of each tried HKS range."""
    out = []
    for name, a in x["accuracy"].items():
        for what in a:
            out.append(row(ITEM, f"{name}: {what} 1-NN accuracy", ["accuracy", name, what],
                           digits=2))
    for name in x["hks_ranges"]:
        out.append(row(ITEM, f"HKS range {name}: subject 1-NN accuracy at k = {x['ks'][-1]}",
                       ["hks_ranges", name, "subject"], digits=2))
    return out


# --------------------------------------------------------------------------- figures
def _label_bar(fig, ax, sc, n_labels, what):
    bar = fig.colorbar(sc, ax=ax, ticks=range(n_labels), fraction=0.05, pad=0.02, aspect=15,
                       boundaries=np.arange(n_labels + 1) - 0.5)
    bar.set_ticklabels([str(i + 1) for i in range(n_labels)])  # ids 1..n as in the assignment
    bar.set_label(f"{what} id")


def _figures(part_dir, collection, bundles, info, embeddings, distances, numbers):
    with print_style():
        return _drawn_figures(part_dir, collection, bundles, info, embeddings, distances,
                              numbers)


def _mds_figure(part_dir, name, embeddings, labelings, bundles, numbers):
    """The MDS embeddings of one descriptor, full width: one column per bandwidth k and one row
    per labelling (one colour bar per row), or, for one k, the labellings side by side."""
    accuracy, stability = numbers["accuracy"], numbers["distance_correlation_with_kmax"]
    keys = [key for key in embeddings if key[0] == name]
    grid = (len(labelings), len(keys)) if len(keys) > 1 else (1, len(labelings))
    fig, axes = plt.subplots(*grid, figsize=(FULL_WIDTH_IN, 2.2 * grid[0] + 0.1), squeeze=False,
                             layout="constrained")
    for c, key in enumerate(keys):
        X = embeddings[key]
        label = name if key[1] is None else f"{name} k={key[1]}"
        for r, (labels, what) in enumerate(labelings):
            ax = axes[r, c] if len(keys) > 1 else axes[0, r]
            sc = ax.scatter(X[:, 0], X[:, 1], c=labels, cmap="tab10", vmin=-0.5, vmax=9.5,
                            s=14, edgecolors="black", linewidths=0.3)
            title = f"{label}\nby {what}: 1-NN {100 * accuracy[label][what]:.0f}%"
            if label in stability and r == 0:
                title += f"\ncorr. with k={numbers['ks'][-1]}: {stability[label]:.3f}"
            ax.set_title(title)
            ax.set_xlabel("MDS axis 1")
            if ax.get_subplotspec().is_first_col() or len(keys) == 1:
                ax.set_ylabel("MDS axis 2")
            ax.set_aspect("equal", adjustable="datalim")
            ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
            ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
            if len(keys) == 1:
                _label_bar(fig, ax, sc, int(labels.max()) + 1, what)
            elif c == len(keys) - 1:
                _label_bar(fig, axes[r, :].tolist(), sc, int(labels.max()) + 1, what)
    slug = name.lower().replace(" ", "_").replace("-", "_")
    two = len(labelings) > 1
    caption = texts.CAPTION_MDS.format(
        name=name, n=len(bundles),
        labels=("subject (top row) and pose (bottom row)" if len(keys) > 1
                else "subject (left) and pose (right)") if two else "subject",
        rows="" if len(keys) == 1 else ", one column per bandwidth k")
    if name.startswith("GPS"):
        caption += texts.CAPTION_GPS_NOTE
    return save_figure(fig, part_dir / f"mds_{slug}.png", bbox_inches=None).name, caption


def _drawn_figures(part_dir, collection, bundles, info, embeddings, distances, numbers):
    out = []
    accuracy, has_pose = numbers["accuracy"], numbers["has_pose"]
    subjects, poses = collection.subjects, collection.poses
    labelings = [(subjects, "subject")] + ([(poses, "pose")] if has_pose else [])
    order = ["ShapeDNA", "GPS", "GPS sign-aligned", "HKS", "mean curvature"]
    names = sorted({name for name, _ in embeddings}, key=order.index)
    for name in names:
        out.append(_mds_figure(part_dir, name, embeddings, labelings, bundles, numbers))

    # the HKS figure (a full page) first: the two small figures after it share a page
    out.append(_hks_figure(part_dir, collection, bundles, info, numbers))

    keys = [key for key in distances
            if key[1] in (None, info["ks"][-1]) and key[0] != "GPS sign-aligned"]
    fig, axes = plt.subplots(1, len(keys), figsize=(FULL_WIDTH_IN, 2.0), squeeze=False,
                             layout="constrained")
    for ax, key in zip(axes[0], keys):
        im = ax.imshow(distances[key], cmap="viridis")
        ax.xaxis.set_major_locator(MaxNLocator(nbins=3, integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=3, integer=True))
        ax.set_title(key[0] if key[1] is None else f"{key[0]}\nk={key[1]}")  # two lines: no overlap
        ax.set_xlabel("shape index")
        if ax is axes[0, 0]:
            ax.set_ylabel("shape index")
        bar = fig.colorbar(im, ax=ax, fraction=0.08, pad=0.03, aspect=15)
        bar.ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
    out.append((save_figure(fig, part_dir / "distance_matrices.png", bbox_inches=None).name,
                texts.CAPTION_MATRICES))

    # half width; the legend above the bars, never over them
    fig, ax = plt.subplots(figsize=(HALF_WIDTH_IN, 0.17 * len(accuracy) + 1.1),
                           layout="constrained")
    labels = list(accuracy)
    y = np.arange(len(labels))
    ax.barh(y - 0.2, [accuracy[k]["subject"] for k in labels], height=0.4, label="subject")
    if has_pose:
        ax.barh(y + 0.2, [accuracy[k]["pose"] for k in labels], height=0.4, label="pose")
    ax.set_yticks(y)
    ax.set_yticklabels(labels)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.axvline(1.0 / numbers["classes"], color="grey", lw=0.8, ls="--",
               label=f"chance ({numbers['classes']} classes)")
    ax.set_xlabel("leave-one-out 1-NN accuracy")
    fig.legend(loc="outside upper center", ncols=3, frameon=False, columnspacing=1.0,
               handlelength=1.5)
    out.append((save_figure(fig, part_dir / "accuracy.png", bbox_inches=None).name,
                texts.CAPTION_ACCURACY))
    return out


def _pair(collection):
    """Two meshes of one subject (an isometric pair), or the first two."""
    s = collection.subjects
    for i in range(len(s)):
        same = np.flatnonzero(s == s[i])
        if len(same) > 1:
            return [int(same[0]), int(same[1])]
    return [0, 1]


def _hks_figure(part_dir, collection, bundles, info, numbers):
    """Every tried HKS range (rows) at its first, middle and last time (column pairs), on both
    meshes of an isometric pair, with one colour bar below each pair: full width, panels large
    enough to read (the figure once showed five times on two rows per range, 40 panels)."""
    pair = _pair(collection)
    meshes = [collection.load(i) for i in pair]
    ranges = info["ranges"]
    n_times = len(next(iter(ranges.values())))
    shown = sorted({0, (n_times - 1) // 2, n_times - 1})
    fig, axes = mesh_figure(len(ranges), 2 * len(shown), aspect=1.6, max_panel_height=1.9,
                            margins=Margins(left=0.22, top=0.36, bottom=0.34, row_gap=0.52,
                                            col_gap=0.0))
    height = fig.get_size_inches()[1]
    for ax, i in zip(axes[0], [i for _ in shown for i in pair]):  # the meshes, over the times
        box = ax.get_position()
        fig.text((box.x0 + box.x1) / 2, 1 - 0.03 / height, collection.names[i], ha="center",
                 va="top")
    for r, (name, columns) in enumerate(ranges.items()):
        for c, j in enumerate(shown):
            column = columns[j]
            values = []
            for i in pair:
                h = bundles[i]["hks"][:, :, column].astype(np.float64).sum(axis=0)
                m = bundles[i]["mass"].astype(np.float64)
                # HKS over its mean: at large t it tends to 1/area everywhere, and the pair's
                # small area difference would otherwise fill the colour range
                values.append(np.log10(np.maximum(h / (np.sum(m * h) / m.sum()), 1e-300)))
            norm = value_norm(np.concatenate(values), robust=1.0)
            cells = axes[r, 2 * c:2 * c + 2]
            for q, ax in enumerate(cells):
                v, f = meshes[q]
                if len(f) == 0:  # a point cloud: drawn as its points
                    mappable = plot_cloud(ax, v, values[q], cmap="inferno", norm=norm,
                                          up=collection.up)
                else:
                    mappable = plot_mesh(ax, v, f, values[q], cmap="inferno", norm=norm,
                                         up=collection.up)
            box = cells[0].get_position().union([a.get_position() for a in cells])
            fig.text((box.x0 + box.x1) / 2, box.y1 + 0.02 / fig.get_size_inches()[1],
                     f"t = {info['times'][column]:.3g}", ha="center", va="bottom")
            bar = colorbar(fig, mappable, cells, shrink=0.7, side="bottom", pad=0.03,
                           thickness=0.07)
            bar.ax.xaxis.set_major_locator(MaxNLocator(nbins=3))
            bar.ax.xaxis.set_major_formatter(FuncFormatter(_short_number))
        chosen = "*" if name == numbers["hks_chosen"] else ""
        row_label(fig, axes[r], f"{name}{chosen}")
    caption = texts.CAPTION_HKS.format(kmax=info["ks"][-1], a=collection.names[pair[0]],
                                       b=collection.names[pair[1]], shown=len(shown),
                                       times=n_times,
                                       given=", and the range given" if "given" in ranges else "",
                                       chosen=numbers["hks_chosen"])
    return _save_mesh_figure(fig, part_dir / "hks_times.png").name, caption


def _short_number(x, _position=None):
    """A tick label of two significant digits with a true minus sign."""
    return f"{x:.2g}".replace("-", "−")


def _save_mesh_figure(fig, path):
    """:func:`save_figure` with the tight bounding box found with the meshes hidden: the box
    of the titles and colour bars (a mesh stays inside its axes), so that the 3-D collections of
    13776 faces each are projected and drawn once, not twice (measured 2.2 -> 1.8 s for ten
    FAUST panels)."""
    meshes = [c for ax in fig.axes for c in ax.collections if isinstance(c, Poly3DCollection)]
    for mesh in meshes:
        mesh.set_visible(False)
    box = fig.get_tightbbox(fig.canvas.get_renderer())
    for mesh in meshes:
        mesh.set_visible(True)
    full = fig.bbox_inches
    box = Bbox.from_extents(min(box.x0, full.x0), min(box.y0, full.y0), max(box.x1, full.x1),
                            max(box.y1, full.y1))  # drawn at its printed width: never cropped
    return save_figure(fig, path, bbox_inches=box)
