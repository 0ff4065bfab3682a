"""Part 4 — canonical forms: classical MDS into R³ and spherical MDS onto S² of geodesic distances.

For each mesh (the assignment's ``man1`` and ``man2`` by default, cleaned first: the files carry
duplicated faces and non-manifold edges; or one or two ``--mesh`` files), the all-pairs
fast-marching geodesic matrix ``D`` is embedded by classical MDS in R³ and by spherical MDS on a
sphere. ``D̂`` is then recomputed on each embedding in two ways, and ``‖D − D̂‖_F`` reported for
both:

- *mesh geodesics*: fast marching on the embedded mesh (the same faces, the embedded positions) —
  the assignment's "geodesic distance matrix recomputed on the resulting shape";
- *embedding distances*: Euclidean distances in R³, great-circle distances on S² — the distances
  MDS actually fits.

The canonical forms are written as ``<mesh>_mds_classical.ply`` and ``<mesh>_mds_spherical.ply``
(the mesh's faces on the embedded vertices). See ``docs/mds.md``.
"""

import time
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from scipy.spatial.distance import cdist

import fmm
import meshgeo
from eikgeo.parts.shared.datasets import man_pair
from eikgeo.parts.shared.mesh_plotting import (
    GEODESICS,
    Margins,
    colorbar,
    column_titles,
    mesh_figure,
    output_file,
    plot_cloud,
    plot_mesh,
    plot_points,
    read_user_mesh,
    require_inputs,
    row_label,
    unique_names,
    value_norm,
)
from eikgeo.parts.texts import mds as texts
from eikgeo.report.answers import answer, row
from eikgeo.runtime import mesh_cache as _mesh_cache
from eikgeo.runtime.io import (
    InputError,
    cache_key,
    cached_arrays,
    part_folder,
    part_result,
    save_figure,
)
from eikgeo.runtime.options import ASSETS, Option, existing_file
from eikgeo.runtime.print_size import FULL_WIDTH_IN, print_style

PART = "mds"
ITEM = "1.4"
TITLE = "Canonical forms: classical MDS (R³) and spherical MDS (S²) of geodesic distances"
METHODS = ("classical", "spherical")
DISTANCES = ("mesh_geodesic", "embedding")
#: The one warning expected while marching on an embedding: its folded faces may be degenerate.
#: Anything else (a damaged cache file above all) is shown.
DEGENERATE_FACES_WARNING = r"\d+ of \d+ faces are degenerate"
#: The spherical probe with a free radius is expected to flatten (that is its finding).
FLATTENING_WARNING = r"spherical_mds: the fitted radius"

#: Memory of the part on one mesh (measured, docs/memory.md): the float64 all-pairs geodesic
#: matrix, one recomputed matrix at a time and the marcher's work (bytes a pair of vertices; 23
#: measured at 10 242 vertices), a per-vertex part and a fixed base.
MEMORY_PER_PAIR = 32
MEMORY_PER_VERTEX = 2_000
MEMORY_BASE = 250 << 20


def memory_needed(n_vertices):
    """Estimated peak bytes of the part on a mesh of ``n_vertices`` (see docs/memory.md)."""
    n = int(n_vertices)
    return MEMORY_BASE + MEMORY_PER_VERTEX * n + MEMORY_PER_PAIR * n * n


OPTIONS = (
    ASSETS,
    Option("mesh", "a mesh (.ply/.off/.obj; cleaned, non-manifold edges kept) or a point cloud "
           "(.xyz/.pts/.npy, .ply of vertices only) to embed; give it once or twice "
           "(default: man1.ply and man2.ply from --assets, or built-in stand-ins)",
           existing_file, repeat=True, metavar="PATH"),
)


#: How a non-manifold mesh is served, said in the warning.
NON_MANIFOLD_SERVED = "geodesics by fast marching on the mesh as it is (fmm.MeshMarcher marches "\
    "any triangle soup)"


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


def embed(D, *, probe=True, n_jobs=None):
    """Classical MDS into R³ and spherical MDS onto S² of ``D``: ``{method: (points, info)}``.

    The sphere's radius is fixed at ``R = max(D) / π``, so the surface's diameter becomes half a
    great circle. ``info`` of the spherical embedding also holds a probe with the radius free:
    for these elongated shapes the optimal radius keeps growing (the sphere flattens towards a
    plane) and the iteration does not converge, so that run is only reported (skipped without
    ``probe``).
    """
    X, eig = meshgeo.classical_mds(D, 3, return_eigenvalues=True)
    S, info = meshgeo.spherical_mds(D, radius=float(D.max()) / np.pi, return_info=True,
                                    n_jobs=n_jobs)
    info = {k: info[k] for k in ("radius", "relative_stress", "n_iter", "converged")}
    if probe:
        with warnings.catch_warnings():  # the flattening warning is expected: it is the finding
            warnings.filterwarnings("ignore", message=FLATTENING_WARNING,
                                    category=meshgeo.MeshWarning)
            _, free = meshgeo.spherical_mds(D, radius="fit", max_iter=FREE_RADIUS_ITERATIONS,
                                            return_info=True, n_jobs=n_jobs)
        info.update(free_radius=free["radius"], free_relative_stress=free["relative_stress"],
                    free_converged=free["converged"], free_iterations=free["n_iter"])
    return {"classical": (X, {"eigenvalues": eig}), "spherical": (S, info)}


def cached_embed(D, cache_dir, label, *, probe=True, n_jobs=None):
    """:func:`embed`, cached on the content of ``D`` and the code of `meshgeo.mds`."""
    key = cache_key(D=meshgeo.content_key(np.ascontiguousarray(D)),
                    free_iterations=FREE_RADIUS_ITERATIONS if probe else 0,
                    code=meshgeo.code_key("meshgeo.mds"))

    def compute():
        e = embed(D, probe=probe, n_jobs=n_jobs)
        info = e["spherical"][1]
        return {"classical": e["classical"][0], "eigenvalues": e["classical"][1]["eigenvalues"],
                "spherical": e["spherical"][0],
                **{f"info_{k}": np.asarray(v) for k, v in info.items()}}

    directory = None if cache_dir is None else Path(cache_dir) / "mds"
    a = cached_arrays(directory, f"mds-{label}", key, compute)
    info = {k[5:]: a[k].item() for k in a if k.startswith("info_")}
    return {"classical": (a["classical"], {"eigenvalues": a["eigenvalues"]}),
            "spherical": (a["spherical"], info)}


def embedded_geodesics(X, f, cache_dir, n_jobs):
    """Geodesic matrix on the embedded mesh ``(X, f)``: its degenerate faces are expected (folds).

    Only that warning is silenced; a damaged-cache warning (or any other) reaches the user.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=DEGENERATE_FACES_WARNING,
                                category=meshgeo.MeshWarning)
        return _mesh_cache.geodesic_matrix(X, f, cache_dir, n_jobs=n_jobs)


def cloud_geodesics(mesh, cache_dir, n_jobs):
    """``(faces, D)`` of a point cloud: the triangles :class:`fmm.PointCloudMarcher` marches
    (the embedded forms are re-marched on them) and its all-pairs distances, cached.

    Raises
    ------
    InputError
        The cloud's local triangulations fall apart (some distances infinite): the embedding
        needs one connected surface.
    """
    def compute():
        marcher = fmm.PointCloudMarcher(mesh.v)
        return {"faces": marcher.faces, "D": marcher.distances(n_jobs=n_jobs)}

    key = cache_key(points=meshgeo.content_key(np.ascontiguousarray(mesh.v)), kind="cloud")
    directory = None if cache_dir is None else Path(cache_dir) / "mds"
    a = cached_arrays(directory, "mds-cloud-geodesics", key, compute)
    D = a["D"]
    if not np.isfinite(D).all():
        unreached = int((~np.isfinite(D[0])).sum())
        raise InputError(f"--mesh {mesh.name}: the point cloud's local triangulations fall apart "
                         f"({unreached} of {len(D)} points unreachable from point 0); MDS needs "
                         "the distances between all points: sample the surface more densely")
    return a["faces"], D


def degenerate_face_count(X, f):
    """Faces of ``(X, f)`` with a repeated index or (numerically) zero area."""
    return int(len(meshgeo.degenerate_faces(f)) + len(meshgeo.zero_area_faces(X, f)))


# --------------------------------------------------------------------------- inputs
def select_meshes(mesh=None, assets=None, *, quick=False):
    """One or two meshes: ``--mesh`` files, man1/man2 from ``assets``, or the built-in pair.

    Every missing file is named before any is read.
    """
    if mesh:
        paths = [Path(p) for p in mesh]
        if len(paths) > 2:
            raise InputError(f"--mesh: give one mesh or a pair; got {len(paths)}")
        require_inputs(paths, "--mesh")
        meshes = [read_user_mesh(p, "--mesh", non_manifold=NON_MANIFOLD_SERVED, clouds=True)
                  for p in paths]
    elif assets is not None:
        paths = [Path(assets) / f"man{i}.ply" for i in (1, 2)]
        require_inputs(paths, "assignment mesh")
        meshes = [read_user_mesh(p, "assignment mesh", up="z") for p in paths]
    else:
        meshes = man_pair(None, quick=quick)
    unique_names(meshes)
    return meshes


# --------------------------------------------------------------------------- compute
#: pairs of vertices a mesh's Shepard diagram shows (a random sample of the upper triangle)
SHEPARD_PAIRS = 20000
#: rows of D compared with a recomputed matrix at a time (no (n, n) temporaries)
COMPARE_ROWS = 256


def upper_pairs(flat, n):
    """``(i, j)`` of the pairs numbered ``flat`` in the row-major upper triangle (``i < j``) of an
    ``n x n`` matrix: ``np.triu_indices(n, 1)`` at ``flat``, without its ``n²`` indices."""
    flat = np.asarray(flat, dtype=np.int64)
    rows = np.arange(n, dtype=np.int64)
    starts = rows * n - rows * (rows + 1) // 2  # pairs before row i
    i = np.searchsorted(starts, flat, side="right") - 1
    return i, flat - starts[i] + i + 1


def compare(D, D_hat):
    """``(meshgeo.embedding_error(D, D_hat), mean of D_hat / D over D > 0)``, the mean a block
    of rows at a time (as the error is), so no (n, n) temporary is made.

    Raises
    ------
    ValueError
        ``D_hat`` holds NaN or inf (from `meshgeo.embedding_error`).
    """
    error = meshgeo.embedding_error(D, D_hat)
    ratio_sum, count = 0.0, 0
    for start in range(0, len(D), COMPARE_ROWS):
        a, b = D[start:start + COMPARE_ROWS], D_hat[start:start + COMPARE_ROWS]
        positive = a > 0
        ratio_sum += float(np.sum(b[positive] / a[positive]))
        count += int(positive.sum())
    return error, ratio_sum / count


def compute_mesh(mesh, cache_dir, n_jobs, probe, pair_rng):
    """Geodesic matrix, both embeddings and the recomputed distances of one mesh (a dict).

    A recomputed matrix is reduced to its numbers (`compare`) and its values at the Shepard
    diagram's pairs (drawn from ``pair_rng``) as soon as it is made, so one is held at a time
    beside ``D``.
    """
    timings = {}
    clock = time.perf_counter()
    if mesh.is_cloud:
        v, kept = mesh.v, np.arange(len(mesh.v))
        f, D = cloud_geodesics(mesh, cache_dir, n_jobs)
    else:
        v, f, kept = largest_component(mesh.v, mesh.f)
        D = _mesh_cache.geodesic_matrix(v, f, cache_dir, n_jobs=n_jobs)
    timings["geodesic_matrix_s"] = time.perf_counter() - clock
    clock = time.perf_counter()
    embeddings = cached_embed(D, cache_dir, mesh.name, probe=probe, n_jobs=n_jobs)
    timings["mds_s"] = time.perf_counter() - clock
    clock = time.perf_counter()
    n_pairs = len(D) * (len(D) - 1) // 2
    pairs = upper_pairs(pair_rng.choice(n_pairs, size=min(SHEPARD_PAIRS, n_pairs),
                                        replace=False), len(D))
    compared, degenerate = {}, {}
    for method, (X, _) in embeddings.items():
        for kind in ("mesh_geodesic", "embedding"):
            if kind == "mesh_geodesic":
                D_hat = embedded_geodesics(X, f, cache_dir, n_jobs)
            else:
                D_hat = (cdist(X, X) if method == "classical"
                         else meshgeo.great_circle_distances(X, n_jobs=n_jobs))
            error, mean_ratio = compare(D, D_hat)
            compared[method, kind] = {"error": error, "mean_ratio": mean_ratio,
                                      "at_pairs": D_hat[pairs]}
            del D_hat
        degenerate[method] = degenerate_face_count(X, f)
    timings["embedded_geodesics_s"] = time.perf_counter() - clock
    return {"mesh": mesh, "v": v, "f": f, "kept": kept, "D": D, "embeddings": embeddings,
            "compared": compared, "pairs": pairs, "degenerate": degenerate, "timings": timings}


def mesh_numbers(c):
    """The numbers of one mesh's embeddings."""
    mesh, v, D = c["mesh"], c["v"], c["D"]
    norm_D = float(np.linalg.norm(D))
    x = {"name": mesh.name, "vertices": int(len(v)), "faces": int(len(c["f"])),
         "kind": mesh.kind, "non_manifold_edges_kept": int(mesh.non_manifold),
         "geodesics": GEODESICS[mesh.geodesics],
         "dropped_to_largest_component": int(len(mesh.v) - len(c["kept"])),
         "cleaning": dict(getattr(mesh, "cleaning", {}) or {}),
         "norm_D": norm_D, "max_geodesic": float(D.max())}
    for (method, kind), found in c["compared"].items():
        x[f"error_{method}_{kind}"] = found["error"]
        x[f"relative_error_{method}_{kind}"] = found["error"] / norm_D
        x[f"mean_ratio_{method}_{kind}"] = found["mean_ratio"]
    for method in METHODS:
        x[f"degenerate_faces_{method}"] = c["degenerate"][method]
    embeddings = c["embeddings"]
    x["classical_top3_eigenvalues"] = [float(e) for e in embeddings["classical"][1]["eigenvalues"]]
    x["classical_principal_spreads"] = [float(s)
                                        for s in principal_spreads(embeddings["classical"][0])]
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
    x["timings_s"] = {k: round(t, 3) for k, t in c["timings"].items()}
    return x


def _relative_spread_difference(s, t):
    s, t = np.asarray(s), np.asarray(t)
    return float(np.max(np.abs(s - t) / (0.5 * (s + t))))


# --------------------------------------------------------------------------- outputs
def write_canonical_forms(part_dir, c):
    """``<mesh>_mds_classical.ply`` and ``<mesh>_mds_spherical.ply``: the mesh's faces on the
    embedded vertices, with the original geodesic distance from the topmost vertex as a field."""
    mesh = c["mesh"]
    top = int(np.argmax(c["v"][:, {"y": 1, "z": 2}[mesh.up]]))
    written = []
    for method in METHODS:
        path = output_file(part_dir, mesh.name, f"_mds_{method}.ply")
        if mesh.is_cloud:  # a cloud's form is a cloud: its points, with the field
            write_cloud(path, c["embeddings"][method][0], {"geodesic_from_top": c["D"][top]})
        else:
            meshgeo.write_mesh(path, c["embeddings"][method][0], c["f"],
                               {"geodesic_from_top": c["D"][top]})
        written.append(path.name)
    return written


def write_cloud(path, points, fields):
    """A binary PLY of ``points`` (n, 3) with per-point ``fields``, vertices only (a cloud)."""
    import meshio

    meshgeo.atomic_write(path, lambda tmp: meshio.write_points_cells(
        str(tmp), np.asarray(points, np.float64), [], point_data=dict(fields), binary=True,
        file_format="ply"))


# --------------------------------------------------------------------------- the part
def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, assets=None,
        mesh=None):
    """Embed one or two meshes by classical and spherical MDS; figures, .ply forms, numbers.

    ``n_jobs`` threads march the geodesic matrices (None: all cores).
    """
    meshes = select_meshes(mesh, assets, quick=quick)
    for m in meshes:
        meshgeo.check_memory(memory_needed(len(m.v)), f"mds on {m.name} ({len(m.v)} vertices)",
                             error=InputError)
    part_dir = part_folder(out_dir, PART, create=False)
    part_dir.mkdir(parents=True, exist_ok=True)
    numbers = {"meshes": [m.name for m in meshes]}
    computed, outputs = [], []
    pair_rng = np.random.default_rng(0)  # the Shepard diagrams' pairs, mesh after mesh
    with meshgeo.Progress(len(meshes), progress=progress, desc="mds") as bar:
        for m in meshes:
            c = compute_mesh(m, cache_dir, n_jobs, not quick, pair_rng)
            numbers[m.name] = mesh_numbers(c)
            outputs += write_canonical_forms(part_dir, c)
            computed.append(c)
            bar.advance()
    numbers["outputs"] = outputs
    if len(meshes) == 2:
        a, b = (numbers[m.name] for m in meshes)
        numbers["spread_difference_original"] = _relative_spread_difference(
            a["original_principal_spreads"], b["original_principal_spreads"])
        numbers["spread_difference_canonical"] = _relative_spread_difference(
            a["classical_principal_spreads"], b["classical_principal_spreads"])
    numbers["words"] = words(numbers)
    source = "; ".join(m.source for m in meshes)
    clock = time.perf_counter()
    key = _mesh_cache.figures_key(PART, numbers, source, __name__, texts.__name__)
    figures = _mesh_cache.cached_figures(cache_dir, part_dir, key,
                                         lambda: _figures(part_dir, computed))
    numbers["timings_s"] = {"figures": round(time.perf_counter() - clock, 3)}
    return part_result(PART, TITLE, figures, numbers, answers(numbers), source,
                       item=ITEM, rows=rows(numbers))


# --------------------------------------------------------------------------- answers
def words(x):
    """Run-dependent sentences of the answers, each chosen and filled from the numbers."""
    names = x["meshes"]
    ys = [x[n] for n in names]
    mean = lambda key: float(np.mean([y[key] for y in ys]))  # noqa: E731
    out = {"per_mesh": " ".join(texts.PER_MESH.format(**y) for y in ys)}
    if len(names) == 2:
        closer = x["spread_difference_canonical"] < x["spread_difference_original"]
        word, regardless = texts.POSE_CLOSER if closer else texts.POSE_NOT_CLOSER
        out["pose"] = texts.POSE_PAIR.format(a=names[0], b=names[1],
                                             original=x["spread_difference_original"],
                                             canonical=x["spread_difference_canonical"],
                                             closer=word, regardless=regardless)
    else:
        out["pose"] = texts.POSE_SINGLE
    chord = mean("mean_ratio_classical_embedding")
    out["chord"] = (texts.CHORD_SHORTER if chord < 1 else texts.CHORD_LONGER).format(ratio=chord)
    ratios = [y["mean_ratio_classical_mesh_geodesic"] for y in ys]
    if all(r is not None for r in ratios):
        r = float(np.mean(ratios))
        out["mesh_geodesic"] = texts.MESH_GEODESIC.format(
            ratio=r, word="longer" if r > 1 else "shorter",
            degenerate=sum(y["degenerate_faces_classical"] for y in ys))
    else:
        out["mesh_geodesic"] = ("Some vertices of the embedded mesh are unreachable by "
                                "fast marching.")
    out["ratio_sphere"] = mean("mean_ratio_spherical_embedding")
    sphere_mesh = [y["mean_ratio_spherical_mesh_geodesic"] for y in ys]
    out["ratio_sphere_mesh"] = (float(np.mean(sphere_mesh)) if None not in sphere_mesh
                                else float("nan"))
    out["best"] = min(METHODS, key=lambda m: sum(y[f"relative_error_{m}_embedding"] for y in ys))
    y = ys[0]
    out["probe"] = "" if "free_radius" not in y else texts.PROBE.format(
        stress=y["spherical_relative_stress"], free_stress=y["free_radius_relative_stress"],
        free_radius=y["free_radius"], iterations=y["free_radius_iterations"],
        state="converged" if y["free_radius_converged"] else "still growing, not converged")
    found = [f"{y['name']}: "
             + ("; ".join(f"{k.replace('_', ' ')} {v}" for k, v in y["cleaning"].items() if v)
                                 or "nothing") for y in ys]
    dropped = sum(y["dropped_to_largest_component"] for y in ys)
    cleaned = any(v for y in ys for v in y["cleaning"].values())
    built_in = not any(y["cleaning"] for y in ys)
    out["cleaning"] = (texts.BUILT_IN if built_in else texts.CLEANED if cleaned
                       else texts.NOT_CLEANED).format(
        found=", ".join(found), dropped=dropped)
    return out


def answers(x):
    """The answers of item 1.4, filled from the numbers."""
    first = x["meshes"][0]
    w = lambda name: ["words", name]  # noqa: E731
    return [
        answer(ITEM, texts.Q_ERRORS, texts.A_ERRORS, x, per_mesh=w("per_mesh")),
        answer(ITEM, texts.Q_EXPLAIN, texts.A_EXPLAIN, x, pose=w("pose"), chord=w("chord"),
               mesh_geodesic=w("mesh_geodesic"), radius=[first, "spherical_radius"],
               first=["meshes", 0],
               ratio_sphere=w("ratio_sphere"), ratio_sphere_mesh=w("ratio_sphere_mesh"),
               best=w("best"), probe=w("probe")),
        answer(ITEM, texts.Q_CLEAN, texts.A_CLEAN, x, cleaning=w("cleaning")),
    ]


def rows(x):
    """Table rows: the four errors of each mesh, absolute and relative."""
    out = []
    label = {"mesh_geodesic": "geodesics on the embedded mesh",
             "embedding": "embedding's own distance"}
    for name in x["meshes"]:
        for method in METHODS:
            for kind in DISTANCES:
                out.append(row(ITEM, f"{name}: {method} MDS, ‖D − D̂‖ Frobenius ({label[kind]})",
                               [name, f"error_{method}_{kind}"], unit="mesh units", digits=4))
                out.append(row(ITEM, f"{name}: {method} MDS, relative ({label[kind]})",
                               [name, f"relative_error_{method}_{kind}"], digits=3))
    return out


# --------------------------------------------------------------------------- figures
def _figures(part_dir, computed):
    with print_style():
        return [_forms_figure(part_dir, computed), _shepard_figure(part_dir, computed)]


def _forms_figure(part_dir, computed):
    """Original, classical and spherical form per mesh (rows), full width."""
    fig, axes = mesh_figure(len(computed), 3, aspect=0.95,
                            margins=Margins(left=0.22, right=0.85, top=0.2, row_gap=0.05))
    column_titles(axes[0], ["original", "classical MDS in R³", "spherical MDS on S²"])
    for r, c in enumerate(computed):
        mesh, v, f, D, embeddings = c["mesh"], c["v"], c["f"], c["D"], c["embeddings"]
        up_axis = {"y": 1, "z": 2}[mesh.up]
        landmark = int(np.argmax(v[:, up_axis]))
        values = D[landmark]
        norm = value_norm(values)
        panels = [v]
        for method in METHODS:
            X = embeddings[method][0]
            R = procrustes_rotation(X, v)
            panels.append((X - X.mean(axis=0)) @ R + v.mean(axis=0))
        for col, points in enumerate(panels):
            ax = axes[r, col]
            if mesh.is_cloud:
                mappable = plot_cloud(ax, points, values, cmap="viridis", norm=norm, up=mesh.up)
            else:
                mappable = plot_mesh(ax, points, f, values, cmap="viridis", norm=norm,
                                     up=mesh.up)
            plot_points(ax, points[[landmark]], up=mesh.up, size=25)
        row_label(fig, axes[r], f"{mesh.name} (point cloud)" if mesh.is_cloud else mesh.name)
        colorbar(fig, mappable, axes[r], label="geodesic distance\nfrom the red vertex",
                 shrink=0.75)
    return (save_figure(fig, part_dir / "canonical_forms.png", bbox_inches=None).name,
            texts.CAPTION_FORMS)


def _shepard_figure(part_dir, computed):
    """Shepard diagrams: one row per mesh, one column per method, full width; one legend above
    the panels (never over the data), with opaque swatches."""
    n = len(computed)
    fig, axes = plt.subplots(n, 2, figsize=(FULL_WIDTH_IN, 2.3 * n + 0.45), squeeze=False,
                             sharex="row", sharey="row", layout="constrained")
    n_pairs = 0
    own = {"classical": "Euclidean in R³", "spherical": "great-circle on S²"}
    colours = {"embedding": "#1f77b4", "mesh_geodesic": "#d62728"}
    for r, c in enumerate(computed):
        mesh, D, compared = c["mesh"], c["D"], c["compared"]
        i, j = c["pairs"]
        n_pairs = max(n_pairs, len(i))
        top = D.max()
        shown = np.concatenate([found["at_pairs"] for found in compared.values()])
        high = max(top, float(np.max(shown[np.isfinite(shown)], initial=0.0)))
        for col, method in enumerate(METHODS):
            ax = axes[r, col]
            for kind in ("embedding", "mesh_geodesic"):
                ax.scatter(D[i, j], compared[method, kind]["at_pairs"], s=1, alpha=0.3,
                           color=colours[kind], rasterized=True, linewidths=0)
            ax.plot([0, top], [0, top], color="black", lw=0.8)
            ax.set_xlabel("geodesic distance D on the original")
            if col == 0:
                ax.set_ylabel("recomputed distance D̂")
            ax.set_title(f"{mesh.name}: {method} MDS")
            ax.set_xlim(0, 1.05 * top)
            ax.set_ylim(0, 1.05 * high)
    handles = [Line2D([], [], ls="", marker="o", ms=5, color=colours["embedding"],
                      label="the embedding's own distance (" + " / ".join(own.values()) + ")"),
               Line2D([], [], ls="", marker="o", ms=5, color=colours["mesh_geodesic"],
                      label="geodesic on the embedded mesh"),
               Line2D([], [], color="black", lw=0.8, label="D̂ = D")]
    fig.legend(handles=handles, loc="outside upper center", ncols=2, frameon=False)
    return (save_figure(fig, part_dir / "shepard.png", bbox_inches=None).name,
            texts.CAPTION_SHEPARD.format(pairs=f"{n_pairs:,}".replace(",", " ")))
