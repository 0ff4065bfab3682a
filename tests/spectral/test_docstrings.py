"""The docstring examples of spectral run and print what they say."""

import doctest

import pytest

import spectral.curvature
import spectral.descriptors
import spectral.eigen
import spectral.operators

MODULES = [spectral.operators, spectral.eigen, spectral.descriptors, spectral.curvature]


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_examples(module):
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
