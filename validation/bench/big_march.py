"""Fast marching on the big-mesh ladder (issue #26): ``python -m validation.bench big_march``.

Each rung (FAUST ``tr_reg_000`` as the reference size, then the icospheres of levels 6-8 and FAUST
split twice and three times, :mod:`validation.ladder`) is measured in a fresh child process, so
that its memory figures are its own: the :class:`fmm.MeshMarcher` construction (wall and CPU
seconds, the better of two builds; seconds per million faces), the marcher's resident memory
(``VmRSS`` after construction and two marches minus before: bytes a vertex), the peak resident
memory during construction (``VmRSS`` sampled every 5 ms, above its value before), and one-source
marches (the median over sources of the wall and of the thread's CPU time, per vertex, and its
ratio to FAUST's). Then the one-off :func:`fmm.geodesic_distance` on FAUST (construction included)
against tvb-gdist's exact distance, alternated source by source in this process, as in
:mod:`validation.bench.mesh`. Other work on the machine slows both; the load average is recorded.
"""

import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

RUNGS = ("faust", "sphere-41k", "sphere-164k", "sphere-655k", "faust-110k", "faust-441k")
QUICK_RUNGS = ("faust", "sphere-41k")


def _rss():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


def _mesh(name):
    from meshgeo import read_mesh
    from validation.ladder import FAUST_MESH, rung

    return read_mesh(FAUST_MESH) if name == "faust" else rung(name)


def _measure(name, n_sources):
    """One rung's numbers (runs in a child process)."""
    import gc

    import fmm
    from meshgeo import icosphere

    fmm.MeshMarcher(*icosphere(2)).distance(0)  # compiled kernels loaded
    v, f = _mesh(name)
    n = len(v)
    gc.collect()
    before = _rss()
    peak = [before]
    done = threading.Event()

    def sample():
        while not done.wait(0.005):
            peak[0] = max(peak[0], _rss())

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    marcher = fmm.MeshMarcher(v, f)
    done.set()
    sampler.join()
    marcher.distance(0)
    marcher.distance(1)  # the second march moves the table onto huge pages
    resident = _rss() - before
    builds = []
    for _ in range(2):
        start, cpu = time.perf_counter(), time.thread_time()
        fmm.MeshMarcher(v, f)
        builds.append((time.perf_counter() - start, time.thread_time() - cpu))
    rng = np.random.default_rng(0)
    walls, cpus = [], []
    for s in rng.choice(n, n_sources, replace=False):
        start, cpu = time.perf_counter(), time.thread_time()
        marcher.distance(int(s))
        walls.append(time.perf_counter() - start)
        cpus.append(time.thread_time() - cpu)
    build_wall, build_cpu = min(builds, key=lambda b: b[1])
    return {
        "rung": name, "vertices": n, "faces": int(len(f)),
        "build_s": build_wall, "build_cpu_s": build_cpu,
        "build_cpu_s_per_million_faces": build_cpu / len(f) * 1e6,
        "march_ns_per_vertex": float(np.median(walls)) / n * 1e9,
        "march_cpu_ns_per_vertex": float(np.median(cpus)) / n * 1e9,
        "march_min_cpu_ns_per_vertex": float(np.min(cpus)) / n * 1e9,
        "sources": n_sources,
        "marcher_resident_bytes_per_vertex": resident / n,
        "build_peak_bytes_per_vertex": (peak[0] - before) / n,
        # the arrays the marcher holds (MeshMarcher.nbytes)
        "held_bytes_per_vertex": marcher.nbytes / n,
        "load": os.getloadavg()[0],
    }


def _one_off_against_gdist(n_sources):
    """Median wall and CPU times of the one-off geodesic_distance and of tvb-gdist on FAUST,
    alternated source by source."""
    import gdist

    from fmm import geodesic_distance

    v, f = _mesh("faust")
    f32 = np.ascontiguousarray(f, np.int32)
    geodesic_distance(v, f, 0)
    gdist.compute_gdist(v, f32, np.array([0], np.int32))
    times = {"ours": [], "tvb-gdist": []}
    cpu = {"ours": [], "tvb-gdist": []}
    calls = {"ours": lambda s: geodesic_distance(v, f, int(s)),
             "tvb-gdist": lambda s: gdist.compute_gdist(v, f32, np.array([s], np.int32))}
    rng = np.random.default_rng(1)
    for r, s in enumerate(rng.choice(len(v), n_sources, replace=False)):
        for name in (("ours", "tvb-gdist") if r % 2 == 0 else ("tvb-gdist", "ours")):
            start, c = time.perf_counter(), time.thread_time()
            calls[name](s)
            times[name].append(time.perf_counter() - start)
            cpu[name].append(time.thread_time() - c)
    ours, theirs = float(np.median(times["ours"])), float(np.median(times["tvb-gdist"]))
    return {"one_off_geodesic_distance_s": ours, "tvb_gdist_s": theirs,
            "ratio_ours_over_gdist": ours / theirs,
            "cpu_ratio_ours_over_gdist": float(np.median(cpu["ours"])
                                               / np.median(cpu["tvb-gdist"])),
            "sources": n_sources}


def run(quick=False):
    rows = []
    context = get_context("spawn")
    for name in (QUICK_RUNGS if quick else RUNGS):
        n_sources = (20 if name == "faust" else 5) if not quick else 3
        with ProcessPoolExecutor(max_workers=1, mp_context=context) as child:
            row = child.submit(_measure, name, n_sources).result()
        rows.append(row)
        print(f"{name:12s} {row['vertices']:>8d} v  build {row['build_cpu_s']:.3f} s CPU "
              f"({row['build_cpu_s_per_million_faces']:.2f} s per million faces)  march "
              f"{row['march_cpu_ns_per_vertex']:.0f} ns CPU a vertex  marcher "
              f"{row['marcher_resident_bytes_per_vertex']:.0f} B a vertex resident (held "
              f"{row['held_bytes_per_vertex']:.0f}), build peak "
              f"{row['build_peak_bytes_per_vertex']:.0f} B a vertex  load {row['load']:.1f}",
              flush=True)
    reference = rows[0]["march_cpu_ns_per_vertex"]
    for row in rows:
        row["march_cpu_per_vertex_over_faust"] = row["march_cpu_ns_per_vertex"] / reference
    gdist = _one_off_against_gdist(3 if quick else 10)
    print(f"one-off geodesic_distance on FAUST {gdist['one_off_geodesic_distance_s'] * 1e3:.1f} ms,"
          f" tvb-gdist {gdist['tvb_gdist_s'] * 1e3:.1f} ms: ours / gdist "
          f"{gdist['ratio_ours_over_gdist']:.3f} (CPU {gdist['cpu_ratio_ours_over_gdist']:.3f})")
    for row in rows:
        print(f"  {row['rung']:12s} march a vertex / FAUST's: "
              f"{row['march_cpu_per_vertex_over_faust']:.2f}")
    return {"rungs": rows, "faust_one_off_vs_gdist": gdist}
