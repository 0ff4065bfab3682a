"""report.pdf: typeset from the same document as report.html, read back with pypdf."""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from eikgeo.registry import report_parts
from eikgeo.report import build as report
from eikgeo.report import document
from eikgeo.report import pdf as report_pdf
from eikgeo.report.answers import answer, row
from eikgeo.runtime import print_size

pypdf = pytest.importorskip("pypdf")

#: the assignment's items, in order
ITEMS = ("1.1", "1.2", "1.3", "1.4", "1.5", "2.1", "2.2", "2.3", "2.4", "2.5", "2.6", "2.7")
MAX_PAGES = 40


def _png(path, shape, seed):
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.random.default_rng(seed).integers(0, 255, (*shape, 3), dtype=np.uint8)
    Image.fromarray(pixels).save(path)


def synthetic_results(out_dir, *, with_rows=True, validation=True):
    """One entry per part of `eikgeo.registry.report_parts()`, with tiny PNG figures on its
    items."""
    out_dir = Path(out_dir)
    results = {}
    seed = 0
    for part in report_parts():
        if not part.items:  # the Validation section: its own entry below
            continue
        numbers = {"length_px": 123.456789, "ratio": 0.000012345, "count": 42, "flag": True,
                   "nested": {"inner_rel_diff": 0.5, "series": list(range(50))}, "time_s": 1.25}
        figures = []
        for item in part.items:
            for k, shape in enumerate(((40, 90), (60, 40))):
                seed += 1
                file = f"{part.name}/fig_{item}_{k}.png"
                _png(out_dir / file, shape, seed)
                figures.append({"file": file,
                                "caption": f"Figure of item {item} <{k}> & \"quotes\" #$*_",
                                "item": item})
        if part.name == "maze":
            for sub in "abc":
                seed += 1
                file = f"maze/fig_1.1{sub}.png"
                _png(out_dir / file, (30, 60), seed)
                figures.append({"file": file, "caption": f"Maze sub-item {sub}",
                                "item": "1.1" + sub})
        entry = {"part": part.name, "title": part.help, "figures": figures, "numbers": numbers,
                 "answers": [answer(part.items[-1], f"What is the length in {part.name}?",
                                    "The length is {x:.1f} px.", numbers, x="length_px"),
                             {"question": "An answer without item", "answer": "It goes first."}],
                 "data_source": "procedural test data" if part.name == "pool"
                 else f"/data/{part.name}",
                 "status": "ok", "seconds": 1.5}
        if with_rows:
            entry["rows"] = [row(part.items[0], "Length of the path", "length_px", unit="px",
                                 digits=4),
                             row(part.items[-1], "A small ratio", "ratio", digits=2),
                             row(part.items[-1], "Inner difference", ["nested", "inner_rel_diff"])]
        results[part.name] = entry
    results["segment"]["status"] = "failed"
    results["segment"]["note"] = "RuntimeError: boom"
    if validation:
        numbers = {"maze_max_rel_diff": 1e-12, "maze_ours_s": 0.01, "maze_ref_s": 0.5}
        results["validation"] = {
            "part": "validation", "title": "Validation", "figures": [], "numbers": numbers,
            "rows": [row("Grid, order 1, against eikonalfm", "Maze: max relative difference",
                         "maze_max_rel_diff"),
                     row("Grid, order 1, against eikonalfm", "Maze: our time", "maze_ours_s",
                         unit="s")],
            "answers": [], "data_source": "test", "status": "ok", "seconds": 0.1}
    return results


def pdf_text(path):
    reader = pypdf.PdfReader(str(path))
    return reader, [page.extract_text() for page in reader.pages]


def count_images(reader):
    return sum(len(page.images) for page in reader.pages)


def check_pdf(out_dir):
    """Items in order, every figure embedded with its caption, page limit, extractable text."""
    out_dir = Path(out_dir)
    results = json.loads((out_dir / "results.json").read_text(encoding="utf-8"))
    reader, pages = pdf_text(out_dir / "report.pdf")
    assert len(pages) <= MAX_PAGES
    text = "\n".join(pages)
    assert len(text) > 1000, "no extractable text"
    flat = re.sub(r"\s+", " ", text)
    position = 0
    # the headings, after the table of contents (which lists them once already)
    body = flat[flat.index("Introduction", flat.index("Contents") + 10) + 10:]
    for item in ITEMS:
        title = document.ITEMS[item][0]
        heading = f"{item} {title}"
        found = body.find(heading, position)
        assert found >= 0, f"heading {heading!r} missing or out of order"
        position = found
    assert body.find(f"{document.VALIDATION_NUMBER} {document.VALIDATION_TITLE}",
                     position) > position
    figures = [f for name, entry in results.items() for f in entry.get("figures", [])
               if not f.get("html_only")]  # an animation is report.html's only
    assert count_images(reader) >= len(figures)
    for k in range(1, len(figures) + 1):
        assert f"Figure {k}." in flat, f"Figure {k} has no caption in the PDF"
    return results, flat


# --------------------------------------------------------------------------- unit level
@pytest.mark.parametrize("text", ['plain', 'quote " and \\ backslash', "#let x = 1", "$x$ *b* _i_",
                                  "line\nbreak\ttab", "]) [( <a> @ref ~ // comment /* c */"])
def test_typst_string_is_literal(tmp_path, text):
    source = f"#let s = {report_pdf.typst_string(text)}\n#s"
    pdf = report_pdf.compile_pdf(source + "\n", tmp_path)
    (tmp_path / "t.pdf").write_bytes(pdf)
    _, pages = pdf_text(tmp_path / "t.pdf")
    got = re.sub(r"\s+", "", pages[0])
    assert got == re.sub(r"\s+", "", text)


def test_compile_error_is_reported(tmp_path):
    with pytest.raises(report_pdf.PdfError, match="typst could not compile"):
        report_pdf.compile_pdf("#image(\"/no/such.png\")", tmp_path)


def test_format_quantity():
    f = document.format_quantity
    assert f(123.456789, 4) == "123.5" and f(0.5, 3) == "0.5" and f(42, 3) == "42"
    assert f(0.000012345, 2) == "1.2 × 10⁻⁵" and f(2.5e9, 3) == "2.50 × 10⁹"
    assert f(True) == "yes" and f([1, 2.25], 2) == "1, 2.2" and f(0.0) == "0" and f(None) == "—"
    assert f(99999.4, 3) == "99999" and f(12.3456, 3) == "12.3" and f(1.5e5, 2) == "1.5 × 10⁵"
    assert f(-2.345e-5, 2) == "−2.3 × 10⁻⁵"


def test_prose_writes_e_notation_with_minus_signs():
    assert document.prose("residual -2.3e-05, gap 4.5e+04") == "residual −2.3 × 10⁻⁵, gap 4.5 × 10⁴"


def test_label_from_key_reads_as_words():
    assert document.label_from_key(("fmm_path_length_s",)) == ("FMM path length", "s")
    label, unit = document.label_from_key(("graph8w_s2t_euclidean_length",))
    assert "_" not in label and unit == ""
    assert document.label_from_key(("images", "horse", "iou")) == ("Images: horse: IoU", "")


# --------------------------------------------------------------------------- synthetic report
def test_synthetic_report_pdf(tmp_path):
    results = synthetic_results(tmp_path)
    merged = report.write_report(tmp_path, results, merge=False, meta={"command": "eikgeo test"})
    assert "_report" not in merged
    written, flat = check_pdf(tmp_path)
    assert "Command eikgeo test" in flat and "python" in flat
    assert "Length of the path 123.5 px" in flat            # a row: label, rounded value, unit
    assert "failed in this run: RuntimeError: boom" in flat
    assert "built-in data" in flat                          # the pool ran on procedural data
    assert "What is the length in maze?" in flat and "The length is 123.5 px." in flat
    assert "#$*_" in flat                                   # captions are text, not markup
    assert "Maze: max relative difference" in flat


def test_document_places_figures_rows_and_answers_by_item(tmp_path):
    results = synthetic_results(tmp_path)
    model = document.build_document(results, {}, tmp_path)
    sections = {s.number: s for s in model.walk()}
    figures_b = [b for b in sections["1.1b"].blocks if isinstance(b, document.Figure)]
    assert [f.caption for f in figures_b] == ["Maze sub-item b"]
    numbers = [f.number for f in model.figures()]
    assert numbers == list(range(1, len(numbers) + 1))
    spectral_last = sections["2.5"]
    answers = [b for b in spectral_last.blocks if isinstance(b, document.Answers)]
    assert answers and answers[0].items[0].answer == "The length is 123.5 px."
    first = [b for b in sections["2.1"].blocks if isinstance(b, document.Answers)]
    assert first[0].items[0].question == "An answer without item"
    tables = [b for b in sections["2.5"].blocks if isinstance(b, document.Table)]
    assert [r.label for r in tables[0].rows] == ["A small ratio", "Inner difference"]
    assert [s.number for s in model.items()] == list(ITEMS)


def test_fallback_table_without_rows_uses_words(tmp_path):
    results = synthetic_results(tmp_path, with_rows=False)
    model = document.build_document(results, {}, tmp_path)
    maze = next(s for s in model.walk() if s.number == "1.1")
    table = next(b for b in maze.blocks if isinstance(b, document.Table))
    labels = [r.label for r in table.rows]
    assert "Length (px)" not in labels and "Length" in labels and "Time" in labels
    assert all("_" not in label and "›" not in label for label in labels)
    assert not any(r.path[-1] == "series" for r in table.rows)   # a 50-value list stays in JSON


def test_missing_part_and_validation_say_so(tmp_path):
    results = synthetic_results(tmp_path, validation=False)
    del results["classify"]
    report.write_report(tmp_path, results, merge=False)
    _, pages = pdf_text(tmp_path / "report.pdf")
    flat = re.sub(r"\s+", " ", "\n".join(pages))
    assert "Part 'classify' was not run" in flat
    assert "pip install -e ." in flat and "[oracles]" not in flat


def _recorded_png(path, width_in, aspect, texts=(("a label", 8.0),)):
    """A PNG as `save_figure` writes it: ``width_in`` × PRINT_DPI pixels wide, with its record."""
    from PIL import Image, PngImagePlugin

    width = round(width_in * print_size.PRINT_DPI)
    info = PngImagePlugin.PngInfo()
    info.add_text(print_size.METADATA_KEY, print_size.encode_texts(list(texts), width_in))
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", (width, round(width / aspect)), (200, 30, 30)).save(path, pnginfo=info)


def image_widths_pt(reader):
    """Printed width (points) of every image drawn in the PDF, in page order: the scale of the
    transformation Typst sets just before drawing it."""
    from pypdf.generic import ContentStream

    widths = []
    for page in reader.pages:
        last = None
        for operands, op in ContentStream(page.get_contents(), reader).operations:
            if op == b"cm":
                last = float(operands[0])
            elif op == b"Do" and last is not None:
                widths.append(last)
    return widths


def test_figures_are_printed_at_their_placed_width(tmp_path):
    """Half-width figures side by side at half width, full-width ones at the text width, an image
    without record at the text width (narrower only when it would be too tall): never shrunk to
    the room left on a page."""
    results = synthetic_results(tmp_path)
    for part in ("maze", "pool"):
        results[part]["figures"] = []
    widths = {"half_a.png": (print_size.HALF_WIDTH_IN * 0.95, 1.3),
              "half_b.png": (print_size.HALF_WIDTH_IN, 1.0),
              "full.png": (print_size.FULL_WIDTH_IN * 0.98, 2.0),
              "wide_drawn.png": (9.0, 2.0)}
    for name, (width_in, aspect) in widths.items():
        _recorded_png(tmp_path / "maze" / name, width_in, aspect)
        results["maze"]["figures"].append({"file": f"maze/{name}", "caption": name,
                                           "item": "1.1a"})
    _png(tmp_path / "pool" / "tall.png", (400, 100), 7)  # no record, 4 × taller than wide
    results["pool"]["figures"].append({"file": "pool/tall.png", "caption": "tall"})
    _recorded_png(tmp_path / "maze" / "lone_half.png", print_size.HALF_WIDTH_IN, 1.0)
    results["maze"]["figures"].append({"file": "maze/lone_half.png", "caption": "lone half",
                                       "item": "1.1a"})
    _png(tmp_path / "pool" / "anim.png", (40, 40), 3)  # report.html's only
    results["pool"]["figures"].append({"file": "pool/anim.png", "caption": "animated",
                                       "html_only": True})
    model = document.build_document(results, {}, tmp_path)
    placed = {f.file: f for f in model.figures()}
    half, full = print_size.HALF_WIDTH_IN, print_size.FULL_WIDTH_IN
    assert placed["maze/half_a.png"].placed_width_in == half
    assert placed["maze/half_b.png"].half_width and placed["maze/full.png"].placed_width_in == full
    assert placed["maze/wide_drawn.png"].scale == pytest.approx(full / 9.0)
    tall = placed["pool/tall.png"]
    assert not tall.recorded and tall.placed_width_in == pytest.approx(
        print_size.MAX_PRINTED_HEIGHT_IN / 4)
    source = report_pdf.render_typst(model, tmp_path)
    pair = re.search(r"grid\(columns: 2.*half_a\.png.*half_b\.png", source)
    assert pair, "two consecutive half-width figures are not set side by side"
    beside = re.search(r"grid\(columns: \([0-9.]+in, 1fr\).*lone_half\.png.*lone half", source)
    assert beside, "a half-width figure without a partner has no caption beside it"
    assert "anim.png" not in source
    anim = next(f for f in model.figures() if f.html_only)
    assert anim.label == "Animation 1"
    pdf, pages, _ = report_pdf.fitted_pdf(model, tmp_path)
    (tmp_path / "a.pdf").write_bytes(pdf)
    reader = pypdf.PdfReader(str(tmp_path / "a.pdf"))
    assert pages == len(reader.pages) <= MAX_PAGES
    printed = image_widths_pt(reader)
    expected = [72 * f.placed_width_in for f in model.figures() if not f.html_only]
    assert printed == pytest.approx(expected, abs=0.05)


def test_typst_failure_keeps_html_and_json(tmp_path, monkeypatch, capsys):
    results = synthetic_results(tmp_path)
    (tmp_path / "report.pdf").write_bytes(b"old")

    def broken(source, out_dir):
        raise report_pdf.PdfError("typst could not compile the report: simulated")

    monkeypatch.setattr(report_pdf, "compile_pdf", broken)
    merged = report.write_report(tmp_path, results, merge=False)
    assert merged["_report"]["pdf_error"].endswith("simulated")
    assert "report.pdf not written" in capsys.readouterr().err
    assert not (tmp_path / "report.pdf").exists()
    assert (tmp_path / "report.html").stat().st_size > 0
    assert "_report" not in json.loads((tmp_path / "results.json").read_text())

# The PDF of a real `eikgeo report --quick` run is checked with check_pdf (and opened in the
# browser) by tests/eikgeo/test_report.py::test_report_quick_end_to_end, one run for both.


def test_figures_sit_below_their_items_heading(quick_report):
    """A figure set on the page of its item's heading is printed below the heading (top floats
    put six figures of a --quick run above theirs)."""
    from tests.eikgeo.figure_order import figures_above_their_heading, have_pdftotext

    if not have_pdftotext():
        if os.environ.get("CI"):
            pytest.fail("pdftotext (poppler-utils) is needed to read the report's layout")
        pytest.skip("pdftotext (poppler-utils) is not installed")
    checked, above = figures_above_their_heading(quick_report.out)
    results = json.loads((quick_report.out / "results.json").read_text(encoding="utf-8"))
    printed = sum(not f.get("html_only") for entry in results.values()
                  for f in entry.get("figures", []))
    assert checked >= 0.9 * printed, f"only {checked} of {printed} figures found in the text"
    assert not above, above
