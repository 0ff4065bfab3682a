"""Every ``--mesh`` command on a point cloud (each file format) and on a non-manifold mesh (a fin).

The cloud is a Fibonacci sampling of the unit sphere (600 points, spacing about 0.15), whose
analytic spectrum is ``l (l + 1)`` with multiplicity ``2 l + 1`` and whose geodesics are
``arccos(p · q)``; the fin is an icosphere with one more triangle on one of its edges (three faces
on that edge).
"""

import json
import warnings

import meshio
import numpy as np
import pytest

import meshgeo
from eikgeo import cli
from eikgeo.parts import classify, fps, mds, retrieve, scale_invariance
from eikgeo.parts import spectral as spectral_part
from eikgeo.parts.shared.mesh_plotting import (
    LAPLACIANS,
    is_point_cloud_file,
    read_user_mesh,
)
from eikgeo.runtime.io import InputError

N_POINTS = 600
CLOUD = LAPLACIANS["point_cloud"]
ROBUST = LAPLACIANS["robust"]


def fibonacci_sphere(n):
    i = np.arange(n) + 0.5
    polar, azimuth = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    return np.c_[np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)]


def write_formats(folder, p, stem="sphere"):
    """The cloud ``p`` in each format a user may have: ``{format: path}``."""
    paths = {"npy": folder / f"{stem}_npy.npy", "xyz": folder / f"{stem}_xyz.xyz",
             "pts": folder / f"{stem}_pts.pts", "ply": folder / f"{stem}_ply.ply",
             "ply_ascii": folder / f"{stem}_plya.ply"}
    np.save(paths["npy"], p)
    paths["xyz"].write_text("//X Y Z Nx Ny Nz\n" + "".join(
        " ".join(f"{x:.17g}" for x in row) + "\n" for row in np.c_[p, p]))
    paths["pts"].write_text(f"{len(p)}\n" + "".join(f"{x:.17g} {y:.17g} {z:.17g} 0 10 20 30\n"
                                                    for x, y, z in p))
    meshio.write_points_cells(str(paths["ply"]), p, [], binary=True)
    meshio.write_points_cells(str(paths["ply_ascii"]), p, [], binary=False)
    return paths


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clouds")
    p = fibonacci_sphere(N_POINTS)
    paths = write_formats(folder, p)
    v, f = meshgeo.icosphere(2)
    a, b = f[0, 0], f[0, 1]
    fin_v = np.vstack([v, 0.7 * (v[a] + v[b])])  # a flap standing out of the sphere
    fin_f = np.vstack([f, [a, b, len(v)]])
    assert len(meshgeo.non_manifold_edges(fin_f)) == 1
    meshgeo.write_mesh(folder / "fin.ply", fin_v, fin_f)
    return {"folder": folder, "points": p, "paths": paths, "cloud": paths["npy"],
            "fin": folder / "fin.ply"}


# ------------------------------------------------------------------------------- reading
def test_every_format_reads_as_the_same_cloud(data):
    for name, path in data["paths"].items():
        assert is_point_cloud_file(path), name
        m = read_user_mesh(path, clouds=True)
        assert m.is_cloud and m.f.shape == (0, 3) and m.laplacian == "point_cloud", name
        assert np.allclose(m.v, data["points"], rtol=0, atol=1e-12), name
    assert not is_point_cloud_file(data["fin"])


def test_a_cloud_where_a_mesh_is_needed_says_why(data):
    with pytest.raises(InputError, match=r"--mesh .*sphere_npy\.npy: a point cloud, which this "
                                         "command cannot take: it needs a triangle mesh"):
        read_user_mesh(data["cloud"])


def test_a_bad_cloud_names_the_file_for_the_command(data, tmp_path):
    bad = tmp_path / "bad.xyz"
    bad.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 nan\n")
    with pytest.raises(InputError, match=r"--mesh unusable: .*bad\.xyz: expected finite "
                                         r"coordinates; found 1 points with NaN or inf "
                                         r"\(lines 4\)"):
        read_user_mesh(bad, clouds=True)
    few = tmp_path / "few.npy"
    np.save(few, data["points"][:20])
    with pytest.raises(InputError, match=r"few\.npy: expected more than 30 points"):
        read_user_mesh(few, clouds=True)


def test_non_manifold_mesh_kept_with_one_warning_or_cut(data):
    with pytest.warns(meshgeo.MeshWarning, match=r"fin\.ply: 1 non-manifold edge kept: served so"):
        m = read_user_mesh(data["fin"], non_manifold="served so")
    assert m.non_manifold == 1 and m.laplacian == "robust" and len(m.f) == 321
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # cut silently, as before, when no reason is given
        cut = read_user_mesh(data["fin"])
    assert cut.non_manifold == 0 and len(meshgeo.non_manifold_edges(cut.f)) == 0


def test_non_manifold_edges_kept_are_counted_after_cleaning(data, tmp_path):
    # five faces repeated: cleaning removes them, and the kept edge is counted on what is left
    v, f = meshgeo.read_mesh(data["fin"])
    doubled = tmp_path / "doubled.ply"
    meshgeo.write_mesh(doubled, v, np.vstack([f, f[:5]]))
    with pytest.warns(meshgeo.MeshWarning, match=r"doubled\.ply: 1 non-manifold edge kept"):
        m = read_user_mesh(doubled, non_manifold="served so")
    assert m.non_manifold == 1 and len(m.f) == len(f) and m.cleaning["duplicated_faces"] == 5


# ------------------------------------------------------------------------------- commands
def test_fps_on_a_cloud_and_a_fin(data, tmp_path):
    with pytest.warns(meshgeo.MeshWarning, match="1 non-manifold edge kept: sampled as it is"):
        r = fps.run(tmp_path, mesh=[data["cloud"], data["fin"]], n=[10, 40, 100], progress=False)
    x = r["numbers"]
    cloud, fin = x["sphere_npy"], x["fin"]
    assert cloud["laplacian"] == CLOUD and "point cloud" in cloud["geodesics"]
    assert fin["laplacian"] == ROBUST and fin["geodesics"] == "fast marching on the mesh"
    for y in (cloud, fin):
        radii = [y["covering_radius"][str(n)] for n in (10, 40, 100)]
        assert radii[0] > radii[1] > radii[2] > 0
    # the sphere's area from the point-cloud Laplacian's mass, 4π to the sampling
    assert abs(cloud["area"] / (4 * np.pi) - 1) < 0.01
    # a covering of the unit sphere: no point farther than the covering radius; 100 geodesic
    # discs of radius r cover 4π only if 100 · π r² ≥ 4π (r ≥ 0.2)
    assert 0.2 <= cloud["covering_radius"]["100"] < 0.4
    assert (tmp_path / "fps" / "sphere_npy_fps.txt").is_file()
    assert all((tmp_path / f["file"]).is_file() for f in r["figures"])


def test_mds_on_a_cloud(data, tmp_path):
    cache = tmp_path / "cache"
    r = mds.run(tmp_path, mesh=[data["cloud"]], progress=False, quick=True, cache_dir=cache)
    x = r["numbers"]["sphere_npy"]
    assert "point cloud" in x["geodesics"]
    p = data["points"]
    exact = np.arccos(np.clip(p @ p.T, -1, 1))
    D = mds.cloud_geodesics(read_user_mesh(data["cloud"], clouds=True), cache, 1)[1]  # cached
    geodesic_error = float(np.linalg.norm(D - exact) / np.linalg.norm(exact))
    assert geodesic_error < 0.03
    # the sphere's own points embed D with a stress of the geodesic error (radius max D / π, off
    # 1 by its relative error): the fitted sphere does at least as well, up to that radius error
    assert abs(x["max_geodesic"] / np.pi - 1) < 0.03
    assert np.isfinite(x["spherical_relative_stress"])
    assert x["spherical_relative_stress"] <= geodesic_error + abs(x["max_geodesic"] / np.pi - 1)
    form = tmp_path / "mds" / "sphere_npy_mds_spherical.ply"
    assert meshgeo.read_point_cloud(form).shape == (N_POINTS, 3)  # a cloud's form is a cloud


def test_mds_on_a_fin(data, tmp_path):
    with pytest.warns(meshgeo.MeshWarning, match="1 non-manifold edge kept: geodesics"):
        r = mds.run(tmp_path, mesh=[data["fin"]], progress=False, quick=True)
    x = r["numbers"]["fin"]
    assert x["non_manifold_edges_kept"] == 1 and x["geodesics"] == "fast marching on the mesh"
    assert np.isfinite(x["spherical_relative_stress"]) and x["spherical_relative_stress"] < 0.1


def test_spectral_on_a_cloud_and_a_fin(data, tmp_path):
    with pytest.warns(meshgeo.MeshWarning, match="kept: spectra from the robust Laplacian"):
        r = spectral_part.run(tmp_path, mesh=[data["paths"]["xyz"], data["fin"]], k=[5, 20],
                              progress=False)
    x = r["numbers"]
    assert x["laplacians"] == {"sphere_xyz": CLOUD, "fin": ROBUST}
    for name in ("sphere_xyz", "fin"):
        evals = np.array(x[name]["eigenvalues"])
        assert evals[0] == pytest.approx(0.0, abs=1e-9)
        # the unit sphere's l (l + 1), 2 l + 1 times: 0; 2, 2, 2; 6 five times
        assert np.allclose(evals[1:4], 2.0, rtol=0.03), evals
        assert np.allclose(evals[4:9], 6.0, rtol=0.05), evals
        assert evals[9] > 1.5 * evals[8]
        # a smooth function is approximated far better than a delta by 20 eigenfunctions
        assert x[name]["relative_error"]["distance"]["k20"] < 0.05
    csv = (tmp_path / "spectral" / "sphere_xyz_spectrum.csv").read_text().splitlines()
    assert csv[0] == "index,eigenvalue,laplacian" and csv[1].endswith(CLOUD)
    saved = np.load(tmp_path / "spectral" / "fin_spectrum.npz")
    assert str(saved["laplacian"]) == ROBUST and saved["evecs"].shape == (163, 20)
    assert CLOUD in r["figures"][0]["caption"] and (tmp_path / r["figures"][0]["file"]).is_file()


def test_mds_refuses_a_cloud_in_two_pieces(tmp_path):
    p = fibonacci_sphere(200)
    np.save(tmp_path / "two.npy", np.vstack([p, p + [5.0, 0.0, 0.0]]))
    with pytest.raises(InputError, match=r"two: the point cloud's local triangulations fall apart "
                                         r"\(200 of 400 points unreachable from point 0\)"):
        mds.run(tmp_path, mesh=[tmp_path / "two.npy"], progress=False, quick=True)


def test_spectral_refuses_a_cloud_in_two_pieces_and_fps_seeds_both(tmp_path):
    p = fibonacci_sphere(200)
    np.save(tmp_path / "two.npy", np.vstack([p, p + [5.0, 0.0, 0.0]]))
    with pytest.raises(InputError, match=r"two\.npy: a point cloud whose local triangulations "
                                         r"fall into 2 pieces \(200 points from point 0, 200 "
                                         r"points from point 200\); its Laplacian has 2 zero"):
        spectral_part.run(tmp_path / "s", mesh=[tmp_path / "two.npy"], progress=False)
    # farthest points seed the unreached piece next (at infinite distance), then cover both
    result = fps.run(tmp_path / "f", mesh=[tmp_path / "two.npy"], n=[10], progress=False)
    samples = np.loadtxt(tmp_path / "f" / "fps" / "two_fps.txt", dtype=int)
    assert {0, 1} == set((samples[:10] >= 200).astype(int))
    assert np.isfinite(result["numbers"]["two"]["covering_radius"]["10"])


def test_spectral_k_beyond_the_points(data, tmp_path):
    with pytest.raises(InputError, match=f"--k 700 needs more than 700 points; the smallest input "
                                         f"has {N_POINTS}"):
        spectral_part.run(tmp_path, mesh=[data["cloud"]], k=[10, 700], progress=False)


def test_spectral_refuses_pair_and_cls_on_a_cloud(data, tmp_path):
    with pytest.raises(InputError, match="--pair compares .* sphere_npy, sphere_pts are point "
                                         "clouds or non-manifold meshes"):
        spectral_part.run(tmp_path, mesh=[data["cloud"], data["paths"]["pts"]],
                          pair=[("sphere_npy", "sphere_pts")], progress=False)
    with pytest.raises(InputError, match="--cls uniform chooses a Laplacian of a manifold mesh"):
        spectral_part.run(tmp_path, mesh=[data["cloud"]], cls="uniform", progress=False)


def test_scale_invariance_on_two_scaled_clouds(data, tmp_path):
    big = tmp_path / "big.npy"
    np.save(big, 3.0 * data["points"])
    r = scale_invariance.run(tmp_path / "out", mesh=[data["paths"]["ply"], big], progress=False)
    x = r["numbers"]
    assert x["sphere_ply"]["laplacian"] == CLOUD and x["big"]["kind"] == "cloud"
    # |K| g does not change with the scale; the regular eigenvalues fall by 3² = 9
    assert x["scale_invariant_eigenvalue_relative_difference_mean"] < 1e-8
    ratio = np.array(x["sphere_ply"]["regular_eigenvalues"][1:]) / np.array(
        x["big"]["regular_eigenvalues"][1:])
    assert np.allclose(ratio, 9.0, rtol=1e-8)
    # the angle defects of the local fans sum to 4π (Gauss-Bonnet): the mass is a curvature
    assert x["sphere_ply"]["scale_invariant_total_mass"] == pytest.approx(4 * np.pi, rel=1e-3)


def test_scale_invariance_cuts_a_fin_and_says_why(data, tmp_path):
    with pytest.warns(meshgeo.MeshWarning, match="1 non-manifold edge cut to two faces each: "
                                                 "the scale-invariant metric's angle defects"):
        scale_invariance.select_meshes([data["fin"], data["cloud"]])


def test_classify_a_folder_of_clouds(data, tmp_path):
    folder = tmp_path / "meshes"
    folder.mkdir()
    rows = ["file,label"]
    for c, stretch in enumerate(([1.0, 1.0, 1.0], [1.6, 1.0, 0.7])):
        for j in range(2):
            np.save(folder / f"s{c}{j}.npy", fibonacci_sphere(300) * stretch * (1 + 0.02 * j))
            rows.append(f"s{c}{j}.npy,{c}")
    (folder / "labels.csv").write_text("\n".join(rows) + "\n")
    r = classify.run(tmp_path / "out", meshes=folder, labels=folder / "labels.csv",
                     progress=False, n_jobs=1, quick=True, k=[5, 10])
    x = r["numbers"]
    assert x["laplacian"] == {f"s{c}{j}": CLOUD for c in range(2) for j in range(2)}
    assert x["accuracy"]["ShapeDNA k=10"]["subject"] == 1.0
    assert all((tmp_path / "out" / f["file"]).is_file() for f in r["figures"])


def test_retrieve_a_gallery_of_clouds_and_a_fin(data, tmp_path):
    gallery = tmp_path / "gallery"
    gallery.mkdir()
    for name in ("npy", "xyz", "ply"):
        path = data["paths"][name]
        (gallery / path.name).write_bytes(path.read_bytes())
    (gallery / "fin.ply").write_bytes(data["fin"].read_bytes())
    r = retrieve.run(tmp_path / "out", gallery=gallery, k=8, n_jobs=1, progress=False)
    assert r["failures"] == []
    written = json.loads((tmp_path / "out" / "retrieval.json").read_text())
    assert written["laplacians"] == {"fin.ply": ROBUST, "sphere_npy.npy": CLOUD,
                                     "sphere_ply.ply": CLOUD, "sphere_xyz.xyz": CLOUD}
    # the same cloud in two formats is its own nearest neighbour at distance 0
    query = next(q for q in written["queries"] if q["file"] == "sphere_npy.npy")
    assert query["ranking"][0]["file"].startswith("sphere_")
    assert query["ranking"][0]["distance"] == pytest.approx(0.0, abs=1e-9)


def test_the_command_prints_the_laplacian(data, tmp_path, capsys):
    status = cli.main(["fps", "--mesh", str(data["paths"]["pts"]), "--n", "10,20", "--out",
                       str(tmp_path), "--no-progress", "--no-cache"])
    assert status == 0
    out = capsys.readouterr().out
    assert f"fps: sphere_pts: {CLOUD}; geodesics by fast marching on the point cloud" in out


def test_scale_invariance_refuses_a_cloud_without_curvature(data, monkeypatch):
    monkeypatch.setattr(scale_invariance, "cloud_defects", lambda p: np.zeros(len(p)))
    m = read_user_mesh(data["cloud"], clouds=True)
    with pytest.raises(InputError, match="every angle defect of the point cloud is 0"):
        scale_invariance.cloud_spectra(m)
