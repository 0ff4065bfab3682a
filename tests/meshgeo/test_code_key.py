"""meshgeo.code_key: a key of source bytes, stable until a file changes, imports followed."""

import ast
import sys
import textwrap
import threading
import time
import types

import numpy as np
import pytest

import meshgeo
from meshgeo import code_key, content_key
from meshgeo._code_key import source_modules


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A throwaway package ``pkg_ck`` with modules that import each other, on ``sys.path``."""
    root = tmp_path / "pkg_ck"
    root.mkdir()
    files = {
        "__init__.py": "VALUE = 1\n",
        "front.py": """
            from . import _kernels
            from ._helpers import helper
            from . import VALUE
            import numpy as np

            def run():
                import pkg_ck.late
                return helper() + VALUE + np.pi
            """,
        "_kernels.py": "from .deeper import SIZE\n",
        "deeper.py": "SIZE = 3\n",
        "_helpers.py": "def helper():\n    return 2\n",
        "late.py": "X = 0\n",
        "unrelated.py": "Y = 0\n",
    }
    for name, text in files.items():
        (root / name).write_text(textwrap.dedent(text))
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [m for m in sys.modules if m == "pkg_ck" or m.startswith("pkg_ck.")]:
        monkeypatch.delitem(sys.modules, name)
    yield root
    for name in [m for m in sys.modules if m == "pkg_ck" or m.startswith("pkg_ck.")]:
        del sys.modules[name]


def test_key_is_stable_until_a_file_changes(package):
    first = code_key("pkg_ck.front")
    assert len(first) == 64 and code_key("pkg_ck.front") == first
    (package / "deeper.py").write_text("SIZE = 4\n")  # a module two imports away
    assert code_key("pkg_ck.front") != first
    (package / "deeper.py").write_text("SIZE = 3\n")
    assert code_key("pkg_ck.front") == first  # bytes, not modification times


def test_imports_within_the_package_are_followed(package):
    assert list(source_modules("pkg_ck.front")) == [
        "pkg_ck", "pkg_ck._helpers", "pkg_ck._kernels", "pkg_ck.deeper", "pkg_ck.front",
        "pkg_ck.late"]  # numpy (another package) and pkg_ck.unrelated are not
    before = code_key("pkg_ck.front")
    (package / "unrelated.py").write_text("Y = 1\n")
    assert code_key("pkg_ck.front") == before
    assert list(source_modules("pkg_ck.front", follow_imports=False)) == ["pkg_ck.front"]
    alone = code_key("pkg_ck.front", follow_imports=False)
    (package / "_helpers.py").write_text("def helper():\n    return 3\n")
    assert code_key("pkg_ck.front", follow_imports=False) == alone
    assert code_key("pkg_ck.front") != before


def test_the_key_is_the_content_key_of_names_and_bytes(package):
    files = source_modules("pkg_ck._kernels")
    assert list(files) == ["pkg_ck._kernels", "pkg_ck.deeper"]
    parts = []
    for name, path in files.items():
        parts += [name, np.frombuffer(path.read_bytes(), np.uint8)]
    assert code_key("pkg_ck._kernels", extra=(1e-12,)) == content_key(*parts, "extra", 1e-12)


def test_names_objects_order_and_extra(package):
    import pkg_ck.deeper

    assert code_key(pkg_ck.deeper) == code_key("pkg_ck.deeper")
    assert code_key("pkg_ck.late", "pkg_ck.deeper") == code_key("pkg_ck.deeper", "pkg_ck.late")
    assert code_key("pkg_ck.deeper", extra=(1e-12,)) != code_key("pkg_ck.deeper")
    assert code_key("pkg_ck.deeper", extra=(np.zeros(2),)) != code_key(
        "pkg_ck.deeper", extra=(np.zeros(3),))


def test_errors(package):
    with pytest.raises(ValueError, match="at least one module"):
        code_key()
    with pytest.raises(TypeError, match="dotted module names or module objects; got int"):
        code_key(3)
    with pytest.raises(ModuleNotFoundError, match="pkg_ck.absent"):
        code_key("pkg_ck.absent")
    with pytest.raises(ValueError, match="no source file"):
        code_key("sys")  # built in
    with pytest.raises(ModuleNotFoundError, match="made_in_memory"):
        code_key(types.ModuleType("made_in_memory"))


def test_the_solver_keys_cover_their_kernel_modules():
    from spectral import cache

    covered = set(source_modules(*cache.SOLVER_MODULES))
    # the seven files the hand-kept list held, and what it missed
    assert {"spectral.operators", "spectral._operator_kernels", "spectral.eigen",
            "spectral._slicing", "spectral._ldl", "spectral._ldl_kernels", "spectral.cache",
            "spectral._options", "meshgeo.tolerances"} <= covered
    assert "spectral.descriptors" not in covered
    fmm_covered = set(source_modules("fmm.mesh"))
    assert {"fmm.mesh", "fmm._mesh_table", "fmm._mesh_kernels", "fmm._prefetch",
            "fmm._mesh_matrix"} <= fmm_covered
    assert meshgeo.code_key is code_key


def test_sources_are_parsed_one_at_a_time(monkeypatch):
    # two spectra keyed side by side once failed in CPython 3.11's ast.parse ("AST constructor
    # recursion depth mismatch"); a parse that sleeps makes two unlocked calls overlap here
    import meshgeo._code_key as module

    inside, most, lock = [0], [0], threading.Lock()
    real = ast.parse

    def slow_parse(*args, **kwargs):
        with lock:
            inside[0] += 1
            most[0] = max(most[0], inside[0])
        time.sleep(0.005)
        try:
            return real(*args, **kwargs)
        finally:
            with lock:
                inside[0] -= 1

    monkeypatch.setattr(module.ast, "parse", slow_parse)
    threads = [threading.Thread(target=code_key, args=("meshgeo",)) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert most[0] == 1
