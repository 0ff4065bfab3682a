"""results.json / report.html assembly, and the end-to-end ``eikgeo report --quick`` run."""

import json
import math
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from eikgeo import report, report_html
from tests.conftest import REPO_ROOT


class _Cells(HTMLParser):
    """Collects every src/href and every number cell (data-path, data-value, text)."""

    def __init__(self):
        super().__init__()
        self.links, self.cells, self.sections = [], [], []
        self._cell = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("src", "href"):
            if key in attrs:
                self.links.append(attrs[key])
        if tag == "section":
            self.sections.append(attrs.get("id"))
        if tag == "td" and "num" in attrs.get("class", "").split():
            self._cell = [attrs["data-path"], attrs["data-value"], ""]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[2] += data

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.cells.append(tuple(self._cell))
            self._cell = None


def _count_leaves(value):
    """Independent count of displayed values: scalars, and lists of scalars count as one."""
    if isinstance(value, dict):
        return sum(_count_leaves(v) for v in value.values())
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        return sum(_count_leaves(v) for v in value)
    return 1


def check_report(out_dir):
    """The report's contract: links resolve to non-empty files, numbers equal results.json's."""
    out_dir = Path(out_dir)
    results = json.loads((out_dir / "results.json").read_text(encoding="utf-8"))
    parser = _Cells()
    parser.feed((out_dir / "report.html").read_text(encoding="utf-8"))
    local = [link for link in parser.links if not link.startswith("#")]
    assert local, "the report links no files"
    for link in local:
        path = out_dir / link
        assert path.is_file() and path.stat().st_size > 0, f"report.html links missing {link}"
    for data_path, data_value, text in parser.cells:
        path = json.loads(data_path)
        expected = report_html.lookup(results, path)
        assert json.loads(data_value) == expected, path
        assert text == report_html.format_value(expected), path
    assert len(parser.cells) == sum(_count_leaves(e["numbers"]) for e in results.values())
    assert parser.sections == list(results)
    for name, entry in results.items():
        figures = {f["file"] for f in entry["figures"]}
        assert figures <= set(local), f"{name}: figures not shown in the report"
    return results, parser


# --------------------------------------------------------------------------- unit level
@pytest.mark.parametrize("value, text", [
    (True, "true"), (3, "3"), (0.0, "0"), (1234.56789, "1234.57"), (1.5e-7, "1.5000e-07"),
    (2.5e9, "2.5000e+09"), ("abc", "abc"), (None, "null"), ([1, 2.5, "x"], "[1, 2.5, x]"),
])
def test_format_value(value, text):
    assert report_html.format_value(value) == text


def test_format_value_abbreviates_long_lists():
    text = report_html.format_value(list(range(100)))
    assert text.startswith("[0, 1,") and text.endswith("96, 97, 98, 99] (100 values)")


def test_flatten_and_lookup_round_trip():
    numbers = {"a": 1.5, "b": {"c": [1, 2], "d": {"e": "x"}}, "f": [{"g": 1}, {"g": 2.0}], "h": []}
    results = {"p": {"numbers": numbers}}
    leaves = report_html.flatten(numbers)
    assert [p for p, _ in leaves] == [("a",), ("b", "c"), ("b", "d", "e"), ("f", 0, "g"), ("f", 1, "g"),
                                     ("h",)]
    for path, value in leaves:
        assert report_html.lookup(results, ("p", *path)) == value


def test_checked_result_converts_and_flags(tmp_path):
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "ok.png").write_bytes(b"\x89PNG fake but non-empty")
    result = {"part": "p", "title": "T", "data_source": "d",
              "figures": [{"file": "p/ok.png", "caption": "c"}, {"file": "p/gone.png", "caption": ""},
                          {"file": str(tmp_path / "p" / "ok.png"), "caption": "absolute"}],
              "numbers": {"x": np.float64(2.5), "v": np.arange(3), "bad": float("inf")},
              "answers": [{"question": "q", "answer": "a"}, "not a dict"]}
    entry, problems = report.checked_result("p", result, tmp_path)
    assert entry["numbers"] == {"x": 2.5, "v": [0, 1, 2], "bad": "inf"}
    assert type(entry["numbers"]["x"]) is float and type(entry["numbers"]["v"][0]) is int
    assert entry["figures"] == [{"file": "p/ok.png", "caption": "c", "item": ""}]
    assert entry["answers"] == [{"question": "q", "answer": "a"}]
    text = "; ".join(problems)
    assert "p/gone.png is missing" in text and "relative" in text and "numbers.bad is inf" in text
    assert "malformed answer" in text


def test_run_part_missing_and_failing_modules(tmp_path, monkeypatch):
    monkeypatch.setitem(report.PART_MODULES, "maze", "eikgeo._no_such_module_")
    entry = report.run_part("maze", tmp_path)
    assert entry["status"] == "missing" and "eikgeo._no_such_module_" in entry["note"]

    (tmp_path / "fake_broken_part.py").write_text("def run(out_dir, **kw):\n    raise RuntimeError('boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(report.PART_MODULES, "maze", "fake_broken_part")
    entry = report.run_part("maze", tmp_path)
    assert entry["status"] == "failed" and entry["note"] == "RuntimeError: boom"


def test_run_part_lets_input_errors_through(tmp_path, monkeypatch):
    (tmp_path / "fake_input_part.py").write_text(
        "from eikgeo import InputError\n"
        "def run(out_dir, **kw):\n    raise InputError('thing.png not found: gone')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(report.PART_MODULES, "pool", "fake_input_part")
    from eikgeo import InputError

    with pytest.raises(InputError, match="thing.png not found"):
        report.run_part("pool", tmp_path)


def test_write_report_merges_and_escapes(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "f.png").write_bytes(b"x" * 10)
    first = {"a": {"part": "a", "title": "<A & B>", "figures": [{"file": "a/f.png", "caption": "<c>"}],
                   "numbers": {"x": 0.1 + 0.2, "s": "<tag>"}, "answers": [{"question": "q?", "answer": "<b>"}],
                   "data_source": "d", "status": "ok"}}
    report.write_report(tmp_path, first)
    second = {"b": report.missing_result("b", "module eikgeo.b is not available yet")}
    merged = report.write_report(tmp_path, second)
    assert list(merged) == ["a", "b"]
    results, parser = check_report(tmp_path)
    assert results["a"]["numbers"]["x"] == 0.1 + 0.2                 # exact repr survives
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "&lt;A &amp; B&gt;" in page and "<tag>" not in page
    assert "not available yet" in page


# --------------------------------------------------------------------------- end to end
def _eikgeo(*args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "eikgeo.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_report_quick_end_to_end(tmp_path):
    out = tmp_path / "out"
    proc = _eikgeo("report", "--out", str(out), "--quick", "--no-progress", cwd=REPO_ROOT)
    assert proc.returncode in (0, 1), proc.stderr
    results, parser = check_report(out)
    assert list(results) == list(report.PART_MODULES)
    for name in ("maze", "pool", "segment"):
        entry = results[name]
        assert entry["status"] == "ok", entry.get("note")
        assert entry["figures"] and entry["answers"] and entry["numbers"]
    for name, entry in results.items():
        if entry["status"] == "failed":
            pytest.fail(f"part {name} failed: {entry.get('note')}\n{proc.stderr[-3000:]}")
        assert entry["status"] in ("ok", "missing")
    assert proc.returncode == 0
    assert (out / "cache").is_dir()
    gifs = [f for f in results["segment"]["figures"] if f["file"].endswith(".gif")]
    assert len(gifs) >= 4


def test_missing_input_prints_one_line_and_writes_nothing(tmp_path):
    assets = tmp_path / "assets"
    assets.mkdir()
    out = tmp_path / "out"
    proc = _eikgeo("maze", "--out", str(out), "--assets", str(assets), "--no-progress", cwd=REPO_ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "maze.png" in lines[0] and "does not exist" in lines[0]
    assert not (out / "results.json").exists() and not (out / "report.html").exists()


def test_unreadable_input_is_named(tmp_path):
    assets = tmp_path / "assets"
    assets.mkdir()
    (assets / "pool.mat").write_text("this is not a MAT file")
    proc = _eikgeo("pool", "--out", str(tmp_path / "out"), "--assets", str(assets), "--no-progress",
                   cwd=REPO_ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "pool.mat" in lines[0] and "unreadable" in lines[0]
