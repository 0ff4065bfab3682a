"""The big-mesh ladder: the meshes on which size is measured (issue #26).

Two families, each four times larger per rung: icospheres of levels 6 to 8 (40 962, 163 842 and
655 362 vertices; a sphere's spectrum is known in closed form) and FAUST ``tr_reg_000`` split
1-to-4 two and three times (110 210 and 440 834 vertices; a real shape's irregular triangles).
Meshes are built on demand, never stored.
"""

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt

from meshgeo import icosphere, read_mesh, subdivide

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

DATA = Path(os.environ.get("EIKGEO_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
FAUST_MESH = DATA / "faust" / "tr_reg_000.off"

SPHERE_RUNGS = {"sphere-41k": 6, "sphere-164k": 7, "sphere-655k": 8}
FAUST_RUNGS = {"faust-110k": 2, "faust-441k": 3}
RUNGS = (*SPHERE_RUNGS, *FAUST_RUNGS)


def rung(name: str) -> tuple[FloatArray, IntArray]:
    """The mesh ``(v, f)`` of one rung, by name (one of :data:`RUNGS`).

    FAUST rungs read ``$EIKGEO_DATA/faust/tr_reg_000.off`` and raise ``FileNotFoundError`` naming
    it when it is absent.
    """
    if name in SPHERE_RUNGS:
        return icosphere(SPHERE_RUNGS[name])
    if name in FAUST_RUNGS:
        if not FAUST_MESH.is_file():
            raise FileNotFoundError(f"the FAUST rungs need {FAUST_MESH} (set EIKGEO_DATA)")
        return subdivide(*read_mesh(FAUST_MESH), times=FAUST_RUNGS[name])
    raise ValueError(f"`name` must be one of {', '.join(RUNGS)}; got {name!r}")


def ladder(names: tuple[str, ...] = RUNGS) -> Iterator[tuple[str, FloatArray, IntArray]]:
    """Yield ``(name, v, f)`` for each rung in ``names``, building one mesh at a time."""
    for name in names:
        v, f = rung(name)
        yield name, v, f
