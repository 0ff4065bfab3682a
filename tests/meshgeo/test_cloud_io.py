"""meshgeo.read_point_cloud: each format as CloudCompare and Open3D users write it; refusals."""

import meshio
import numpy as np
import pytest

import meshgeo
from meshgeo.cloud_io import ply_face_count


@pytest.fixture(scope="module")
def points():
    rng = np.random.default_rng(7)
    p = rng.standard_normal((40, 3))
    return p / np.linalg.norm(p, axis=1)[:, None]


def _text(path, body):
    path.write_text(body)
    return path


def test_xyz_with_header_comments_and_extra_columns(tmp_path, points):
    normals = -points
    body = "//X Y Z Nx Ny Nz\n# scanner export\n\n" + "".join(
        " ".join(f"{x:.17g}" for x in row) + "\n" for row in np.c_[points, normals])
    assert np.array_equal(meshgeo.read_point_cloud(_text(tmp_path / "a.xyz", body)), points)


def test_pts_count_line_intensity_colours_and_separators(tmp_path, points):
    body = f"{len(points)}\n" + "".join(f"{x:.17g},{y:.17g};{z:.17g}\t-1200 255 128 0\n"
                                        for x, y, z in points)
    got = meshgeo.read_point_cloud(_text(tmp_path / "a.pts", body))
    assert np.array_equal(got, points)


@pytest.mark.parametrize("binary", [True, False])
def test_ply_vertices_only(tmp_path, points, binary):
    path = tmp_path / "a.ply"
    meshio.write_points_cells(str(path), points, [], point_data={"nx": points[:, 0]},
                              binary=binary)
    assert ply_face_count(path) == 0
    assert np.allclose(meshgeo.read_point_cloud(path), points, rtol=0, atol=1e-15 if binary
                       else 1e-12)


def test_float32_big_endian_ply_with_other_properties_first(tmp_path, points):
    path = tmp_path / "b.ply"
    header = ("ply\nformat binary_big_endian 1.0\nelement vertex 40\nproperty uchar red\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n")
    rows = np.zeros(40, dtype=[("r", "u1"), ("x", ">f4"), ("y", ">f4"), ("z", ">f4")])
    rows["x"], rows["y"], rows["z"] = points.T
    path.write_bytes(header.encode() + rows.tobytes())
    assert np.allclose(meshgeo.read_point_cloud(path), points, atol=1e-7)


def test_npy_float_and_integer(tmp_path, points):
    np.save(tmp_path / "a.npy", points)
    assert np.array_equal(meshgeo.read_point_cloud(tmp_path / "a.npy"), points)
    grid = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1]], dtype=np.int32)
    np.save(tmp_path / "b.npy", grid)
    assert meshgeo.read_point_cloud(tmp_path / "b.npy").dtype == np.float64


# ---------------------------------------------------------------------------- refusals
def test_nan_rows_located_by_line(tmp_path, points):
    rows = [" ".join(map(str, r)) for r in points]
    rows[3] = "0.1 nan 0.2"
    rows[9] = "inf 0 0"
    path = _text(tmp_path / "a.xyz", "x y z\n" + "\n".join(rows) + "\n")
    with pytest.raises(meshgeo.PointCloudFileError,
                       match=r"a\.xyz: expected finite coordinates; found 2 points with NaN or inf "
                             r"\(lines 5, 11\)"):
        meshgeo.read_point_cloud(path)


def test_nan_rows_located_by_row_in_npy(tmp_path, points):
    p = points.copy()
    p[7, 2] = np.nan
    np.save(tmp_path / "a.npy", p)
    with pytest.raises(meshgeo.PointCloudFileError, match=r"found 1 points with NaN.*rows 7\)"):
        meshgeo.read_point_cloud(tmp_path / "a.npy")


def test_duplicate_points_named(tmp_path, points):
    p = np.vstack([points, points[[4]]])
    np.save(tmp_path / "a.npy", p)
    with pytest.raises(meshgeo.PointCloudFileError,
                       match=r"expected distinct points; found 1 duplicates \(rows 4, 40 are both"):
        meshgeo.read_point_cloud(tmp_path / "a.npy")


def test_too_few_points_for_the_neighbourhood(tmp_path, points):
    np.save(tmp_path / "a.npy", points)
    with pytest.raises(meshgeo.PointCloudFileError,
                       match=r"expected more than 40 points .*holds 40 others\); found 40"):
        meshgeo.read_point_cloud(tmp_path / "a.npy", n_neighbors=40)
    assert len(meshgeo.read_point_cloud(tmp_path / "a.npy", n_neighbors=39)) == 40


def test_single_point(tmp_path):
    path = _text(tmp_path / "a.xyz", "1 2 3\n")
    with pytest.raises(meshgeo.PointCloudFileError, match="found a single point"):
        meshgeo.read_point_cloud(path)


def test_empty_file(tmp_path):
    path = _text(tmp_path / "a.xyz", "# nothing\n")
    with pytest.raises(meshgeo.PointCloudFileError, match=r"expected points \(x y z\); found none"):
        meshgeo.read_point_cloud(path)


def test_collinear(tmp_path):
    t = np.linspace(0, 1, 20)
    np.save(tmp_path / "a.npy", np.c_[t, 2 * t, -t])
    with pytest.raises(meshgeo.PointCloudFileError, match="found all 20 on one line"):
        meshgeo.read_point_cloud(tmp_path / "a.npy")


def test_planar_cloud_is_a_surface(tmp_path):
    x, y = np.meshgrid(np.arange(5.0), np.arange(5.0))
    np.save(tmp_path / "a.npy", np.c_[x.ravel(), y.ravel(), 0 * x.ravel()])
    assert meshgeo.read_point_cloud(tmp_path / "a.npy").shape == (25, 3)


@pytest.mark.parametrize("array, found", [
    (np.zeros((10, 2)), r"expected an array of shape \(n, 3\); found shape \(10, 2\)"),
    (np.zeros(30), r"found shape \(30,\)"),
    (np.zeros((10, 3), dtype=complex), "expected a real .* found dtype complex128"),
    (np.zeros((10, 3), dtype=bool), "found dtype bool"),
    (np.array([["a", "b", "c"]] * 4), "found dtype <U1"),
])
def test_npy_of_the_wrong_shape_or_dtype(tmp_path, array, found):
    np.save(tmp_path / "a.npy", array)
    with pytest.raises(meshgeo.PointCloudFileError, match=found):
        meshgeo.read_point_cloud(tmp_path / "a.npy")


def test_object_array_is_not_unpickled(tmp_path):
    np.save(tmp_path / "a.npy", np.array([[1.0, 2.0, 3.0], None], dtype=object),
            allow_pickle=True)
    with pytest.raises(meshgeo.PointCloudFileError, match="found an object array"):
        meshgeo.read_point_cloud(tmp_path / "a.npy")


def test_npz_archive_named_npy(tmp_path, points):
    with open(tmp_path / "a.npy", "wb") as fh:
        np.savez(fh, points=points)
    with pytest.raises(meshgeo.PointCloudFileError, match=r"archive of several \(\.npz\)"):
        meshgeo.read_point_cloud(tmp_path / "a.npy")


def test_ply_with_faces_is_a_mesh(tmp_path):
    v, f = meshgeo.icosphere(1)
    meshgeo.write_mesh(tmp_path / "m.ply", v, f)
    assert ply_face_count(tmp_path / "m.ply") == len(f)
    with pytest.raises(meshgeo.PointCloudFileError, match=f"found {len(f)} faces: a mesh"):
        meshgeo.read_point_cloud(tmp_path / "m.ply")


def test_ply_without_xyz(tmp_path):
    path = tmp_path / "a.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float u\nproperty float v\n"
                    "end_header\n0 0\n1 1\n")
    with pytest.raises(meshgeo.PointCloudFileError, match="expected vertex properties x, y, z; "
                                                          "found u, v"):
        meshgeo.read_point_cloud(path)


def test_cut_binary_ply(tmp_path, points):
    path = tmp_path / "a.ply"
    meshio.write_points_cells(str(path), points, [], binary=True)
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(meshgeo.PointCloudFileError, match="expected 40 vertices of 24 bytes"):
        meshgeo.read_point_cloud(path)


def test_cut_ascii_ply(tmp_path, points):
    path = tmp_path / "a.ply"
    meshio.write_points_cells(str(path), points, [], binary=False)
    path.write_text("\n".join(path.read_text().splitlines()[:-3]) + "\n")
    with pytest.raises(meshgeo.PointCloudFileError, match="expected 40 vertex lines"):
        meshgeo.read_point_cloud(path)


def test_not_a_ply_header(tmp_path):
    path = _text(tmp_path / "a.ply", "hello\n")
    with pytest.raises(meshgeo.PointCloudFileError, match="expected a PLY header"):
        meshgeo.read_point_cloud(path)


def test_text_line_that_is_not_numbers(tmp_path):
    path = _text(tmp_path / "a.xyz", "0 0 0\n1 0 0\n0 1 zero\n")
    with pytest.raises(meshgeo.PointCloudFileError,
                       match=r"line 3: expected at least three numbers x y z; found '0 1 zero'"):
        meshgeo.read_point_cloud(path)


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(meshgeo.PointCloudFileError, match=r"found the suffix '\.las'"):
        meshgeo.read_point_cloud(tmp_path / "a.las")
    with pytest.raises(meshgeo.PointCloudFileError, match="no such file"):
        meshgeo.read_point_cloud(tmp_path / "a.xyz")


def test_argument_types(tmp_path):
    with pytest.raises(TypeError, match="`path` must be a str or os.PathLike; got int"):
        meshgeo.read_point_cloud(3)
    with pytest.raises(TypeError, match="`n_neighbors` must be an integer or None; got float"):
        meshgeo.read_point_cloud(tmp_path / "a.xyz", n_neighbors=3.0)


def test_ragged_columns_and_comments_between_points(tmp_path, points):
    rows = [" ".join(f"{x:.17g}" for x in r) + (" 1 2 3" if i % 2 else "")
            for i, r in enumerate(points)]
    rows.insert(10, "# a comment in the middle")
    got = meshgeo.read_point_cloud(_text(tmp_path / "a.xyz", "\n".join(rows) + "\n"))
    assert np.array_equal(got, points)


@pytest.mark.parametrize("header, found", [
    ("format binary_middle_endian 1.0\nelement vertex 1\nproperty float x\n",
     "expected a PLY format ascii or binary; found 'binary_middle_endian'"),
    ("format ascii 1.0\nelement color 1\nproperty float r\nelement vertex 1\nproperty float x\n",
     r"expected a PLY whose first element is 'vertex'; found \['color', 'vertex'\]"),
    ("format ascii 1.0\nelement vertex 1\nproperty list uchar float x\n",
     "expected scalar vertex properties; found a list"),
    ("format binary_little_endian 1.0\nelement vertex 1\nproperty quad x\nproperty float y\n"
     "property float z\n", "unknown PLY property type 'quad'"),
])
def test_ply_headers_that_are_not_a_cloud(tmp_path, header, found):
    path = tmp_path / "a.ply"
    path.write_bytes(f"ply\n{header}end_header\n".encode() + b"\0" * 64)
    with pytest.raises(meshgeo.PointCloudFileError, match=found):
        meshgeo.read_point_cloud(path)


def test_ascii_ply_vertex_line_not_numbers(tmp_path):
    path = tmp_path / "a.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n0 0 0\n1 one 1\n")
    with pytest.raises(meshgeo.PointCloudFileError, match="expected numbers in the vertex lines"):
        meshgeo.read_point_cloud(path)


def test_unreadable_path(tmp_path):
    (tmp_path / "d.xyz").mkdir()
    with pytest.raises(meshgeo.PointCloudFileError, match="no such file"):
        meshgeo.read_point_cloud(tmp_path / "d.xyz")
