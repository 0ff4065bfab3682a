"""Part 3 — the four-pronged geodesic active contour."""

import inspect
import json
import re
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import fmm
from eikgeo import InputError
from eikgeo.parts import segment as seg
from eikgeo.parts.shared.plotting import read_xy_csv
from eikgeo.report.answers import refill


def test_grey_image_kinds():
    assert seg.grey_image(np.array([[True, False]])).tolist() == [[1.0, 0.0]]
    assert seg.grey_image(np.array([[0, 255]], np.uint8)).tolist() == [[0.0, 1.0]]
    assert seg.grey_image(np.array([[2.0, 4.0]])).tolist() == [[0.0, 1.0]]   # floats rescaled
    rgb = np.zeros((1, 2, 3), np.uint8)
    rgb[0, 1] = 255
    assert seg.grey_image(rgb) == pytest.approx(np.array([[0.0, 1.0]]))
    la = np.stack([np.array([[0, 255]], np.uint8), np.zeros((1, 2), np.uint8)], axis=2)
    assert seg.grey_image(la).tolist() == [[0.0, 1.0]]                    # grey + alpha
    with pytest.raises(ValueError, match=r"got shape \(2, 2, 5\)"):
        seg.grey_image(np.zeros((2, 2, 5)))
    with pytest.raises(TypeError, match=r"must hold integers or floats; got dtype complex128"):
        seg.grey_image(np.zeros((2, 2), complex))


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
    out = seg.four_pronged(g, (5, 5, 114, 114), n_jobs=2)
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


def test_closed_contour_and_mask_of_a_square():
    # four geodesics p_(i+1) -> p_i around the square with corners (2, 2), (2, 7), (7, 7), (7, 2)
    p = np.array([(2, 2), (2, 7), (7, 7), (7, 2)], float)
    paths = [np.linspace(p[(i + 1) % 4], p[i], 6) for i in range(4)]
    contour = seg.closed_contour(paths)
    assert contour[0].tolist() == [2, 2] and contour[-1].tolist() == [2, 2]
    mask = seg.contour_mask(contour, (10, 10))
    expected = np.zeros((10, 10), bool)
    expected[2:8, 2:8] = True
    assert np.array_equal(mask, expected)


def _distance_to_edges(points, rows, cols):
    """Distance of each (row, col) point to the closed polygon's edges (a slow, plain oracle)."""
    a = np.c_[rows, cols]
    b = np.roll(a, -1, axis=0)
    out = []
    for p in np.asarray(points, float):
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum((ab ** 2).sum(1), 1e-12), 0, 1)
        out.append(np.hypot(*(p - (a + t[:, None] * ab)).T).min())
    return np.array(out)


def test_fill_polygon_matches_skimage_but_on_edges(rng):
    from skimage.draw import polygon

    for k in range(150):
        n, shape = int(rng.integers(3, 25)), (int(rng.integers(5, 50)), int(rng.integers(5, 50)))
        rows, cols = rng.uniform(-5, shape[0] + 5, n), rng.uniform(-5, shape[1] + 5, n)
        if k % 3 == 0:                                       # integer vertices: pixels on edges
            rows, cols = np.round(rows), np.round(cols)
        expected = np.zeros(shape, bool)
        expected[polygon(rows, cols, shape)] = True
        differ = np.argwhere(seg.fill_polygon(rows, cols, shape) != expected)
        # the two differ only on pixels whose centre lies exactly on an edge (a convention)
        assert len(differ) == 0 or _distance_to_edges(differ, rows, cols).max() < 1e-9
    t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    disc = seg.fill_polygon(700 + 650 * np.cos(t), 700 + 650 * np.sin(t), (1411, 1411))
    assert disc.sum() == pytest.approx(np.pi * 650 ** 2, rel=1e-3)


def test_coverage_iou_and_missed_parts():
    truth = np.zeros((30, 30), bool)
    truth[0:30, 0:30] = True
    mask = truth.copy()
    mask[20:, :10] = False                                   # the lower-left ninth cut off
    out = seg.coverage(mask, truth)
    assert out["iou"] == pytest.approx(800 / 900) and out["covered"] == pytest.approx(800 / 900)
    assert out["extra"] == 0.0
    assert out["missed_parts"] == [{"where": "lower left", "fraction": pytest.approx(100 / 900),
                                    "count": 1}]
    with pytest.raises(ValueError, match=r"`truth` is empty"):
        seg.coverage(mask, np.zeros_like(truth))
    with pytest.raises(ValueError, match=r"`mask` and `truth` must have one shape"):
        seg.coverage(mask[:5], truth)


def test_options_are_keywords_of_run():
    keywords = inspect.signature(seg.run).parameters
    assert [o.name for o in seg.OPTIONS] == ["image", "box", "truth", "sigma", "gain", "eps",
                                             "max_iterations"]
    assert all(o.name in keywords for o in seg.OPTIONS)
    by_name = {o.name: o for o in seg.OPTIONS}
    assert by_name["image"].repeat and by_name["box"].repeat
    assert by_name["box"].type("1,2,3,4") == (1, 2, 3, 4)
    with pytest.raises(Exception, match=r"must be four numbers X0,Y0,X1,Y1; got 'a'"):
        by_name["box"].type("a")


def _check(result, out_dir):
    assert {"part", "title", "figures", "numbers", "rows", "answers", "data_source",
            "builtin"} <= set(result) <= {"part", "title", "figures", "numbers", "rows", "answers",
                                          "data_source", "builtin", "data_note"}
    assert result["builtin"] == ("data_note" in result)
    # the animation is report.html's only; its strip stands for it in the PDF
    assert all(bool(f.get("html_only")) == f["file"].endswith(".gif") for f in result["figures"])
    assert {f["item"] for f in result["figures"]} == {"1.3"}
    numbers = json.loads(json.dumps(result["numbers"]))
    for entry in result["answers"]:
        assert entry["item"] == "1.3" and entry["answer"] == refill(entry, numbers)
    for r in result["rows"]:
        value = numbers
        for key in r["path"]:
            value = value[key]
    return numbers


def _check_outputs(folder, name, shape):
    with Image.open(folder / f"{name}_mask.png") as im:
        mask = np.asarray(im)
    assert mask.shape == shape and mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255}
    assert (folder / f"{name}_contour.csv").read_text().splitlines()[0] == "x,y"
    xy = read_xy_csv(folder / f"{name}_contour.csv")
    assert np.allclose(xy[0], xy[-1])                       # closed
    assert (xy[:, 0] >= 0).all() and (xy[:, 0] < shape[1]).all() and (xy[:, 1] < shape[0]).all()
    return mask > 0


def test_run_quick_builtin_images(tmp_path, monkeypatch):
    monkeypatch.setattr(seg, "SWEEP_SIGMAS", (1.0, 2.0))      # a short sweep keeps the test fast
    monkeypatch.setattr(seg, "SWEEP_GAINS", (100.0,))
    kinds = [kind for _, kind, *_ in seg.BUILTIN_IMAGES]
    assert sum("clear" in k for k in kinds) >= 2 and sum("clutter" in k or "textured" in k
                                                         for k in kinds) >= 2
    # four of the six (both with a ground truth; the large retina and the astronaut run alike)
    monkeypatch.setattr(seg, "BUILTIN_IMAGES", tuple(
        b for b in seg.BUILTIN_IMAGES
        if b[0] in ("shepp_logan_phantom", "horse", "star", "coffee")))
    result = seg.run(tmp_path, quick=True, progress=False)
    x = _check(result, tmp_path)
    names = [name for name, *_ in seg.BUILTIN_IMAGES]
    assert len(names) == 4
    assert len(result["figures"]) == 4 * len(names)
    for name in names:
        n = x[name]
        gif = tmp_path / "segment" / f"{name}_iterations.gif"
        with Image.open(gif) as im:
            assert im.n_frames == n["iterations"]
        for suffix in ("contour.png", "energy.png", "iterations.png"):
            assert (tmp_path / "segment" / f"{name}_{suffix}").stat().st_size > 0
        assert n["energy_final"] <= n["energy_initial"]
        _check_outputs(tmp_path / "segment", name, tuple(n["input_shape"]))
    # issue #22: every built-in image has a reference, an IoU and a verdict from it
    assert x["images_with_truth"] == names
    for name in names:
        assert (0 <= x[name]["iou"] <= 1
                and x[name]["iou_sweep"][x[name]["setting"]] == x[name]["iou"])
        assert f"IoU {x[name]['iou']:.3f}" in x[name]["coverage"]
        assert x[name]["verdict"] == seg.iou_verdict(x[name]["iou"])
        assert x[name]["iou_low"] <= x[name]["iou"] <= x[name]["iou_high"]
        assert x[name]["verdict"] in {"succeeds", "partial", "fails"}
    verdicts = next(a for a in result["answers"] if a["question"] == seg.text.Q_VERDICT)
    for name in names:
        assert f"{name} ({x[name]['iou']:.3f})" in verdicts["answer"]
    assert sorted(x["images_succeeds"] + x["images_partial"] + x["images_fails"]) == sorted(names)
    # the box of 1.3 is not "pass --assets": the part's note says why these pictures
    from eikgeo.report.document import is_builtin

    assert is_builtin(result) and "assignment supplies no images" in result["data_note"]
    assert "skimage.data" in result["data_note"]


def test_star_iou_against_its_known_mask(tmp_path):
    from eikgeo.parts.shared.procedural import star_on_texture

    image, truth = star_on_texture((120, 160), seed=1)
    Image.fromarray((image * 255).astype(np.uint8)).save(tmp_path / "star.png")
    result = seg.run(tmp_path / "out", image=tmp_path / "star.png", box="20,8,140,112", sigma=1.5,
                     progress=False)
    x = _check(result, tmp_path / "out")
    mask = _check_outputs(tmp_path / "out" / "segment", "star", truth.shape)
    iou = (mask & truth).sum() / (mask | truth).sum()
    assert iou > 0.8                                         # the star, not a collapse
    assert x["star"]["contour_area_px"] == mask.sum()
    assert "No reference mask" in x["star"]["coverage"]     # a user image has none
    # ... unless its mask is given: then the IoU is measured, on the input's pixels
    Image.fromarray(np.where(truth, 255, 0).astype(np.uint8)).save(tmp_path / "star_truth.png")
    with_truth = seg.run(tmp_path / "out2", image=tmp_path / "star.png", box="20,8,140,112",
                         sigma=1.5, truth=tmp_path / "star_truth.png", progress=False)
    y = _check(with_truth, tmp_path / "out2")
    assert y["star"]["iou"] == pytest.approx(iou) and y["images_with_truth"] == ["star"]
    assert f"IoU {iou:.3f}" in y["star"]["coverage"]
    with pytest.raises(InputError, match=r"give one --truth per --image; got 1 masks for 2 images"):
        seg.run(tmp_path, image=[tmp_path / "star.png", tmp_path / "star_truth.png"],
                truth=tmp_path / "star_truth.png", progress=False)
    Image.fromarray(np.zeros((10, 12), np.uint8)).save(tmp_path / "small.png")
    with pytest.raises(InputError,
                       match=r"ground-truth mask \(--truth\) .*small.png is 12×10 px; its "
                                         r"image is 160×120 px"):
        seg.run(tmp_path, image=tmp_path / "star.png", truth=tmp_path / "small.png", progress=False)
    Image.fromarray(np.zeros((120, 160), np.uint8)).save(tmp_path / "black.png")
    with pytest.raises(InputError, match=r"marks no object pixel"):
        seg.run(tmp_path, image=tmp_path / "star.png", truth=tmp_path / "black.png", progress=False)


def test_run_user_images_and_options(tmp_path):
    image = (_disk_image(80, 22) * 255).astype(np.uint8)
    Image.fromarray(image).save(tmp_path / "blob.png")
    Image.fromarray(np.dstack([image] * 3)[:70]).save(tmp_path / "blob2.png")
    result = seg.run(tmp_path / "out", image=[tmp_path / "blob.png", tmp_path / "blob2.png"],
                     box=["4,4,75,75", (4, 4, 75, 65)], sigma=1.5, gain=50.0, eps=1e-2,
                     max_iterations=2, progress=False)
    x = _check(result, tmp_path / "out")
    assert list(x["blob"]["box_x0y0x1y1"]) == [4, 4, 75,
                                               75] and list(x["blob2"]["box_x0y0x1y1"]) == [4, 4,
                                                                                            75, 65]
    assert x["gain"] == 50.0 and x["relative_eps"] == 1e-2 and x["max_iterations"] == 2
    assert x["blob"]["iterations"] <= 2 and x["blob"]["sigma"] == 1.5
    mask = _check_outputs(tmp_path / "out" / "segment", "blob", (80, 80))
    _check_outputs(tmp_path / "out" / "segment", "blob2", (70, 80))
    disk = _disk_image(80, 22) > 0
    assert (mask & disk).sum() / (mask | disk).sum() > 0.5
    assert (tmp_path / "out" / "segment" / "blob_iterations.gif").is_file()
    one_box = seg.run(tmp_path / "out2", image=[tmp_path / "blob.png"], box=["4,4,75,75"],
                      max_iterations=1, progress=False)
    assert one_box["numbers"]["blob"]["iterations"] == 1


def test_run_user_image_errors(tmp_path):
    image = (_disk_image(80, 22) * 255).astype(np.uint8)
    Image.fromarray(image).save(tmp_path / "blob.png")
    (tmp_path / "other").mkdir()
    Image.fromarray(image).save(tmp_path / "other" / "blob.png")
    with pytest.raises(InputError,
                       match=r"segmentation image not found: .*nope.png does not exist"):
        seg.run(tmp_path, image=tmp_path / "nope.png", progress=False)
    with pytest.raises(InputError, match=r"segmentation box unusable for .*blob.png: `box`"):
        seg.run(tmp_path, image=tmp_path / "blob.png", box=(0, 0, 500, 10), progress=False)
    with pytest.raises(ValueError, match="--box needs --image"):
        seg.run(tmp_path, box=(0, 0, 5, 5), progress=False)
    with pytest.raises(InputError,
                       match=r"give --box once \(for every image\) or once per --image; "
                                         r"got 2 boxes for 3 images"):
        seg.run(tmp_path, image=[tmp_path / "blob.png"] * 3, box=["1,1,5,5", "1,1,6,6"],
                progress=False)
    with pytest.raises(InputError, match=r"two --image files share the name 'blob'"):
        seg.run(tmp_path, image=[tmp_path / "blob.png", tmp_path / "other" / "blob.png"],
                progress=False)
    for name, value, match in (("gain", -1.0, r"--gain must be a finite number > 0; got -1.0"),
                               ("eps", 0.0, r"--eps must be a finite number > 0; got 0.0"),
                               ("sigma", float("inf"),
                                r"--sigma must be a finite number > 0; got inf"),
                               ("max_iterations", 0,
                                r"--max-iterations must be a positive integer; got 0")):
        with pytest.raises(InputError, match=match):
            seg.run(tmp_path, image=tmp_path / "blob.png", progress=False, **{name: value})
    Image.fromarray(np.zeros((4, 30), np.uint8)).save(tmp_path / "thin.png")
    with pytest.raises(InputError,
                       match=r"segmentation image unusable: .*thin.png is 30×4 px; need at "
                                         r"least 8×8"):
        seg.run(tmp_path, image=tmp_path / "thin.png", progress=False)
    dotted = tmp_path / "..png"
    dotted.write_bytes((tmp_path / "blob.png").read_bytes())
    with pytest.raises(InputError,
                       match=r"segmentation image name unusable: output file '._mask.png' "
                                         r"would not stay inside"):
        seg.run(tmp_path / "out", image=dotted, progress=False)


def test_cache_is_read_on_the_second_run(tmp_path, monkeypatch):
    image = (_disk_image(60, 18) * 255).astype(np.uint8)
    Image.fromarray(image).save(tmp_path / "blob.png")
    calls = []
    compute = seg.four_pronged
    monkeypatch.setattr(seg, "four_pronged", lambda *a, **k: calls.append(1) or compute(*a, **k))
    first = seg.run(tmp_path / "a", image=tmp_path / "blob.png", progress=False,
                    cache_dir=tmp_path / "c")
    second = seg.run(tmp_path / "b", image=tmp_path / "blob.png", progress=False,
                     cache_dir=tmp_path / "c")
    assert len(calls) == 1
    assert second["numbers"]["blob"]["energy_final"] == first["numbers"]["blob"]["energy_final"]


def test_reference_outlines_rasterise_to_plausible_masks():
    import skimage.data
    from scipy import ndimage

    from eikgeo.parts.shared.segment_references import REFERENCES

    assert set(REFERENCES) == {"shepp_logan_phantom", "retina", "coffee", "astronaut"}
    inside = {"coffee": [(280, 150), (120, 250), (420, 260), (410, 80)],   # cup, saucer, spoon
              "astronaut": [(230, 100), (230, 20), (220, 175)],            # face, hair, neck
              "shepp_logan_phantom": [(200, 200), (200, 20)], "retina": [(700, 700)]}
    outside = {"coffee": [(550, 50), (30, 380), (520, 300)],               # table
               "astronaut": [(230, 300), (100, 50), (320, 150)],           # suit, flag, sky
               "shepp_logan_phantom": [(5, 5), (200, 395)], "retina": [(20, 20), (1390, 1390)]}
    for name, ref in REFERENCES.items():
        assert ref["object"] and ("by eye" in ref["how"] or "traced" in ref["how"])
        grey = seg.grey_image(getattr(skimage.data, name)())
        mask = seg.reference_mask(name, grey.shape)
        assert mask.shape == grey.shape and 0.03 < mask.mean() < 0.9
        assert ndimage.label(mask)[1] == 1 and not ndimage.binary_fill_holes(mask)[~mask].any()
        assert all(mask[y, x] for x, y in inside[name]), name
        assert not any(mask[y, x] for x, y in outside[name]), name
    # the traced outlines follow what they were traced from: the bright region, holes filled
    for name, level in (("shepp_logan_phantom", 0.05), ("retina", 0.15)):
        grey = seg.grey_image(getattr(skimage.data, name)())
        bright = ndimage.binary_fill_holes(grey > level)
        mask = seg.reference_mask(name, grey.shape)
        assert (mask & bright).sum() / (mask | bright).sum() > 0.99
    with pytest.raises(ValueError, match=r"no reference outline for 'horse'"):
        seg.reference_mask("horse", (10, 10))


def test_iou_verdicts_and_range():
    assert [seg.iou_verdict(v) for v in (0.8, 0.79, 0.5, 0.49)] == ["succeeds", "partial",
                                                                    "partial", "fails"]
    truth = np.zeros((40, 40), bool)
    truth[10:30, 10:30] = True
    assert seg.iou_range(truth, truth, 0) == (1.0, 1.0)
    low, high = seg.iou_range(truth, truth, 2.0)
    assert low == pytest.approx(16 ** 2 / 20 ** 2) and high == 1.0


def test_contour_check_collapse_and_leak():
    box = (10, 10, 110, 110)
    square = np.array([(10, 10), (10, 110), (110, 110), (110, 10), (10, 10)], float)
    assert seg.contour_check(square, box, 1.0)["state"] == "leaked"
    assert seg.contour_check(square, box, 1.0)["on_box_share"] == pytest.approx(1.0)
    t = np.linspace(0, 2 * np.pi, 400)
    circle = np.c_[60 + 50 * np.cos(t), 60 + 50 * np.sin(t)]    # inscribed: touches at 4 points
    check = seg.contour_check(circle, box, np.pi / 4)
    # within 2 px of the box where 50 (1 - cos θ) <= 2: 4 × 2 acos(0.96) of 2π, 36% of it
    assert check["state"] == "ok" and check["on_box_share"] == pytest.approx(0.36, abs=0.01)
    small = np.c_[60 + 10 * np.cos(t), 60 + 10 * np.sin(t)]
    assert seg.contour_check(small, box, 0.149)["state"] == "collapsed"
    assert seg.contour_check(small, box, 0.151)["state"] == "ok"
    outside = np.c_[60 + 80 * np.cos(t), 60 + 80 * np.sin(t)]  # ran past the box
    assert seg.contour_check(outside, box, 0.9)["state"] == "leaked"


def test_collapse_and_leak_are_warned_on_the_command_line(tmp_path):
    rr, cc = np.mgrid[:100, :100]
    Image.fromarray(np.where(np.hypot(rr - 50, cc - 50) < 9, 255, 0).astype(np.uint8)).save(
        tmp_path / "dot.png")                                    # a small disc in a big box
    with pytest.warns(seg.ContourWarning, match=r"contour of dot encloses only \d+\.\d% of its "
                                                r"box .*--gain .*--eps .*--box"):
        result = seg.run(tmp_path / "a", image=tmp_path / "dot.png", box="5,5,94,94",
                         sigma=1.5, progress=False)
    x = result["numbers"]["dot"]
    assert x["contour_state"] == "collapsed" and x["contour_area_over_box"] < seg.COLLAPSED_AREA
    assert "Flagged: segment: the final contour of dot" in x["coverage"]
    square = np.zeros((100, 100), np.uint8)
    square[20:81, 20:81] = 255                                   # the box on the square's corners
    Image.fromarray(square).save(tmp_path / "block.png")
    with pytest.warns(seg.ContourWarning, match=r"contour of block runs along or outside its box "
                                                r"for \d+% .*--gain .*--sigma .*--box"):
        result = seg.run(tmp_path / "b", image=tmp_path / "block.png", box="20,20,80,80",
                         sigma=1.0, progress=False)
    assert result["numbers"]["block"]["contour_state"] == "leaked"
    # and the command prints it for the user's photo, on stderr
    done = subprocess.run([sys.executable, "-m", "eikgeo", "segment", "--out", str(tmp_path / "c"),
                           "--image", str(tmp_path / "dot.png"), "--box", "5,5,94,94",
                           "--sigma", "1.5", "--no-cache", "--no-progress"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert re.search(r"eikgeo: ContourWarning: segment: the final contour of dot encloses only "
                     r"\d+\.\d% of its box", done.stderr), done.stderr
    assert ".py:" not in done.stderr and "warnings.warn" not in done.stderr  # no source lines


def test_strip_shows_every_iteration_at_print_size(tmp_path, monkeypatch):
    from eikgeo.runtime.print_size import FULL_WIDTH_IN, MIN_PRINTED_PT, figure_texts

    drawn = {}

    def keep(fig, path, **_):
        drawn[path.name] = (fig.get_size_inches()[0], figure_texts(fig),
                            sum(ax.get_visible() for ax in fig.axes))
        path.write_bytes(b"png")

    monkeypatch.setattr(seg, "save_figure", keep)
    monkeypatch.setattr(seg, "STRIP_COLUMNS", 2)                # several rows
    image = (_disk_image(60, 18) * 255).astype(np.uint8)
    Image.fromarray(image).save(tmp_path / "blob.png")
    result = seg.run(tmp_path / "a", image=tmp_path / "blob.png", progress=False, sigma=1.5)
    n = result["numbers"]["blob"]["iterations"]
    width, texts, panels = drawn["blob_iterations.png"]
    assert width == pytest.approx(FULL_WIDTH_IN) and panels == n
    assert [t.split(",")[0] for t, _ in texts] == [f"t = {k}" for k in range(n)]
    assert min(size for _, size in texts) >= MIN_PRINTED_PT
    assert "segment/blob_iterations.png" in [f["file"] for f in result["figures"]]
    # the contour and energy figures too, and the animation's first frame (its GIF's record)
    from eikgeo.runtime.print_size import HALF_WIDTH_IN, read_record

    for png, column in (("blob_contour.png", FULL_WIDTH_IN), ("blob_energy.png", HALF_WIDTH_IN)):
        width, texts, _ = drawn[png]
        assert width == pytest.approx(column), png
        assert min(size for _, size in texts) >= MIN_PRINTED_PT, png
    gif_width, gif_texts = read_record(tmp_path / "a" / "segment" / "blob_iterations.gif")
    assert gif_width == pytest.approx(HALF_WIDTH_IN, abs=1e-3)
    assert min(size for _, size in gif_texts) >= MIN_PRINTED_PT
