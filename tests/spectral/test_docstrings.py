"""The docstring examples of every spectral module run and print what they say."""

import doctest
import importlib
import pkgutil

import pytest

import spectral

MODULES = ["spectral"] + sorted(
    f"spectral.{info.name}" for info in pkgutil.iter_modules(spectral.__path__)
)


def _public(name):
    return not name.rsplit(".", 1)[-1].startswith("_")


def test_every_module_is_listed():
    assert {"spectral.eigen", "spectral.cache", "spectral._slicing", "spectral._ldl"} <= set(
        MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    if _public(name):  # every public module shows how it is used
        assert result.attempted > 0, f"{name} has no docstring example"
