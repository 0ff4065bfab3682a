"""The report's Validation section: the project's solvers against the reference packages, measured
now.

The assignment prescribes eikonalfm, tvb-gdist and scipy's ``eigsh``; the project uses its own
solvers, so the report measures them against those references in the same run (nothing here is
cached: every line is a measurement of this run). :func:`run` has the contract of a part
(`eikgeo.report.build`), so the report runs it like one; register it as the ``"validation"`` entry
of
the results.

Measured against each reference that can be imported (all three are dependencies of the project,
so ``pip install -e .`` installs them; one that is missing nonetheless is named in the answers):

- grid, order 1: ``fmm.travel_time`` against eikonalfm on the maze and the pool (largest relative
  difference over reached cells), both times;
- grid, order 2: both against the analytic distance of a point source in a uniform medium over a
  few resolutions (largest error, observed order), both times;
- mesh geodesics: ``fmm.MeshMarcher`` against tvb-gdist (exact polyhedral distances) on man1/man2
  (cleaned) and two FAUST meshes, or the built-in stand-ins: mean and largest relative error, time
  per source;
- spectrum: ``spectral.laplacian_spectrum`` against ``scipy.sparse.linalg.eigsh(L, k, M,
  sigma=-0.01)`` at k = 200 (20 with ``quick``): eigenvalue agreement and both times;
- operators: ``spectral.laplacian`` and ``barycenter_vertex_mass_matrix`` against libigl's
  ``cotmatrix`` and barycentric ``massmatrix``.
"""

import importlib.util
import math

import numpy as np
import scipy.sparse.linalg as sla

import fmm
import meshgeo
import spectral
from eikgeo.parts import maze, pool
from eikgeo.parts.shared.datasets import faust_file, load_mesh_file, man_pair
from eikgeo.parts.shared.timing import best_time
from eikgeo.parts.texts import validation as T
from eikgeo.report.answers import answer, row
from eikgeo.runtime.options import ASSETS, FAUST
from meshgeo import Progress
from validation.eikonal_oracle import eikonalfm_travel_time
from validation.gdist_oracle import gdist_distance
from validation.igl_oracle import igl_laplacian, igl_mass_matrix, relative_difference

PART = "validation"
TITLE = "Validation against the reference packages"
HINT = T.HINT
#: the references: import name -> package name
REFERENCES = {"eikonalfm": "eikonalfm", "gdist": "tvb-gdist", "igl": "libigl"}

G1, G2, GM, GS, GO = T.G_ORDER1, T.G_ORDER2, T.G_MESH, T.G_SPECTRUM, T.G_OPERATORS


def available():
    """{import name: installed?} for the reference packages."""
    return {name: importlib.util.find_spec(name) is not None for name in REFERENCES}


def _max_rel_diff(ours, ref):
    """Largest ``|ours − ref| / ref`` over cells both reach with ``ref > 0`` (the source
    excluded)."""
    both = np.isfinite(ours) & np.isfinite(ref) & (ref > 0)
    reach_mismatch = int((np.isfinite(ours) != np.isfinite(ref)).sum())
    if not both.any():
        return math.nan, reach_mismatch
    return float(np.max(np.abs(ours[both] - ref[both]) / ref[both])), reach_mismatch


# --------------------------------------------------------------------------- grids
def grid_order1(assets, quick, repeats):
    """Maze and pool at order 1: ours against eikonalfm (the parts' own inputs and spacing)."""
    fmm.travel_time(np.ones((8, 8)), (0, 0), order=1)  # compile outside the clock
    out = {}
    grey, source, _, _, maze_data = maze.load_input(assets, quick=quick)
    walls, _ = maze.wall_mask(grey)
    source, _ = maze.snap_to_free(~walls, source)
    cost = np.where(walls, np.inf, 1.0)
    n, water, _, spacing, _, pool_data = pool.load_input(assets, quick=quick)
    cases = (("maze", cost, source, 1.0, maze_data), ("pool", n, water, spacing, pool_data))
    for name, c, src, h, data in cases:
        ours, t_ours = best_time(lambda: fmm.travel_time(c, src, spacing=h, order=1), repeats)
        ref, t_ref = best_time(lambda: eikonalfm_travel_time(c, src, spacing=h, order=1), repeats)
        diff, mismatch = _max_rel_diff(ours, ref)
        out[name] = {"shape": list(c.shape), "data": data, "max_rel_diff": diff,
                     "reach_mismatch_cells": mismatch, "ours_s": t_ours, "eikonalfm_s": t_ref,
                     "speedup": t_ref / t_ours if t_ours > 0 else math.nan}
    return out


def grid_order2(quick, repeats, with_eikonalfm):
    """Point source in a unit square of slowness 1, order 2, over resolutions: errors and orders."""
    sizes = (41, 81, 161) if quick else (101, 201, 401, 801)
    fmm.travel_time(np.ones((8, 8)), (0, 0), order=2)
    runs = []
    for n in sizes:
        h = 1.0 / (n - 1)
        # the source off-centre, on a grid node, so the exact solution is the Euclidean distance
        src = ((n - 1) // 4, (n - 1) // 3)
        rr, cc = np.mgrid[0:n, 0:n]
        exact = h * np.hypot(rr - src[0], cc - src[1])
        cost = np.ones((n, n))
        ours, t_ours = best_time(lambda: fmm.travel_time(cost, src, spacing=h, order=2), repeats)
        entry = {"n": n, "h": h, "ours_max_error": float(np.abs(ours - exact).max()),
                 "ours_s": t_ours}
        if with_eikonalfm:
            ref, t_ref = best_time(lambda: eikonalfm_travel_time(cost, src, spacing=h, order=2),
                                    repeats)
            entry.update(eikonalfm_max_error=float(np.abs(ref - exact).max()), eikonalfm_s=t_ref)
        runs.append(entry)
    for who in ("ours", "eikonalfm") if with_eikonalfm else ("ours",):
        for k in range(1, len(runs)):
            a, b = runs[k - 1][f"{who}_max_error"], runs[k][f"{who}_max_error"]
            ratio = runs[k - 1]["h"] / runs[k]["h"]
            runs[k][f"{who}_order"] = ((math.log(a / b) / math.log(ratio)) if a > 0 and b > 0
                                       else math.nan)
    return {"sizes": list(sizes), "runs": runs}


# --------------------------------------------------------------------------- meshes
def _validation_meshes(assets, faust, quick):
    """[(name, v, f, description)]: man1/man2 (cleaned) or stand-ins, and two FAUST meshes."""

    meshes = [(m.name, m.v, m.f, m.source) for m in man_pair(assets, quick=quick)]
    if faust is not None:
        for index in (0, 1):
            path = faust_file(faust, index)
            if path is not None:
                v, f, _ = load_mesh_file(path, f"FAUST mesh tr_reg_{index:03d}")
                meshes.append((path.stem, v, f, str(path)))
    return meshes


def mesh_geodesics(meshes, n_sources):
    """Ours against tvb-gdist from a few sources per mesh: mean/max relative error, time per
    source."""

    out = {}
    rng = np.random.default_rng(0)
    for name, v, f, description in meshes:
        sources = rng.choice(len(v), size=min(n_sources, len(v)), replace=False)
        try:
            marcher = fmm.MeshMarcher(v, f)
            marcher.distance(int(sources[0]))  # compile and warm outside the clock
            marcher.distance(int(sources[0]), method="exact")
            ours_t, ref_t, exact_t, rel, exact_rel, fmm_vs_exact = [], [], [], [], [], []
            for s in sources:
                d, t = best_time(lambda: marcher.distance(int(s)), 1)
                exact, t_exact = best_time(lambda: marcher.distance(int(s), method="exact"), 1)
                ref, t_ref = best_time(lambda: gdist_distance(v, f, [int(s)]), 1)
                ours_t.append(t)
                ref_t.append(t_ref)
                exact_t.append(t_exact)
                ok = np.isfinite(ref) & (ref > 0) & np.isfinite(d)
                rel.append(np.abs(d[ok] - ref[ok]) / ref[ok])
                exact_rel.append(np.abs(exact[ok] - ref[ok]) / ref[ok])
                fmm_vs_exact.append(np.abs(d[ok] - exact[ok]) / exact[ok])
        except ValueError as exc:  # e.g. a mesh tvb-gdist cannot take in this process
            out[name] = {"vertices": int(len(v)), "skipped": str(exc)}
            continue
        rel, exact_rel, fmm_vs_exact = (np.concatenate(r) for r in (rel, exact_rel, fmm_vs_exact))
        out[name] = {"vertices": int(len(v)), "faces": int(len(f)), "data": description,
                     "sources": [int(s) for s in sources],
                     "mean_rel_error": float(rel.mean()), "max_rel_error": float(rel.max()),
                     "ours_s_per_source": float(np.mean(ours_t)),
                     "gdist_s_per_source": float(np.mean(ref_t)),
                     # our exact window propagation: against tvb-gdist, and as the reference
                     # the fast marcher's error is measured against
                     "exact_max_rel_diff": float(exact_rel.max()),
                     "exact_s_per_source": float(np.mean(exact_t)),
                     "fmm_vs_exact_mean_rel_error": float(fmm_vs_exact.mean())}
        out[name]["speedup"] = out[name]["gdist_s_per_source"] / out[name]["ours_s_per_source"]
    return out


def spectrum(name, v, f, k, n_jobs):
    """Ours against eigsh(L, k, M, sigma=-0.01): largest relative eigenvalue difference, times."""
    L = spectral.laplacian(v, f, "half_cotangent").tocsc()
    M = spectral.barycenter_vertex_mass_matrix(v, f).tocsc()
    # compile outside the clock
    spectral.laplacian_spectrum(*meshgeo.icosphere(1), 4, n_jobs=n_jobs)
    (ours, _), t_ours = best_time(lambda: spectral.laplacian_spectrum(v, f, k, n_jobs=n_jobs), 1)
    (ref, _), t_ref = best_time(lambda: sla.eigsh(L, k, M, sigma=-0.01), 1)
    ref = np.sort(ref)
    ours = np.sort(np.asarray(ours))
    rel = np.abs(ours[1:] - ref[1:]) / np.abs(ref[1:])
    return {"mesh": name, "vertices": int(len(v)), "k": int(k),
            "max_rel_eigenvalue_diff": float(rel.max()),
            "median_rel_eigenvalue_diff": float(np.median(rel)),
            "ours_lambda0": float(ours[0]), "eigsh_lambda0": float(ref[0]),
            "ours_lambda_max": float(ours[-1]), "eigsh_lambda_max": float(ref[-1]),
            "ours_s": t_ours, "eigsh_s": t_ref,
            "speedup": t_ref / t_ours if t_ours > 0 else math.nan}


def operators(meshes):
    """``max |ours − igl| / max |igl|`` of L and M on each mesh."""

    out = {}
    for name, v, f, _ in meshes:
        out[name] = {
            "laplacian_rel_diff": relative_difference(spectral.laplacian(v, f,
                                                                         "half_cotangent").tocsr(),
                                                      igl_laplacian(v, f)),
            "mass_rel_diff": relative_difference(spectral.barycenter_vertex_mass_matrix(v,
                                                                                        f).tocsr(),
                                                 igl_mass_matrix(v, f, "barycentric")),
        }
    return out


# --------------------------------------------------------------------------- rows and answers
def _rows(numbers):
    rows = []
    g1 = numbers.get("grid_order1", {})
    for name in ("maze", "pool"):
        if name in g1:
            shape = "×".join(str(s) for s in g1[name]["shape"])
            rows += [row(G1, f"{name.capitalize()} ({shape}): largest relative difference",
                         ["grid_order1", name, "max_rel_diff"], digits=2),
                     row(G1, f"{name.capitalize()}: cells reached by one solver only",
                         ["grid_order1", name, "reach_mismatch_cells"]),
                     row(G1, f"{name.capitalize()}: time, ours", ["grid_order1", name, "ours_s"],
                         unit="s", digits=2),
                     row(G1, f"{name.capitalize()}: time, eikonalfm",
                         ["grid_order1", name, "eikonalfm_s"], unit="s", digits=2)]
    g2 = numbers.get("grid_order2", {})
    for i, run in enumerate(g2.get("runs", [])):
        size = f"{run['n']}×{run['n']}"
        for who, word in (("ours", "ours"), ("eikonalfm", "eikonalfm")):
            if f"{who}_max_error" not in run:
                continue
            rows.append(row(G2, f"{size}: largest error, {word}",
                            ["grid_order2", "runs", i, f"{who}_max_error"], digits=2))
            if f"{who}_order" in run:
                rows.append(row(G2, f"{size}: observed order, {word}",
                                ["grid_order2", "runs", i, f"{who}_order"], digits=3))
            rows.append(row(G2, f"{size}: time, {word}", ["grid_order2", "runs", i, f"{who}_s"],
                            unit="s", digits=2))
    for name, m in numbers.get("mesh_geodesics", {}).items():
        if "skipped" in m:
            continue
        base = ["mesh_geodesics", name]
        rows += [row(GM, f"{name} ({m['vertices']} vertices): mean relative error",
                     base + ["mean_rel_error"], digits=2),
                 row(GM, f"{name}: largest relative error", base + ["max_rel_error"], digits=2),
                 row(GM, f"{name}: time per source, ours", base + ["ours_s_per_source"], unit="s",
                     digits=2),
                 row(GM, f"{name}: time per source, tvb-gdist", base + ["gdist_s_per_source"],
                     unit="s", digits=2)]
        if "exact_max_rel_diff" in m:
            rows += [row(GM, f"{name}: exact (ours) against tvb-gdist, largest relative "
                         "difference", base + ["exact_max_rel_diff"], digits=2),
                     row(GM, f"{name}: time per source, exact (ours)",
                         base + ["exact_s_per_source"], unit="s", digits=2),
                     row(GM, f"{name}: fast marching against exact (ours), mean relative error",
                         base + ["fmm_vs_exact_mean_rel_error"], digits=2)]
    s = numbers.get("spectrum")
    if s:
        rows += [row(GS, f"{s['mesh']} ({s['vertices']} vertices), k = {s['k']}: largest relative "
                     "eigenvalue difference (λ₁ … λₖ₋₁)", ["spectrum", "max_rel_eigenvalue_diff"],
                     digits=2),
                 row(GS, "Median relative eigenvalue difference",
                     ["spectrum", "median_rel_eigenvalue_diff"], digits=2),
                 row(GS, "First eigenvalue λ₀, ours", ["spectrum", "ours_lambda0"], digits=2),
                 row(GS, "First eigenvalue λ₀, eigsh", ["spectrum", "eigsh_lambda0"], digits=2),
                 row(GS, "Time, ours", ["spectrum", "ours_s"], unit="s", digits=2),
                 row(GS, "Time, eigsh", ["spectrum", "eigsh_s"], unit="s", digits=2)]
    for name in numbers.get("operators", {}):
        rows += [row(GO, f"{name}: L, max |ours − igl| / max |igl|",
                     ["operators", name, "laplacian_rel_diff"], digits=2),
                 row(GO, f"{name}: M, max |ours − igl| / max |igl|",
                     ["operators", name, "mass_rel_diff"], digits=2)]
    return rows


def _answers(numbers, missing):
    out = []
    if missing:
        numbers["references_missing"] = ", ".join(missing)
        out.append(answer("", T.Q_SKIPPED, T.A_SKIPPED, numbers, missing="references_missing"))
    g1 = numbers.get("grid_order1", {})
    if "maze" in g1 and "pool" in g1:
        out.append(answer("", T.Q_ORDER1, T.A_ORDER1, numbers,
                          m=["grid_order1", "maze", "max_rel_diff"],
                          p=["grid_order1", "pool", "max_rel_diff"],
                          mo=["grid_order1", "maze", "ours_s"],
                          po=["grid_order1", "pool", "ours_s"],
                          mr=["grid_order1", "maze", "eikonalfm_s"],
                          pr=["grid_order1", "pool", "eikonalfm_s"]))
    runs = numbers.get("grid_order2", {}).get("runs", [])
    if len(runs) >= 2 and "ours_order" in runs[-1]:
        run = ["grid_order2", "runs"]
        fields = dict(n0=run + [0, "n"], n1=run + [-1, "n"], e0=run + [0, "ours_max_error"],
                      e1=run + [-1, "ours_max_error"], o=run + [-1, "ours_order"])
        template = T.A_ORDER2
        if "eikonalfm_order" in runs[-1]:
            template += T.A_ORDER2_REF
            fields.update(r0=run + [0, "eikonalfm_max_error"], r1=run + [-1, "eikonalfm_max_error"],
                          ro=run + [-1, "eikonalfm_order"])
        out.append(answer("", T.Q_ORDER2, template, numbers, **fields))
    meshes = [k for k, m in numbers.get("mesh_geodesics", {}).items() if "skipped" not in m]
    if meshes:
        worst = numbers["mesh_geodesics_worst"] = max(
            meshes, key=lambda k: numbers["mesh_geodesics"][k]["mean_rel_error"])
        base = ["mesh_geodesics", worst]
        out.append(answer("", T.Q_MESH, T.A_MESH, numbers, e=base + ["mean_rel_error"],
                          name="mesh_geodesics_worst", t=base + ["ours_s_per_source"],
                          r=base + ["gdist_s_per_source"]))
        with_exact = [k for k in meshes if "exact_max_rel_diff" in numbers["mesh_geodesics"][k]]
        if with_exact:
            geo = numbers["mesh_geodesics"]
            numbers["exact_worst"] = max(with_exact, key=lambda k: geo[k]["exact_max_rel_diff"])
            numbers["exact_largest"] = max(with_exact, key=lambda k: geo[k]["vertices"])
            worst, largest = numbers["exact_worst"], numbers["exact_largest"]
            out.append(answer(
                "", T.Q_EXACT, T.A_EXACT, numbers,
                d=["mesh_geodesics", worst, "exact_max_rel_diff"], worst="exact_worst",
                big="exact_largest", n=["mesh_geodesics", largest, "vertices"],
                t=["mesh_geodesics", largest, "exact_s_per_source"],
                r=["mesh_geodesics", largest, "gdist_s_per_source"],
                fmm_worst="mesh_geodesics_worst",
                e=["mesh_geodesics", numbers["mesh_geodesics_worst"],
                   "fmm_vs_exact_mean_rel_error"],
                g=["mesh_geodesics", numbers["mesh_geodesics_worst"], "mean_rel_error"]))
    if "spectrum" in numbers:
        s = ["spectrum"]
        out.append(answer("", T.Q_SPECTRUM, T.A_SPECTRUM, numbers, mesh=s + ["mesh"],
                          n=s + ["vertices"],
                          k=s + ["k"], d=s + ["max_rel_eigenvalue_diff"], t=s + ["ours_s"],
                          r=s + ["eigsh_s"]))
    ops = numbers.get("operators", {})
    if ops:
        numbers["operators_worst"] = {
            "laplacian_rel_diff": max(o["laplacian_rel_diff"] for o in ops.values()),
            "mass_rel_diff": max(o["mass_rel_diff"] for o in ops.values())}
        out.append(answer("", T.Q_OPERATORS, T.A_OPERATORS, numbers,
                          l=["operators_worst", "laplacian_rel_diff"],
                          m=["operators_worst", "mass_rel_diff"]))
    return out


# --------------------------------------------------------------------------- the part
#: Command-line options (`eikgeo.runtime.options`): the data folders the measurements read.
OPTIONS = (ASSETS, FAUST)


def run(out_dir, *, quick=False, cache_dir=None, progress=True, n_jobs=None, assets=None,
        faust=None, **_ignored):
    """Measure the solvers against the installed references; a part's result dict.

    ``cache_dir`` is accepted and ignored: validation numbers are always measured in this run.
    Without any reference installed, the result has no rows and one answer saying how to
    install them.
    """

    have = available()
    missing = [REFERENCES[name] for name, ok in have.items() if not ok]
    numbers = {"references_installed": {REFERENCES[k]: v for k, v in have.items()},
               "quick": bool(quick)}
    repeats = 1 if quick else 3
    steps = sum((have["eikonalfm"], True, have["gdist"], True, have["igl"]))
    with Progress(steps, progress=progress, desc="validation") as bar:
        if have["eikonalfm"]:
            numbers["grid_order1"] = grid_order1(assets, quick, repeats)
            bar.advance()
        numbers["grid_order2"] = grid_order2(quick, repeats, have["eikonalfm"])
        bar.advance()
        meshes = _validation_meshes(assets, faust, quick)
        if have["gdist"]:
            numbers["mesh_geodesics"] = mesh_geodesics(meshes, 1 if quick else 3)
            bar.advance()
        name, v, f, _ = meshes[-1]
        numbers["spectrum"] = spectrum(name, v, f, min(20 if quick else 200, len(v) - 2), n_jobs)
        bar.advance()
        if have["igl"]:
            numbers["operators"] = operators(meshes)
            bar.advance()
    data = "; ".join(f"{m[0]}: {m[3]}" for m in meshes)
    answers = _answers(numbers, missing)  # adds the summary fields its templates read
    return {"part": PART, "title": TITLE, "figures": [], "numbers": numbers, "rows": _rows(numbers),
            "answers": answers,
            "data_source": ("quick sizes; " if quick else "") + data}
