"""Where a report PDF prints each figure against its item's heading: a figure of an item (a level-2
section) set on the page of that item's heading must sit below the heading, never above it.

Words and their positions come from poppler's ``pdftotext -bbox``; a figure is found by its caption
("Figure N." and the caption's first words), a heading by its words, the last occurrence of each
(the Contents page lists the headings first).

    python -m tests.eikgeo.figure_order OUT_DIR     # the report.pdf of a report run in OUT_DIR
"""

import html
import re
import shutil
import subprocess
import sys
from pathlib import Path

from eikgeo.report import document as doc
from eikgeo.report.build import read_results

#: words of a caption matched after "Figure N." (enough to tell it from a mention in the text)
CAPTION_WORDS = 3
#: words of a heading matched (its number and the first words of its title)
HEADING_WORDS = 5


def have_pdftotext():
    return shutil.which("pdftotext") is not None


def pdf_words(pdf):
    """``[(page, y_top, word)]`` of a PDF file, in reading order, pages from 1."""
    text = subprocess.run(["pdftotext", "-bbox", str(pdf), "-"], capture_output=True, text=True,
                          check=True).stdout
    words = []
    for page, body in enumerate(text.split("<page ")[1:], 1):
        for found in re.finditer(r'yMin="([\d.]+)"[^>]*>([^<]*)</word>', body):
            words.append((page, float(found.group(1)), html.unescape(found.group(2))))
    return words


def _last_position(words, sequence):
    """(page, y) of the last place where ``sequence`` of words is printed, or None."""
    texts = [w[2] for w in words]
    n = len(sequence)
    for i in range(len(texts) - n, -1, -1):
        if texts[i:i + n] == sequence:
            return words[i][:2]
    return None


def item_figures(document):
    """``[(figure, item heading)]`` of every figure printed in the PDF that belongs to an item."""
    found = []

    def walk(section, item):
        item = section.heading if section.level == 2 else item
        for block in section.blocks:
            if isinstance(block, doc.Figure) and not block.html_only and item is not None:
                found.append((block, item))
        for child in section.children:
            walk(child, item)

    for section in document.sections:
        walk(section, None)
    return found


def figures_above_their_heading(out_dir):
    """``(checked, [(figure label, page, heading)])``: the figures of ``out_dir/report.pdf``
    printed above their item's heading on the heading's page; ``checked`` counts the figures
    whose caption and heading were both found."""
    out_dir = Path(out_dir)
    document = doc.build_document(read_results(out_dir), {"versions": {}}, out_dir)
    words = pdf_words(out_dir / "report.pdf")
    checked, above = 0, []
    for figure, heading in item_figures(document):
        label = figure.label.split() + figure.caption.split()[:CAPTION_WORDS]
        label[1] += "."  # printed "Figure N." before the caption
        caption_at = _last_position(words, label)
        heading_at = _last_position(words, heading.split()[:HEADING_WORDS])
        if caption_at is None or heading_at is None:
            continue
        checked += 1
        if caption_at[0] == heading_at[0] and caption_at[1] < heading_at[1]:
            above.append((figure.label, caption_at[0], heading))
    return checked, above


if __name__ == "__main__":
    n_checked, wrong = figures_above_their_heading(sys.argv[1])
    for label, page, heading in wrong:
        print(f"{label} above its heading on page {page}: {heading}")
    print(f"{n_checked} figures found; {len(wrong)} above their heading")
