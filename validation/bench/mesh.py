"""Benchmark of mesh geodesics (``fmm``) against tvb-gdist, libigl, potpourri3d and scipy on FAUST.

``python -m validation.bench mesh [--json FILE] [--quick]``

On FAUST ``tr_reg_000`` (6890 vertices): the time of one source with a solver built once, the
precomputation of each solver, the one-off ``geodesic_distance``, all pairs (ours with both cores,
the references extrapolated from their time a source, scipy's Dijkstra measured), farthest point
sampling of 1000 points, and the mean relative error of each method against tvb-gdist's exact
distances on the same sources. Every solver is warmed up first; per-source timings go round-robin
over the methods, source after source, in this one process.
"""

import os
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from fmm import MeshMarcher, farthest_point_sampling, geodesic_distance, geodesic_matrix
from meshgeo import edges, is_manifold, read_mesh, subdivide

DATA = Path(os.environ.get("EIKGEO_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))


def _timed(function, *args):
    start = time.perf_counter()
    result = function(*args)
    return time.perf_counter() - start, result


def _timed_cpu(function, *args):
    """Wall and CPU time of this thread (the CPU time ignores waiting for a busy machine)."""
    start, cpu = time.perf_counter(), time.thread_time()
    result = function(*args)
    return time.perf_counter() - start, time.thread_time() - cpu, result


def _mean_relative_error(d, exact):
    off = exact > 0
    return float(np.mean(np.abs(np.asarray(d)[off] - exact[off]) / exact[off]))


def _references(v, f):
    """name -> (build, query(solver, source)); the build is timed as the precomputation."""
    import gdist
    import igl
    import potpourri3d as pp3d

    v32 = np.ascontiguousarray(f, np.int32)
    everything = np.arange(len(v), dtype=np.int64)
    empty = np.empty(0, np.int64)

    def edge_graph():
        e = edges(f)
        w = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
        return sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(v), len(v))).tocsr()

    def igl_heat():
        data = igl.HeatGeodesicsData()
        igl.heat_geodesics_precompute(v, f, data)
        return data

    return {
        "tvb-gdist": (lambda: None,
                      lambda _, s: gdist.compute_gdist(v, v32, np.array([s], np.int32))),
        "libigl exact": (lambda: None,
                         lambda _, s: igl.exact_geodesic(v, f, np.array([s]), empty, everything,
                                                         empty)),
        "pp3d fmm": (lambda: pp3d.MeshFastMarchingDistanceSolver(v, f),
                     lambda solver, s: np.asarray(solver.compute_distance([[(int(s), [])]]))),
        "pp3d heat": (lambda: pp3d.MeshHeatMethodDistanceSolver(v, f),
                      lambda solver, s: solver.compute_distance(int(s))),
        "libigl heat": (igl_heat, lambda data, s: igl.heat_geodesics_solve(data, np.array([s]))),
        "csgraph dijkstra": (edge_graph,
                             lambda graph, s: dijkstra(graph, directed=False, indices=s)),
    }


def run(quick=False):
    v, f = read_mesh(DATA / "faust" / "tr_reg_000.off")
    n = len(v)
    assert is_manifold(f), "tvb-gdist and libigl exact need a manifold mesh"
    rng = np.random.default_rng(0)
    sources = np.r_[0, rng.choice(np.arange(1, n), 5 if quick else 20, replace=False)]
    slow_rounds = {"tvb-gdist": 3 if quick else 8, "libigl exact": 1 if quick else 3}

    # Warm-up: the JIT and every reference's first call.
    MeshMarcher(v[:100], f[np.all(f < 100, axis=1)]).distance(0)
    farthest_point_sampling(v, f, 3)
    geodesic_matrix(v, f, [0, 1], n_jobs=2)

    methods = {
        "ours wide": (lambda: MeshMarcher(v, f), lambda m, s: m.distance(s)),
        "ours compact": (lambda: MeshMarcher(v, f, stencil="compact"), lambda m, s: m.distance(s)),
    }
    methods.update(_references(v, f))
    built, build_s = {}, {}
    for name, (build, query) in methods.items():
        build()
        build_s[name], built[name] = min(_timed(build) for _ in range(3))[0], build()
        query(built[name], 0)

    times = {name: [] for name in methods}
    cpu_times = {name: [] for name in methods}
    one_off, one_off_cpu = [], []
    answers = {name: {} for name in methods}
    for r, s in enumerate(sources):
        for name, (_, query) in methods.items():
            if name in slow_rounds and r >= slow_rounds[name]:
                continue
            elapsed, cpu, d = _timed_cpu(query, built[name], s)
            times[name].append(elapsed)
            cpu_times[name].append(cpu)
            answers[name][s] = np.asarray(d, dtype=np.float64)
        elapsed, cpu, _ = _timed_cpu(geodesic_distance, v, f, s)
        one_off.append(elapsed)
        one_off_cpu.append(cpu)
    exact = answers["tvb-gdist"]
    errors = {
        name: [_mean_relative_error(d, exact[s]) for s, d in by_source.items() if s in exact]
        for name, by_source in answers.items()
    }

    per_source = {name: float(np.median(t)) for name, t in times.items()}
    # Ours back to back (the round-robin above starts each of our marches with a cache that the
    # references have filled with their own data: the table is fetched from memory each time).
    repeated = {name: [_timed_cpu(methods[name][1], built[name], s)[:2] for s in sources]
                for name in ("ours wide", "ours compact")}
    rows = None if not quick else np.arange(0, n, 10)
    fraction = 1.0 if rows is None else len(rows) / n
    start_cpu = time.process_time()
    all_pairs_s = _timed(lambda: geodesic_matrix(v, f, rows, n_jobs=2))[0] / fraction
    all_pairs_cpu_s = (time.process_time() - start_cpu) / fraction
    graph = built["csgraph dijkstra"]
    every = np.arange(n) if rows is None else rows
    dijkstra_all_s = _timed(lambda: dijkstra(graph, directed=False, indices=every))[0] / fraction
    fps_s = float(np.median([_timed(farthest_point_sampling, v, f, 1000)[0]
                             for _ in range(1 if quick else 3)]))

    results = {
        "mesh": "FAUST tr_reg_000",
        "vertices": n,
        "faces": int(len(f)),
        "sources": [int(s) for s in sources],
        "one_off_geodesic_distance_s": float(np.median(one_off)),
        "one_off_geodesic_distance_cpu_s": float(np.median(one_off_cpu)),
        "all_pairs_ours_s": float(all_pairs_s),
        "all_pairs_ours_cpu_s": float(all_pairs_cpu_s),
        "all_pairs_extrapolated": bool(quick),
        "all_pairs_csgraph_s": float(dijkstra_all_s),
        "fps_1000_s": fps_s,
        "fps_1000_full_marches_extrapolated_s": per_source["ours wide"] * 1000,
        "methods": {},
    }
    # Issue #14's targets: one source against libigl's heat solve (precomputed), both from the
    # round-robin above, the mean error beside each; all pairs on 2 threads against n heat solves.
    heat = per_source["libigl heat"]
    results["vs_heat_solve"] = {
        "per_source": {name: {"ratio": per_source[name] / heat,
                              # thread CPU times: the same ratio less sensitive to a busy machine
                              "cpu_ratio": float(np.median(cpu_times[name])
                                                 / np.median(cpu_times["libigl heat"])),
                              "mean_relative_error": float(np.mean(errors[name]))}
                       for name in ("ours wide", "ours compact", "libigl heat")},
        "all_pairs_ratio": float(all_pairs_s / (n * heat)),
        # CPU of both threads over n heat solves' CPU: twice the wall ratio on two idle cores
        "all_pairs_cpu_ratio": float(all_pairs_cpu_s / (n * np.median(cpu_times["libigl heat"]))),
        "all_pairs_extrapolated": bool(quick),
    }
    for name in methods:
        results["methods"][name] = {
            "precompute_s": float(build_s[name]),
            "per_source_s": per_source[name],
            "per_source_min_s": float(np.min(times[name])),
            "per_source_cpu_s": float(np.median(cpu_times[name])),
            "ratio_ours_wide": per_source["ours wide"] / per_source[name],
            "all_pairs_extrapolated_s": per_source[name] * n + build_s[name],
            "mean_relative_error": float(np.mean(errors[name])) if errors[name] else None,
            "timed_sources": len(times[name]),
        }
        if name in repeated:
            results["methods"][name]["back_to_back_s"] = float(
                np.median([w for w, _ in repeated[name]]))
            results["methods"][name]["back_to_back_cpu_s"] = float(
                np.median([c for _, c in repeated[name]]))
    _print(results)
    return results


def _print(results):
    print(f"{results['mesh']}: {results['vertices']} vertices, {results['faces']} faces")
    header = (f"{'method':<18}{'precompute':>12}{'per source':>12}{'(min)':>10}{'(cpu)':>10}"
              f"{'ours/them':>11}{'all pairs*':>12}{'mean rel err':>14}")
    print(header)
    print("-" * len(header))
    for name, row in results["methods"].items():
        error = row["mean_relative_error"]
        print(
            f"{name:<18}{row['precompute_s'] * 1e3:>10.1f}ms{row['per_source_s'] * 1e3:>10.2f}ms"
            f"{row['per_source_min_s'] * 1e3:>8.2f}ms{row['per_source_cpu_s'] * 1e3:>8.2f}ms"
            f"{row['ratio_ours_wide']:>11.3f}{row['all_pairs_extrapolated_s']:>11.1f}s"
            f"{'' if error is None else f'{100 * error:.3f}%':>14}"
        )
    print("per source: median wall (min wall, median CPU of the thread) over the timed sources;")
    for name, row in results["methods"].items():
        if "back_to_back_s" in row:
            print(f"  {name} back to back (no other solver in between): "
                  f"{row['back_to_back_s'] * 1e3:.2f} ms (CPU "
                  f"{row['back_to_back_cpu_s'] * 1e3:.2f} ms)")
    print("ours/them: ratio of the wall medians;")
    print("* per source x n + precompute (extrapolated)")
    print("one-off geodesic_distance (precompute included): "
          f"{results['one_off_geodesic_distance_s'] * 1e3:.2f} ms (CPU "
          f"{results['one_off_geodesic_distance_cpu_s'] * 1e3:.2f} ms)")
    kind = ("extrapolated from 1/10 of the sources" if results["all_pairs_extrapolated"]
            else "measured")
    print(f"all pairs, ours on 2 threads ({kind}): {results['all_pairs_ours_s']:.2f} s "
          f"(CPU of both threads {results['all_pairs_ours_cpu_s']:.2f} s); "
          f"scipy csgraph Dijkstra: {results['all_pairs_csgraph_s']:.2f} s")
    print(f"farthest point sampling, 1000 points: {results['fps_1000_s']:.3f} s "
          f"(1000 full marches would take {results['fps_1000_full_marches_extrapolated_s']:.2f} s)")
    heat = results["vs_heat_solve"]
    print("against libigl heat geodesics solve (precomputed HeatGeodesicsData), same round-robin:")
    for name, row in heat["per_source"].items():
        print(f"  {name:<13} per source / heat solve = {row['ratio']:.3f} (CPU "
              f"{row['cpu_ratio']:.3f})   mean rel err {100 * row['mean_relative_error']:.3f}%")
    print(f"  all pairs, 2 threads / (n x heat solve) = {heat['all_pairs_ratio']:.3f} ({kind}; CPU "
          f"of both threads / n heat solves' CPU = {heat['all_pairs_cpu_ratio']:.3f})")


def _anonymous_rss():
    """Resident anonymous memory of this process in bytes (``RssAnon``: excludes file pages, such
    as those of a memory-mapped output file)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("RssAnon:"):
                return int(line.split()[1]) * 1024
    return 0


def stream_all_pairs(path="/tmp/eikgeo-stream-all-pairs.npy", n_jobs=2, keep=False):
    """Issue #13's measurement: all pairs of FAUST tr_reg_000 subdivided once (27554 vertices)
    streamed to ``path`` as float32 with ``n_jobs`` threads; wall time and the peak resident
    anonymous memory (``RssAnon`` sampled every 50 ms, minus its value before the call: the
    memory besides the mapped file's pages). The file is deleted afterwards unless ``keep``."""
    import threading

    from fmm import geodesic_matrix

    v, f = subdivide(*read_mesh(DATA / "faust" / "tr_reg_000.off"))
    from meshgeo import icosphere

    geodesic_matrix(*icosphere(1), out=Path(path).with_name("warm-up.npy"), dtype=np.float32)  # JIT
    for warm in Path(path).parent.glob("warm-up.npy*"):
        warm.unlink()
    path = Path(path)
    sides = (".sha256.json", ".partial", ".journal")
    for stale in (path, *(path.with_name(path.name + s) for s in sides)):
        stale.unlink(missing_ok=True)
    base = _anonymous_rss()
    peak = [base]
    done = threading.Event()

    def sample():
        while not done.wait(0.05):
            peak[0] = max(peak[0], _anonymous_rss())

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    start = time.perf_counter()
    matrix = geodesic_matrix(v, f, out=path, dtype=np.float32, n_jobs=n_jobs)
    wall = time.perf_counter() - start
    done.set()
    sampler.join()
    check = {"rows": int(matrix.shape[0]), "finite": bool(np.isfinite(matrix[::997]).all()),
             "symmetric": bool(np.array_equal(matrix[:50, 1000:1050], matrix[1000:1050, :50].T))}
    size = path.stat().st_size
    del matrix
    if not keep:
        path.unlink()
        path.with_name(path.name + ".sha256.json").unlink(missing_ok=True)
    result = {"vertices": int(len(v)), "faces": int(len(f)), "n_jobs": n_jobs, "wall_s": wall,
              "file_bytes": size, "peak_anonymous_rss_bytes": peak[0] - base,
              "anonymous_rss_before_bytes": base, "load_before": os.getloadavg(), **check}
    print(f"all pairs of FAUST tr_reg_000 subdivided ({len(v)} vertices), float32 streamed to "
          f"{path} on {n_jobs} threads: {wall:.1f} s; file {size / 2**30:.2f} GiB; peak memory "
          "besides the file (RssAnon above its start) "
          f"{result['peak_anonymous_rss_bytes'] / 2**20:.0f} MiB")
    return result


if __name__ == "__main__":
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m validation.bench.mesh")
    parser.add_argument("--stream", metavar="PATH", nargs="?",
                        const="/tmp/eikgeo-stream-all-pairs.npy",
                        help="the streamed all-pairs measurement of issue #13 (file deleted after)")
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args()
    out = stream_all_pairs(args.stream) if args.stream else run()
    out["when"] = time.strftime("%Y-%m-%dT%H:%M:%S")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2), encoding="utf-8")
