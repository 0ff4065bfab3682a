"""Part 3 — the four-pronged geodesic active contour."""

import numpy as np
import pytest
from PIL import Image

from eikgeo import InputError, segmentation as seg


def test_grey_image_kinds():
    assert seg.grey_image(np.array([[True, False]])).tolist() == [[1.0, 0.0]]
    assert seg.grey_image(np.array([[0, 255]], np.uint8)).tolist() == [[0.0, 1.0]]
    assert seg.grey_image(np.array([[2.0, 4.0]])).tolist() == [[0.0, 1.0]]   # floats rescaled
    rgb = np.zeros((1, 2, 3), np.uint8)
    rgb[0, 1] = 255
    assert seg.grey_image(rgb) == pytest.approx(np.array([[0.0, 1.0]]))
    with pytest.raises(ValueError, match=r"got shape \(2, 2, 5\)"):
        seg.grey_image(np.zeros((2, 2, 5)))


def test_edge_weight_values():
    flat = seg.edge_weight(np.full((20, 20), 0.3), 2.0)
    assert np.allclose(flat, 1.0)
    step = np.zeros((40, 40))
    step[:, 20:] = 1.0
    g = seg.edge_weight(step, 2.0, gain=100.0)
    # |∇(K_σ * step)| is the Gaussian itself, 1/(σ√(2π)) at the step, which lies half-way between
    # pixel centres: sampled at 0.5 px from it the peak is exp(-1/(8σ²))/(σ√(2π))
    peak = np.exp(-1 / (8 * 2.0 ** 2)) / (2.0 * np.sqrt(2 * np.pi))
    assert g.min() == pytest.approx(1 / (1 + 100 * peak), rel=0.01)
    assert g[:, 0].min() > 0.999 and (g > 0).all() and (g <= 1).all()
    with pytest.raises(ValueError, match=r"`sigma` must be a finite number > 0; got 0"):
        seg.edge_weight(step, 0)
    with pytest.raises(ValueError, match=r"`gain` must be a finite number > 0; got -1"):
        seg.edge_weight(step, 1.0, gain=-1)


def test_box_and_parse_box():
    corners = seg.box_corners((2, 3, 10, 12), (20, 30))
    assert corners.tolist() == [[3, 2], [3, 10], [12, 10], [12, 2]]
    with pytest.raises(ValueError, match=r"0 <= x0 < x1 < 30 and 0 <= y0 < y1 < 20"):
        seg.box_corners((2, 3, 40, 12), (20, 30))
    assert seg.parse_box("1, 2,3,4") == (1, 2, 3, 4)
    with pytest.raises(ValueError, match=r"--box must be four numbers X0,Y0,X1,Y1; got 'a,b'"):
        seg.parse_box("a,b")


def test_geodesic_midpoint_on_uniform_cost():
    import fmm

    cost = np.ones((40, 60))
    a, b = (5, 5), (30, 50)
    da, db = fmm.travel_time(cost, a), fmm.travel_time(cost, b)
    path = fmm.trace_path(da, b)
    mid = seg.geodesic_midpoint(path, da, db)
    # equal distances from both ends on a straight segment: the Euclidean midpoint (FMM error
    # of order one pixel near the sources)
    assert np.hypot(*(mid - np.array([17.5, 27.5]))) < 1.0


def _disk_image(size=120, radius=35):
    rr, cc = np.mgrid[:size, :size]
    return (np.hypot(rr - size / 2, cc - size / 2) < radius).astype(float)


def test_four_pronged_finds_a_disk():
    radius = 35
    image = _disk_image(radius=radius)
    g = seg.edge_weight(image, 1.5)
    out = seg.four_pronged(g, (5, 5, 114, 114), jobs=2)
    assert out["converged"] and len(out["energy"]) < seg.MAX_ITERATIONS
    assert out["energy"][-1] < 0.5 * out["energy"][0]
    # the final points lie on the disk's edge (within the smoothing scale plus a pixel)
    r = np.hypot(*(out["points"][-1] - 60).T)
    assert np.abs(r - radius).max() < 1.5 + 1.0
    # every geodesic stays near the edge too: the contour is the circle, not a shortcut
    for path in out["paths"][-1]:
        assert np.abs(np.hypot(*(path - 60).T) - radius).max() < 3.0
    # D_{p_i}(p_j) equals ∫ g ds along the traced geodesic up to discretisation (a few %)
    assert np.allclose(out["path_integral"], out["energy"], rtol=0.05)


def test_run_quick_builtin_images(tmp_path):
    result = seg.run(tmp_path, quick=True, progress=False)
    assert set(result) == {"part", "title", "figures", "numbers", "answers", "data_source"}
    names = [name for name, *_ in seg.BUILTIN_IMAGES]
    kinds = [kind for _, kind, *_ in seg.BUILTIN_IMAGES]
    assert kinds.count("clear background") >= 2 and kinds.count("cluttered") >= 2
    assert len(result["figures"]) == 3 * len(names)
    for name in names:
        x = result["numbers"][name]
        gif = tmp_path / "segment" / f"{name}_iterations.gif"
        with Image.open(gif) as im:
            assert im.n_frames == x["iterations"]
        for suffix in ("contour.png", "energy.png"):
            assert (tmp_path / "segment" / f"{name}_{suffix}").stat().st_size > 0
        assert x["energy_final"] <= x["energy_initial"]


def test_run_user_image_and_errors(tmp_path):
    image = (_disk_image(80, 22) * 255).astype(np.uint8)
    Image.fromarray(image).save(tmp_path / "blob.png")
    result = seg.run(tmp_path / "out", image=tmp_path / "blob.png", box="4,4,75,75", sigma=1.5,
                     progress=False)
    assert list(result["numbers"]["blob"]["box_x0y0x1y1"]) == [4, 4, 75, 75]
    assert (tmp_path / "out" / "segment" / "blob_iterations.gif").is_file()
    with pytest.raises(InputError, match=r"segmentation image not found: .*nope.png does not exist"):
        seg.run(tmp_path, image=tmp_path / "nope.png", progress=False)
    with pytest.raises(InputError, match=r"segmentation box unusable for .*blob.png: `box`"):
        seg.run(tmp_path, image=tmp_path / "blob.png", box=(0, 0, 500, 10), progress=False)
    with pytest.raises(ValueError, match="--box needs --image"):
        seg.run(tmp_path, box=(0, 0, 5, 5), progress=False)
