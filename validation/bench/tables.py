"""Markdown tables of the benchmarks' JSON output, for the README.

``python -m validation.bench.tables [--write]`` reads
``docs/bench/{grid,mesh,spectral,volume,exact,robust}.json``
(written by ``python -m validation.bench SUITE --json docs/bench/SUITE.json``), and the ratios of a
second run from ``docs/bench/SUITE-run2.json`` where present, and prints the
tables, or with ``--write`` replaces the README's block between ``<!-- bench:begin -->`` and
``<!-- bench:end -->``; a test checks that the README holds exactly these tables, so no number in
it is copied by hand.
"""

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BENCH_DIR = ROOT / "docs" / "bench"
README = ROOT / "README.md"
BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"


def _seconds(value):
    """A duration in the unit that keeps three significant digits readable."""
    if value is None:
        return "–"
    if value < 1e-3:
        return f"{value * 1e6:.0f} µs"
    if value < 1:
        return f"{value * 1e3:.3g} ms"
    return f"{value:.3g} s"


def _ratio(value):
    """Two decimals, three below 0.1 (a target such as 0.08 must not be met by rounding)."""
    if value is None:
        return "–"
    return f"{value:.3f}" if value < 0.1 else f"{value:.2f}"


def _load(suite, bench_dir):
    path = Path(bench_dir) / f"{suite}.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def _load_average(payload):
    """``"load average 1.2 → 1.5"`` (start → end of the run) as recorded, or None."""
    load = payload.get("machine", {}).get("load")
    return f"load average {load[0]:.1f} → {load[1]:.1f}" if load else None


def _header(payload, command, how=("ours and the reference timed alternately in one process "
                                   "after a warm-up, medians")):
    machine = payload.get("machine", {})
    quick = " --quick" if payload.get("quick") else ""  # the JSON records whether --quick was given
    load = _load_average(payload)
    load = f", {load}" if load else ""
    return (f"`{command}{quick}`, measured {payload.get('when', '?')} on "
            f"{machine.get('cpus', '?')} cores (Python {machine.get('python', '?')}{load}); "
            f"{how}; ratio = ours / reference.")


def grid_table(payload, bench_dir=BENCH_DIR):
    lines = [_header(payload, "python -m validation.bench grid"), "",
             "| case | order | ours | eikonalfm | scikit-fmm | ours / eikonalfm | ours / "
             "scikit-fmm | mean error, ours / eikonalfm (cells) |",
             "|---|---|---|---|---|---|---|---|"]
    for row in payload["results"]["cases"]:
        error = ""
        if row.get("ours_mean_error") is not None:
            error = (f"{row['ours_mean_error']:.3g} / "
                     f"{row.get('eikonalfm_mean_error', float('nan')):.3g}")
        lines.append(f"| {row['case']} | {row['order']} | {_seconds(row.get('ours_s'))} | "
                     f"{_seconds(row.get('eikonalfm_s'))} | {_seconds(row.get('skfmm_s'))} | "
                     f"{_ratio(row.get('ratio_eikonalfm'))} | "
                     f"{_ratio(row.get('ratio_skfmm'))} | {error} |")
    first = payload["results"].get("first_result")
    if first:
        lines += ["", "A fresh process with cached kernels reaches its first `travel_time` result "
                      f"in {_seconds(first['process_wall_s'])} (interpreter start included)."]
    return "\n".join(lines)


def mesh_table(payload, bench_dir=BENCH_DIR):
    """Mesh geodesics against tvb-gdist and libigl; the streamed all-pairs line from
    ``docs/bench/mesh-stream.json`` where present."""
    results = payload["results"]
    lines = [_header(payload, "python -m validation.bench mesh"), "",
             f"{results['mesh']} ({results['vertices']} vertices); error = mean relative error "
             "against tvb-gdist (exact).", "",
             "| method | precompute | per source | ours (wide) / this | mean rel. error |",
             "|---|---|---|---|---|"]
    for name, row in results["methods"].items():
        error = row.get("mean_relative_error")
        lines.append(f"| {name} | {_seconds(row.get('precompute_s'))} | "
                     f"{_seconds(row.get('per_source_s'))} | {_ratio(row.get('ratio_ours_wide'))} "
                     f"| {'–' if error is None else f'{100 * error:.2f}%'} |")
    heat = results.get("vs_heat_solve")
    if heat:
        lines += ["", "Against libigl's heat-method solve (`HeatGeodesicsData` precomputed), per "
                      "source, wall / CPU time ratio and mean error: " + "; ".join(
                          f"{name} {_ratio(row['ratio'])} / {_ratio(row.get('cpu_ratio'))} at "
                          f"{100 * row['mean_relative_error']:.2f}%"
                          for name, row in heat["per_source"].items() if name != "libigl heat")
                  + f" (the heat method's own error: "
                    f"{100 * heat['per_source']['libigl heat']['mean_relative_error']:.2f}%). All "
                    f"pairs on 2 threads against n heat solves: {_ratio(heat['all_pairs_ratio'])} "
                    f"wall, {_ratio(heat.get('all_pairs_cpu_ratio'))} CPU"
                  + (" (extrapolated)." if heat.get("all_pairs_extrapolated") else ".")]
    pairs = ("extrapolated from a tenth of the rows" if results.get("all_pairs_extrapolated")
             else "measured")
    lines += ["", f"All pairs with ours: {_seconds(results['all_pairs_ours_s'])} ({pairs}); "
                  "one-off `geodesic_distance` (precomputation included): "
                  f"{_seconds(results['one_off_geodesic_distance_s'])}; farthest point sampling of "
                  f"1000 points: {_seconds(results['fps_1000_s'])}."]
    stream = _load("mesh-stream", bench_dir)
    if stream is not None:
        lines += ["", stream_line(stream)]
    return "\n".join(lines)


def stream_line(payload):
    """The streamed all-pairs measurement (``python -m validation.bench.mesh --stream --json``)."""
    load = payload.get("load_before")
    return (f"All pairs of FAUST tr_reg_000 subdivided once ({payload['vertices']} vertices), "
            f"streamed as float32 to a {payload['file_bytes'] / 2**30:.2f} GiB `.npy` with "
            f"`geodesic_matrix(..., out=PATH, dtype=np.float32, n_jobs={payload['n_jobs']})`: "
            f"{_seconds(payload['wall_s'])} wall, "
            f"{payload['peak_anonymous_rss_bytes'] / 2**20:.0f} MiB of memory besides the file "
            "(peak anonymous resident memory above its level before the call), measured "
            f"{payload.get('when', '?')}"
            + (f" at load average {load[0]:.1f}" if load else "") + ".")


def _k1000_reference(results):
    """eigsh k = 200 as timed alternately with k = 1000 (older files: the k = 200 step's time)."""
    return results.get("k1000_eigsh_k200_seconds", results["k200_seconds"]["eigsh"])


def spectral_table(payload, bench_dir=BENCH_DIR):
    results = payload["results"]
    ops = results["operators_seconds"]
    k200 = results["k200_seconds"]
    lines = [_header(payload, "python -m validation.bench spectral"), "",
             "| case (" + results["mesh"] + ") | ours | reference | ratio |", "|---|---|---|---|",
             f"| build `L` vs `igl.cotmatrix` | {_seconds(ops['laplacian'])} | "
             f"{_seconds(ops['igl.cotmatrix'])} | "
             f"{_ratio(ops['laplacian'] / ops['igl.cotmatrix'])} |",
             f"| build `M` vs `igl.massmatrix` | {_seconds(ops['mass'])} | "
             f"{_seconds(ops['igl.massmatrix'])} | {_ratio(ops['mass'] / ops['igl.massmatrix'])} |",
             "| `laplacian_spectrum` k = 200 vs `eigsh(L, 200, M, sigma=-0.01)` | "
             f"{_seconds(k200['ours'])} | {_seconds(k200['eigsh'])} | "
             f"{_ratio(k200['ours'] / k200['eigsh'])} |"]
    eigsh_1000 = results.get("k1000_eigsh_seconds")
    lines.append("| `laplacian_spectrum` k = 1000 vs `eigsh` k = 1000 | "
                 f"{_seconds(results['k1000_seconds'])} | {_seconds(eigsh_1000)} | "
                 f"{_ratio(None if eigsh_1000 is None else results['k1000_seconds'] / eigsh_1000)} "
                 "|")
    eigsh_200 = _k1000_reference(results)
    lines.append("| `laplacian_spectrum` k = 1000 vs `eigsh` k = 200 | "
                 f"{_seconds(results['k1000_seconds'])} | {_seconds(eigsh_200)} | "
                 f"{_ratio(results['k1000_seconds'] / eigsh_200)} |")
    cold = results.get("classify_cold")
    if cold:
        lines.append(f"| classify part cold, {cold['meshes']} FAUST meshes, k = 1000, vs 100 × "
                     f"`eigsh` k = 200 | {_seconds(cold['part_seconds'])} | "
                     f"{_seconds(cold['reference_seconds'])} | {_ratio(cold['ratio'])} |")
    quality = results["k1000_quality"]
    lines += ["", f"k = 1000: largest relative residual ‖Lφ − λMφ‖/‖Lφ‖ = "
                  f"{quality['max_relative_residual']:.1e}, ‖ΦᵀMΦ − I‖max = "
                  f"{quality['orthonormality_error']:.1e}."]
    return "\n".join(lines)


def volume_table(payload, bench_dir=BENCH_DIR):
    lines = [_header(payload, "python -m validation.bench volume"), "",
             "| case | order | ours | eikonalfm | scikit-fmm | ours / eikonalfm | ours / "
             "scikit-fmm | mean error, ours / eikonalfm (cells) |",
             "|---|---|---|---|---|---|---|---|"]
    porous = []
    for row in payload["results"]["cases"]:
        if "dijkstra26_s" in row:
            porous.append(row)
            continue
        lines.append(f"| {row['case']} | {row['order']} | {_seconds(row.get('ours_s'))} | "
                     f"{_seconds(row.get('eikonalfm_s'))} | {_seconds(row.get('skfmm_s'))} | "
                     f"{_ratio(row.get('ratio_eikonalfm'))} | {_ratio(row.get('ratio_skfmm'))} | "
                     f"{row['ours_mean_error']:.3g} / {row['eikonalfm_mean_error']:.3g} |")
    for row in porous:
        lines += ["", f"{row['case']} (walls, {100 * row['open_fraction']:.0f}% open): march and "
                      f"path {_seconds(row['ours_s'])} against a 26-connected Dijkstra's "
                      f"{_seconds(row['dijkstra26_s'])} (ratio {_ratio(row['ratio_dijkstra26'])}); "
                      f"path length {row['ours_length']:.4g} against Dijkstra's "
                      f"{row['dijkstra_length']:.4g} cells."]
    return "\n".join(lines)


def _exact_row(name, r):
    return (f"| {name} ({r['n_vertices']} vertices) | {r['windows_per_face_median']:.1f} | "
            f"{_seconds(r['ours ms median'] / 1e3)} | {_seconds(r['tvb-gdist ms median'] / 1e3)} | "
            f"{_ratio(r['ours / tvb-gdist'])} | {_ratio(r['ours / tvb-gdist (cpu)'])} | "
            f"{r['max relative difference to tvb-gdist']:.1e} |")


def exact_table(payload, bench_dir=BENCH_DIR):
    """Exact geodesics per source: ours (window propagation) against tvb-gdist and libigl's exact
    geodesics; the 110k-vertex rung from ``docs/bench/exact-110k.json``, the curved meshes from
    ``exact-curved.json`` and the subdivision ladder from ``exact-ladder.json`` where present."""
    r = payload["results"]
    lines = [_header(payload, "python -m validation.bench exact"), "",
             "| mesh | windows per face (median) | ours per source | tvb-gdist | ours / tvb-gdist "
             "| same, CPU time | largest relative difference |", "|---|---|---|---|---|---|---|",
             _exact_row(Path(r["mesh"]).stem, r)]
    rung = _load("exact-110k", bench_dir)
    if rung is not None:
        lines.append(_exact_row("FAUST tr_reg_000 split twice", rung))
    curved = _load("exact-curved", bench_dir)
    for row in (curved or {}).get("meshes", []):
        lines.append(_exact_row(row["mesh"], row))
    steps = _load("exact-ladder", bench_dir)
    if steps is not None:
        lines += ["", "How the cost grows (`python -m validation.bench.exact --ladder`: FAUST "
                      "tr_reg_000 split 0-3 times by `meshgeo.subdivide`; its new vertices are "
                      "flat, where windows merge; load average "
                      f"{steps['load_average_before'][0]:.1f} → "
                      f"{steps['load_average_after'][0]:.1f}):", "",
                  "| splits | vertices | windows per face | ours per source (CPU) | tvb-gdist "
                  "(CPU) | ours / tvb-gdist (wall, CPU) |", "|---|---|---|---|---|---|"]
        for row in steps["rungs"]:
            gd = row.get("tvb-gdist s median")
            lines.append(
                f"| {row['splits']} | {row['n_vertices']} | {row['windows_per_face_median']:.1f} | "
                f"{_seconds(row['ours s median'])} ({_seconds(row['ours cpu s median'])}) | "
                + (f"{_seconds(gd)} ({_seconds(row['tvb-gdist cpu s median'])}) | "
                   f"{_ratio(row['ours / tvb-gdist'])}, {_ratio(row['ours / tvb-gdist (cpu)'])} |"
                   if gd is not None else "not run | – |"))
    if "libigl exact ms median" in r:
        lines += ["", f"libigl's exact geodesics on {Path(r['mesh']).stem}: "
                      f"{_seconds(r['libigl exact ms median'] / 1e3)} per source (ours / libigl "
                      f"{_ratio(r['ours / libigl exact'])}, CPU "
                      f"{_ratio(r['ours / libigl exact (cpu)'])}), largest relative difference "
                      f"{r['max relative difference to libigl exact']:.1e}."
                  + (" torus-100k and faust-110k-jittered: `python -m validation.bench.exact "
                     "--curved`, 3 sources each (a torus, half its vertices saddles; FAUST split "
                     "twice with its new vertices moved off flat along the normal, so no windows "
                     "merge)." if curved else "")]
    return "\n".join(lines)


def robust_table(payload, bench_dir=BENCH_DIR):
    """The robust Laplacian and point clouds against robust-laplacian and potpourri3d."""
    r = payload["results"]
    cloud, geo = r.get("point_cloud_laplacian"), r.get("point_cloud_geodesics")
    lines = [_header(payload, "python -m validation.bench robust"), "",
             "| what | ours | reference | ours / reference | agreement |",
             "|---|---|---|---|---|",
             f"| `robust_laplacian` on {r['mesh']} ({r['n_vertices']} vertices) | "
             f"{_seconds(r['ours_median_seconds'])} | "
             f"{_seconds(r['robust_laplacian_median_seconds'])} (robust-laplacian) | "
             f"{_ratio(r['ratio_of_medians'])} | L {r['L_relative_difference']:.0e}, "
             f"M {r['M_relative_difference']:.0e} |"]
    if cloud:
        lines.append(f"| `point_cloud_laplacian`, {cloud['n_points']} points | "
                     f"{_seconds(cloud['ours_median_seconds'])} | "
                     f"{_seconds(cloud['robust_laplacian_median_seconds'])} (robust-laplacian) | "
                     f"{_ratio(cloud['ratio_of_medians'])} | L {cloud['L_relative_difference']:.0e}"
                     f", M {cloud['M_relative_difference']:.0e} |")
    if geo:
        lines.append(f"| `PointCloudMarcher` per source, {geo['cloud']} | "
                     f"{_seconds(geo['ours_median_seconds_a_source'])} | "
                     f"{_seconds(geo['potpourri3d_median_seconds_a_source'])} (potpourri3d heat) | "
                     f"{_ratio(geo['time_ratio_of_medians'])} | mean relative error against "
                     f"tvb-gdist on the mesh: {100 * geo['ours_mean_relative_error']:.1f}% vs "
                     f"{100 * geo['potpourri3d_mean_relative_error']:.1f}% |")
    if geo and geo.get("other_poses"):
        lines += ["", "Point-cloud geodesics on other FAUST poses (mean relative error against "
                      "tvb-gdist, same sources): " + ", ".join(
                          f"tr_reg_{pose} {100 * e['ours']:.1f}% vs {100 * e['potpourri3d']:.1f}% "
                          f"({_ratio(e['ours'] / e['potpourri3d'])})"
                          for pose, e in geo["other_poses"].items()) + "."]
    mesh = r.get("intrinsic_mesh_geodesics")
    if mesh:
        lines += ["", "| mesh geodesics against tvb-gdist (mean relative error) | `MeshMarcher` "
                      "(raw mesh) | `IntrinsicMarcher` (intrinsic Delaunay cover) | intrinsic / "
                      "raw | time a source, raw / intrinsic |", "|---|---|---|---|---|"]
        for row in mesh["rows"]:
            lines.append(f"| {row['mesh']} | {100 * row['mesh_marcher_error']:.3g}% | "
                         f"{100 * row['intrinsic_error']:.3g}% | "
                         f"{_ratio(row['intrinsic_error'] / row['mesh_marcher_error'])} | "
                         f"{_seconds(row['mesh_marcher_median_seconds'])} / "
                         f"{_seconds(row['intrinsic_median_seconds'])} |")
    return "\n".join(lines)


def big_march_table(payload, bench_dir=BENCH_DIR):
    """Fast marching on the big-mesh ladder (``python -m validation.bench big_march``)."""
    r = payload["results"]
    lines = [_header(payload, "python -m validation.bench big_march"), "",
             "Each rung in a child process; CPU times (the machine's load slows the wall clock).",
             "", "| mesh | vertices | construction, CPU s per million faces | march, CPU ns a "
             "vertex | / FAUST's | marcher holds, bytes a vertex |", "|---|---|---|---|---|---|"]
    for rung in r["rungs"]:
        lines.append(f"| {rung['rung']} | {rung['vertices']} | "
                     f"{rung['build_cpu_s_per_million_faces']:.2f} | "
                     f"{rung['march_cpu_ns_per_vertex']:.0f} | "
                     f"{_ratio(rung['march_cpu_per_vertex_over_faust'])} | "
                     f"{rung['held_bytes_per_vertex']:.0f} |")
    one = r.get("faust_one_off_vs_gdist")
    if one:
        lines += ["", "One-off `fmm.geodesic_distance` on FAUST (construction included): "
                      f"{_seconds(one['one_off_geodesic_distance_s'])} against tvb-gdist's "
                      f"{_seconds(one['tvb_gdist_s'])} (ratio "
                      f"{_ratio(one['ratio_ours_over_gdist'])}, CPU "
                      f"{_ratio(one['cpu_ratio_ours_over_gdist'])})."]
    return "\n".join(lines)


def _reference_ratio(case, reference):
    """``"0.0074"``, ``"≤ 0.0060"`` (the reference stopped) or ``"–"`` for one rung and k."""
    if f"ratio_to_{reference}" in case:
        return _ratio(case[f"ratio_to_{reference}"])
    if f"ratio_to_{reference}_at_most" in case:
        return f"≤ {_ratio(case[f'ratio_to_{reference}_at_most'])}"
    return "–"


def _merged_rows(payload):
    """`` Rows re-run with --merge: ...`` naming the rows of ``payload["merged"]`` by their last
    re-run (every rung's row of one k as ``k = K on every rung``), or ``""``."""
    last = {}
    for merge in payload.get("merged", []):
        for row in merge["rows"]:
            if " k=" in row:
                last[row] = merge["when"]
    if not last:
        return ""
    rungs = payload["results"]["rungs"]
    groups = {}
    for row, when in last.items():
        groups.setdefault(when, []).append(row)
    phrases = []
    for when, rows in sorted(groups.items()):
        ks = sorted({row.split(" ")[1] for row in rows})
        whole = [k for k in ks if all(f"{r} {k}" in rows for r in rungs)]
        names = [k.replace("k=", "k = ") + " on every rung" for k in whole]
        names += [row for row in rows if row.split(" ")[1] not in whole]
        phrases.append(f"{', '.join(names)} at {when}")
    return " Re-run later with `--merge` (each row with its own load in the JSON): " + \
        "; ".join(phrases) + "."


def big_table(payload, bench_dir=BENCH_DIR):
    """Spectra on the big-mesh ladder (``python -m validation.bench big``), ours and the
    references from one run."""
    r = payload["results"]
    lines = [_header(payload, "python -m validation.bench big",
                     "each solver in a process of its own, ours before and after the references "
                     "(the better time shown)"), "",
             "`laplacian_spectrum(k)` against scipy's `eigsh` shift-invert with `splu` (its "
             "fastest `permc_spec`) and `lobpcg` with pyamg's smoothed aggregation, `≤` where "
             "one was stopped at its time limit." + _merged_rows(payload), "",
             "| mesh | k = 10 | peak memory | nnz(L) | / eigsh | / lobpcg | k = 200 | peak memory "
             "| / eigsh | / lobpcg |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, rung in r["rungs"].items():
        k10, k200 = rung.get("k=10", {}), rung.get("k=200", {})
        ours, ours200 = k10.get("ours", {}), k200.get("ours", {})
        lines.append(f"| {name} | {_seconds(k10.get('ours_best_seconds'))} | "
                     f"{ours.get('peak_rss_bytes', 0) / 2**30:.2f} GiB | "
                     f"{ours.get('factor_nnz_exact', 0) / 1e6:.2f} M | "
                     f"{_reference_ratio(k10, 'eigsh')} | {_reference_ratio(k10, 'lobpcg')} | "
                     f"{_seconds(k200.get('ours_best_seconds'))} | "
                     f"{ours200.get('peak_rss_bytes', 0) / 2**30:.2f} GiB | "
                     f"{_reference_ratio(k200, 'eigsh')} | {_reference_ratio(k200, 'lobpcg')} |")
    fits = r.get("fitted_exponents", {})
    if fits:
        lines += ["", "Time against vertices, fitted exponent over each family's rungs (that of "
                      "n log n over the same rungs in brackets): "
                      + "; ".join(f"{name} {fit['exponent']:.2f} ({fit['n_log_n']:.2f})"
                                  for name, fit in fits.items()) + "."]
    return "\n".join(lines)


def _ratio_summary(suite, payload):
    """The ratios of one run, as short ``label ratio`` phrases (for the second run's line)."""
    results = payload["results"]
    if suite in ("grid", "volume"):
        return [f"{row['case']} order {row['order']} {_ratio(row['ratio_eikonalfm'])} of eikonalfm"
                + (f" ({_ratio(row['ratio_skfmm'])} of scikit-fmm)" if row.get("ratio_skfmm")
                   else "")
                for row in results["cases"] if row.get("ratio_eikonalfm") is not None]
    if suite == "mesh":
        heat = results.get("vs_heat_solve")
        if not heat:
            return []
        return ([f"{name} per source {_ratio(row['ratio'])} of libigl heat"
                 for name, row in heat["per_source"].items() if name != "libigl heat"]
                + [f"all pairs {_ratio(heat['all_pairs_ratio'])} of n heat solves"])
    if suite == "spectral":
        eigsh = results["k200_seconds"]["eigsh"]
        cold = results.get("classify_cold")
        return ([f"k = 200 {_ratio(results['k200_seconds']['ours'] / eigsh)}",
                 f"k = 1000 {_ratio(results['k1000_seconds'] / _k1000_reference(results))} "
                 "of eigsh k = 200"]
                + ([f"classify cold {_ratio(cold['ratio'])} of 100 × eigsh k = 200"] if cold
                   else []))
    if suite == "big-march":
        return [f"{rung['rung']} march {_ratio(rung['march_cpu_per_vertex_over_faust'])} of "
                "FAUST's CPU time a vertex" for rung in results["rungs"][1:]]
    return []


def second_run(suite, payload):
    """One line with the ratios of a second run of the same suite."""
    load = _load_average(payload)
    return (f"Second run, measured {payload.get('when', '?')}"
            f"{' (--quick)' if payload.get('quick') else ''}{f' ({load})' if load else ''}: "
            + "; ".join(_ratio_summary(suite, payload)) + ".")


@dataclass(frozen=True)
class Table:
    """One suite's README block: its title and its renderer ``render(payload, bench_dir)``
    (``SUITE-run2.json``'s ratios, where present, follow the table as one line)."""

    title: str
    render: Callable[[dict, Path], str]


TABLES = {"grid": Table("Grid fast marching", grid_table),
          "mesh": Table("Mesh geodesics", mesh_table),
          "spectral": Table("Spectra", spectral_table),
          "volume": Table("Volumes (3-D grids)", volume_table),
          "exact": Table("Exact geodesics", exact_table),
          "big-march": Table("Big meshes: fast marching", big_march_table),
          "big": Table("Big meshes: spectra", big_table),
          "robust": Table("Robust Laplacian and point clouds", robust_table)}


def tables(bench_dir=BENCH_DIR):
    """The README's measured-figures block, from the JSON files present in ``bench_dir``."""
    blocks = []
    for suite, table in TABLES.items():
        payload = _load(suite, bench_dir)
        if payload is None:
            continue
        block = f"### {table.title}\n\n{table.render(payload, Path(bench_dir))}"
        again = _load(f"{suite}-run2", bench_dir)
        if again is not None:
            block += "\n\n" + second_run(suite, again)
        blocks.append(block)
    if not blocks:
        return "No benchmark has been recorded yet (`docs/bench/` is empty)."
    return "\n\n".join(blocks)


def readme_block(text):
    """The text between the README's markers (None when the markers are absent)."""
    if BEGIN not in text or END not in text:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation.bench.tables", description=__doc__)
    parser.add_argument("--write", action="store_true", help="replace the README's block")
    args = parser.parse_args(argv)
    block = tables()
    if not args.write:
        print(block)
        return 0
    text = README.read_text(encoding="utf-8")
    if readme_block(text) is None:
        print(f"{README} has no {BEGIN} … {END} block", file=sys.stderr)
        return 2
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    README.write_text(f"{head}{BEGIN}\n{block}\n{END}{tail}", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
