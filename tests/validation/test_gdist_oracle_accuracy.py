"""Our fast marching against tvb-gdist's exact polyhedral distances on real meshes.

The issue's acceptance: mean relative error at most 1% on man1, man2, sphero_cyl1, sphero_cyl2
(cleaned and made manifold, since tvb-gdist crashes otherwise) and on at least five FAUST meshes,
random sources. Stretch: at most 0.5% on FAUST. The anchors measured on FAUST tr_reg_000, source
0: libigl heat 2.1%, potpourri3d heat 2.3%, potpourri3d fast marching 1.85%, edge Dijkstra 5.2%.
"""

import warnings

import numpy as np
import pytest

from fmm import MeshMarcher
from meshgeo import clean_mesh, is_manifold, read_mesh
from tests.conftest import data_file, require_oracle

ISSUE_BOUND = 0.01
STRETCH_BOUND = 0.005


def mean_relative_error(d, exact):
    off_source = exact > 0
    return float(np.mean(np.abs(d[off_source] - exact[off_source]) / exact[off_source]))


def errors_against_gdist(v, f, sources):
    from validation.gdist_oracle import gdist_distance

    assert is_manifold(f), "the oracle runs in-process only on meshes proven manifold"
    marcher = MeshMarcher(v, f)
    return [mean_relative_error(marcher.distance(s), gdist_distance(v, f, [s])) for s in sources]


@pytest.fixture(scope="module", autouse=True)
def oracle():
    require_oracle("gdist")


@pytest.mark.parametrize("name", ["man1", "man2", "sphero_cyl1", "sphero_cyl2"])
def test_assignment_meshes(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reader and the cleaner report the repairs
        v, f = read_mesh(data_file("assignment", f"{name}.ply"))
        v, f, _ = clean_mesh(v, f, make_manifold=True)
    rng = np.random.default_rng(sum(map(ord, name)))
    errors = errors_against_gdist(v, f, rng.choice(len(v), 6, replace=False))
    assert np.mean(errors) <= ISSUE_BOUND, errors


@pytest.mark.parametrize("index", [0, 20, 40, 60, 80])
def test_faust_meshes(index):
    v, f = read_mesh(data_file("faust", f"tr_reg_{index:03d}.off"))
    rng = np.random.default_rng(index)
    errors = errors_against_gdist(v, f, rng.choice(len(v), 2, replace=False))
    assert np.mean(errors) <= ISSUE_BOUND, errors
    assert np.mean(errors) <= STRETCH_BOUND, errors


def test_faust_source_zero_beats_every_anchor():
    v, f = read_mesh(data_file("faust", "tr_reg_000.off"))
    (error,) = errors_against_gdist(v, f, [0])
    assert error < 0.0185  # potpourri3d fast marching, the best anchor
