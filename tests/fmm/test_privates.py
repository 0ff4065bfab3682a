"""No module outside fmm/mesh.py touches a MeshMarcher's private attributes or methods.

The names are taken from a live marcher (every attribute and method starting with one underscore),
so a new private name is covered without editing this test; the names of earlier versions
(``_check_cost``, ``_check_sources``, ``_order``) are kept on the list.
"""

import re

from fmm import MeshMarcher
from meshgeo import icosphere
from tests.conftest import REPO_ROOT

#: The marcher's own module (its kernels take plain arrays, not the marcher).
OWNERS = {"fmm/mesh.py"}
PACKAGES = ("fmm", "spectral", "meshgeo", "validation", "eikgeo", "tests")


def _private_names():
    v, f = icosphere(1)
    marcher = MeshMarcher(v, f)
    names = set(vars(marcher)) | set(vars(MeshMarcher))
    marcher.trace_path(marcher.distance(0), 5)  # lazily set attributes too
    names |= set(vars(marcher)) | {"_check_cost", "_check_sources", "_order"}
    return sorted(name for name in names if name.startswith("_") and not name.startswith("__"))


def _sources():
    this = __file__
    for package in PACKAGES:
        for path in sorted((REPO_ROOT / package).rglob("*.py")):
            relative = path.relative_to(REPO_ROOT).as_posix()
            if relative not in OWNERS and str(path) != this:
                yield relative, path.read_text(encoding="utf-8")


def test_the_names_are_found():
    names = _private_names()
    expected = {"_table", "_rank", "_order", "_slowness", "_sources", "_scale", "_check_cost"}
    assert expected <= set(names)


def test_no_module_reaches_into_a_marcher():
    # ``x._table`` on anything but ``self`` (a relative import ``from ._heap`` has no name
    # before the dot, and other classes' ``self._x`` are their own business).
    names = "|".join(map(re.escape, _private_names()))
    pattern = re.compile(r"(?<!\bself)(?<=[\w\)\]])\.(" + names + r")\b")
    found = [
        f"{relative}:{number}: {line.strip()}"
        for relative, text in _sources()
        for number, line in enumerate(text.splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, "private marcher attributes used outside fmm/mesh.py:\n" + "\n".join(found)


def test_the_pattern_catches_a_reach_in():
    names = _private_names()
    pattern = re.compile(r"(?<!\bself)(?<=[\w\)\]])\.(" + "|".join(map(re.escape, names)) + r")\b")
    assert pattern.search("table = marcher._table")
    assert pattern.search("MeshMarcher(v, f)._rank[0]")
    assert not pattern.search("from ._heap import least_of_four")
    assert not pattern.search("self._table = table")
