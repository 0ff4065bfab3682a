"""Part 1 — maze: walls from the image, the pixel graph, and the FMM/Dijkstra numbers."""

import itertools

import numpy as np
import pytest
from PIL import Image

from eikgeo import InputError, maze
from tests.conftest import data_file


# --------------------------------------------------------------------------- image -> walls
def test_grey_levels_of_each_kind():
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[0] = 255
    assert np.array_equal(maze.grey_levels(rgb), [[1, 1, 1], [0, 0, 0]])
    rgba = np.concatenate([rgb, np.zeros((2, 3, 1), np.uint8)], axis=2)   # alpha ignored
    assert np.array_equal(maze.grey_levels(rgba), maze.grey_levels(rgb))
    assert np.array_equal(maze.grey_levels(np.array([[True, False]])), [[1.0, 0.0]])
    assert maze.grey_levels(np.array([[0, 65535]], np.uint16))[0, 1] == 1.0
    with pytest.raises(ValueError, match=r"`image` must be \(h, w\), \(h, w, 3\) or \(h, w, 4\); got shape \(2, 2, 2\)"):
        maze.grey_levels(np.zeros((2, 2, 2)))


def test_wall_threshold_separates_two_levels_with_antialiasing(rng):
    grey = np.where(rng.random((40, 60)) < 0.4, 0.05, 0.97)
    grey[::7] = 0.5 * (0.05 + 0.97) + 0.01               # a few anti-aliased mid-grey rows
    walls, threshold = maze.wall_mask(grey)
    assert 0.05 < threshold < 0.97
    assert np.array_equal(walls[grey == 0.05], np.ones((grey == 0.05).sum(), bool))
    assert not walls[grey == 0.97].any()
    with pytest.raises(ValueError, match="`image` is constant"):
        maze.wall_mask(np.ones((4, 4)))


def test_snap_to_free():
    free = np.zeros((5, 5), bool)
    free[4, 4] = True
    assert maze.snap_to_free(free, (4, 4)) == ((4, 4), 0.0)
    point, moved = maze.snap_to_free(free, (1, 4))
    assert point == (4, 4) and moved == 3.0


# --------------------------------------------------------------------------- the pixel graph
def _naive_edges(free):
    """Every pair of 8-neighbouring free pixels, by brute force."""
    edges = {}
    h, w = free.shape
    for (r, c), (dr, dc) in itertools.product(np.argwhere(free), itertools.product((-1, 0, 1), repeat=2)):
        if (dr, dc) != (0, 0) and 0 <= r + dr < h and 0 <= c + dc < w and free[r + dr, c + dc]:
            edges[frozenset({(int(r), int(c)), (int(r + dr), int(c + dc))})] = np.hypot(dr, dc)
    return edges


def test_pixel_graph_matches_brute_force(rng):
    free = rng.random((9, 13)) < 0.7
    graph, pixels, index = maze.pixel_graph(free)
    got = {frozenset({tuple(pixels[u]), tuple(pixels[v])}): d["weight"] for u, v, d in graph.edges(data=True)}
    expected = _naive_edges(free)
    assert got.keys() == expected.keys()
    assert all(got[e] == pytest.approx(expected[e]) for e in expected)
    assert np.array_equal(index[free], np.arange(free.sum())) and (index[~free] == -1).all()


def test_graph_path_lengths_in_open_square():
    """From corner to corner of an open 5x5 square: L1 = 8, Chebyshev = 4, √2-weighted = 4√2."""
    free = np.ones((5, 5), bool)
    graph, pixels, index = maze.pixel_graph(free)
    expected = {"4-connected": (8, 8.0), "8-connected": (4, 4 * np.sqrt(2)),
                "8-connected, √2 weights": (4 * np.sqrt(2), 4 * np.sqrt(2))}
    for variant, (graph_length, euclid) in expected.items():
        path, length = maze.graph_path(graph, pixels, index, (0, 0), (4, 4), variant)
        assert length == pytest.approx(graph_length)
        assert maze.polyline_length(path) == pytest.approx(euclid)
        steps = np.abs(np.diff(path, axis=0)).sum(axis=1)
        assert (steps == 1).all() if variant == "4-connected" else (steps <= 2).all()


# --------------------------------------------------------------------------- the part
def _check_contract(result, out_dir):
    assert set(result) == {"part", "title", "figures", "numbers", "answers", "data_source"}
    assert result["part"] == "maze" and len(result["figures"]) == 4
    for fig in result["figures"]:
        path = out_dir / fig["file"]
        assert path.is_file() and path.stat().st_size > 0 and fig["file"].startswith("maze/")
        with Image.open(path) as im:
            assert min(im.size) > 200


def _acceptance(x):
    # the acceptance numbers
    assert x["fmm_symmetry_rel_diff"] < 0.01
    assert abs(x["fmm_path_length_target_to_source"] - x["fmm_distance_at_target"]) < 0.02 * x["fmm_distance_at_target"]
    assert abs(x["fmm_path_length_source_to_target"] - x["fmm_distance_at_source_swapped"]) < 0.02 * x["fmm_distance_at_target"]
    fmm_length = x["fmm_path_length_target_to_source"]
    assert x["graph8_s2t_euclidean_length"] > fmm_length and x["graph8_t2s_euclidean_length"] > fmm_length
    # lattice facts that hold on any maze: L1 ≥ Euclidean and Chebyshev ≤ Euclidean, for the same
    # path; an optimal 4-path has no shorter polyline; the √2 graph is exact on its own polylines
    assert x["graph4_s2t_graph_length"] == x["graph4_s2t_euclidean_length"] == x["graph4_t2s_graph_length"]
    assert x["graph8_s2t_graph_length"] <= x["graph8w_s2t_graph_length"] <= x["graph4_s2t_graph_length"]
    assert x["graph8w_s2t_graph_length"] == pytest.approx(x["graph8w_t2s_graph_length"])
    assert x["points_snapped_px"] == 0.0


def test_procedural_maze_run(tmp_path):
    # the full-size built-in maze (14 x 24 cells, 314 x 514 px); --quick uses a smaller one whose
    # denser corners put the traced length nearer the 2% bound (see test_quick_maze_run)
    result = maze.run(tmp_path, progress=False)
    _check_contract(result, tmp_path)
    _acceptance(result["numbers"])
    assert "procedural" in result["data_source"]
    assert all(str(round(result["numbers"]["fmm_path_length_target_to_source"], 1)) in a["answer"]
               for a in result["answers"][1:])


def test_quick_maze_run(tmp_path):
    result = maze.run(tmp_path, quick=True, progress=False)
    _check_contract(result, tmp_path)
    x = result["numbers"]
    assert x["fmm_symmetry_rel_diff"] < 0.01
    assert x["graph8_s2t_euclidean_length"] > x["fmm_path_length_target_to_source"]


def test_cache_gives_identical_graph_paths(tmp_path):
    first = maze.run(tmp_path / "a", quick=True, progress=False, cache_dir=tmp_path / "cache")
    assert list((tmp_path / "cache").glob("maze-graph-*.npz"))
    second = maze.run(tmp_path / "b", quick=True, progress=False, cache_dir=tmp_path / "cache")
    for key, value in first["numbers"].items():
        if not key.endswith("_s"):
            assert second["numbers"][key] == value, key


@pytest.mark.slow
def test_real_maze_acceptance(tmp_path):
    assets = data_file("assignment", "maze.png").parent
    result = maze.run(tmp_path, assets=assets, progress=False)
    _check_contract(result, tmp_path)
    x = result["numbers"]
    assert x["image_shape"] == [810, 1476] and x["source_rc"] == [383, 814] and x["target_rc"] == [233, 8]
    _acceptance(x)


def test_missing_and_unreadable_maze(tmp_path):
    with pytest.raises(InputError, match=r"maze image not found: .*maze.png does not exist"):
        maze.run(tmp_path, assets=tmp_path, progress=False)
    (tmp_path / "maze.png").write_text("not a png")
    with pytest.raises(InputError, match=r"maze image unreadable: .*maze.png is not an image"):
        maze.run(tmp_path, assets=tmp_path, progress=False)
    Image.fromarray(np.full((50, 60, 3), 255, np.uint8)).save(tmp_path / "maze.png")
    with pytest.raises(InputError, match=r"is 60×50 px, the source \(x, y\) = \(814, 383\) lies outside it"):
        maze.run(tmp_path, assets=tmp_path, progress=False)
