"""Background compilation of the numba kernels a run will need.

On a cold numba cache, :class:`KernelWarmer` starts a second interpreter that makes tiny calls of
the public API (:data:`WARM_UPS`, one per kernel group named by `eikgeo.registry.Part.kernels`)
while
the run's first part compiles and runs its own kernels; numba's on-disk cache hands the compiled
kernels over, so the run loads them instead of compiling. ``docs/library/compile.md`` has the
measurements.
"""

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from meshgeo import available_cores, limited_threads


def _warm_grid():
    import fmm

    fmm.travel_time(np.ones((6, 6)), (2, 2))  # order 2 around a point source, as the parts march


def _warm_paths():
    import fmm

    T = np.hypot(*np.indices((6, 6), dtype=np.float64))  # a travel-time map of the corner
    fmm.path_cost(fmm.trace_path(T, (4.5, 3.5)), np.ones((6, 6)))


def _warm_mesh():
    import fmm
    from meshgeo.shapes import icosphere

    v, f = icosphere(1)
    fmm.geodesic_matrix(v, f, symmetric=True, n_jobs=1)  # all pairs (mds)
    fmm.geodesic_matrix(v, f, np.arange(0, len(v), 5, dtype=np.int64), n_jobs=1)  # some sources
    fmm.farthest_point_sampling(v, f, 4, return_radius=True)  # fps
    fmm.farthest_point_sampling(v, f, 4, cost=np.ones(len(v)), return_radius=True)
    import meshgeo  # mds's embedding kernels, after the marches the part runs first

    D = meshgeo.great_circle_distances(v, n_jobs=1)
    meshgeo.spherical_mds(D, max_iter=1, n_jobs=1)
    meshgeo.spherical_mds(D, radius="fit", max_iter=1, n_jobs=1)


def _warm_spectral():
    import meshgeo
    import spectral
    from meshgeo.shapes import icosphere

    v, f = icosphere(2)
    spectral.laplacian_spectrum(v, f, 6, method="slicing", n_jobs=1)  # the slicing's LDLᵀ kernels
    spectral.mean_curvature(v, f)
    spectral.mean_curvature(v, f, mass="barycentric")
    # the robust Laplacian of a point cloud and of a mesh (the surfaces part): the fans, the
    # tufted cover and its flips; fmm.PointCloudMarcher's fans are the same kernels
    spectral.laplacian_spectrum(v, f, 4, "robust", n_jobs=1)
    spectral.point_cloud_spectrum(v, 4, n_neighbors=8, n_jobs=1)
    meshgeo.point_cloud_normals(v, 6)


def _warm_volume():
    import fmm

    T = fmm.travel_time(np.ones((6, 6, 6)), (2, 2, 2))  # order 2 around a point source
    fmm.path_cost(fmm.trace_path(T, (4.5, 3.5, 5.0)), np.ones((6, 6, 6)))


#: Kernel group -> a call on a tiny input that compiles (or loads from numba's cache) the kernels
#: of that group with the signatures the parts use: the `eikgeo.registry.Part.kernels` names.
WARM_UPS = {"grid": _warm_grid, "paths": _warm_paths, "mesh": _warm_mesh,
            "spectral": _warm_spectral, "volume": _warm_volume}


def warm_up(groups, *, parent=None):
    """Run the warm-up of each kernel group in ``groups`` (names of :data:`WARM_UPS`), in order,
    on one thread; a warm-up that fails is skipped (the run then compiles that group itself).
    With ``parent`` (a process id), stop before the next group once that process has ended."""
    with limited_threads(1):
        for group in groups:
            if parent is not None and os.getppid() != parent:
                return
            try:
                WARM_UPS[group]()
            except Exception:  # best effort only: never more than a cold kernel for the run
                pass


def warm_up_order(parts):
    """The kernel groups a background process should compile for a run of ``parts``
    (`eikgeo.registry.Part` s, in run order): every group in order of first need, except the first
    part's first group, which the run itself starts compiling at once."""
    order = [group for part in parts for group in part.kernels]
    first = parts[0].kernels[:1] if parts else ()
    return tuple(g for g in dict.fromkeys(order) if g not in first and g in WARM_UPS)


#: CPU priority of the background process below the run's (``os.nice``): on an idle core it
#: runs at full speed, and should the cores get busy the run's own work goes first.
WARM_UP_NICE = 10


def idle_cores():
    """Cores this process may use minus the 1-minute load average (the cores nothing else runs
    on, about); all of them where the platform has no load average."""
    cores = available_cores()
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return float(cores)
    return max(0.0, cores - load)


#: The background process's program: this interpreter's ``sys.path``, then :func:`warm_up`.
_WARM_UP_PROGRAM = """\
import os, signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
try:
    os.nice({nice!r})
except (AttributeError, OSError):
    pass
sys.path[:] = {path!r}
from eikgeo.runtime.warm_up import warm_up
warm_up({groups!r}, parent={parent!r})
"""


class KernelWarmer:
    """Compile numba kernels in a background process while the run works on something else.

    ``with KernelWarmer(groups):`` starts one new interpreter (``subprocess``, with this one's
    ``sys.path`` and environment) that runs :func:`warm_up` on ``groups``. numba's on-disk cache
    (the ``cache=True`` kernels, shared by both processes) then holds those kernels when the run
    reaches them, and the run loads them instead of compiling. A kernel the run reaches first it
    compiles itself, as without the warmer: the same code, so the same results (numba writes
    its cache files atomically, so either process's copy serves).

    The process runs in its own session with SIGINT ignored (Ctrl-C interrupts the run, not the
    warm-up), its output discarded, and is terminated when the block ends, however it ends
    (done, an exception, KeyboardInterrupt); should this process die without ending the block,
    the warm-up stops after its current group. Nothing is started for an empty ``groups``.
    """

    def __init__(self, groups):
        self.groups = tuple(groups)
        self.process = None

    def __enter__(self):
        if self.groups and sys.executable:  # (an embedded interpreter has no executable)
            program = _WARM_UP_PROGRAM.format(path=list(sys.path), groups=self.groups,
                                              parent=os.getpid(), nice=WARM_UP_NICE)
            self.process = subprocess.Popen([sys.executable, "-c", program],
                                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                            stderr=subprocess.DEVNULL, start_new_session=True)
        return self

    def __exit__(self, *exc):
        process, self.process = self.process, None
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        return False


# --------------------------------------------------------------------------- numba's cache
#: Packages whose kernels numba compiles on first use (``cache=True``).
KERNEL_PACKAGES = ("fmm", "spectral", "meshgeo")
#: The kernel modules of each package that the report's parts compile (numba's cache after a cold
#: real-data report holds exactly these): a package is cold while one of them is. The others
#: (mesh path tracing, big-mesh orderings) serve other commands; counting them kept a package
#: "cold" after every report. meshgeo's intrinsic kernels (the fans, flips and the robust
#: Laplacian's cover) are the report's since the surfaces section; the spectral warm-up compiles
#: them.
REPORT_KERNEL_MODULES = {
    "fmm": ("_exact_kernels", "_grid_kernels", "_heap", "_mesh_kernels", "_mesh_table",
            "_path_kernels", "_volume_kernels"),
    "spectral": ("_ldl_kernels", "_operator_kernels"),
    "meshgeo": ("_intrinsic_kernels", "_mds_kernels"),
}

_DECORATOR = re.compile(r"@[\w.]*jit\(([^)]*)\)")


def _has_cached_kernel(text):
    """Whether a module's source has a ``cache=True`` kernel numba compiles on its own: one that is
    ``inline="always"`` only ever compiles inside its callers and leaves no index file."""
    return any("cache=True" in args and 'inline="always"' not in args
               for args in _DECORATOR.findall(text))


def cold_kernels(packages=KERNEL_PACKAGES):
    """The packages of ``packages`` whose report kernels (:data:`REPORT_KERNEL_MODULES`) are
    not all in numba's on-disk cache.

    A module with ``cache=True`` kernels is compiled once its index files
    (``<module>.<function>-<line>.pyXY.nbi``) exist in ``__pycache__`` beside it, or under
    ``$NUMBA_CACHE_DIR`` when that is set.
    """
    override = os.environ.get("NUMBA_CACHE_DIR")
    cold = set()
    for package in packages:
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            continue
        for folder in spec.submodule_search_locations:
            for source in Path(folder).glob("*.py"):
                if source.stem not in REPORT_KERNEL_MODULES.get(package, (source.stem,)):
                    continue
                if not _has_cached_kernel(source.read_text(encoding="utf-8", errors="replace")):
                    continue
                where = Path(override) if override else source.parent / "__pycache__"
                pattern = f"{source.stem}.*.nbi"
                if not (any(where.rglob(pattern)) if override else any(where.glob(pattern))):
                    cold.add(package)
    return cold


def kernels_compiled(packages=KERNEL_PACKAGES):
    """Whether numba's on-disk cache holds every kernel module of ``packages``."""
    return not cold_kernels(packages)
