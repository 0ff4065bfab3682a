"""Answers that are true: each numeric claim of an answer, recomputed from independent data.

"Independent" means not the number the answer prints: the saved paths (CSV) and distance map of a
small run, the meshes themselves with naive re-implementations (angle defects from face angles,
a dense generalized eigensolver), or hand-made inputs to the functions that choose the words. Each
test fails when its claim is false (the word, the ranking, the count or the value).
"""

import re

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse.linalg
from scipy.ndimage import map_coordinates
from scipy.spatial import cKDTree

import meshgeo
import spectral
from eikgeo.parts import classify, fps, maze, mds, pool, scale_invariance, tubes
from eikgeo.parts import spectral as spectral_part
from eikgeo.parts.shared.datasets import man_pair, shape_collection, sphero_pair
from eikgeo.parts.shared.procedural import pool_indices
from validation.volumes import tube_network

NUMBER = r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"


def _answer(result, start):
    """The text of the answer whose question starts with ``start``."""
    return next(a["answer"] for a in result["answers"] if a["question"].startswith(start))


def _number_after(text, before):
    """The first number in ``text`` right after the words ``before``."""
    match = re.search(re.escape(before) + r"\s*" + NUMBER, text)
    assert match, f"{before!r} not found in {text!r}"
    return float(match.group(1))


# --------------------------------------------------------------------------- 1.1 maze
def _polyline(path):
    xy = np.loadtxt(path, delimiter=",", skiprows=1)
    return xy


def _length(xy):
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


@pytest.fixture(scope="module")
def maze_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("maze")
    result = maze.run(out, quick=True, progress=False, cache_dir=out / "cache")
    return out / "maze", result


def test_1_1b_path_lengths_and_symmetry_from_the_saved_paths(maze_run):
    folder, result = maze_run
    text = _answer(result, "Is the path length the same")
    t2s = _length(_polyline(folder / "maze_path_target_to_source.csv"))
    s2t = _length(_polyline(folder / "maze_path_source_to_target.csv"))
    assert _number_after(text, "Target→source path") == pytest.approx(t2s, abs=0.06)
    assert _number_after(text, "source→target path") == pytest.approx(s2t, abs=0.06)
    assert _number_after(text, "they differ by") == pytest.approx(
        100 * abs(t2s - s2t) / (0.5 * (t2s + s2t)), abs=0.006)
    # the distance map at the target, read from the saved map (the target is the start of the
    # target→source path)
    distance = np.load(folder / "maze_distance.npy")
    x, y = np.rint(_polyline(folder / "maze_path_target_to_source.csv")[0]).astype(int)
    at_target = float(distance[y, x])
    assert _number_after(text, "The distance map at the target reads") == pytest.approx(
        at_target, abs=0.06)
    shorter = "The traced curve is shorter than the map value" in text
    not_shorter = "The traced curve is not shorter than the map value" in text
    assert shorter != not_shorter and shorter == (t2s < at_target)


def _graph_lengths(folder, slug, direction):
    xy = _polyline(folder / f"maze_{slug}_path_{direction}.csv")
    steps = np.abs(np.diff(xy, axis=0))
    assert np.all(steps <= 1) and np.all(steps.sum(axis=1) >= 1)  # lattice steps
    diagonal = int((steps.sum(axis=1) == 2).sum())
    return {"curve": _length(xy), "edges": len(steps),
            "sqrt2": len(steps) - diagonal + np.sqrt(2) * diagonal}


def test_1_1c_graph_claims_from_the_saved_paths(maze_run):
    folder, result = maze_run
    text = _answer(result, "How do the graph (Dijkstra) paths compare")
    fmm_len = _length(_polyline(folder / "maze_path_target_to_source.csv"))
    lengths = {(slug, d): _graph_lengths(folder, slug, d) for slug in ("graph4", "graph8",
                                                                       "graph8w")
               for d in ("source_to_target", "target_to_source")}
    g4, g8 = (lengths[s, "source_to_target"]["curve"] for s in ("graph4", "graph8"))
    h8 = lengths["graph8", "source_to_target"]["edges"]
    w8 = lengths["graph8w", "source_to_target"]["sqrt2"]
    assert _number_after(text, "the 4-connected path is") == pytest.approx(g4, abs=0.06)
    assert _number_after(text, "the 8-connected unweighted path") == pytest.approx(g8, abs=0.06)
    assert _number_after(text, "every edge counting 1, is") == h8
    assert _number_after(text, "with √2 diagonal weights") == pytest.approx(w8, abs=0.06)
    # "Both directions of each graph give the same graph length"
    assert "Both directions of each graph give the same graph length" in text
    for slug, measure in (("graph4", "edges"), ("graph8", "edges"), ("graph8w", "sqrt2")):
        ab = [lengths[slug, d][measure] for d in ("source_to_target", "target_to_source")]
        assert ab[0] == pytest.approx(ab[1], rel=1e-9)
    # the conclusion: each comparison word, and which graph comes closer
    pct = {name: 100 * (value / fmm_len - 1) for name, value in
           (("g4", g4), ("g8", g8), ("h8", h8), ("w8", w8))}

    def word(p):
        return "as long as" if abs(p) < maze.SAME_LENGTH_PCT else "longer" if p > 0 else "shorter"

    conclusion = text[text.index("On this maze"):]
    if word(pct["g4"]) == word(pct["g8"]) != "as long as":
        assert f"both graph paths are {word(pct['g4'])} than the FMM path" in conclusion
    else:
        assert f"the 4-connected path is {word(pct['g4'])}" in conclusion
        assert f"the 8-connected path {word(pct['g8'])}" in conclusion
    if abs(abs(pct["g4"]) - abs(pct["g8"])) >= maze.SAME_LENGTH_PCT:
        closer = "8" if abs(pct["g8"]) < abs(pct["g4"]) else "4"
        assert f"the {closer}-connected path comes closer" in conclusion
    assert f"the unweighted 8-connected count is {word(pct['h8'])}" in conclusion
    assert f"the √2-weighted one {word(pct['w8'])}" in conclusion


@pytest.mark.parametrize("pcts, expected", [
    ((12.0, 6.8, -4.7, 2.2), ["both graph paths are longer than the FMM path",
                              "4-connected one by 12.0%", "8-connected path comes closer",
                              "count is shorter than the FMM path by 4.7%",
                              "√2-weighted one longer than the FMM path by 2.2%"]),
    ((-1.0, 3.0, 0.01, -0.5), ["the 4-connected path is shorter than the FMM path by 1.0%",
                               "the 8-connected path longer than the FMM path by 3.0%",
                               "4-connected path comes closer",
                               "count is as long as the FMM path",
                               "√2-weighted one shorter"]),
    ((0.01, 0.02, 1.0, 1.0), ["the 4-connected path is as long as the FMM path",
                              "the 8-connected path as long as"]),
])
def test_1_1c_conclusion_words_follow_the_signs(pcts, expected):
    keys = ("graph4_euclidean_vs_fmm_pct", "graph8_euclidean_vs_fmm_pct",
            "graph8_graph_vs_fmm_pct", "graph8w_graph_vs_fmm_pct")
    text = maze.graph_conclusion(dict(zip(keys, pcts)))
    for phrase in expected:
        assert phrase in text
    assert "closer" not in text or abs(abs(pcts[0]) - abs(pcts[1])) >= maze.SAME_LENGTH_PCT


# --------------------------------------------------------------------------- 2.7 scale invariance
def naive_angle_defects(v, f):
    """2π minus the sum of the face angles at each vertex, one face corner at a time."""
    total = np.zeros(len(v))
    for face in f:
        for k in range(3):
            a, b, c = v[face[k]], v[face[(k + 1) % 3]], v[face[(k + 2) % 3]]
            u, w = b - a, c - a
            total[face[k]] += np.arctan2(np.linalg.norm(np.cross(u, w)), u @ w)
    return 2 * np.pi - total


def naive_floored(v, f):
    magnitude = np.abs(naive_angle_defects(v, f))
    floor = scale_invariance.FLOOR_FRACTION * magnitude.mean()
    return int((magnitude < floor).sum()), float(magnitude.min()), floor


@pytest.mark.filterwarnings("ignore:.*angle defect.*:meshgeo.MeshWarning")
@pytest.mark.parametrize("mesh", ["capsule", "icosahedron"])
def test_floored_count_is_the_vertices_below_the_floor(mesh):
    if mesh == "capsule":  # a cylinder of two rings: zero defects there
        v, f = meshgeo.capsule(0.3, 0.4, n_around=12, n_along=2, n_cap=4)
    else:  # every defect equal: none is floored, though every mass equals the least one
        v, f = _icosahedron()
    count, _, _ = naive_floored(v, f)
    assert scale_invariance.mass_diagonal(v, f, "scale_invariant")[1] == count
    assert (count > 0) == (mesh == "capsule")


def _icosahedron():
    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    return v, f


@pytest.fixture(scope="module")
def si_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("si")
    result = scale_invariance.run(out, quick=True, progress=False, cache_dir=out / "cache")
    return result, sphero_pair(None, quick=True)


def test_2_7_floor_sentence_and_half_masses_from_the_meshes(si_run):
    result, meshes = si_run
    text = _answer(result, "Where are the discrepancies")
    counts = [naive_floored(m.v, m.f) for m in meshes]
    if not any(c[0] for c in counts):
        assert "no vertex is floored" in text and "get the floor as their mass" not in text
        least = re.search(r"the least \|angle defect\| is " + NUMBER + r" \(\S+\) and " + NUMBER,
                          text)
        assert [float(g) for g in least.groups()] == pytest.approx([c[1] for c in counts],
                                                                   rel=0.01)
    else:
        assert f"{counts[0][0]} ({meshes[0].name}) and {counts[1][0]} ({meshes[1].name}) " \
               "vertices have an |angle defect| below the floor" in text
    # "each half ... has mass X (a) and Y (b)": recomputed from the naive defects
    for mesh in meshes:
        m = np.maximum(np.abs(naive_angle_defects(mesh.v, mesh.f)),
                       scale_invariance.FLOOR_FRACTION
                       * np.abs(naive_angle_defects(mesh.v, mesh.f)).mean())
        half = m[mesh.v[:, 2] > 0].sum() + 0.5 * m[mesh.v[:, 2] == 0].sum()
        printed = re.search(NUMBER + rf" \({mesh.name}\)", text)
        assert float(printed.group(1)) == pytest.approx(half, abs=0.0015)


def _dense_spectrum(v, f, mass):
    L = spectral.laplacian(v, f, "half_cotangent").toarray()
    return scipy.linalg.eigh(L, np.diag(mass), eigvals_only=True)[:scale_invariance.N_SHOWN]


def test_2_7_eigenvalue_claims_from_a_dense_solver(si_run):
    result, meshes = si_run
    text = _answer(result, "Are the eigenfunctions approximately")
    spectra = {}
    for mesh in meshes:
        defects = np.abs(naive_angle_defects(mesh.v, mesh.f))
        areas = np.zeros(len(mesh.v))
        np.add.at(areas, mesh.f.ravel(), np.repeat(meshgeo.face_areas(mesh.v, mesh.f) / 3, 3))
        si_mass = np.maximum(defects, scale_invariance.FLOOR_FRACTION * defects.mean())
        spectra[mesh.name] = {"regular": _dense_spectrum(mesh.v, mesh.f, areas),
                              "si": _dense_spectrum(mesh.v, mesh.f, si_mass)}
    a, b = (m.name for m in meshes)
    rel = {}
    for metric in ("regular", "si"):
        ea, eb = spectra[a][metric][1:], spectra[b][metric][1:]
        rel[metric] = np.abs(ea - eb) / (0.5 * (ea + eb))
    assert _number_after(text, "differ by") == pytest.approx(100 * rel["si"].mean(), abs=0.6)
    assert _number_after(text, "on average against") == pytest.approx(100 * rel["regular"].mean(),
                                                                      abs=0.6)
    best, worst = int(np.argmin(rel["si"])) + 1, int(np.argmax(rel["si"])) + 1
    assert f"λ{best} agrees best" in text and f"λ{worst} worst" in text
    verdict = ("Yes, approximately" if rel["si"].mean() < 0.05 else "Closer, but not invariant"
               if rel["si"].mean() < rel["regular"].mean() else "No")
    assert text.startswith(verdict + ":")
    alike = _answer(result, "Where are the discrepancies")
    word = "more" if rel["si"].mean() < rel["regular"].mean() else "not more"
    assert alike.startswith(f"Under the scale-invariant metric the two shapes are {word} alike")


# --------------------------------------------------------------------------- 2.6 classification
def _accuracy():
    """Hand-made scores where the best subject and the best pose of a descriptor sit at other k."""
    acc = {}
    for name, by_k in {"ShapeDNA": {50: (0.9, 0.05), 200: (0.8, 0.3)},
                       "GPS": {50: (0.6, 0.2), 200: (0.55, 0.4)},
                       "GPS sign-aligned": {50: (0.7, 0.1), 200: (0.85, 0.15)},
                       "HKS": {50: (0.95, 0.0), 200: (1.0, 0.02)}}.items():
        for k, (subject, pose) in by_k.items():
            acc[f"{name} k={k}"] = {"subject": subject, "pose": pose}
    acc["mean curvature"] = {"subject": 0.5, "pose": 0.07}
    return acc


def _numbers(acc):
    return {"accuracy": acc, "ks": [50, 200], "has_pose": True, "classes": 10, "gps_vertices": 6,
            "distance_correlation_with_kmax": {"GPS k=50": 0.99},
            "hks_ranges": {"middle": {"start": 0.01, "stop": 0.1, "subject": 1.0, "pose": 0.0,
                                      "separation": 2.0}},
            "hks_chosen": "middle",
            "sign_and_order": {"tracked_eigenfunctions": 9,
                               "same_subject_as_reference": {"mean_sign_flips": 0.5,
                                                             "mean_order_swaps": 0.0,
                                                             "mean_abs_cosine": 0.9},
                               "other_subjects": {"mean_sign_flips": 2.0,
                                                  "mean_order_swaps": 1.0,
                                                  "mean_abs_cosine": 0.8}}}


def _scores(sentence):
    """``{label: (subject, pose)}`` of every "LABEL k=K (S% on subject, P% on pose)" in it."""
    found = re.findall(r"((?:ShapeDNA|GPS sign-aligned|GPS|HKS) k=\d+) "
                       r"\((\d+)% on subject, (\d+)% on pose\)", sentence)
    return {label.strip(): (int(s) / 100, int(p) / 100) for label, s, p in found}


def test_2_6_one_k_per_sentence_and_its_own_scores():
    acc = _accuracy()
    x = _numbers(acc)
    x["words"] = classify.words(x)
    text = classify.answers(x)[1]["answer"]
    seen = {}
    for sentence in re.split(r"(?<=[.:])\s+(?=[A-Z])", text):
        ks = set(re.findall(r"k=(\d+)", sentence))
        assert len(ks) <= 1, f"more than one k in one sentence: {sentence!r}"
        seen.update(_scores(sentence))
    assert len(seen) == 4
    for label, (subject, pose) in seen.items():  # each score pair is that label's, at that k
        assert (subject, pose) == (acc[label]["subject"], acc[label]["pose"])
    # the best-on-subject label of each family, with the pose of that same k
    assert "do best on subject with HKS k=200 (100% on subject, 2% on pose)" in text
    assert "On pose, the best of them is ShapeDNA k=200 (80% on subject, 30% on pose)" in text
    assert "Plain GPS does best on subject with GPS k=50 (60% on subject, 20% on pose)" in text
    assert "GPS sign-aligned k=200 (85% on subject, 15% on pose)" in text
    assert "costs plain GPS 25 percentage points" in text        # 85% − 60%
    assert "Subject: HKS k=200 (100%)" in text and "Pose: GPS k=200 (40%)" in text
    assert "scores 50% on subject, 7% on pose" in text             # mean curvature


def test_2_6_gps_verdict_follows_the_scores():
    acc = _accuracy()
    acc["GPS sign-aligned k=200"]["subject"] = 0.5  # alignment no longer helps
    acc["GPS sign-aligned k=50"]["subject"] = 0.6
    x = _numbers(acc)
    x["words"] = classify.words(x)
    text = classify.answers(x)[1]["answer"]
    assert "sign alignment does not help here" in text and "percentage points" not in text


# --------------------------------------------------------------------------- 1.2 pool
@pytest.fixture(scope="module")
def pool_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool")
    result = pool.run(out, quick=True, progress=False, cache_dir=out / "cache")
    n, source, target = pool_indices((125, 200))  # the --quick procedural pool, spacing 1
    assert result["numbers"]["image_shape"] == list(n.shape)
    return out / "pool", result, n, source, target


def _rc(folder, name):
    """A saved path as (row, col) positions (the CSV holds x = column, y = row)."""
    return _polyline(folder / f"pool_{name}.csv")[:, ::-1]


def _bilinear(field, rc):
    return map_coordinates(field, np.asarray(rc, float).T, order=1, mode="nearest")


def _opl(rc, n, steps=8):
    """∫ n ds along a polyline, n sampled at ``steps`` points inside every segment."""
    t = (np.arange(steps) + 0.5) / steps
    a, b = rc[:-1], rc[1:]
    inside = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
    mean_n = _bilinear(n, inside.reshape(-1, 2)).reshape(len(a), steps).mean(axis=1)
    return float((mean_n * np.hypot(*(b - a).T)).sum())


def test_1_2_optical_path_lengths_from_the_saved_paths_and_map(pool_run):
    folder, result, n, source, target = pool_run
    text = _answer(result, "What is the optical path length")
    distance = np.load(folder / "pool_distance.npy")            # OPL from the source
    at_target = float(distance[target])
    assert _number_after(text, "gives OPL") == pytest.approx(at_target, abs=0.01)
    t2s, s2t = _rc(folder, "path_target_to_source"), _rc(folder, "path_source_to_target")
    assert np.allclose(t2s[0], target) and np.allclose(t2s[-1], source, atol=1.5)
    assert _number_after(text, "along the traced paths gives") == pytest.approx(_opl(t2s, n),
                                                                               rel=2e-3)
    printed_s2t = float(re.search(r"traced paths gives \S+ and " + NUMBER, text).group(1))
    assert printed_s2t == pytest.approx(_opl(s2t, n), rel=2e-3)
    # the straight segment, sampled densely; Fermat: the ray's OPL does not exceed it
    line = np.linspace(target, source, 2000)
    straight = _opl(line, n, steps=1)
    assert _number_after(text, "the straight segment would cost") == pytest.approx(straight,
                                                                                   rel=1e-3)
    assert _number_after(text, "from the straight one's by") == pytest.approx(
        100 * (at_target / straight - 1), abs=0.06)
    assert at_target <= straight * (1 + 1e-3)
    assert _number_after(text, "The ray is") == pytest.approx(_length(t2s), abs=0.06)
    # symmetric: the two traced paths' OPLs agree to the printed fraction (plus the sampling)
    apart = _number_after(text, "the other way (")
    assert abs(_opl(t2s, n) - _opl(s2t, n)) / at_target * 100 <= apart + 0.2


def _uniform_runs(rc, n):
    """The path points in uniform air just above the surface and in uniform water just below."""
    values = _bilinear(n, rc)
    n_air, n_water = n.min(), n.max()
    delta = 0.01 * (n_water - n_air)
    k = int(np.argmax(values >= 0.5 * (n_air + n_water)))      # first crossing of the mid-level
    air = np.nonzero(values[:k] <= n_air + delta)[0]
    air = air[np.nonzero(np.diff(air) > 1)[0][-1] + 1:] if np.any(np.diff(air) > 1) else air
    water = np.nonzero(values[k:] >= n_water - delta)[0] + k
    water = water[:np.nonzero(np.diff(water) > 1)[0][0] + 1] if np.any(np.diff(water) > 1) \
        else water
    return rc[air[rc[air, 0] >= rc[air[-1], 0] - 25]], rc[water[rc[water, 0] <= rc[water[0], 0]
                                                                + 25]]


def _angle_to_vertical(points):
    """Angle (degrees) of the least-squares line through ``points`` to the vertical normal."""
    u = np.linalg.svd(points - points.mean(axis=0))[2][0]
    return float(np.degrees(np.arctan2(abs(u[1]), abs(u[0]))))


def test_1_2_snell_and_the_bend_from_the_saved_path_and_the_index_image(pool_run):
    folder, result, n, _, _ = pool_run
    text = _answer(result, "Does the traced path obey Snell")
    air, water = _uniform_runs(_rc(folder, "path_target_to_source"), n)
    assert len(air) >= 3 and len(water) >= 3
    theta_air, theta_water = _angle_to_vertical(air), _angle_to_vertical(water)
    assert _number_after(text, "θ =") == pytest.approx(theta_air, abs=1.0)
    assert _number_after(text, "to the normal in air and") == pytest.approx(theta_water, abs=1.0)
    s_air = n.min() * np.sin(np.radians(theta_air))
    s_water = n.max() * np.sin(np.radians(theta_water))
    assert abs(s_air - s_water) / max(s_air, s_water) < 0.02    # Snell holds, recomputed
    bends = theta_water < theta_air
    assert ("The ray bends towards the normal" in text) == bends
    assert ("The ray does not bend towards the normal" in text) == (not bends)
    printed_air = _number_after(text, "θ =")
    assert _number_after(text, "predicts θ₂ =") == pytest.approx(
        np.degrees(np.arcsin(n.min() * np.sin(np.radians(printed_air)) / n.max())), abs=0.01)


def test_1_2_graph_claims_from_the_saved_dijkstra_path(pool_run):
    folder, result, n, source, target = pool_run
    text = _answer(result, "Repeating 1.1c")
    fmm_opl = float(np.load(folder / "pool_distance.npy")[target])
    graph, ray = _rc(folder, "dijkstra_path_source_to_target"), _rc(folder,
                                                                      "path_target_to_source")
    steps = np.abs(np.diff(graph, axis=0))
    assert np.all(steps <= 1) and np.all(steps.sum(axis=1) >= 1)          # lattice steps
    rounded = np.rint(graph).astype(int)
    nodes = n[rounded[:, 0], rounded[:, 1]]
    cost = float((0.5 * (nodes[1:] + nodes[:-1]) * np.hypot(*steps.T)).sum())
    assert _number_after(text, "gives OPL") == pytest.approx(cost, abs=0.01)
    assert _number_after(text, "% against FMM's") == pytest.approx(fmm_opl, abs=0.01)
    word = "longer" if cost > fmm_opl else "not longer"
    assert f"the graph path is {word}." in text
    # the lattice cost of the FMM ray: each segment's cheapest staircase, n at its midpoint
    d = np.abs(np.diff(ray, axis=0))
    lattice = float((_bilinear(n, 0.5 * (ray[1:] + ray[:-1]))
                     * (d.max(axis=1) + (np.sqrt(2) - 1) * d.min(axis=1))).sum())
    assert _number_after(text, "the FMM ray itself would cost") == pytest.approx(lattice, abs=0.02)
    assert ("Dijkstra's optimum does not exceed that" in text) == (cost <= lattice + 1e-6)
    assert _number_after(text, "a staircase of") == len(graph) - 1
    gap = cKDTree(ray).query(_rc(folder, "dijkstra_path_target_to_source"))[0]
    assert _number_after(text, "stays within") == pytest.approx(gap.max(), abs=0.06)
    assert _number_after(text, "(mean") == pytest.approx(gap.mean(), abs=0.06)


# --------------------------------------------------------------------------- tubes (volumes)
@pytest.fixture(scope="module")
def tubes_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tubes")
    result = tubes.run(out, quick=True, progress=False, cache_dir=out / "cache")
    layout = tubes.network(quick=True)
    # the traced path, read back from the part's own cache file (the run saved it there)
    path = np.asarray(tubes.compute_tubes(layout, cache_dir=out / "cache")["path"])
    return result, layout, path


def _to_segment(points, a, b):
    """Distance of each point to the segment ab (projection clipped to the segment)."""
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def _route_lengths(nodes):
    """Centre-line length of the loop's two routes 0 → 1 → via → 3, by hand."""
    def leg(u, v):
        return float(np.linalg.norm(nodes[u] - nodes[v]))
    return {via: leg(0, 1) + leg(1, via) + leg(via, 3) for via in (2, 4)}


def test_tubes_length_and_route_from_the_traced_path(tubes_run):
    result, layout, path = tubes_run
    nodes = layout["nodes"]
    assert np.allclose(path[0], layout["target"], atol=1e-6)
    assert np.allclose(path[-1], layout["source"], atol=1.0)
    routes = _route_lengths(nodes)
    short = min(routes, key=routes.get)
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    text = _answer(result, "How long is the minimal path")
    assert _number_after(text, "from the target is") == pytest.approx(length, abs=0.006)
    assert f"0 → 1 → {short} → 3, is" in text
    assert _number_after(text, f"0 → 1 → {short} → 3, is") == pytest.approx(routes[short],
                                                                             abs=0.006)
    shorter = length < routes[short]
    assert text.rstrip().endswith(tubes.text.PATH_SHORTER if shorter
                                  else tubes.text.PATH_NOT_SHORTER)
    line = nodes[[0, 1, short, 3]]
    offset = np.min([_to_segment(path, a, b) for a, b in zip(line[:-1], line[1:])], axis=0)
    assert _number_after(text, "stays within") == pytest.approx(offset.max(), abs=0.006)
    # the route: the path runs inside the tubes of one branch of the loop, not the other
    text = _answer(result, "Does the path take the shortest route")
    assert _number_after(text, f"through node {short} (") == pytest.approx(routes[short], abs=0.006)
    other = 6 - short
    assert _number_after(text, f"through node {other} (") == pytest.approx(routes[other], abs=0.006)
    near = {via: int((np.minimum(_to_segment(path, nodes[1], nodes[via]),
                                 _to_segment(path, nodes[via], nodes[3])) <= layout["radius"])
                     .sum()) for via in (2, 4)}
    on_short = near[short] > 0.5 * len(path) and near[other] < 0.5 * len(path)
    assert ("which is the shortest route" in text) == on_short
    assert f"route 0 → 1 → {short} → 3, which is the shortest" in text or not on_short


def test_tubes_travel_time_against_eikonalfm_and_the_path_cost(tubes_run):
    eikonalfm = pytest.importorskip("eikonalfm")
    result, layout, path = tubes_run
    cost = tube_network(layout["shape"], layout["nodes"], layout["edges"], layout["radius"],
                        profile=layout["profile"])
    speed = np.where(np.isfinite(cost), 1.0 / cost, 1e-9)
    reference = eikonalfm.fast_marching(speed, np.array(layout["source"]), np.ones(3), 2)
    text = _answer(result, "Does the travel time agree")
    T = _number_after(text, "T at the target is")
    assert T == pytest.approx(float(reference[layout["target"]]), rel=0.015)
    # the cost along the path: the cost volume's nearest cell at the middle of pieces of 1/8 cell
    fine = np.concatenate([a + np.linspace(0, 1, 8, endpoint=False)[:, None] * (b - a)
                           for a, b in zip(path[:-1], path[1:])] + [path[-1:]])
    d = np.min([_to_segment(fine, layout["nodes"][a], layout["nodes"][b])
                for a, b in layout["edges"]], axis=0)
    assert d.max() <= layout["radius"] + 0.5          # inside the tubes all along
    cell = np.floor(0.5 * (fine[1:] + fine[:-1]) + 0.5).astype(int)
    path_cost = float((cost[tuple(cell.T)] * np.linalg.norm(np.diff(fine, axis=0), axis=1)).sum())
    assert _number_after(text, "the cost integrated along the traced path is") == pytest.approx(
        path_cost, rel=0.01)
    assert _number_after(text, "T / path cost =") == pytest.approx(T / path_cost, rel=0.01)
    assert _number_after(text, "rising to") == 1 + layout["profile"]


# --------------------------------------------------------------------------- 1.5 fps
@pytest.fixture(scope="module")
def fps_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fps")
    result = fps.run(out, quick=True, progress=False, cache_dir=out / "cache")
    return out / "fps", result, fps.select_meshes(quick=True)


def _exact_covering_radius(v, f, samples):
    """Largest exact geodesic distance (tvb-gdist) from a vertex to its nearest sample."""
    gdist = pytest.importorskip("gdist")
    return float(gdist.compute_gdist(np.ascontiguousarray(v, float),
                                     np.ascontiguousarray(f, np.int32),
                                     source_indices=np.asarray(samples, np.int32)).max())


def test_1_5_covering_radii_fall_recomputed_by_exact_geodesics(fps_run):
    folder, result, meshes = fps_run
    text = _answer(result, "How well does farthest point sampling")
    counts = result["numbers"]["sample_counts"]
    falls, ratios = True, []
    for mesh in meshes:
        samples = np.loadtxt(folder / f"{mesh.name}_fps.txt", dtype=int)
        assert len(samples) == counts[-1] and len(set(samples)) == len(samples)
        radii = [_exact_covering_radius(mesh.v, mesh.f, samples[:n]) for n in counts]
        printed = result["numbers"][mesh.name]["covering_radius"]  # the table's rows
        for n, r in zip(counts, radii):
            assert printed[str(n)] == pytest.approx(r, rel=0.01)
        falls &= all(a > b for a, b in zip(radii, radii[1:]))
        area = 0.5 * np.linalg.norm(np.cross(mesh.v[mesh.f[:, 1]] - mesh.v[mesh.f[:, 0]],
                                             mesh.v[mesh.f[:, 2]] - mesh.v[mesh.f[:, 0]]),
                                    axis=1).sum()
        ratios += [r / np.sqrt(2 * area / (3 * np.sqrt(3) * n)) for n, r in zip(counts, radii)]
    assert ("radius to its nearest sample" in text or "covering radius (the largest" in text)
    assert ("falls at every step as n grows" in text) == falls
    assert ("does not fall at every step" in text) == (not falls)
    printed = re.search(r"the measured radii are " + NUMBER + "–" + NUMBER, text).groups()
    assert [float(p) for p in printed] == pytest.approx([min(ratios), max(ratios)], abs=0.015)


def test_1_5_each_sample_is_the_farthest_from_the_earlier_ones(fps_run):
    folder, _, meshes = fps_run
    gdist = pytest.importorskip("gdist")
    mesh = meshes[0]
    v, f = np.ascontiguousarray(mesh.v, float), np.ascontiguousarray(mesh.f, np.int32)
    samples = np.loadtxt(folder / f"{mesh.name}_fps.txt", dtype=np.int32)
    for n in (1, 5, 20, 60):
        d = gdist.compute_gdist(v, f, source_indices=samples[:n])
        assert d[samples[n]] == pytest.approx(d.max(), rel=1e-6)


def test_1_5_weighted_samples_go_to_the_curved_quarter(fps_run):
    folder, result, meshes = fps_run
    igl = pytest.importorskip("igl")
    mesh = meshes[0]
    text = _answer(result, "What does the weighted")
    v, f = np.ascontiguousarray(mesh.v, float), np.ascontiguousarray(mesh.f, np.int64)
    # |H| = ½ |M⁻¹ L V| with libigl's cotangent matrix and Voronoi areas
    mass = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_VORONOI).diagonal()
    h = 0.5 * np.linalg.norm(igl.cotmatrix(v, f) @ v / mass[:, None], axis=1)
    h = np.minimum(h, np.percentile(h, fps.CURVATURE_CLIP_PERCENTILE))
    cost = 1 + h / h.mean()
    # the most curved quarter of the area, with barycentric vertex areas from the faces
    area = np.zeros(len(v))
    np.add.at(area, f.ravel(), np.repeat(0.5 * np.linalg.norm(
        np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1) / 3, 3))
    order = np.argsort(-cost)
    curved = np.zeros(len(v), bool)
    curved[order[:np.searchsorted(np.cumsum(area[order]), 0.25 * area.sum()) + 1]] = True
    n_ref = int(_number_after(text, "of the first"))
    share = {kind: curved[np.loadtxt(folder / f"{mesh.name}{suffix}.txt",
                                     dtype=int)[:n_ref]].mean()
             for kind, suffix in (("weighted", "_fps_weighted"), ("uniform", "_fps"))}
    assert _number_after(text, "area receives") == pytest.approx(100 * share["weighted"], abs=1.5)
    assert _number_after(text, "samples against") == pytest.approx(100 * share["uniform"],
                                                                   abs=1.5)
    more = share["weighted"] > share["uniform"]
    assert ("puts more points there" in text) == more
    assert ("does not put more points there" in text) == (not more)
    assert _number_after(text, "range") == pytest.approx(cost.min(), abs=0.006)


# --------------------------------------------------------------------------- 1.4 mds
def _exact_geodesic_matrix(v, f):
    gdist = pytest.importorskip("gdist")
    D = gdist.local_gdist_matrix(np.ascontiguousarray(v, float), np.ascontiguousarray(f, np.int32),
                                 max_distance=1e9).toarray()
    return 0.5 * (D + D.T)


@pytest.fixture(scope="module")
def mds_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mds")
    result = mds.run(out, quick=True, progress=False, cache_dir=out / "cache")
    meshes = mds.select_meshes(quick=True)
    forms = {}
    for mesh in meshes:
        for method in ("classical", "spherical"):
            X, f = meshgeo.read_mesh(out / "mds" / f"{mesh.name}_mds_{method}.ply")
            assert len(X) == len(mesh.v) and np.array_equal(f, mesh.f)  # one component, as given
            forms[mesh.name, method] = X
    exact = {mesh.name: _exact_geodesic_matrix(mesh.v, mesh.f) for mesh in meshes}
    return result, meshes, forms, exact


def _great_circle(X):
    radius = np.linalg.norm(X, axis=1)
    assert np.allclose(radius, radius[0], rtol=1e-6)           # on one sphere about the origin
    cos = np.clip(X @ X.T / radius[0] ** 2, -1.0, 1.0)
    return radius[0] * np.arccos(cos), float(radius[0])


def _spreads(X):
    return np.linalg.svd(X - X.mean(axis=0), compute_uv=False) / np.sqrt(len(X))


def test_1_4_embedding_errors_and_the_better_fit_from_the_saved_forms(mds_run):
    result, meshes, forms, exact = mds_run
    text = _answer(result, "What are the embedding errors")
    relative = {"classical": 0.0, "spherical": 0.0}
    for mesh in meshes:
        D = exact[mesh.name]
        chord = np.linalg.norm(forms[mesh.name, "classical"][:, None]
                               - forms[mesh.name, "classical"][None], axis=2)
        arc, radius = _great_circle(forms[mesh.name, "spherical"])
        part = text[text.index(f"{mesh.name} ("):]
        assert _number_after(part, "‖D‖ =") == pytest.approx(np.linalg.norm(D), rel=0.01)
        assert _number_after(part, "and") == pytest.approx(np.linalg.norm(D - chord), rel=0.05)
        assert float(re.search(r"and " + NUMBER + r" with great-circle", part).group(1)) == \
            pytest.approx(np.linalg.norm(D - arc), rel=0.05)
        assert _number_after(part, "on a sphere of radius") == pytest.approx(radius, rel=1e-3)
        assert radius == pytest.approx(D.max() / np.pi, rel=0.01)   # R = max D / π
        relative["classical"] += np.linalg.norm(D - chord) / np.linalg.norm(D)
        relative["spherical"] += np.linalg.norm(D - arc) / np.linalg.norm(D)
    best = min(relative, key=relative.get)
    explain = _answer(result, "Explain the results")
    assert f"the {best} embedding fits better here" in explain
    assert abs(relative["classical"] - relative["spherical"]) > 0.02 * len(meshes)  # not a tie


def test_1_4_distance_ratios_and_pose_claims_from_the_saved_forms(mds_run):
    result, meshes, forms, exact = mds_run
    text = _answer(result, "Explain the results")
    ratio = {"chord": [], "arc": []}
    for mesh in meshes:
        D = exact[mesh.name]
        off = D > 0
        X = forms[mesh.name, "classical"]
        ratio["chord"].append(np.mean(np.linalg.norm(X[:, None] - X[None], axis=2)[off] / D[off]))
        ratio["arc"].append(np.mean(_great_circle(forms[mesh.name, "spherical"])[0][off] / D[off]))
    chord = float(np.mean(ratio["chord"]))
    assert _number_after(text, "distances are on average") == pytest.approx(chord, abs=0.01)
    assert ("straight chords cut across the bends" in text) == (chord < 1)
    assert ("at the cost of stretching short ones" in text) == (chord >= 1)
    assert _number_after(text, "the great-circle distances are") == pytest.approx(
        np.mean(ratio["arc"]), abs=0.01)
    # geodesics on the embedded (classical) mesh, exact, against the original exact ones
    mesh = meshes[0]
    D, off = exact[mesh.name], exact[mesh.name] > 0
    on_form = _exact_geodesic_matrix(forms[mesh.name, "classical"], mesh.f)
    r = float(np.mean(on_form[off] / D[off]))
    printed = _number_after(text, "Geodesics recomputed on the embedded mesh are")
    assert printed == pytest.approx(r, abs=0.02)          # the printed value averages both meshes
    word = "longer" if r > 1 else "shorter"
    assert f"× the originals ({word})" in text and abs(r - 1) > 0.02
    # the canonical forms are closer than the poses: principal spreads by an SVD of each
    if len(meshes) == 2:
        def differ(a, b):
            return float(np.max(np.abs(a - b) / (0.5 * (a + b))))
        a, b = meshes
        original = differ(_spreads(a.v), _spreads(b.v))
        canonical = differ(_spreads(forms[a.name, "classical"]), _spreads(forms[b.name,
                                                                                "classical"]))
        assert _number_after(text, "differ by up to") == pytest.approx(100 * original, abs=0.6)
        assert _number_after(text, "as given but by") == pytest.approx(100 * canonical, abs=0.6)
        word = "closer" if canonical < original else "not closer"
        assert f"the canonical forms are {word} than the poses" in text


# --------------------------------------------------------------------------- 2.2 / 2.3 spectral
@pytest.fixture(scope="module")
def spectral_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("spectral")
    collection = shape_collection(None, quick=True)
    files = []
    for name in ("s0_p0", "s0_p1"):                      # one subject in two poses: an isometry
        v, f = collection.load(collection.names.index(name))
        meshgeo.write_mesh(out / f"{name}.ply", v, f)
        files.append(out / f"{name}.ply")
    result = spectral_part.run(out, quick=True, progress=False, cache_dir=out / "cache",
                               mesh=files, pair=[("s0_p0", "s0_p1")])
    spectra = {name: dict(np.load(out / "spectral" / f"{name}_spectrum.npz"))
               for name in ("s0_p0", "s0_p1")}
    for name, s in spectra.items():  # the saved geodesic distance, the band-limited function
        fields = meshgeo.read_mesh(out / "spectral" / f"{name}_fields.ply",
                                   return_vertex_data=True)[2]
        s["geodesic_distance"] = fields["geodesic_distance"]
    meshes = {p.stem: meshgeo.read_mesh(p) for p in files}
    return result, spectra, meshes


def test_2_2_zero_eigenvalue_and_constant_eigenvector_from_the_saved_spectra(spectral_run):
    result, spectra, meshes = spectral_run
    igl = pytest.importorskip("igl")
    text = _answer(result, "Did you receive a first eigenvalue of 0")
    yes = True
    for name, s in spectra.items():
        v, f = meshes[name]
        # the saved pairs solve L φ = λ M φ with libigl's cotangent matrix and barycentric mass
        L = -igl.cotmatrix(v, f)
        M = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_BARYCENTRIC)
        evals, evecs = s["evals"], s["evecs"]
        residual = np.linalg.norm(L @ evecs[:, :6] - (M @ evecs[:, :6]) * evals[:6], axis=0)
        assert residual.max() < 1e-6 * max(1.0, evals[5])
        phi0 = evecs[:, 0]
        yes &= abs(evals[0]) <= 1e-8 * evals[1] and np.ptp(phi0) / abs(phi0).mean() < 1e-6
        assert abs(phi0 @ (M @ phi0) - 1) < 1e-8                     # unit M-norm
        assert abs(phi0).mean() == pytest.approx(1 / np.sqrt(M.diagonal().sum()), rel=1e-8)
    assert text.startswith("Yes:" if yes else "Not exactly:")


def test_2_3_isometry_claims_from_the_saved_spectra(spectral_run):
    result, spectra, meshes = spectral_run
    text = _answer(result, "Are the eigenfunctions approximately isometry")
    a, b = spectra["s0_p0"], spectra["s0_p1"]
    flips, swaps, least = 0, 0, 1.0
    for suffix, label in (("", "cotangent"), ("_uniform", "uniform")):
        A, B = a[f"evecs{suffix}"][:, :5], b[f"evecs{suffix}"][:, :5]
        # the cosines vertex by vertex, in the metric of either pose's mass (they agree closely)
        cos = (A / np.linalg.norm(A, axis=0)).T @ (B / np.linalg.norm(B, axis=0))
        diagonal = np.diag(cos)
        part = text[text.index(f"s0_p0/s0_p1, {label}:"):]
        printed = [float(c) for c in re.findall(NUMBER, part[part.index("0..4 = ") + 7:])[:5]]
        assert printed == pytest.approx(diagonal, abs=0.006)
        flips += int((diagonal < 0).sum())
        swaps += int((np.argmax(np.abs(cos), axis=1) != np.arange(5)).sum())
        least = min(least, float(np.abs(diagonal).min()))
    if flips == 0 and swaps == 0 and least > 0.99:
        assert "Yes: on these pairs" in text
    else:
        assert "Yes:" not in text
        assert f"In total {flips} sign flips and {swaps} order swaps" in text
        assert _number_after(text, "the smallest |cos| is") == pytest.approx(least, abs=0.002)
    if least > 0.99:   # "corresponding eigenfunctions nearly coincide" up to sign
        assert "nearly coincide" in text or "agree vertex by vertex" in text


def test_2_4_mean_curvature_claims_recomputed_with_libigl(spectral_run):
    import igl

    result, spectra, meshes = spectral_run
    text = _answer(result, "How is the mean curvature connected to M⁻¹LV?")
    name = re.search(r"On (\w+) the median \|H\|", text).group(1)
    v, f = meshes[name]
    # the part's M is Meyer's mixed Voronoi areas (spectral.mean_curvature's default)
    hn = scipy.sparse.linalg.spsolve(
        igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_VORONOI).tocsc(), -igl.cotmatrix(v, f) @ v)
    normals = igl.per_vertex_normals(v, f, igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_AREA)
    h = 0.5 * np.linalg.norm(hn, axis=1) * np.sign(np.einsum("ij,ij->i", hn, normals))
    assert _number_after(text, "the median |H| is") == pytest.approx(np.median(abs(h)), rel=2e-3)
    low, high = (float(x) for x in re.search(r"2–98% range " + NUMBER + " … " + NUMBER,
                                             text).groups())
    assert low == pytest.approx(np.percentile(h, 2), rel=0.03, abs=0.05)
    assert high == pytest.approx(np.percentile(h, 98), rel=0.03)
    convex = float(re.search(r"(\d+)% of the vertices convex", text).group(1))
    assert convex == pytest.approx(100 * np.mean(h > 0), abs=1.0)  # normals differ at H ≈ 0


def test_2_5_band_limited_errors_recomputed_from_the_saved_eigenvectors(spectral_run):
    import igl

    result, spectra, meshes = spectral_run
    text = _answer(result, "What do the band-limited approximations show?")
    name = re.search(r"On (\w+), relative M-norm errors", text).group(1)
    v, f = meshes[name]
    mass = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_BARYCENTRIC).diagonal()
    distance = spectra[name]["geodesic_distance"]
    for suffix, label in (("", "cotangent"), ("_uniform", "uniform")):
        phi = spectra[name][f"evecs{suffix}"]
        part = text[text.index(f"distance, {label}:"):]
        for k, printed in re.findall(r"k=(\d+): " + NUMBER, part.split(";")[0]):
            k = int(k)
            coefficients = phi[:, :k].T @ (mass * distance)
            error = distance - phi[:, :k] @ coefficients
            relative = np.sqrt(error @ (mass * error) / (distance @ (mass * distance)))
            assert float(printed) == pytest.approx(relative, rel=6e-3, abs=6e-4), (label, k)


# --------------------------------------------------------------------------- 2.6 HKS ranges
@pytest.fixture(scope="module")
def classify_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("classify")
    result = classify.run(out, quick=True, progress=False, cache_dir=out / "cache", n_jobs=1)
    return result, shape_collection(None, quick=True)


def _libigl_spectrum(v, f, k):
    """The first ``k`` eigenpairs of libigl's cotangent stiffness and barycentric mass, dense:
    an independent route to the HKS."""
    import igl

    stiffness = -igl.cotmatrix(v, f).toarray()
    mass = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_BARYCENTRIC).toarray()
    return scipy.linalg.eigh(stiffness, mass, subset_by_index=[0, k - 1])


def _ranges(text):
    """``{name: (start, stop, subject share)}`` of the answer's "NAME a–b: subject S%" list."""
    found = re.findall(r"(\w+) " + NUMBER + "–" + NUMBER + r": subject (\d+)%", text)
    return {name: (float(a), float(b), int(s) / 100) for name, a, b, s in found}


def test_2_6_hks_ranges_and_the_chosen_one_from_a_dense_solver(classify_run):
    result, collection = classify_run
    x = result["numbers"]
    text = _answer(result, "HKS: which start and stop")
    ranges = _ranges(text)
    assert set(ranges) == set(x["hks_ranges"]) and len(ranges) >= 3
    k_max = int(re.search(r"subject accuracy at k = (\d+)", text).group(1))
    spectra = [_libigl_spectrum(*collection.load(i), k_max) for i in range(len(collection))]
    # the full range is Sun et al.'s [4 ln10 / λ_(k−1), 4 ln10 / λ1] of the first mesh
    lam = spectra[0][0]
    full = ranges["full"]
    assert full[0] == pytest.approx(4 * np.log(10) / lam[k_max - 1], rel=2e-3)
    assert full[1] == pytest.approx(4 * np.log(10) / lam[1], rel=2e-3)
    subjects = np.asarray(collection.subjects)
    recomputed = {}
    for name, (start, stop, _) in ranges.items():
        times = np.geomspace(start, stop, 10)
        hks = np.array([((phi ** 2) @ np.exp(-np.outer(evals, times))).ravel()
                        for evals, phi in spectra])
        d = np.linalg.norm(hks[:, None, :] - hks[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        recomputed[name] = float(np.mean(subjects[d.argmin(axis=1)] == subjects))
    for name, (_, _, share) in ranges.items():
        # the printed start and stop carry 3 digits: one shape's verdict may move with them
        assert abs(share - recomputed[name]) <= 1 / len(subjects) + 1e-12, (name, recomputed)
    # ShapeDNA's subject accuracy of the table, from the same dense spectra (area-scaled
    # eigenvalues λ1 … λk−1, L2 distances, leave-one-out 1-NN)
    table = _answer(result, "Leave-one-out nearest-neighbour accuracy")
    areas = [meshgeo.face_areas(*collection.load(i)).sum() for i in range(len(collection))]
    dna_claims = re.findall(r"ShapeDNA k=(\d+): subject (\d+)%", table)
    assert len(dna_claims) >= 2
    for k, printed in dna_claims:
        dna = np.array([a * evals[1:int(k)] for a, (evals, _) in zip(areas, spectra)])
        d = np.linalg.norm(dna[:, None, :] - dna[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        share = float(np.mean(subjects[d.argmin(axis=1)] == subjects))
        assert int(printed) / 100 == pytest.approx(share, abs=1 / len(subjects) + 0.005), k
    chosen = re.search(r"Chosen: (\w+) \(", text).group(1)
    assert chosen == x["hks_chosen"]
    best = max(recomputed.values())
    assert recomputed[chosen] >= best - 1 / len(subjects) - 1e-12, recomputed
    if ", the highest subject accuracy" in text:  # the criterion claimed
        assert ranges[chosen][2] == max(share for _, _, share in ranges.values())


# --------------------------------------------------------------------------- Validation section
@pytest.fixture(scope="module")
def validation_run(tmp_path_factory):
    from eikgeo.parts import validation

    out = tmp_path_factory.mktemp("validation")
    result = validation.run(out, quick=True, progress=False, cache_dir=out / "cache")
    return result, {m.name: m for m in man_pair(None, quick=True)}


def test_validation_mesh_claim_recomputed_with_tvb_gdist(validation_run):
    import gdist

    import fmm

    result, meshes = validation_run
    text = _answer(result, "How close are the mesh geodesics")
    claimed = _number_after(text, "The largest mean relative error against tvb-gdist is") / 100
    name = re.search(r"% \(on (\w+)\)", text).group(1)
    errors = {}
    for mesh_name, entry in result["numbers"]["mesh_geodesics"].items():
        m = meshes[mesh_name]
        v, f = np.ascontiguousarray(m.v, float), np.ascontiguousarray(m.f, np.int32)
        per_source = []
        for s in entry["sources"]:
            exact = gdist.compute_gdist(v, f, source_indices=np.array([s], np.int32))
            ours = fmm.geodesic_distance(m.v, m.f, s)
            away = exact > 0
            per_source.append(np.mean(np.abs(ours[away] - exact[away]) / exact[away]))
        errors[mesh_name] = float(np.mean(per_source))
    assert name == max(errors, key=errors.get)
    assert claimed == pytest.approx(errors[name], abs=5e-5)  # printed as a percentage, 2 decimals


def test_validation_operator_claims_recomputed_with_libigl(validation_run):
    import igl

    result, meshes = validation_run
    text = _answer(result, "Do L and M equal libigl's?")
    claimed_l = _number_after(text, "relative difference over the meshes is")
    claimed_m = _number_after(text, "for L (against −igl.cotmatrix) and")
    worst_l = worst_m = 0.0
    for m in meshes.values():
        ours_l = spectral.laplacian(m.v, m.f)
        ours_m = spectral.barycenter_vertex_mass_matrix(m.v, m.f)
        ref_l = -igl.cotmatrix(m.v, m.f)
        ref_m = igl.massmatrix(m.v, m.f, igl.MASSMATRIX_TYPE_BARYCENTRIC)
        worst_l = max(worst_l, abs(ours_l - ref_l).max() / abs(ref_l).max())
        worst_m = max(worst_m, abs(ours_m - ref_m).max() / abs(ref_m).max())
    # the claims print two significant digits
    assert claimed_l == pytest.approx(worst_l, rel=0.06)
    assert claimed_m == pytest.approx(worst_m, rel=0.06)


def test_validation_observed_order_from_the_errors_of_the_run(validation_run):
    result, _ = validation_run
    text = _answer(result, "What order does the second-order scheme reach?")
    runs = result["numbers"]["grid_order2"]["runs"]
    ours = np.log(runs[-2]["ours_max_error"] / runs[-1]["ours_max_error"]) / np.log(
        runs[-2]["h"] / runs[-1]["h"])
    theirs = np.log(runs[-2]["eikonalfm_max_error"] / runs[-1]["eikonalfm_max_error"]) / np.log(
        runs[-2]["h"] / runs[-1]["h"])
    assert _number_after(text, "(observed order") == pytest.approx(ours, abs=0.006)
    assert _number_after(text, "order-2 scheme goes from") == pytest.approx(
        runs[0]["eikonalfm_max_error"], rel=6e-3)
    assert float(re.findall(r"observed order " + NUMBER, text)[1]) == pytest.approx(theirs,
                                                                                  abs=0.006)


def test_validation_exact_claims_recomputed_with_tvb_gdist(validation_run):
    import gdist

    import fmm

    result, meshes = validation_run
    text = _answer(result, "Does our exact solver equal tvb-gdist?")
    claimed = _number_after(text, "differs from tvb-gdist by at most")
    worst = re.search(r"largest on (\w+)\)", text).group(1)
    fmm_worst = re.search(r"mean relative error on (\w+) is", text).group(1)
    diffs, fmm_errors = {}, {}
    for name, entry in result["numbers"]["mesh_geodesics"].items():
        m = meshes[name]
        marcher = fmm.MeshMarcher(m.v, m.f)
        v, f = np.ascontiguousarray(m.v, float), np.ascontiguousarray(m.f, np.int32)
        d, e = [], []
        for s in entry["sources"]:
            ref = gdist.compute_gdist(v, f, source_indices=np.array([s], np.int32))
            exact = marcher.distance(s, method="exact")
            away = ref > 0
            d.append(np.max(np.abs(exact[away] - ref[away]) / ref[away]))
            e.append(np.mean(np.abs(marcher.distance(s)[away] - exact[away]) / exact[away]))
        diffs[name], fmm_errors[name] = max(d), float(np.mean(e))
    assert worst == max(diffs, key=diffs.get)
    # two significant digits, and rounding-level values may differ in their last bits
    assert claimed == pytest.approx(diffs[worst], rel=0.06, abs=1e-15)
    assert claimed < 1e-9  # the claim of equality itself
    assert _number_after(text, f"mean relative error on {fmm_worst} is") / 100 == pytest.approx(
        fmm_errors[fmm_worst], abs=5e-5)
