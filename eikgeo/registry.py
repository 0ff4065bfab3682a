"""The parts of ``eikgeo``, listed once: one :class:`Part` record per command.

Everything the command line, the report, the time estimate and the kernel warm-up need to know
about a part is on its record; `eikgeo.cli` reads this list and nothing else. A part's options
are declared beside the defaults they override, as ``OPTIONS`` in its module
(`eikgeo.runtime.options.Option`), and reached through :attr:`Part.options`.

To add a part: write ``eikgeo/parts/<command>.py`` with ``OPTIONS`` and ``run`` (the contract in
`eikgeo.report.build`), its answer texts in ``eikgeo/parts/texts/<command>.py``, and one record
below (``docs/architecture.md``).
"""

import importlib
import importlib.util
from dataclasses import dataclass, field

from eikgeo.runtime.options import Option

#: The kinds of data a part runs on, the keys of :attr:`Part.typical_seconds`: a ``--quick``
#: report, the built-in data, the real data (``--assets``/``--faust``).
DATA_KINDS = ("quick", "builtin", "real")


@dataclass(frozen=True)
class Part:
    """One part: ``eikgeo <name>`` runs ``<module>.run``.

    Attributes
    ----------
    name : str
        The command (``eikgeo maze``).
    help : str
        One line for ``eikgeo list`` and ``--help``.
    items : tuple of str
        The assignment's items this part answers, e.g. ``("1.1",)``; none for sections beyond.
    module : str
        The module with ``OPTIONS`` and ``run``; default ``eikgeo.parts.<name>`` (dashes as
        underscores).
    kernels : tuple of str
        The numba kernel groups it runs, in the order it first needs them
        (`eikgeo.runtime.warm_up.WARM_UPS`).
    typical_seconds : dict
        ``data kind -> seconds`` on a quiet 2-core machine with compiled kernels (see
        :data:`DATA_KINDS`; only their ratios matter, `eikgeo.runtime.eta.Eta` scales them).
    compile_seconds : tuple or None
        ``(package, seconds)``: the CPU seconds of compiling ``package``'s kernels that this part
        bears when they are not in numba's cache (the first part to use each kernel family), as
        ``python scripts/compile_times.py -- report --quick --out DIR`` measures them.
    in_report : bool
        ``eikgeo report`` runs it and the report has its section; ``eikgeo retrieve`` is a tool
        of its own, with its own output (``retrieval.json``).
    items_share : float or None
        The share of its seconds spent in its per-item progress bar (classify: its meshes), for
        the time left while it runs (`eikgeo.runtime.eta.Eta.progress`); None: no such bar.
    """

    name: str
    help: str
    items: tuple = ()
    module: str = ""
    kernels: tuple = ()
    typical_seconds: dict = field(default_factory=dict)
    compile_seconds: tuple | None = None
    in_report: bool = True
    items_share: float | None = None

    def __post_init__(self):
        if not self.module:
            object.__setattr__(self, "module", "eikgeo.parts." + self.name.replace("-", "_"))

    def load(self):
        """The part's module, or None when it does not exist (yet)."""
        return load_module(self.module)

    @property
    def options(self):
        """The part's :class:`eikgeo.runtime.options.Option` s (its module's ``OPTIONS``)."""
        module = self.load()
        return () if module is None else part_options(module)


def _seconds(quick, builtin, real):
    return dict(zip(DATA_KINDS, (quick, builtin, real)))


def _compile(package, small, real):
    """``(package, {kind: seconds})``: ``small`` for the quick and built-in data (short parts,
    where the background warm-up overlaps little), ``real`` for the real data."""
    return package, dict(zip(DATA_KINDS, (small, small, real)))


# Typical seconds, quick: a warm --quick report on this machine (busy, about 5 times slower: maze
# 9.8 s, pool 6.2, segment 39.6, mds 42.1, fps 15.6, spectral 38.6 with its kernels compiling,
# classify 37.8, scale-invariance 15.4) divided by 5; built-in: the README's report timings
# (180 s with classify 112 s) spread like the quick run; real: the parts of a real-data report on
# this 2-core machine with nothing else running (load 0.8-1.4), an empty result cache and compiled
# kernels (session 9, tests/data/eta/real-warm-s9.json: maze 20.8 s, pool 4.4, segment 23.1,
# mds 8.2, fps 6.3, spectral 20.1, classify 120.8, scale-invariance 2.2, validation 5.9,
# tubes 1.8), as measured.
# Compile seconds: what a part took more, on average, in two such reports with numba's cache empty
# (real-cold-s9-a.json, -b.json): maze 11.2 s (while it compiles, the background warm-up compiles
# the later parts' kernels on the other core, so most later parts start warm), spectral 2.4,
# classify 4.5 (its worker processes load the spectral kernels), validation 13.4 (the exact
# geodesics' kernels); the others less than their run-to-run spread (about ±2 s). For the quick
# and built-in data (short parts, little overlap with the warm-up): a cold --quick report
# (scripts/compile_times.py), validation's from two cold reports of session 8. Tubes compiles
# nothing of its own by the time it runs (the warm-up has compiled the volume kernels: 0.25 s).
PARTS = (
    Part("maze", "maze distances by FMM, gradient-descent paths, Dijkstra on pixel graphs",
         ("1.1",), kernels=("grid", "paths"), typical_seconds=_seconds(2, 6, 20.8),
         compile_seconds=_compile("fmm", 46, 11.2)),
    Part("pool", "optical path length in the pool, Snell's law, Dijkstra on the index image",
         ("1.2",), kernels=("grid", "paths"), typical_seconds=_seconds(1.2, 3, 4.4)),
    Part("segment", "four-pronged geodesic active contour segmentation", ("1.3",),
         kernels=("grid", "paths"), typical_seconds=_seconds(8, 20, 23.1)),
    Part("mds", "canonical forms: classical and spherical MDS of geodesic distances", ("1.4",),
         kernels=("mesh",), typical_seconds=_seconds(8.5, 12, 8.2),
         compile_seconds=_compile("fmm", 23, 0)),
    Part("fps", "farthest point sampling on meshes", ("1.5",), kernels=("mesh",),
         typical_seconds=_seconds(3, 8, 6.3), compile_seconds=_compile("fmm", 5, 0)),
    Part("spectral", "Laplacians, spectra, eigenfunctions, mean curvature, band-limited "
         "approximations", ("2.1", "2.2", "2.3", "2.4", "2.5"), kernels=("spectral",),
         typical_seconds=_seconds(6, 12, 20.1), compile_seconds=_compile("spectral", 4, 2.4)),
    Part("classify", "ShapeDNA / GPS / HKS / curvature descriptors and nearest-neighbour "
         "accuracy", ("2.6",), kernels=("spectral",), typical_seconds=_seconds(7.5, 112, 120.8),
         items_share=0.88, compile_seconds=_compile("spectral", 0, 4.5)),
    Part("scale-invariance", "regular vs scale-invariant Laplacian on the sphero-cylinders",
         ("2.7",), kernels=("spectral",), typical_seconds=_seconds(3, 5, 2.2)),
    # not an item of the assignment: the report's Validation section, after the items
    Part("validation", "our solvers against eikonalfm, tvb-gdist, eigsh and libigl, measured in "
         "this run", kernels=("grid", "mesh", "spectral"), typical_seconds=_seconds(5, 5, 5.9),
         # real: 13.4 s more cold in session 9, 7.7 in session 12 (its exact kernels compile
         # faster); 10 keeps every recorded cold run (tests/data/eta) within the bound
         compile_seconds=_compile("fmm", 9, 10.0)),
    # not an item either: the section after the Validation on point clouds and non-manifold
    # meshes (issue #25). Seconds: 11.5 s in a --quick report at load 7-8 (divided by 5 as
    # above); real data 4.7 and 5.0 s in the cold reports of sessions 10 and 11 (load about 1);
    # built-in: the quick data with 20 eigenpairs, 3 sources and 60 fins, estimated. No compile
    # seconds of its own: the spectral warm-up compiles the robust Laplacian's kernels (cover,
    # flips, fans) during the first parts, and its marches use the mesh kernels of mds and fps.
    Part("surfaces", "the robust Laplacian and point-cloud geodesics on a pose taken as a point "
         "cloud and with non-manifold fins, against robust-laplacian, potpourri3d and tvb-gdist",
         kernels=("mesh", "spectral"), typical_seconds=_seconds(2.3, 3, 4.8)),
    # not an item either: an optional section after the Validation (volumes, issue #15)
    Part("tubes", "a minimal path through a generated 3-D tube network, against its centre line",
         kernels=("volume", "paths"), typical_seconds=_seconds(1.5, 1.5, 1.8)),
    # a tool of its own, not in the report
    Part("retrieve", "shape retrieval: rank a gallery of meshes for each query",
         kernels=("spectral",), in_report=False),
)

#: name -> Part, in the order of :data:`PARTS`: every reader looks parts up here (a test swaps a
#: record here to run a stand-in module).
BY_NAME = {part.name: part for part in PARTS}


def all_parts():
    """Every part, in order."""
    return tuple(BY_NAME.values())


def report_parts():
    """The parts ``eikgeo report`` runs, in report order."""
    return tuple(part for part in BY_NAME.values() if part.in_report)


# --------------------------------------------------------------------------- a part's module
def load_module(module_name):
    """The module ``module_name``, or None when it does not exist (yet)."""
    if importlib.util.find_spec(module_name) is None:
        return None
    return importlib.import_module(module_name)


def part_options(module):
    """The :class:`eikgeo.runtime.options.Option` s of a part module: its ``OPTIONS``."""
    options = tuple(getattr(module, "OPTIONS", ()))
    for option in options:
        if not isinstance(option, Option):
            raise TypeError(f"{module.__name__}.OPTIONS must hold eikgeo.runtime.options.Option; "
                            f"found {type(option).__name__}")
    return options
