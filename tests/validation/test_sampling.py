"""validation.sampling.sample_surface: uniform by area, seeded, checked."""

import numpy as np
import pytest

from validation.sampling import sample_surface


def test_points_lie_on_the_faces_and_follow_area():
    # two unit-square halves at z = 0 and a triangle 3 times as large at z = 1
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [3, 0, 1], [0, 2, 1]])
    p = sample_surface(v, np.array([[0, 1, 2], [3, 4, 5]]), 20_000, seed=3)
    top = np.abs(p[:, 2] - 1.0) < 1e-12
    assert ((p[:, 2] == 0.0) | top).all()
    assert abs(top.mean() - 6 / 7) < 0.01
    assert (p[top, 0] / 3 + p[top, 1] / 2 <= 1 + 1e-12).all()
    assert (p[~top, 0] + p[~top, 1] <= 1 + 1e-12).all()


def test_seeded():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    f = np.array([[0, 1, 2]])
    assert np.array_equal(sample_surface(v, f, 50, seed=1), sample_surface(v, f, 50, seed=1))
    assert not np.array_equal(sample_surface(v, f, 50, seed=1), sample_surface(v, f, 50, seed=2))


@pytest.mark.parametrize(("v", "f", "n", "match"), [
    (np.zeros((3, 2)), [[0, 1, 2]], 5, "vertices"),
    (np.eye(3), [[0, 1]], 5, "faces"),
    (np.eye(3), [[0, 1, 2]], 0, "`n`"),
    (np.zeros((3, 3)), [[0, 1, 2]], 5, "zero area"),
])
def test_bad_input(v, f, n, match):
    with pytest.raises(ValueError, match=match):
        sample_surface(v, f, n)
