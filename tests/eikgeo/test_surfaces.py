"""The surfaces section (`eikgeo.parts.surfaces`): its helpers on hand-made inputs, and every claim
of its answers recomputed from the saved outputs of a quick run with an independent oracle
(robust-laplacian, potpourri3d, tvb-gdist, libigl, a dense all-pairs shortest path), and the
plain sentences when a reference is missing."""

import importlib.util
import os
import re

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as sla

import meshgeo
from eikgeo.parts import surfaces
from eikgeo.parts.texts import surfaces as text
from eikgeo.report.answers import refill

HAVE = {name: importlib.util.find_spec(name) is not None
        for name in ("robust_laplacian", "potpourri3d", "gdist", "igl")}
# a missing reference skips here, and fails in CI (``CI`` set), as require_oracle does
needs = {name: pytest.mark.skipif(not ok and not os.environ.get("CI"),
                                  reason=f"{name} is not installed")
         for name, ok in HAVE.items()}


# --------------------------------------------------------------------------- helpers
def test_fins_make_exactly_their_edges_non_manifold_with_a_flat_apex():
    v, f = meshgeo.icosphere(2)
    vf, ff, pick = surfaces.with_fins(v, f, 7)
    assert len(vf) == len(v) + 7 and np.array_equal(vf[:len(v)], v)
    assert np.array_equal(ff[:len(f)], f)
    # edge -> face count, counted by hand
    counts = {}
    for face in ff:
        for a, b in ((0, 1), (1, 2), (2, 0)):
            key = tuple(sorted((int(face[a]), int(face[b]))))
            counts[key] = counts.get(key, 0) + 1
    assert sorted(k for k, c in counts.items() if c == 3) == sorted(map(tuple, pick.tolist()))
    a, b, apex = vf[ff[len(f):, 0]], vf[ff[len(f):, 1]], vf[ff[len(f):, 2]]
    cos = np.einsum("ij,ij->i", a - apex, b - apex) / (
        np.linalg.norm(a - apex, axis=1) * np.linalg.norm(b - apex, axis=1))
    expected = 2 * np.degrees(np.arctan(1 / (2 * surfaces.FIN_HEIGHT)))
    assert np.allclose(np.degrees(np.arccos(cos)), expected)  # ≈ 169°


def test_positive_off_diagonals_ignore_the_diagonal():
    L = sp.csr_matrix(np.array([[5.0, -1.0, 0.5], [-1.0, 3.0, -2.0], [0.5, -2.0, 9.0]]))
    assert surfaces.positive_off_diagonals(L) == (2, 0.5)
    L[0, 2] = L[2, 0] = 1e-15  # rounding, against the largest entry 2
    assert surfaces.positive_off_diagonals(L) == (0, 1e-15)
    assert surfaces.positive_off_diagonals(sp.identity(3)) == (0, 0.0)


def test_relative_errors_leave_out_the_source():
    e = surfaces.relative_errors([0.0, 1.1, np.inf], [0.0, 1.0, 2.0])
    assert np.isnan(e[0]) and e[1] == pytest.approx(0.1) and e[2] == np.inf


def test_bridge_count_finds_a_shortcut_across_a_gap():
    # a long strip of squares: the triangle joining its two ends bridges a gap
    n = 10
    v = np.array([[x, y, 0.0] for x in range(n) for y in (0, 1)], dtype=float)
    f = np.array([[2 * i, 2 * i + 2, 2 * i + 1] for i in range(n - 1)]
                 + [[2 * i + 1, 2 * i + 2, 2 * i + 3] for i in range(n - 1)])
    bent = v.copy()
    bent[:, 0] = np.where(v[:, 0] > 4, 9 - v[:, 0], v[:, 0])  # folded back on itself
    bent[:, 2] = np.where(v[:, 0] > 4, 0.5, 0.0)
    fan = np.array([[0, 1, 19], [0, 2, 1]])  # 19 lies right above 1, 9 squares away on the mesh
    bridges, edges = surfaces.bridge_count(bent, f, fan)
    assert edges == 5 and bridges == 2  # 0-19 and 1-19


def test_missing_faust_pose_is_named_before_the_run(tmp_path):
    assert surfaces.missing_inputs(faust=tmp_path) == [
        f"FAUST mesh not found: tr_reg_000 (.off or .ply) missing in {tmp_path}"]
    assert surfaces.missing_inputs() == []


# --------------------------------------------------------------------------- the claims
@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("surfaces")
    result = surfaces.run(out, quick=True, progress=False)
    saved = dict(np.load(out / surfaces.PART / surfaces.FILE))
    return result, saved, out


def _answer(result, start):
    return next(a for a in result["answers"] if a["question"].startswith(start))


def _mean_error(ours, reference):
    ok = reference > 0
    return float(np.mean(np.abs(ours[ok] - reference[ok]) / reference[ok]))


def _eigsh(L, M, k):
    return np.sort(sla.eigsh(sp.csc_matrix(L), k, sp.csc_matrix(M), sigma=-1e-3)[0])


def _rel(ours, reference):
    return np.abs(ours[1:] - reference[1:]) / reference[1:]


def test_answers_are_their_templates_filled_from_the_numbers(quick):
    result, _, _ = quick
    assert len(result["answers"]) == 3
    for a in result["answers"]:
        assert refill(a, result["numbers"]) == a["answer"]
        assert "not installed" not in a["answer"] or not all(HAVE.values())
    assert result["figures"] and result["figures"][0]["file"] == "surfaces/surfaces_cloud.png"


@needs["robust_laplacian"]
def test_cloud_spectrum_against_robust_laplacian(quick):
    import robust_laplacian

    result, saved, _ = quick
    x = result["numbers"]["cloud"]
    L, M = robust_laplacian.point_cloud_laplacian(saved["points"], n_neighbors=30)
    reference = _eigsh(L, M, x["k"])
    difference = float(_rel(saved["cloud_evals"], reference).max())
    assert difference <= 1e-8
    assert difference <= 2 * x["vs_rl_max"] + 1e-12  # the stated bound, up to eigsh's rounding
    assert float(M.sum()) == pytest.approx(x["cloud_area"], rel=1e-10)  # the stated mass
    answer = _answer(result, "Does the robust Laplacian of the cloud")["answer"]
    assert f"within {x['vs_rl_max']:.1e} (relative) of robust-laplacian" in answer


@needs["igl"]
def test_cloud_spectrum_against_the_mesh_cotangent_spectrum(quick):
    from validation.igl_oracle import igl_laplacian, igl_mass_matrix

    result, saved, _ = quick
    x = result["numbers"]["cloud"]
    v, f = saved["points"], saved["faces"]
    mesh = _eigsh(igl_laplacian(v, f), igl_mass_matrix(v, f, "barycentric"), x["k"])
    rel = _rel(saved["cloud_evals"], mesh)
    i = int(np.argmax(rel)) + 1
    answer = _answer(result, "Does the robust Laplacian of the cloud")["answer"]
    assert f"differ by {np.median(rel):.1%} (median) and at most {rel.max():.1%} (λ{i}" in answer
    sign = "above" if saved["cloud_evals"][i] > mesh[i] else "below"
    assert f"the cloud's {sign} the mesh's" in answer
    area = 0.5 * float(np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]),
                                      axis=1).sum())
    assert f"the mesh's area {area:.4g}" in answer


def test_bridges_by_all_pairs_shortest_paths(quick):
    result, saved, _ = quick
    v, f = saved["points"], saved["faces"]
    edges = np.unique(np.sort(np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
                      axis=0)
    w = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    graph = sp.coo_matrix((w, (edges[:, 0], edges[:, 1])), shape=(len(v),) * 2).tocsr()
    along = csgraph.shortest_path(graph, method="D", directed=False)  # all pairs, no limit
    fans = meshgeo.point_cloud_faces(v, 30)
    fan = np.unique(np.sort(np.vstack([fans[:, [0, 1]], fans[:, [1, 2]], fans[:, [2, 0]]]),
                            axis=1), axis=0)
    length = np.linalg.norm(v[fan[:, 0]] - v[fan[:, 1]], axis=1)
    bridges = int((along[fan[:, 0], fan[:, 1]] > 3 * length).sum())
    answer = _answer(result, "Does the robust Laplacian of the cloud")["answer"]
    assert f"{bridges} of the {len(fan)} distinct edges" in answer
    assert answer.rstrip(".").endswith(text.BRIDGES) == (bridges > 0)


@needs["gdist"]
def test_cloud_geodesics_against_tvb_gdist_and_potpourri3d(quick):
    from validation.gdist_oracle import gdist_distance

    result, saved, _ = quick
    x = result["numbers"]["cloud"]
    v, f = saved["points"], saved["faces"]
    answer = _answer(result, "How accurate")["answer"]
    errors, heat_errors = [], []
    for k, s in enumerate(saved["sources"]):
        exact = gdist_distance(v, f, [int(s)])
        errors.append(_mean_error(saved["cloud_distance"][k], exact))
        if HAVE["potpourri3d"]:
            import potpourri3d

            heat = potpourri3d.PointCloudHeatSolver(v).compute_distance(int(s))
            heat_errors.append(_mean_error(heat, exact))
    assert f"mean relative error of {np.mean(errors):.2%} on the cloud" in answer
    if HAVE["potpourri3d"]:
        ratio = np.mean(errors) / np.mean(heat_errors)
        word = "lower" if ratio < 1 else "not lower"
        assert f"PointCloudHeatSolver has {np.mean(heat_errors):.2%}" in answer
        assert (f"ours is {word} (ratio of the errors, ours over potpourri3d's: {ratio:.2f})"
                in answer)
    assert x["cloud_unreached"] == 0


@needs["robust_laplacian"]
def test_fins_against_robust_laplacian_and_libigl(quick):
    import robust_laplacian

    from validation.igl_oracle import igl_cotmatrix

    result, saved, _ = quick
    x, k = result["numbers"]["fins"], result["numbers"]["cloud"]["k"]
    vf, ff = saved["fin_vertices"], saved["fin_faces"]
    n = len(saved["points"])
    v, f = saved["points"], saved["faces"]
    answer = _answer(result, "Does the robust Laplacian serve")["answer"]
    counts = np.unique(np.sort(np.vstack([ff[:, [0, 1]], ff[:, [1, 2]], ff[:, [2, 0]]]), axis=1),
                       axis=0, return_counts=True)[1]
    assert f"make {int((counts > 2).sum())} edges non-manifold" in answer
    # libigl's cotmatrix: off-diagonals +½(cot α + cot β); ours is its negative
    for mesh, words in (((v, f), "already on the clean mesh ({} positive"),
                        ((vf, ff), "more with the fins ({})")):
        cot = sp.coo_matrix(igl_cotmatrix(*mesh))
        off = cot.data[cot.row != cot.col]
        negative = int((off < -1e-12 * np.abs(off).max()).sum())
        assert words.format(negative) in answer
    # robust-laplacian's L: its near-ties (≤ 5e-7) apart, no positive off-diagonal either
    L_ref, M_ref = robust_laplacian.mesh_laplacian(vf, ff)
    coo = sp.coo_matrix(L_ref)
    assert coo.data[coo.row != coo.col].max() <= 5e-7
    assert x["robust_positive_fins"] == 0 and "the robust Laplacian has 0" in answer
    clean = _eigsh(*robust_laplacian.mesh_laplacian(v, f), k)
    fins = _eigsh(L_ref, M_ref, k)
    assert float(_rel(fins, clean).max()) == pytest.approx(x["fins_vs_clean_robust_max"],
                                                           rel=1e-4, abs=1e-9)
    assert float(_rel(saved["fin_evals"], fins).max()) <= 2 * x["rl_eigen_max"] + 1e-12
    assert saved["fin_distance"].shape == (len(saved["sources"]), n)


@needs["gdist"]
def test_fin_mesh_geodesics_against_tvb_gdist_on_the_clean_mesh(quick):
    from validation.gdist_oracle import gdist_distance

    result, saved, _ = quick
    v, f = saved["points"], saved["faces"]
    errors = [_mean_error(d, gdist_distance(v, f, [int(s)]))
              for s, d in zip(saved["sources"], saved["fin_distance"])]
    answer = _answer(result, "Does the robust Laplacian serve")["answer"]
    assert f"{np.mean(errors):.2%} with the fins" in answer


def test_the_figure_prints_its_lettering_at_7_pt(quick):
    from eikgeo.runtime import print_size

    result, _, out = quick
    for fig in result["figures"]:
        drawn, texts = print_size.read_record(out / fig["file"])
        assert texts, fig["file"]
        assert not print_size.too_small(texts, print_size.printed_scale(drawn)), fig["file"]


# --------------------------------------------------------------------------- missing references
def test_a_missing_reference_is_said_plainly(tmp_path, monkeypatch):
    monkeypatch.setattr(surfaces, "available", lambda: dict.fromkeys(surfaces.REFERENCES, False))
    result = surfaces.run(tmp_path, quick=True, progress=False)
    text_all = " ".join(a["answer"] for a in result["answers"])
    for package, what in (("robust-laplacian", text.WHAT_RL_CLOUD),
                          ("robust-laplacian", text.WHAT_RL_MESH),
                          ("potpourri3d", text.WHAT_HEAT), ("tvb-gdist", text.WHAT_GDIST)):
        assert re.search(re.escape(package) + r" is not installed \(pip install -e \.\[\w+\]\), "
                         r"so " + re.escape(what) + " was not run", text_all), package
    labels = [r["label"] for r in result["rows"]]
    assert not any("robust-laplacian" in label or "potpourri3d" in label or "tvb-gdist" in label
                   for label in labels)
    assert "fmm.MeshMarcher on the mesh" in text_all
    for a in result["answers"]:
        assert refill(a, result["numbers"]) == a["answer"]
