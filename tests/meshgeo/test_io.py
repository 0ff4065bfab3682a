"""Reading and writing meshes: real files, round trips, and every way a file can be wrong."""

import os
import warnings

import numpy as np
import pytest

import meshgeo
import meshgeo.io
from meshgeo import MeshFileError, MeshWarning, icosphere, read_mesh, write_mesh
from tests.conftest import data_file

HEADER = (
    "ply\nformat ascii 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
    "property float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
)
SQUARE_POINTS = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n"


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def read_quietly(path, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        return read_mesh(path, **kwargs)


def test_man1_counts_and_warning():
    path = data_file("assignment", "man1.ply")
    with pytest.warns(MeshWarning) as record:
        v, f = read_mesh(path)
    assert v.shape == (500, 3) and v.dtype == np.float64
    assert f.shape == (992, 3) and f.dtype == np.int64
    message = str(record[0].message)
    for fragment in ("5 duplicated faces", "6 non-manifold edges", "1 unreferenced vertex"):
        assert fragment in message
    assert "man1.ply" in message


def test_man2_warning():
    with pytest.warns(MeshWarning, match="3 duplicated faces, 5 non-manifold edges"):
        v, f = read_mesh(data_file("assignment", "man2.ply"))
    assert f.shape == (993, 3)


@pytest.mark.parametrize("name", ["sphero_cyl1.ply", "sphero_cyl2.ply"])
def test_clean_assignment_files_read_without_warning(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v, f = read_mesh(data_file("assignment", name))
    assert v.shape == (402, 3) and f.shape == (800, 3)


def test_faust_off_and_binary_ply_agree():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v_off, f_off = read_mesh(data_file("faust", "tr_reg_000.off"))
        v_ply, f_ply = read_mesh(data_file("faust_ply", "tr_reg_000.ply"))
    assert v_off.shape == (6890, 3) and f_off.shape == (13776, 3)
    np.testing.assert_array_equal(f_off, f_ply)
    # The OFF text keeps 6 significant digits (error <= 5e-6 relative); the PLY stores float32
    # (6e-8 relative). Their difference is bounded by the sum.
    np.testing.assert_allclose(v_off, v_ply, rtol=5e-6 + 6e-8, atol=0)


@pytest.mark.parametrize(
    ("name", "kwargs"),
    [
        ("mesh.ply", {}), ("mesh.ply", {"binary": False}), ("mesh.off", {}), ("mesh.obj", {}),
        ("MESH.PLY", {}),
    ],
)
def test_round_trip_is_exact(tmp_path, name, kwargs):
    v, f = icosphere(1, radius=1.7)
    path = write_mesh(tmp_path / "sub" / name, v, f, **kwargs)
    assert path.exists()
    v2, f2 = read_mesh(path)
    np.testing.assert_array_equal(v2, v)  # float64 and shortest-repr text are exact
    np.testing.assert_array_equal(f2, f)
    assert sorted(os.listdir(path.parent)) == [name], "no temporary file left behind"


def test_vertex_data_round_trip_in_ply_and_warning_elsewhere(tmp_path):
    v, f = icosphere(0)
    field = np.linspace(0, 1, len(v))
    path = write_mesh(tmp_path / "m.ply", v, f,
                      vertex_data={"distance": field, "index": np.arange(12)})
    _, _, data = read_mesh(path, return_vertex_data=True)
    np.testing.assert_array_equal(data["distance"], field)
    np.testing.assert_array_equal(data["index"], np.arange(12))
    with pytest.warns(MeshWarning,
                      match=r"\.off cannot store vertex data; not written: \['distance'\]"):
        write_mesh(tmp_path / "m.off", v, f, vertex_data={"distance": field})


def test_read_mesh_returns_the_defects_it_warned_of_last(tmp_path):
    v, f = icosphere(1)
    f = np.r_[f, f[:2]]  # two duplicated faces
    path = write_mesh(tmp_path / "d.ply", v, f, vertex_data={"height": v[:, 2]})
    with pytest.warns(MeshWarning, match="2 duplicated faces"):
        v2, f2, data, defects = read_mesh(path, return_vertex_data=True, return_defects=True)
    np.testing.assert_array_equal(f2, f)
    np.testing.assert_array_equal(data["height"], v[:, 2])
    assert defects.counts() == meshgeo.find_defects(v, f).counts()
    np.testing.assert_array_equal(defects.duplicated_faces, [len(f) - 2, len(f) - 1])


def test_write_is_atomic_when_the_writer_fails(tmp_path, monkeypatch):
    v, f = icosphere(0)
    path = write_mesh(tmp_path / "m.ply", v, f)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(meshgeo.io.meshio.ply, "write", broken)
    with pytest.raises(OSError, match="disk full"):
        write_mesh(path, v * 2, f)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["m.ply"]


@pytest.mark.parametrize(
    ("vertex_data", "match"),
    [
        ({"q": np.zeros(3)}, r"`vertex_data\['q'\]` must be a real \(n,\) array with n = 12"),
        ({"q": np.array(["a"] * 12)}, r"`vertex_data\['q'\]` must be a real"),
        ({"bad name": np.zeros(12)}, "`vertex_data` keys must be identifier-like strings"),
    ],
)
def test_write_mesh_vertex_data_errors(tmp_path, vertex_data, match):
    v, f = icosphere(0)
    with pytest.raises(ValueError, match=match):
        write_mesh(tmp_path / "m.ply", v, f, vertex_data=vertex_data)
    assert not os.listdir(tmp_path)


def test_write_mesh_checks_mesh_and_extension(tmp_path):
    v, f = icosphere(0)
    with pytest.raises(ValueError, match=r"`faces` must index vertices 0..11"):
        write_mesh(tmp_path / "m.ply", v, f + 1)
    with pytest.raises(MeshFileError, match=r"unsupported extension '\.stl'"):
        write_mesh(tmp_path / "m.stl", v, f)


def test_ply_with_vertex_index_name_and_extra_property(tmp_path):
    # meshio 5.3 raises KeyError on 'vertex_index'; read_mesh rewrites the header in memory.
    text = (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty float quality\nelement face 1\n"
        "property list uchar int vertex_index\nend_header\n0 0 0 1.5\n1 0 0 2\n0 1 0 3\n3 0 1 2\n"
    )
    v, f, data = read_mesh(write(tmp_path, "q.ply", text), return_vertex_data=True)
    np.testing.assert_array_equal(f, [[0, 1, 2]])
    np.testing.assert_array_equal(data["quality"], [1.5, 2, 3])


@pytest.mark.parametrize(
    "text",
    [
        "OFF\n4  2 0\n" + SQUARE_POINTS + "3 0 1 2\n3 1 3 2\n",  # two spaces (meshio fails)
        "OFF 4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n3 1 3 2\n",  # counts on the keyword line
        "# comment\nOFF\n# another\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2 # tail\n3 1 3 2\n",
        "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2 255 0 0\n3 1 3 2 0 255 0\n",  # face colours
        "COFF\n4 2 0\n" + SQUARE_POINTS.replace("\n", " 1 1 1 1\n") + "3 0 1 2\n3 1 3 2\n",
    ],
    ids=["double-space", "one-line-header", "comments", "face-colours", "coff"],
)
def test_off_variants(tmp_path, text):
    v, f = read_mesh(write(tmp_path, "s.off", text))
    np.testing.assert_array_equal(v, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    np.testing.assert_array_equal(f, [[0, 1, 2], [1, 3, 2]])


def test_obj_with_texture_and_normal_indices(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n"
    v, f = read_mesh(write(tmp_path, "t.obj", text))
    np.testing.assert_array_equal(f, [[0, 1, 2]])


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        (
            "quad.ply",
            HEADER.format(nv=4, nf=1) + SQUARE_POINTS + "4 0 1 3 2\n",
            "only triangle meshes.*1 quad",
        ),
        (
            "mixed.ply",
            HEADER.format(nv=4, nf=2) + SQUARE_POINTS + "4 0 1 3 2\n3 0 1 2\n",
            "only triangle meshes.*1 quad, 1 triangle",
        ),
        ("quad.off", "OFF\n4 1 0\n" + SQUARE_POINTS + "4 0 1 3 2\n",
         "found faces 1 with 4 vertices"),
        ("quad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n",
         "only triangle meshes.*1 quad"),
        ("none.ply", HEADER.format(nv=3, nf=0) + "0 0 0\n1 0 0\n0 1 0\n",
         "the mesh has no triangles"),
        ("points.obj", "v 0 0 0\nv 1 0 0\n", "the mesh has no vertices|the mesh has no triangles"),
        ("empty.ply", "", "the file is empty"),
        ("blank.off", "\n\n  \n", "the file is empty"),
        (
            "nan.ply",
            HEADER.format(nv=3, nf=1) + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n",
            "1 vertices have NaN or inf",
        ),
        ("inf.off", "OFF\n3 1 0\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n", "NaN or inf coordinates"),
        ("range.ply", HEADER.format(nv=3, nf=1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
         r"indices in \[0, 5\]"),
        ("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", r"indices in \[-1, 1\]"),
        ("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
         r"indices in \[0, 2\] \(0 is not a vertex"),  # OBJ is 1-based, as written
        ("shortv.off", "OFF\n3 1 0\n0 0\n1 0 0 5\n0 1 0\n3 0 1 2\n", "vertex 0 has fewer than 3"),
        ("shortf.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
         "face 0 has fewer than 3 indices"),
        ("word.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n", "bad vertex line"),
        ("neg.off", "OFF\n-3 1 0\n", "negative counts in the header"),
        ("bin.off", "OFF BINARY\n", "binary OFF is not supported"),
        ("trunc.off", "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n", "only 5 data lines follow"),
        ("counts.off", "OFF\nfour two\n", "expected '<vertices> <faces> <edges>'"),
        ("kw.off", "PLY\n3 1 0\n", "expected an OFF header"),
        ("noend.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n",
         "no 'end_header'"),
        ("garbage.ply", "hello\n", "not a PLY file"),
        ("short.ply", HEADER.format(nv=4, nf=2) + SQUARE_POINTS + "3 0 1 2\n",
         r"\(6 lines\); 5 data lines follow \(truncated"),
        ("flat.obj", "v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n", "vertices must have 3 coordinates"),
        ("latin.obj", b"v 0 0 0\xff\n", "not a readable OBJ mesh"),
        ("binary.off", b"OFF\n\xff\xfe\x00", "not a text OFF file"),
    ],
)
def test_bad_files_raise_naming_the_path(tmp_path, name, text, match):
    path = write(tmp_path, name, text)
    with pytest.raises(MeshFileError, match=match) as info:
        read_mesh(path)
    assert str(path) in str(info.value)


def test_truncated_binary_ply(tmp_path):
    header = HEADER.format(nv=3, nf=1).replace("ascii", "binary_little_endian").encode()
    path = write(tmp_path, "cut.ply", header + np.zeros(5, np.float32).tobytes())
    with pytest.raises(MeshFileError,
                       match="announces 3 vertices and 1 faces, which need at least 37"):
        read_mesh(path)


# --------------------------------------------------------------------------- header counts
def binary_ply_bytes(tmp_path, subdivisions=1):
    v, f = icosphere(subdivisions)
    path = write_mesh(tmp_path / "whole.ply", v, f)
    return v, f, path.read_bytes()


def test_binary_ply_cut_at_a_face_boundary_is_refused(tmp_path):
    v, f, data = binary_ply_bytes(tmp_path)
    # meshio writes a face as a uchar count and three int32 indices: 13 bytes.
    path = write(tmp_path, "cut.ply", data[:-13])
    with pytest.raises(MeshFileError,
                       match=rf"announces {len(v)} vertices and {len(f)} faces") as info:
        read_mesh(path)
    assert "cut.ply" in str(info.value)


def test_faust_binary_ply_cut_at_a_face_boundary_is_refused(tmp_path):
    source = data_file("faust_ply", "tr_reg_000.ply")
    path = write(tmp_path, "faust_cut.ply", source.read_bytes()[:-13])
    with pytest.raises(MeshFileError,
                       match="announces 6890 vertices and 13776 faces; the file holds "
                       "6890 vertices and 13775 faces"):
        read_mesh(path)


def test_binary_ply_with_data_past_the_counts_is_refused(tmp_path):
    _, _, data = binary_ply_bytes(tmp_path)
    path = write(tmp_path, "long.ply", data + bytes(13))
    with pytest.raises(MeshFileError, match="data past the announced counts"):
        read_mesh(path)


def test_header_announcing_more_than_the_file_holds_is_refused_before_allocating(tmp_path):
    # 225 bytes claiming 10**8 faces: refused from the header (meshio took 91 s and 2.4 GB).
    header = HEADER.format(nv=3, nf=10**8).replace("ascii", "binary_little_endian").encode()
    body = np.zeros(9, "<f4").tobytes() + b"\x03" + np.array([0, 1, 2], "<i4").tobytes()
    path = write(tmp_path, "bomb.ply", header + body)
    with pytest.raises(MeshFileError, match=r"announces 3 vertices and 100000000 faces, which need "
                       r"at least 100000036 bytes of data; the file holds 49"):
        read_mesh(path)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("big.ply", HEADER.format(nv=3, nf=2**31) + "0 0 0\n",
         "announces 2147483648 faces; at most"),
        ("big.off", "OFF\n3 2147483648 0\n", "announces 2147483648 faces; at most 2147483647"),
        ("neg.ply", HEADER.format(nv=-3, nf=1), "negative vertices count"),
        ("word.ply", HEADER.format(nv="three", nf=1), "bad PLY element count"),
        # cut inside the last record (no end of line, values missing): refused, whatever the format
        ("cut.off", "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n3 1 3",
         r"last line \('3 1 3'\) has no end of line and holds 2 of its face's 3 vertices: "
         r"the file is cut"),
        ("cut.ply", HEADER.format(nv=4, nf=2) + SQUARE_POINTS + "3 0 1 2\n3 1 3",
         "face 1 has 3 values where its properties need 4"),
        ("cut.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4",
         r"last line \('f 2 4'\) has no end of line and holds 2 of a face's 3 vertices: "
         r"the file is cut"),
        ("cutv.obj", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1",
         r"last line \('v 0 1'\) has no end of line and holds 2 of a vertex's 3 coordinates"),
        ("cut_count.off", "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n", "only 5 data lines follow"),
        ("long.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n",
         "but 5 data lines follow"),
        ("long.ply", HEADER.format(nv=3, nf=1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n",
         r"\(4 lines\); 5 data lines follow \(the counts disagree"),
        ("short.ply", HEADER.format(nv=3, nf=1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
         "face 0 has 3 values where its properties need 4"),
        ("shortv.ply", HEADER.format(nv=3, nf=1) + "0 0 0\n1 0\n0 1 0 0\n3 0 1 2\n",
         "vertex 1 has 2 values where its properties need 3"),
        ("extra.ply", HEADER.format(nv=3, nf=1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 7\n",
         "face 0 has 5 values where its properties need 4"),
        ("huge.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9223372036854775808\n",
         "an index beyond 64-bit integers"),
        ("huge_count.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n9223372036854775808 0 1 2\n",
         "an index beyond 64-bit integers"),
    ],
)
def test_content_disagreeing_with_the_header_is_refused(tmp_path, name, text, match):
    path = write(tmp_path, name, text)
    with pytest.raises(MeshFileError, match=match) as info:
        read_mesh(path)
    assert str(path) in str(info.value)


COMPLETE = {
    "square.off": "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n3 1 3 2",
    "square.ply": HEADER.format(nv=4, nf=2) + SQUARE_POINTS + "3 0 1 2\n3 1 3 2",
    "square.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3",
}


@pytest.mark.parametrize("name", sorted(COMPLETE))
@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_complete_last_record_without_final_newline_is_read(tmp_path, name, newline):
    # other readers (meshio, trimesh, libigl) read these: the last record holds all its values
    text = COMPLETE[name].replace("\n", newline)
    v, f = read_mesh(write(tmp_path, name, text))
    v_nl, f_nl = read_mesh(write(tmp_path, "nl_" + name, text + newline))
    np.testing.assert_array_equal(f, [[0, 1, 2], [1, 3, 2]])
    np.testing.assert_array_equal(f, f_nl)
    np.testing.assert_array_equal(v, v_nl)


def test_vertex_last_without_final_newline_is_read(tmp_path):
    # OBJ puts records in any order: a complete vertex line may come last
    v, f = read_mesh(write(tmp_path, "vlast.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0.25"))
    np.testing.assert_array_equal(v[2], [0, 1, 0.25])
    np.testing.assert_array_equal(f, [[0, 1, 2]])


def test_last_line_without_newline_but_complete_comment_is_accepted(tmp_path):
    # Only a cut record is refused: a trailing comment without end of line is harmless.
    v, f = read_mesh(write(tmp_path, "c.off",
                           "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n3 1 3 2\n# end"))
    np.testing.assert_array_equal(f, [[0, 1, 2], [1, 3, 2]])


def test_file_larger_than_available_memory_is_refused_before_reading(tmp_path, monkeypatch):
    path = write(tmp_path, "s.off", "OFF\n4 2 0\n" + SQUARE_POINTS + "3 0 1 2\n3 1 3 2\n")
    monkeypatch.setattr(meshgeo.work, "available_memory", lambda: 10)

    def no_read(self):
        raise AssertionError("the file was read")

    monkeypatch.setattr(type(path), "read_bytes", no_read)
    with pytest.raises(MeshFileError,
                       match=r"s\.off: the file has 50 bytes, more than the 10 bytes"):
        read_mesh(path)


def test_path_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="mesh file not found: .*missing.ply"):
        read_mesh(tmp_path / "missing.ply")
    (tmp_path / "dir.ply").mkdir()
    with pytest.raises(MeshFileError, match="dir.ply: not a regular file"):
        read_mesh(tmp_path / "dir.ply")
    with pytest.raises(MeshFileError, match=r"unsupported extension '\.stl'; expected one of"):
        read_mesh(tmp_path / "x.stl")
    with pytest.raises(TypeError, match="`path` must be a str or os.PathLike; got int"):
        read_mesh(3)


def test_read_does_not_repair(tmp_path):
    # A duplicated face, a degenerate face, an unused vertex: all returned as stored, and named.
    text = HEADER.format(nv=5, nf=3) + SQUARE_POINTS + "9 9 9\n3 0 1 2\n3 2 1 0\n3 0 0 3\n"
    with pytest.warns(MeshWarning,
                      match="1 duplicated face, 1 degenerate face.*, 1 unreferenced vertex"):
        v, f = read_mesh(write(tmp_path, "messy.ply", text))
    np.testing.assert_array_equal(f, [[0, 1, 2], [2, 1, 0], [0, 0, 3]])
    assert len(v) == 5


def test_unreadable_file(tmp_path, monkeypatch):
    path = write(tmp_path, "locked.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")

    def denied(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(type(path), "read_bytes", denied)
    with pytest.raises(MeshFileError, match="locked.off: cannot be read \\(Permission denied\\)"):
        read_mesh(path)


def test_write_mesh_refuses_more_vertices_than_32_bit_indices(tmp_path, monkeypatch):
    monkeypatch.setattr(meshgeo.io, "_MAX_FILE_INDEX", 10)  # 2**31 vertices would not fit in memory
    v, f = icosphere(0)
    with pytest.raises(ValueError, match=r"`vertices` has 12 vertices; .*\(at most 11 vertices\)"):
        write_mesh(tmp_path / "m.ply", v, f)
