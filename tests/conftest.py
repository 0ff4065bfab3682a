"""Shared fixtures: the data directory, reference packages, a seeded generator."""

import importlib
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

REPO_ROOT = Path(__file__).resolve().parents[1]

# Hypothesis profiles, chosen with the environment variable HYPOTHESIS_PROFILE (see
# docs/security.md, "Property tests"). "thorough" runs every property test with THOROUGH_FACTOR
# times its examples (a test's own ``@settings(max_examples=...)`` included) and no deadline.
THOROUGH_FACTOR = 10
settings.register_profile("thorough", deadline=None, print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "default")
settings.load_profile(PROFILE)


def pytest_collection_modifyitems(items):
    """Under the "thorough" profile, multiply each hypothesis test's ``max_examples``."""
    if PROFILE != "thorough":
        return
    for item in items:
        test = getattr(item, "obj", None)
        if not getattr(test, "is_hypothesis_test", False):
            continue
        # The settings a test runs with live in this attribute, which @given reads at call time;
        # a test's explicit @settings would override a profile's max_examples, hence the scaling
        # here rather than in the profile.
        own = getattr(test, "_hypothesis_internal_use_settings", None)
        if own is None:
            raise RuntimeError(f"cannot scale the examples of {item.nodeid}: this hypothesis "
                               "version keeps a test's settings elsewhere (update conftest.py)")
        if not getattr(test, "_thorough_scaled", False):  # parametrized items share one function
            test._hypothesis_internal_use_settings = settings(
                own, max_examples=own.max_examples * THOROUGH_FACTOR)
            test._thorough_scaled = True


def data_root():
    """The directory named by ``EIKGEO_DATA`` (default ``../shared/data`` beside the repo)."""
    return Path(os.environ.get("EIKGEO_DATA", REPO_ROOT.parent / "shared" / "data"))


def data_file(*parts):
    """Path of a data file, or skip the test saying which file is missing and where it was
    sought."""
    path = data_root().joinpath(*parts)
    if not path.exists():
        pytest.skip(f"data file {path} is absent (set EIKGEO_DATA to the data directory)")
    return path


def default_sigint():
    """``preexec_fn`` for a child that a test interrupts with Ctrl-C (SIGINT): restore the default
    handler, which a shell ignoring SIGINT (a background job, ``trap "" INT``) would otherwise
    pass on, so that Python in the child raises ``KeyboardInterrupt`` however the suite was
    launched."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def require_oracle(module_name):
    """Import a reference package; in CI (``CI`` set) its absence fails instead of skipping."""
    try:
        return importlib.import_module(module_name)
    except ImportError as exc:
        if os.environ.get("CI"):
            raise
        pytest.skip(f"reference package {module_name!r} is not installed: {exc}")


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def swap_part_module(monkeypatch, name, module_name):
    """Run the module ``module_name`` as part ``name`` for this test (its registry record
    swapped)."""
    import dataclasses

    from eikgeo import registry

    monkeypatch.setitem(registry.BY_NAME, name,
                        dataclasses.replace(registry.BY_NAME[name], module=module_name))


def random_soup(seed, n, m, flat=False):
    """``(v, f)``: ``n`` standard-normal points and ``m`` faces of three distinct random points
    each (a triangle soup: non-manifold edges, repeated faces, loose vertices); ``flat`` scales
    z by 1e-7 (slivers and zero-area faces). ``seed`` is a seed or a ``numpy`` Generator."""
    rng = np.random.default_rng(seed)
    v = rng.standard_normal((n, 3))
    f = np.array([rng.choice(n, 3, replace=False) for _ in range(m)])
    if flat:
        v[:, 2] *= 1e-7
    return v, f

