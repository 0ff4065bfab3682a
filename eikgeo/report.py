"""Assemble ``results.json`` and a one-page ``report.html`` from the parts' result dicts.

Every part module ``eikgeo/<module>.py`` exposes
``run(out_dir, *, quick=False, cache_dir=None, progress=True, **inputs) -> dict`` returning::

    {"part": str, "title": str,
     "figures": [{"file": path relative to out_dir, "caption": str}, ...],
     "numbers": {name: JSON value}, "answers": [{"question": str, "answer": str}, ...],
     "data_source": str}

The report adds ``status`` ("ok", "missing" or "failed"), ``seconds`` and, when something is
wrong, ``note`` to each entry of ``results.json``.

Numbers in the HTML are rendered from the very values written to ``results.json``: each number
cell carries ``data-path`` (the JSON list of keys from the part down to the value) and
``data-value`` (``json.dumps`` of the value, i.e. its exact ``repr`` for floats), and its text is
``format_value(value)``; `tests/eikgeo/test_report.py` checks all three against ``results.json``.
"""

import html
import importlib
import importlib.util
import json
import math
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from eikgeo._io import write_json, write_text

#: Part name (CLI command) -> module, in report order.
PART_MODULES = {
    "maze": "eikgeo.maze",
    "pool": "eikgeo.pool",
    "segment": "eikgeo.segmentation",
    "mds": "eikgeo.canonical_forms",
    "fps": "eikgeo.sampling",
    "spectral": "eikgeo.spectral_figures",
    "classify": "eikgeo.classification",
    "scale-invariance": "eikgeo.scale_invariance",
}
#: Part-specific keyword inputs, beyond the common ``assets``, ``faust`` and ``jobs``.
PART_OPTIONS = {"segment": ("image", "box", "sigma")}
#: Lists longer than this are shown abbreviated (head … tail) in the HTML.
LIST_DISPLAY_MAX = 16


# --------------------------------------------------------------------------- running parts
def load_part(name):
    """The module of part ``name``, or None when that module does not exist (yet)."""
    module_name = PART_MODULES[name]
    if importlib.util.find_spec(module_name) is None:
        return None
    return importlib.import_module(module_name)


def missing_result(name, note, status="missing"):
    """Placeholder entry for a part that could not produce results."""
    return {"part": name, "title": name, "figures": [], "numbers": {}, "answers": [],
            "data_source": "", "status": status, "note": note}


def run_part(name, out_dir, *, quick=False, cache_dir=None, progress=True, **inputs):
    """Import part ``name`` lazily, run it, and return its checked, JSON-ready result dict.

    `eikgeo.InputError` (a missing or unreadable input file) propagates to the caller; a missing
    module gives a "missing" entry; any other exception is recorded as "failed" with its message.
    """
    from eikgeo._io import InputError

    module = load_part(name)
    if module is None:
        return missing_result(name, f"module {PART_MODULES[name]} is not available yet")
    clock = time.perf_counter()
    try:
        result = module.run(out_dir, quick=quick, cache_dir=cache_dir, progress=progress, **inputs)
    except InputError:
        raise
    except Exception as exc:  # a bug in one part must not lose the others' report
        traceback.print_exc(file=sys.stderr)
        entry = missing_result(name, f"{type(exc).__name__}: {exc}", status="failed")
        entry["seconds"] = round(time.perf_counter() - clock, 3)
        return entry
    entry, problems = checked_result(name, result, out_dir)
    entry["status"] = "failed" if problems else "ok"
    entry["seconds"] = round(time.perf_counter() - clock, 3)
    if problems:
        entry["note"] = "; ".join(problems)
    return entry


def to_jsonable(value, problems, where):
    """Plain JSON value: numpy scalars/arrays converted, non-finite floats turned into strings."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v, problems, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [to_jsonable(v, problems, f"{where}[{i}]") for i, v in enumerate(list(value))]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        problems.append(f"{where} is {value}, stored as a string")
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    problems.append(f"{where} has type {type(value).__name__}, stored as its str()")
    return str(value)


def checked_result(name, result, out_dir):
    """(entry, problems): the result coerced to the contract, and what had to be fixed."""
    problems = []
    if not isinstance(result, dict):
        return missing_result(name, f"run() returned {type(result).__name__}, not a dict",
                              "failed"), ["not a dict"]
    entry = {
        "part": str(result.get("part", name)),
        "title": str(result.get("title", name)),
        "data_source": str(result.get("data_source", "")),
        "numbers": to_jsonable(result.get("numbers", {}), problems, "numbers"),
        "answers": [],
        "figures": [],
    }
    for key in ("part", "title", "figures", "numbers", "answers", "data_source"):
        if key not in result:
            problems.append(f"result has no {key!r}")
    for qa in result.get("answers", []):
        if isinstance(qa, dict) and {"question", "answer"} <= set(qa):
            entry["answers"].append({"question": str(qa["question"]), "answer": str(qa["answer"])})
        else:
            problems.append(f"malformed answer {qa!r:.80}")
    out_dir = Path(out_dir)
    for fig in result.get("figures", []):
        file = Path(str(fig.get("file", ""))) if isinstance(fig, dict) else None
        if file is None or file.is_absolute() or ".." in file.parts:
            problems.append(f"figure entry {fig!r:.80} needs a path relative to the output folder")
            continue
        path = out_dir / file
        if not path.is_file() or path.stat().st_size == 0:
            problems.append(f"figure {file.as_posix()} is missing or empty")
            continue
        entry["figures"].append({"file": file.as_posix(), "caption": str(fig.get("caption", ""))})
    return entry, problems


# --------------------------------------------------------------------------- results.json
def read_results(out_dir):
    """The parts already recorded in ``out_dir/results.json`` ({} if absent or unreadable)."""
    path = Path(out_dir) / "results.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def ordered(results):
    """Parts in report order (known parts first, in `PART_MODULES` order)."""
    known = [p for p in PART_MODULES if p in results]
    return {p: results[p] for p in known + sorted(set(results) - set(known))}


def write_report(out_dir, results, *, merge=True, meta=None):
    """Write ``results.json`` then ``report.html`` (both atomically); return the merged results."""
    out_dir = Path(out_dir)
    merged = read_results(out_dir) if merge else {}
    merged.update(results)
    merged = ordered(merged)
    write_json(out_dir / "results.json", merged)
    write_text(out_dir / "report.html", render_html(merged, out_dir, meta=meta))
    return merged


# --------------------------------------------------------------------------- HTML
def format_value(value):
    """The text shown for a JSON value in the report."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value == 0 or 1e-3 <= abs(value) < 1e6:
            return f"{value:.6g}"
        return f"{value:.4e}"
    if isinstance(value, list):
        items = value
        if len(value) > LIST_DISPLAY_MAX:
            head, tail = value[:LIST_DISPLAY_MAX - 4], value[-4:]
            return ("[" + ", ".join(format_value(v) for v in head) + ", …, "
                    + ", ".join(format_value(v) for v in tail) + f"] ({len(value)} values)")
        return "[" + ", ".join(format_value(v) for v in items) + "]"
    if value is None:
        return "null"
    return str(value)


def _is_leaf(value):
    if isinstance(value, dict):
        return False
    if isinstance(value, list):
        return all(not isinstance(v, (dict, list)) for v in value)
    return True


def flatten(numbers, prefix=()):
    """(path, value) for every leaf: scalars and lists of scalars; dicts and nested lists recurse."""
    if _is_leaf(numbers) and prefix:
        return [(prefix, numbers)]
    items = numbers.items() if isinstance(numbers, dict) else enumerate(numbers)
    out = []
    for key, value in items:
        out.extend(flatten(value, prefix + (key,)))
    return out


def lookup(results, path):
    """The value at ``path`` = (part, key, key-or-index, ...) inside ``results[part]["numbers"]``."""
    value = results[path[0]]["numbers"]
    for key in path[1:]:
        value = value[key]
    return value


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:1180px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{margin-bottom:.2em} h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}
figure{margin:1em 0;display:inline-block;max-width:100%;vertical-align:top}
figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#555;max-width:1100px}
table.numbers{border-collapse:collapse;font-size:.85em;margin:.5em 0}
table.numbers td,table.numbers th{border:1px solid #ddd;padding:2px 8px;text-align:left}
table.numbers td.num{font-family:ui-monospace,Menlo,monospace}
.status-missing,.status-failed{background:#fff3f3;border-left:4px solid #d33;padding:.5em 1em}
dt{font-weight:600;margin-top:.6em} dd{margin-left:1.2em}
.meta{color:#666;font-size:.9em}
"""


def render_html(results, out_dir, *, meta=None):
    """One HTML page: a section per part with figures, a table of numbers and the Q&A.

    Only figures whose files exist under ``out_dir`` are referenced.
    """
    out_dir = Path(out_dir)
    esc = html.escape
    lines = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>eikonal-geometry: assignment report</title>", f"<style>{_CSS}</style>",
             "</head><body>", "<h1>The Eikonal equation &amp; spectral geometry</h1>"]
    meta = meta or {}
    info = ", ".join(f"{esc(str(k))}: {esc(str(v))}" for k, v in meta.items())
    lines.append(f'<p class="meta">Generated by <code>eikgeo</code>{"; " + info if info else ""}. '
                 'All numbers below are read from <a href="results.json">results.json</a>.</p>')
    lines.append("<nav><ul>")
    for name, entry in results.items():
        lines.append(f'<li><a href="#{esc(name)}">{esc(entry.get("title", name))}</a>'
                     f' <span class="meta">({esc(entry.get("status", "ok"))})</span></li>')
    lines.append("</ul></nav>")
    for name, entry in results.items():
        lines.extend(_section(name, entry, out_dir))
    lines.append("</body></html>")
    return "\n".join(lines) + "\n"


def _section(name, entry, out_dir):
    esc = html.escape
    out = [f'<section id="{esc(name)}">',
           f'<h2>{esc(entry.get("title", name))} <small class="meta">[{esc(name)}]</small></h2>']
    status = entry.get("status", "ok")
    if status != "ok" or entry.get("note"):
        out.append(f'<p class="status-{esc(status)}"><b>{esc(status)}</b>: '
                   f'{esc(entry.get("note", ""))}</p>')
    if entry.get("data_source"):
        out.append(f'<p class="meta">Data: {esc(entry["data_source"])}'
                   + (f'; {entry["seconds"]:.1f} s' if isinstance(entry.get("seconds"), (int, float))
                      else "") + "</p>")
    for fig in entry.get("figures", []):
        file = fig.get("file", "")
        if not (out_dir / file).is_file():
            out.append(f'<p class="status-failed">figure {esc(file)} is missing</p>')
            continue
        out.append(f'<figure><img src="{esc(file, quote=True)}" alt="{esc(fig.get("caption", ""), quote=True)}" '
                   f'loading="lazy"><figcaption>{esc(fig.get("caption", ""))}</figcaption></figure>')
    leaves = flatten(entry.get("numbers", {}))
    if leaves:
        out.append('<table class="numbers"><tr><th>quantity</th><th>value</th></tr>')
        for path, value in leaves:
            label = " › ".join(str(p) for p in path)
            data_path = json.dumps([name, *path], ensure_ascii=False)
            out.append(f"<tr><th>{esc(label)}</th>"
                       f'<td class="num" data-path="{esc(data_path, quote=True)}" '
                       f'data-value="{esc(json.dumps(value, ensure_ascii=False), quote=True)}">'
                       f"{esc(format_value(value))}</td></tr>")
        out.append("</table>")
    if entry.get("answers"):
        out.append("<dl>")
        for qa in entry["answers"]:
            out.append(f"<dt>{esc(qa['question'])}</dt><dd>{esc(qa['answer'])}</dd>")
        out.append("</dl>")
    out.append("</section>")
    return out
