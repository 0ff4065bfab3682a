"""The docstring examples of every module of fmm run and print what they say."""

import doctest
import importlib
import pkgutil

import pytest

import fmm

#: every module of the package, found rather than listed, so a new module's examples run too
MODULES = ["fmm"] + sorted(f"fmm.{info.name}" for info in pkgutil.iter_modules(fmm.__path__))
#: modules whose docstrings must hold examples (the public wrappers)
WITH_EXAMPLES = {"fmm.grid", "fmm.paths"}


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
    if name in WITH_EXAMPLES:
        assert result.attempted > 0, f"{name} has no docstring examples"


def test_modules_are_discovered():
    assert {"fmm.grid", "fmm.paths", "fmm._grid_kernels"} <= set(MODULES)
