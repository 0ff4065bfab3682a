"""One place for each tolerance: spectral's rules come from meshgeo.tolerances, and a mesh's bad
faces are counted by the Laplacian as meshgeo counts them."""

import ast
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import meshgeo
import spectral
from meshgeo import MeshWarning, degenerate_faces, grid_mesh, read_mesh, tolerances
from meshgeo.cleaning import zero_area_faces
from spectral import laplacian
from tests.conftest import data_file

SPECTRAL = Path(spectral.__file__).parent
TOLERANCE_NAMES = [name for name in vars(tolerances) if name.isupper()]


def _module_constants(path):
    """Module-level UPPER_CASE names bound to a float literal in a source file."""
    constants = {}
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
            for target in node.targets:
                if isinstance(target, ast.Name) and target.id.isupper() and isinstance(
                        node.value.value, float):
                    constants[target.id] = node.value.value
    return constants


@pytest.mark.parametrize("path", sorted(SPECTRAL.glob("*.py")), ids=lambda p: p.name)
def test_no_spectral_module_defines_its_own_tolerance(path):
    constants = _module_constants(path)
    # the old names of the three "zero eigenvalue" rules and the degenerate-face rule are gone
    for name in ("ZERO_EIGENVALUE", "DEGENERATE_FACE_RATIO", "MOMENT_TIE", "FLAT_DEFECT",
                 "ZERO_BACKWARD_ERROR", "DECIMALS"):
        assert name not in constants
    # and nothing redefines a name of meshgeo.tolerances
    assert not set(constants) & set(TOLERANCE_NAMES)
    source = path.read_text()
    for name in TOLERANCE_NAMES:
        if re.search(rf"\b{name}\b", source):
            assert re.search(rf"from meshgeo.tolerances import[^)]*\b{name}\b", source, re.S)


def test_the_three_zero_eigenvalue_rules_have_distinct_names():
    values = {name: getattr(tolerances, name)
              for name in ("NULL_EIGENVALUE_RTOL", "ZERO_MODE_RTOL", "BACKWARD_ERROR_FLOOR")}
    assert len(set(values.values())) == 3
    assert spectral.eigen.NULL_EIGENVALUE_RTOL is tolerances.NULL_EIGENVALUE_RTOL
    assert spectral.descriptors.ZERO_MODE_RTOL is tolerances.ZERO_MODE_RTOL
    assert spectral._slicing.BACKWARD_ERROR_FLOOR is tolerances.BACKWARD_ERROR_FLOOR
    assert spectral.operators.ZERO_AREA_RTOL is meshgeo.tolerances.ZERO_AREA_RTOL


def _count_degenerate_warning(v, f):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        laplacian(v, f)
    counts = [int(re.match(r"(\d+) of", str(w.message)).group(1)) for w in caught
              if issubclass(w.category, MeshWarning) and "degenerate" in str(w.message)]
    return counts[0] if counts else 0


def test_laplacian_counts_bad_faces_as_meshgeo_does():
    # slivers on both sides of 2 area = ZERO_AREA_RTOL longest², plus a repeated index
    v, f = grid_mesh(4, 4)
    heights = np.array([0.2, 0.9, 1.1, 5.0]) * tolerances.ZERO_AREA_RTOL  # 2 area / longest²
    base = len(v)
    v = np.vstack([v, [[10.0, 0, 0], [11.0, 0, 0]], [[10.5, h, 0] for h in heights]])
    f = np.vstack([f, [[base, base + 1, base + 2 + j] for j in range(len(heights))],
                   [[0, 0, 1]]])
    expected = len(zero_area_faces(v, f)) + len(degenerate_faces(f))
    assert expected == 3  # heights 0.2 and 0.9 are zero-area, the repeated index degenerate
    assert _count_degenerate_warning(v, f) == expected


@pytest.mark.parametrize("name", ["man1", "man2"])
def test_assignment_meshes_bad_faces_counted_alike(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        v, f = read_mesh(data_file("assignment", f"{name}.ply"))
    expected = len(zero_area_faces(v, f)) + len(degenerate_faces(f))
    assert _count_degenerate_warning(v, f) == expected
