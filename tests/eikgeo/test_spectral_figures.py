"""Part 6 (spectral figures): contract and the numbers the answers are written from."""

import _thread
import re
import threading
import time

import meshio
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import meshgeo
import spectral
from eikgeo.parts import spectral as spectral_figures
from eikgeo.parts.shared.mesh_plotting import aligned_for_display
from eikgeo.report.answers import refill
from eikgeo.runtime.io import InputError


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("spectral")
    return out, spectral_figures.run(out, quick=True, cache_dir=out / "cache", progress=False)


def test_result_follows_the_contract(quick_run):
    out, result = quick_run
    assert result["part"] == "spectral"
    files = {fig["file"] for fig in result["figures"]}
    assert {"spectral/eigenfunctions_half_cotangent.png", "spectral/eigenfunctions_uniform.png",
            "spectral/mean_curvature.png", "spectral/band_limited.png"} <= files
    for fig in result["figures"]:
        assert (out / fig["file"]).stat().st_size > 10_000
    assert len(result["answers"]) == 6
    # built-in meshes: the fields of the band-limited mesh, no spectrum file (it would be large)
    assert result["numbers"]["outputs"] == ["s0_p0_fields.ply"]
    for qa in result["answers"]:
        assert qa["answer"] == refill(qa, result["numbers"])
    assert [qa["item"] for qa in result["answers"]] == ["2.2", "2.3", "2.4", "2.5", "2.5", "2.5"]
    items = {fig["file"].split("/")[-1]: fig["item"] for fig in result["figures"]}
    assert items["mean_curvature.png"] == "2.4" and items["eigenfunctions_uniform.png"] == "2.3"
    assert "percentile of |H|" in next(f["caption"] for f in result["figures"]
                                       if f["file"].endswith("mean_curvature.png"))


def test_first_eigenpair_is_zero_and_constant(quick_run):
    _, result = quick_run
    for x in result["numbers"]["first_eigenpair"].values():
        assert abs(x["lambda0"]) < 1e-8 * x["lambda1"] + 1e-10
        assert x["phi0_relative_spread"] < 1e-8


def test_isometric_pairs_have_matching_eigenfunctions(quick_run):
    _, result = quick_run
    for p in result["numbers"]["pairs"].values():
        # nearly isometric poses: the eigenfunctions correspond up to sign, except inside a
        # near-degenerate pair, whose span still agrees (cosines stay well above 1/√2)
        assert all(abs(c) > 0.7 for c in p["cosine_diagonal"])
        assert max(p["eigenvalue_relative_difference"]) < 0.05


def test_band_limited_error_decreases_with_k(quick_run):
    _, result = quick_run
    (band,) = result["numbers"]["band_limited"].values()
    for errors in band["relative_error"].values():
        values = list(errors.values())
        assert all(a >= b for a, b in zip(values, values[1:]))
    # the smooth distance function is captured far better than the delta
    err = band["relative_error"]
    assert err["half_cotangent_distance"]["k50"] < 0.2 * err["half_cotangent_delta"]["k50"]


def test_distance_laplacian_is_about_one_over_r(quick_run):
    # Δr = 1/r near a point source on a smooth surface; M⁻¹L = −Δ with L = D − W
    _, result = quick_run
    (band,) = result["numbers"]["band_limited"].values()
    assert 0.5 < band["half_cotangent_minus_r_times_MinvL_distance_near_source"] < 1.5


def test_cosine_matrix_sees_sign_flips():
    rng = np.random.default_rng(1)
    mass = rng.uniform(0.5, 2.0, 30)
    phi = rng.standard_normal((30, 3))
    C = spectral_figures.cosine_matrix(phi, phi * [1.0, -1.0, 2.0], mass)
    assert np.allclose(np.diag(C), [1.0, -1.0, 1.0])


def test_mean_curvature_of_a_sphere():
    v, f = meshgeo.icosphere(3, radius=2.0)
    h = spectral_figures.signed_mean_curvature(v, f, "half_cotangent")
    assert np.allclose(h, 0.5, rtol=1e-3)  # H = 1/R, outward normals give H > 0



@pytest.fixture(scope="module")
def user_run(tmp_path_factory):
    # an ellipsoid and a rotated copy (an exact isometry, same triangulation), and a sphere
    tmp = tmp_path_factory.mktemp("spectral_user")
    v, f = meshgeo.icosphere(3)
    v = v * [1.0, 1.8, 0.7]
    R = Rotation.from_euler("zyx", [40, 70, 10], degrees=True).as_matrix()
    meshgeo.write_mesh(tmp / "egg.ply", v, f)
    meshgeo.write_mesh(tmp / "turned.off", v @ R.T + 3.0, f)
    meshgeo.write_mesh(tmp / "ball.ply", *meshgeo.icosphere(2))
    out = tmp / "out"
    with pytest.MonkeyPatch.context() as patch:  # numbers and files only: skip drawing
        patch.setattr(spectral_figures, "_figures", lambda *args, **kwargs: [])
        result = spectral_figures.run(out,
                                      mesh=[tmp / "egg.ply", tmp / "turned.off", tmp / "ball.ply"],
                                      pair=[("egg", "turned")], k=[5, 20, 60], progress=False)
    return tmp, out, result


def test_user_meshes_and_pair(user_run):
    _, _, result = user_run
    x = result["numbers"]
    assert x["meshes"] == ["egg", "turned", "ball"] and x["pairs_shown"] == [["egg", "turned"]]
    p = x["pairs"]["egg-turned_half_cotangent"]
    assert all(abs(c) > 0.99 for c in p["cosine_diagonal"])  # an isometry: the same functions
    for qa in result["answers"]:
        assert qa["answer"] == refill(qa, x)
    assert set(x["outputs"]) == {f"{n}_{kind}" for n in ("egg", "turned", "ball")
                                 for kind in ("spectrum.npz", "fields.ply")}


def test_spectrum_file_solves_the_eigenproblem(user_run):
    tmp, out, _ = user_run
    v, f = meshgeo.read_mesh(tmp / "egg.ply")
    data = np.load(out / "spectral" / "egg_spectrum.npz")
    evals, evecs = data["evals"], data["evecs"]
    assert evals.shape == (60,) and evecs.shape == (len(v), 60)
    assert list(data["cls"]) == ["half_cotangent",
                                 "uniform"] and data["evecs_uniform"].shape == evecs.shape
    L = spectral.laplacian(v, f, "half_cotangent")
    M = spectral.barycenter_vertex_mass_matrix(v, f)
    residual = np.abs(L @ evecs - (M @ evecs) * evals).max() / (evals.max() * M.diagonal().max())
    assert residual < 1e-8
    assert np.allclose(evecs.T @ (M @ evecs), np.eye(60), atol=1e-8)  # M-orthonormal


def test_fields_ply_round_trips_through_meshio(user_run):
    tmp, out, _ = user_run
    back = meshio.read(out / "spectral" / "egg_fields.ply")
    v, f = meshgeo.read_mesh(tmp / "egg.ply")
    assert np.allclose(back.points, v) and np.array_equal(back.cells_dict["triangle"], f)
    assert {"phi0", "phi1", "phi2", "phi3", "phi4", "mean_curvature",
            "geodesic_distance"} <= set(back.point_data)
    evecs = np.load(out / "spectral" / "egg_spectrum.npz")["evecs"]
    assert np.allclose(back.point_data["phi3"], evecs[:, 3])
    d = back.point_data["geodesic_distance"]
    assert d.min() == 0.0 and np.isfinite(d).all()
    assert np.allclose(back.point_data["mean_curvature"],
                       spectral_figures.signed_mean_curvature(v, f, "half_cotangent"))


def test_one_laplacian_only(tmp_path):
    meshgeo.write_mesh(tmp_path / "ball.ply", *meshgeo.icosphere(2))
    result = spectral_figures.run(tmp_path / "out", mesh=[tmp_path / "ball.ply"], k=[5, 10],
                                  cls="uniform", progress=False)
    assert {f["file"] for f in result["figures"]} == {
        "spectral/mean_curvature.png", "spectral/band_limited.png",
        "spectral/band_limited_error.png"}
    assert result["numbers"]["laplacians"] == ["uniform"]
    assert "Only the uniform Laplacian" in result["answers"][5]["answer"]
    assert "No isometric pair" in result["answers"][1]["answer"]
    assert list(np.load(tmp_path / "out" / "spectral" / "ball_spectrum.npz")["cls"]) == ["uniform"]


def test_pair_errors(tmp_path):
    meshgeo.write_mesh(tmp_path / "a.ply", *meshgeo.icosphere(1))
    meshgeo.write_mesh(tmp_path / "b.ply", *meshgeo.icosphere(2))
    meshes = [tmp_path / "a.ply", tmp_path / "b.ply"]
    with pytest.raises(ValueError,
                       match=r"--pair a,c: c is not the name of a --mesh \(names: a, b\)"):
        spectral_figures.run(tmp_path / "out", mesh=meshes, pair=[("a", "c")], progress=False)
    with pytest.raises(ValueError, match="the meshes have 42 and 162 vertices"):
        spectral_figures.run(tmp_path / "out", mesh=meshes, pair=[("a", "b")], progress=False)
    with pytest.raises(ValueError, match="--pair names --mesh inputs"):
        spectral_figures.run(tmp_path / "out", pair=[("a", "b")], progress=False)
    with pytest.raises(ValueError, match="--k 100 needs more than 100 vertices"):
        spectral_figures.run(tmp_path / "out", mesh=meshes, k=[5, 100], progress=False)
    with pytest.raises(ValueError, match="--cls must be"):
        spectral_figures.run(tmp_path / "out", mesh=meshes, cls="cotan", progress=False)


def test_missing_faust_meshes_are_all_named(tmp_path):
    meshgeo.write_mesh(tmp_path / "tr_reg_000.off", *meshgeo.icosphere(1))
    with pytest.raises(InputError,
                       match=re.escape("tr_reg_001, tr_reg_037, tr_reg_050, tr_reg_058, "
                                                   "tr_reg_081 (.off or .ply) missing")):
        spectral_figures.run(tmp_path / "out", faust=tmp_path, progress=False)


def test_pair_names_option():
    assert spectral_figures.name_pair("a, b") == ("a", "b")
    for bad in ("a", "a,a", "a,b,c", ",b"):
        with pytest.raises(Exception, match="two different mesh names"):
            spectral_figures.name_pair(bad)


def test_display_alignment_undoes_a_rotation(rng):
    v, _ = meshgeo.icosphere(1)
    v = v * [1.0, 2.0, 3.0]
    R = Rotation.from_euler("xyz", [20, -50, 130], degrees=True).as_matrix()
    assert np.allclose(aligned_for_display(v @ R.T + 5.0, v), v, atol=1e-12)


def test_meshes_over_15000_faces_are_drawn_from_a_clustered_copy(monkeypatch):
    """The 655k-vertex icosphere's 18 panels of 1.31 M faces took minutes and passed 6 GB."""
    from eikgeo.parts import spectral as part
    from eikgeo.parts.fps import DISPLAY_FACES
    from meshgeo import icosphere

    drawn = []
    monkeypatch.setattr(part, "plot_mesh", lambda ax, v, f, values=None, **style: drawn.append(
        (len(v), len(f), None if values is None else len(values))))
    big_v, big_f = icosphere(6)  # 81 920 faces
    part._plot(None, part.display_copy(big_v, big_f), big_v[:, 0], cmap="viridis")
    small_v, small_f = icosphere(4)  # 5 120 faces: drawn as it is (FAUST has 13 776)
    part._plot(None, part.display_copy(small_v, small_f), small_v[:, 0], cmap="viridis")
    (nv, nf, nvalues), small = drawn
    assert nf <= 1.5 * DISPLAY_FACES and nvalues == nv < len(big_v)
    assert small == (len(small_v), len(small_f), len(small_v))


def test_one_display_copy_a_mesh_and_figure_not_one_a_panel(tmp_path, monkeypatch):
    # the copy of a 1.31M-face mesh costs about 1 s: made for each of 14 panels it was 15 s
    meshgeo.write_mesh(tmp_path / "ball.ply", *meshgeo.icosphere(2))
    copies, panels = [], []
    display_copy, plot_mesh = spectral_figures.display_copy, spectral_figures.plot_mesh
    monkeypatch.setattr(spectral_figures, "display_copy",
                        lambda v, f: copies.append(len(v)) or display_copy(v, f))
    monkeypatch.setattr(spectral_figures, "plot_mesh",
                        lambda *a, **k: panels.append(1) or plot_mesh(*a, **k))
    spectral_figures.run(tmp_path / "out", mesh=[tmp_path / "ball.ply"], k=[5, 10],
                         progress=False, cache_dir=None)
    assert len(panels) >= 10 and 1 <= len(copies) <= 3  # eigenfunctions, curvature, bands


def test_each_mesh_curvature_is_computed_once(tmp_path, monkeypatch):
    # the curvature maps, the numbers and the fields file share one curvature per Laplacian
    # (the fields file computed the cotangent one again: 1.8 s at 655k vertices)
    meshgeo.write_mesh(tmp_path / "ball.ply", *meshgeo.icosphere(2))
    calls = []
    curvature = spectral_figures.signed_mean_curvature
    monkeypatch.setattr(spectral_figures, "signed_mean_curvature",
                        lambda v, f, cls: calls.append(cls) or curvature(v, f, cls))
    spectral_figures.run(tmp_path / "out", mesh=[tmp_path / "ball.ply"], k=[5, 10],
                         progress=False, cache_dir=None)
    assert sorted(calls) == ["half_cotangent", "uniform"]
    back = meshio.read(tmp_path / "out" / "spectral" / "ball_fields.ply")
    v, f = meshgeo.read_mesh(tmp_path / "ball.ply")
    assert np.allclose(back.point_data["mean_curvature"], curvature(v, f, "half_cotangent"))


def test_two_laplacians_are_solved_side_by_side(monkeypatch):
    # one slice (k < ~90) runs on one thread whatever n_jobs: the two spectra of --cls both run
    # at once, n_jobs // 2 threads each; the barrier is broken (an error) if they run in turn
    v, f = meshgeo.icosphere(2)
    barrier, jobs = threading.Barrier(2, timeout=20), []
    spectrum = spectral_figures._mesh_cache.spectrum

    def meeting(v, f, k, cls, cache_dir, n_jobs):
        jobs.append(n_jobs)
        barrier.wait()
        return spectrum(v, f, k, cls, cache_dir, n_jobs=n_jobs)

    monkeypatch.setattr(spectral_figures._mesh_cache, "spectrum", meeting)
    both = spectral_figures.class_spectra(v, f, 10, spectral_figures.CLASSES, None, 4)
    assert jobs == [2, 2]
    monkeypatch.setattr(spectral_figures._mesh_cache, "spectrum", spectrum)
    for cls in spectral_figures.CLASSES:  # the same bits as one after the other on one thread
        alone = spectral_figures.class_spectra(v, f, 10, (cls,), None, 1)[cls][0]
        assert all(np.array_equal(a, b) for a, b in zip(both[cls][0], alone))


def test_ctrl_c_stops_the_calls_running_side_by_side():
    # Ctrl-C reaches the main thread only; side_by_side passes it on to its threads (a spectrum
    # stops at its next factorization or block step, as it does in the main thread)
    steps = [0, 0]

    def busy(i):
        def call():
            for _ in range(2000):  # 20 s at most, should the interrupt not arrive
                steps[i] += 1
                time.sleep(0.01)
            return i
        return call

    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        spectral_figures.side_by_side([busy(0), busy(1)])
    assert time.perf_counter() - started < 5.0
    assert not [t for t in threading.enumerate() if t.name == "eikgeo-spectrum" and t.is_alive()]
    assert 0 < steps[0] < 2000 and 0 < steps[1] < 2000


def test_side_by_side_returns_in_order_and_raises_a_call_error():
    assert spectral_figures.side_by_side([lambda: 1, lambda: 2]) == [1, 2]

    def bad():
        raise ValueError("no spectrum")

    with pytest.raises(ValueError, match="no spectrum"):
        spectral_figures.side_by_side([lambda: 1, bad])
