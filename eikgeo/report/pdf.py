"""The PDF of the report: `eikgeo.report.document` rendered to Typst markup and compiled with
``typst``.

Why Typst: the ``typst`` wheel on PyPI carries the whole typesetter (and its fonts) for every
common platform, so ``pip install`` alone gives a typed PDF with real math, without LaTeX, a
browser or any system package. All text from the results is passed to Typst as string literals
(``#"..."``), never as markup, so no character of a caption or an answer can change the layout;
formulas are the fixed Typst math of `eikgeo.report.document.ITEMS`. Images are referenced by their
path relative to the output folder, which is the compilation root.
"""

import re
from pathlib import Path

from eikgeo.report import document as doc
from eikgeo.runtime import print_size

#: A4 text width with 2 cm margins (cm)
TEXT_WIDTH_CM = 17.0
#: the assignment's page budget
MAX_PAGES = 40
#: the gap between two half-width figures side by side (inches): the text width less two halves
PAIR_GAP_IN = print_size.FULL_WIDTH_IN - 2 * print_size.HALF_WIDTH_IN
#: tables with more rows are set as two label/value column pairs
WIDE_TABLE_ROWS = 10


class PdfError(RuntimeError):
    """Typst could not compile the report (the message says why)."""


def typst_string(text):
    """A Typst string literal holding ``text`` exactly."""
    text = str(text)
    escaped = (text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
               .replace("\r", "\\r").replace("\t", "\\t"))
    return f'"{escaped}"'


def _caption(fig):
    text = fig.caption
    if Path(fig.file).suffix.lower() == ".gif":
        text += " (First frame of the animation; report.html shows it animated.)"
    return text


def _missing(fig, out_dir):
    return not fig.readable or (out_dir is not None and not (Path(out_dir) / fig.file).is_file())


def _cell(fig):
    """A figure printed exactly ``fig.placed_width_in`` wide, its caption as wide as it."""
    caption = f'strong({typst_string(fig.label + ".")}) + " " + {typst_string(_caption(fig))}'
    path = typst_string("/" + Path(fig.file).as_posix().lstrip("/"))
    width = f"{fig.placed_width_in:.4f}in"
    return (f"block(width: {width}, figure(image({path}, width: {width}), numbering: none, "
            f"caption: {caption}))")


def _beside(fig):
    """A half-width figure without a partner: printed at its placed width with its caption in the
    other half of the row, so the half page beside it is not left blank."""
    caption = (f'text(size: 9pt, strong({typst_string(fig.label + ".")}) + " " + '
               f"{typst_string(_caption(fig))})")
    path = typst_string("/" + Path(fig.file).as_posix().lstrip("/"))
    width = f"{fig.placed_width_in:.4f}in"
    return (f"grid(columns: ({width}, 1fr), column-gutter: {PAIR_GAP_IN:.4f}in, "
            f"align: (center + horizon, left + horizon), image({path}, width: {width}), "
            f"{caption})")


def _float(body):
    """A float at the bottom of the page (the next one if it does not fit), so text fills the room
    a figure leaves instead of a gap. Bottom, not top: a top float set on the page of its item's
    heading went above that heading (6 figures of a --quick run); below the text it never does."""
    return f"#place(bottom, float: true, clearance: 1.2em, align(center, {body}))\n"


def _figures(figs, out_dir):
    """A run of consecutive figures, each at its placed width: two half-width figures in a row side
    by side, a half-width one without a partner with its caption beside it, every other one alone;
    a missing one as a note in the text; an HTML-only one left out."""
    out, pending = [], None
    for fig in figs:
        if fig.html_only:  # another figure stands for it on paper
            continue
        if _missing(fig, out_dir):
            text = (f"{fig.label}: figure file {fig.file} is missing or not a readable image. "
                    f"{fig.caption}")
            out.append('#block(fill: rgb("#fff3f3"), inset: 6pt, width: 100%, '
                       f'{typst_string(text)})\n')
            continue
        if not fig.half_width:
            if pending is not None:
                out.append(_float(_beside(pending)))
                pending = None
            out.append(_float(_cell(fig)))
        elif pending is None:
            pending = fig
        else:
            out.append(_float(f"grid(columns: 2, column-gutter: {PAIR_GAP_IN:.4f}in, align: top, "
                              f"{_cell(pending)}, {_cell(fig)})"))
            pending = None
    if pending is not None:
        out.append(_float(_beside(pending)))
    return out


_NOTE_FILL = {"missing": "#fff0f0", "failed": "#fff0f0", "builtin": "#fff8e6", "cache": "#eef4ff",
              "info": "#f2f2f2"}


def _block(block):
    if isinstance(block, doc.Paragraph):
        return f"#{typst_string(block.text)}\n\n"
    if isinstance(block, doc.Math):
        return f"$ {block.typst} $\n\n"
    if isinstance(block, doc.Note):
        fill = _NOTE_FILL.get(block.kind, "#f2f2f2")
        return (f'#block(fill: rgb("{fill}"), inset: 6pt, radius: 2pt, width: 100%, '
                f"{typst_string(block.text)})\n\n")
    if isinstance(block, doc.Table):
        cells = [f"  {typst_string(row.label)}, {typst_string(row.text)}," for row in block.rows]
        wide = len(block.rows) > WIDE_TABLE_ROWS
        if wide:  # long tables in two column pairs, read row by row
            columns, align, size = "(1fr, auto, 1fr, auto)", "(left, right, left, right)", "8pt"
        else:
            columns, align, size = "(1fr, auto)", "(left, right)", "9pt"
        return ("#block(breakable: true, width: 100%)[\n"
                f"#text(style: \"italic\", size: 9pt, {typst_string(block.caption)})\n"
                f"#text(size: {size}, table(columns: {columns}, stroke: (x: none, y: 0.4pt + "
                f"luma(200)), inset: (x: 4pt, y: 2.2pt), align: {align},\n" + "\n".join(cells)
                + "\n))\n]\n\n")
    if isinstance(block, doc.Answers):  # a question is kept on the page of its answer (sticky)
        out = []
        for qa in block.items:
            out.append("#block(above: 0.9em, below: 0.3em, sticky: true, "
                       f"strong({typst_string(qa.question)}))\n#{typst_string(qa.answer)}\n\n")
        return "".join(out)
    raise TypeError(f"unknown block {type(block).__name__}")


def _section(section, out_dir):
    out = []
    heading = f"heading(level: {section.level}, {typst_string(section.heading)})"
    if section.level == 1:
        # the figures of the section before are set before it, on its own pages; the heading is
        # a float at the top of its new page, above any text and figure of the page
        out.append("#place.flush()\n#pagebreak(weak: true)\n"
                   f"#place(top, float: true, clearance: 0.9em, {heading})\n")
    elif section.level == 2:
        # an item's figures are set before the next item's heading: a figure that floated past
        # it would sit among another question's answers
        out.append(f"#place.flush()\n#{heading}\n")
    else:
        out.append(f"#{heading}\n")
    blocks = section.blocks
    i = 0
    while i < len(blocks):
        if isinstance(blocks[i], doc.Figure):
            j = i
            while j < len(blocks) and isinstance(blocks[j], doc.Figure):
                j += 1
            out.extend(_figures(blocks[i:j], out_dir))
            out.append("\n")
            i = j
            continue
        out.append(_block(blocks[i]))
        i += 1
    for child in section.children:
        out.extend(_section(child, out_dir))
    return out


_PREAMBLE = """#set document(title: {title})
#set page(paper: "a4", margin: (x: 2cm, y: 2cm), numbering: "1")
#set text(size: 10.5pt, lang: "en")
#set par(justify: true)
#set heading(numbering: none)
#show heading.where(level: 1): set text(size: 16pt)
#show heading.where(level: 2): set text(size: 13pt)
#show heading.where(level: 3): set text(size: 11pt)
#show figure.caption: set text(size: 9pt)
#show figure: set block(above: 0.8em, below: 0.8em)
"""


def render_typst(document, out_dir=None):
    """The Typst source of a :class:`eikgeo.report.document.Document`, every figure printed at its
    ``placed_width_in``."""
    out = [_PREAMBLE.format(title=typst_string(document.title))]
    out.append("#page(numbering: none)[\n#v(3cm)\n"
               "#align(center, text(size: 22pt, weight: \"bold\", "
               f"{typst_string(document.title)}))\n#align(center, text(size: 13pt, "
               f"{typst_string(document.subtitle)}))\n#v(1.5cm)\n#text(size: 9.5pt, table(columns: "
               "(auto, 1fr), stroke: none, inset: (x: 4pt, y: 3pt),\n")
    for label, value in document.meta:
        out.append(f"  strong({typst_string(label)}), {typst_string(value)},\n")
    out.append("))\n]\n")
    out.append("#outline(title: \"Contents\", depth: 2)\n\n")
    out.append(f"#heading(level: 1, {typst_string('Introduction')})\n")
    for block in document.intro:
        out.append(_block(block))
    for section in document.sections:
        out.extend(_section(section, out_dir))
    return "".join(out)


def compile_pdf(source, out_dir):
    """PDF bytes of Typst ``source`` with ``out_dir`` as the root for image paths.

    Raises
    ------
    PdfError
        ``typst`` is not installed or the compilation failed; the message holds Typst's.
    """
    try:
        # imported here, not at the top: a broken typst install must cost the PDF only (a
        # PdfError), never results.json and report.html, which eikgeo.report.build writes without it
        import typst
    except ImportError as exc:
        raise PdfError(f"the `typst` package is not installed ({exc}); pip install typst") from None
    try:
        # pdf_tags=False: typst-pdf 0.15.1 fails on tagging floating figures ("parent group")
        return typst.compile(source.encode("utf-8"), root=str(Path(out_dir).resolve()),
                             ignore_system_fonts=True, pdf_tags=False)
    except Exception as exc:  # typst raises its own TypstError; keep its message
        raise PdfError(f"typst could not compile the report: {type(exc).__name__}: {exc}") from exc


def page_count(pdf):
    """Number of pages of PDF bytes written by Typst (its page tree's /Count), or None."""
    found = re.search(rb"/Type\s*/Pages\b[^>]*?/Count\s+(\d+)", pdf)
    return int(found.group(1)) if found else None


def fitted_pdf(document, out_dir, *, max_pages=MAX_PAGES):
    """(pdf bytes, pages, None): the report with every figure at its placed width.

    Figures are never shrunk to meet the page budget (their lettering would shrink below
    `print_size.MIN_PRINTED_PT`); ``max_pages`` is only what the caller compares ``pages`` with.
    The third value, once the figure height tried, is kept for the callers' unpacking.
    """
    del max_pages
    pdf = compile_pdf(render_typst(document, out_dir), out_dir)
    return pdf, page_count(pdf), None
