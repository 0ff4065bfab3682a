"""Cache keys taken from source code: :func:`code_key`.

A cache of what some code computes is keyed on the bytes of that code instead of a version number
bumped by hand, so an entry becomes unreachable exactly when the code that made it changes. By
default the modules a given module imports from its own top-level package are followed, so a new
helper module is covered without anyone adding it to a list.
"""

from __future__ import annotations

import ast
import importlib.util
import threading
import types
from collections.abc import Iterable
from importlib.machinery import ModuleSpec
from pathlib import Path
from typing import Any

import numpy as np

from .array_store import content_key


def _spec(name: str) -> ModuleSpec:
    """The import spec of the module ``name``, which must have a file; nothing is executed but
    the parent packages' ``__init__``."""
    spec = importlib.util.find_spec(name)
    if spec is None:
        raise ModuleNotFoundError(f"no module named {name!r}", name=name)
    if not spec.has_location or spec.origin is None:
        raise ValueError(f"module {name!r} has no source file ({spec.origin}); it cannot be keyed "
                         "by its code")
    return spec


def _module_name(module: object) -> str:
    if isinstance(module, types.ModuleType):
        return module.__name__
    if isinstance(module, str) and module:
        return module
    raise TypeError(f"`modules` must be dotted module names or module objects; got "
                    f"{type(module).__name__} {module!r}")


def _is_package(name: str) -> bool:
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):  # a parent that is not a package, or cannot be imported
        return False
    return spec is not None and spec.submodule_search_locations is not None


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


#: CPython 3.11's ``ast.parse`` keeps its recursion depth in state shared by the threads, so two
#: parses at once can fail with "SystemError: AST constructor recursion depth mismatch" (seen
#: when two spectra computed side by side keyed their caches at the same moment): one at a time
_PARSE_LOCK = threading.Lock()


def _parse(source: bytes, filename: str) -> ast.Module:
    with _PARSE_LOCK:
        return ast.parse(source, filename=filename)


def _imported_modules(name: str, spec: ModuleSpec, source: bytes) -> set[str]:
    """Names of the modules that ``source`` (the module ``name``) imports, at any depth of its
    code: ``from .a import f`` gives ``pkg.a``, ``from . import a`` gives ``pkg.a`` when ``a`` is a
    module and ``pkg`` (its ``__init__``) when ``a`` is a name defined there."""
    package = name if spec.submodule_search_locations is not None else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(_parse(source, str(spec.origin))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                try:
                    base = importlib.util.resolve_name("." * node.level + (node.module or ""),
                                                       package)
                except ImportError:  # beyond the top-level package: Python refuses it too
                    continue
            else:
                base = node.module or ""
            if not _is_package(base):
                found.add(base)
                continue
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                found.add(submodule if alias.name != "*" and _is_module(submodule) else base)
    return found


def source_modules(*modules: str | types.ModuleType, follow_imports: bool = True
                   ) -> dict[str, Path]:
    """The modules whose source :func:`code_key` hashes, sorted by name, with their files.

    Parameters and rules as in :func:`code_key`.
    """
    if not modules:
        raise ValueError("`modules` must name at least one module")
    files: dict[str, Path] = {}
    queue: list[tuple[str, str | None]] = [(_module_name(module), None) for module in modules]
    while queue:
        name, top = queue.pop()
        if name in files:
            continue
        spec = _spec(name)
        path = Path(str(spec.origin))
        files[name] = path
        if not follow_imports or path.suffix != ".py":
            continue
        top = top or name.partition(".")[0]
        for imported in _imported_modules(name, spec, path.read_bytes()):
            if imported.partition(".")[0] == top and imported not in files:
                queue.append((imported, top))
    return dict(sorted(files.items()))


def code_key(*modules: str | types.ModuleType, extra: Iterable[Any] = (),
             follow_imports: bool = True) -> str:
    """A :func:`meshgeo.content_key` of the source files of ``modules``: a cache key part that
    changes whenever that code does.

    ``key = content_key(name_1, bytes_1, ..., name_n, bytes_n, "extra", *extra)`` over the modules
    sorted by dotted name (so the order of ``modules`` does not matter).

    Parameters
    ----------
    *modules : str or module
        Dotted module names (``"spectral.eigen"``, ``__name__``) or module objects; at least one.
        A name is located without importing the module itself (its parent packages are imported).
    extra : iterable, optional
        Further parts of the key (numbers, strings, arrays, as :func:`meshgeo.content_key` takes
        them): values from other packages that the code's results depend on, such as a tolerance.
    follow_imports : bool, optional
        Also hash, recursively, every module that a hashed module imports from the same top-level
        package as the module it was reached from (``from . import _kernels``, ``from .ops import
        f``, ``import pkg.ops``, at any depth of the code): default True. Modules of other
        packages are not followed; name them in ``modules`` when their code matters.

    Returns
    -------
    key : str
        64 hexadecimal characters.

    Raises
    ------
    ValueError
        No module given, or a module without a source file (built in, frozen, namespace package).
    TypeError
        A module given as something other than a str or a module object.
    ModuleNotFoundError
        A given name that is not an importable module.

    Notes
    -----
    Following the imports is what makes the key trustworthy: a hand-kept list of files misses the
    kernel module added later (the list of ``fmm.mesh`` missed ``fmm._mesh_matrix``, which writes
    the distance matrices it keys). It may cover a few modules more than the result depends on;
    that costs a recomputation after an edit there, never a stale result. Imports are read from
    the source (``ast``), so an import made by ``importlib`` at run time is not seen. The key
    hashes files as they are on disk, read at each call (callers cache it per process with
    :func:`functools.cache` when the code cannot change under them).

    Examples
    --------
    >>> key = code_key("meshgeo.array_store")
    >>> len(key), key == code_key("meshgeo.array_store")
    (64, True)
    >>> code_key("meshgeo.array_store", extra=(1e-12,)) == key
    False
    """
    files = source_modules(*modules, follow_imports=follow_imports)
    parts: list[Any] = []
    for name, path in files.items():
        parts += [name, np.frombuffer(path.read_bytes(), dtype=np.uint8)]
    return content_key(*parts, "extra", *extra)
