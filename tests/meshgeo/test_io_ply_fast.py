"""The numpy fast path of binary PLY (``meshgeo.io._read_ply_fast``) against meshio's reader.

Every file is read twice, once as it comes and once with the fast path switched off (meshio's
reader then reads it): the same vertices, faces, vertex data and warnings, or the same error.
"""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import meshgeo.io as mesh_io
from meshgeo import MeshFileError, MeshWarning, icosphere, read_mesh, write_mesh

_NUMPY = {"float": "f4", "double": "f8", "float32": "f4", "uchar": "u1", "uint8": "u1",
          "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4", "int64": "i8", "short": "i2"}


def ply_bytes(v, f, *, order="<", vertex_type="double", count_type="uchar", index_type="int",
              extra=(), counts=None, n_vertices=None, n_faces=None, list_name="vertex_indices"):
    """A binary PLY file of the mesh, written here byte by byte (meshio writes only
    little-endian)."""
    fmt = {"<": "binary_little_endian", ">": "binary_big_endian"}[order]
    names = ["x", "y", "z", *[name for name, _ in extra]]
    types = [vertex_type] * 3 + [t for _, t in extra]
    header = [b"ply", f"format {fmt} 1.0".encode(), b"comment made by a test",
              f"element vertex {len(v) if n_vertices is None else n_vertices}".encode()]
    header += [f"property {t} {name}".encode() for name, t in zip(names, types)]
    header += [f"element face {len(f) if n_faces is None else n_faces}".encode(),
               f"property list {count_type} {index_type} {list_name}".encode(), b"end_header"]
    table = np.zeros(len(v), dtype=[(n, order + _NUMPY[t]) for n, t in zip(names, types)])
    for column, name in enumerate("xyz"):
        table[name] = v[:, column]
    for k, (name, _) in enumerate(extra):
        table[name] = np.arange(len(v)) * (k + 1)
    body = [table.tobytes()]
    counts = [3] * len(f) if counts is None else counts
    for face, count in zip(f, counts):
        body.append(np.array([count], dtype=order + _NUMPY[count_type]).tobytes())
        body.append(np.resize(face, count).astype(order + _NUMPY[index_type]).tobytes())
    return b"\n".join(header) + b"\n" + b"".join(body)


def _read(path, fast):
    """``("ok", v, f, data, warnings)`` or ``("error", message)``, with the fast path on or off."""
    saved = mesh_io._read_ply_fast
    if not fast:
        mesh_io._read_ply_fast = lambda data, offset: None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MeshWarning)
            try:
                v, f, data = read_mesh(path, return_vertex_data=True)
            except MeshFileError as exc:
                return ("error", str(exc))
    finally:
        mesh_io._read_ply_fast = saved
    return ("ok", v, f, data, [str(w.message) for w in caught])


def assert_same(path):
    """Both readers agree on ``path``; returns the result."""
    fast, slow = _read(path, True), _read(path, False)
    assert fast[0] == slow[0], (fast[:2], slow[:2])
    if fast[0] == "error":
        assert fast[1] == slow[1]
        return fast
    _, v, f, data, caught = fast
    _, v2, f2, data2, caught2 = slow
    assert v.dtype == v2.dtype == np.float64 and f.dtype == f2.dtype == np.int64
    assert np.array_equal(v, v2) and np.array_equal(f, f2)
    assert data.keys() == data2.keys()
    assert all(np.array_equal(data[k], data2[k]) and data[k].dtype == data2[k].dtype
               for k in data)
    assert caught == caught2
    return fast


@pytest.fixture(scope="module")
def sphere():
    return icosphere(2)


def test_fast_path_is_taken_on_a_written_mesh(tmp_path, sphere):
    v, f = sphere
    path = write_mesh(tmp_path / "s.ply", v, f)
    data = path.read_bytes()
    offset = data.find(b"end_header") + len(b"end_header\n")
    fast = mesh_io._read_ply_fast(data, offset)
    assert fast is not None and np.array_equal(fast[1], f) and np.array_equal(fast[0], v)
    assert_same(path)


@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("vertex_type", ["float", "double"])
@pytest.mark.parametrize("count_type,index_type", [("uchar", "int"), ("int", "int"),
                                                   ("uint8", "uint32"), ("uchar", "uint")])
def test_layouts_read_as_meshio_reads_them(tmp_path, sphere, order, vertex_type, count_type,
                                           index_type):
    v, f = sphere
    path = tmp_path / "m.ply"
    path.write_bytes(ply_bytes(v, f, order=order, vertex_type=vertex_type, count_type=count_type,
                               index_type=index_type))
    data = path.read_bytes()
    offset = data.find(b"end_header") + len(b"end_header\n")
    assert mesh_io._read_ply_fast(data, offset) is not None
    result = assert_same(path)
    assert result[0] == "ok" and np.array_equal(result[2], f)
    assert np.array_equal(result[1], v.astype(np.float32 if vertex_type == "float" else float))


def test_extra_vertex_properties_and_vertex_index_name(tmp_path, sphere):
    v, f = sphere
    path = tmp_path / "m.ply"
    path.write_bytes(ply_bytes(v, f, extra=[("quality", "float"), ("label", "int")],
                               list_name="vertex_index"))
    result = assert_same(path)
    assert result[0] == "ok" and sorted(result[3]) == ["label", "quality"]
    assert np.array_equal(result[3]["label"], 2.0 * np.arange(len(v)))


@pytest.mark.parametrize("cut", [1, 5, 13, 100])
def test_truncated_body_gives_meshio_s_error(tmp_path, sphere, cut):
    v, f = sphere
    path = tmp_path / "m.ply"
    path.write_bytes(ply_bytes(v, f)[:-cut])
    assert assert_same(path)[0] == "error"


@pytest.mark.parametrize("counts", [dict(n_faces=10), dict(n_vertices=100), dict(n_faces=400),
                                    dict(n_vertices=170)])
def test_wrong_counts_give_meshio_s_error(tmp_path, sphere, counts):
    v, f = sphere
    path = tmp_path / "m.ply"
    path.write_bytes(ply_bytes(v, f, **counts))
    assert assert_same(path)[0] == "error"


def test_non_triangle_faces_give_meshio_s_error(tmp_path, sphere):
    v, f = sphere
    path = tmp_path / "m.ply"
    counts = [3] * len(f)
    counts[7] = 4
    path.write_bytes(ply_bytes(v, f, counts=counts, n_faces=len(f)))
    result = assert_same(path)
    assert result[0] == "error" and "only triangle meshes" in result[1]


def test_quads_of_a_triangle_s_size_are_not_misread(tmp_path, sphere):
    # 4 int indices and a 1-byte count: 17 bytes; 3 indices and a 5-byte record do not exist,
    # but a body of the right length with a count other than 3 must go to meshio too
    v, f = sphere
    path = tmp_path / "m.ply"
    data = bytearray(ply_bytes(v, f))
    head = data.find(b"end_header") + len(b"end_header\n") + len(v) * 24
    data[head] = 2  # the first face claims 2 indices
    path.write_bytes(bytes(data))
    assert assert_same(path)[0] == "error"


def test_defect_warnings_are_the_same(tmp_path, sphere):
    v, f = sphere
    path = tmp_path / "m.ply"
    path.write_bytes(ply_bytes(v, np.r_[f, f[:2], [[0, 0, 1]]]))
    result = assert_same(path)
    assert result[0] == "ok" and any("duplicated" in w for w in result[4])


@settings(deadline=None, max_examples=80,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_changed_or_cut_bytes_read_the_same_both_ways(tmp_path, data):
    v, f = icosphere(1)
    order = data.draw(st.sampled_from("<>"), label="order")
    content = bytearray(ply_bytes(v, f, order=order,
                                  vertex_type=data.draw(st.sampled_from(["float", "double"]))))
    for _ in range(data.draw(st.integers(1, 3), label="changes")):
        at = data.draw(st.integers(0, len(content) - 1), label="at")
        kind = data.draw(st.sampled_from(["set", "cut", "drop"]), label="kind")
        if kind == "set":
            content[at] = data.draw(st.integers(0, 255), label="byte")
        elif kind == "cut":
            del content[at:]
            if not content:
                break
        else:
            del content[at : at + data.draw(st.integers(1, 16), label="length")]
            if not content:
                break
    path = tmp_path / "m.ply"
    path.write_bytes(bytes(content))
    assert_same(path)
