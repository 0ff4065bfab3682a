"""The report's one source of content: a document model built from ``results.json``.

:func:`build_document` turns the merged results (the dict written to ``results.json``) and the
run's ``meta`` into a :class:`Document`: a title page, an introduction, the assignment's items
numbered exactly as the assignment (1.1 (a, b, c), 1.2 … 1.5, 2.1 … 2.7), each with its figures
(numbered in document order), its table of numbers and its answers, then the Validation section.
`eikgeo.report.html` and `eikgeo.report.pdf` only render this model, so the HTML and the PDF
cannot drift apart.

Where things go:

- parts map to items through `eikgeo.registry.report_parts` (``Part.items``);
- a figure, row or answer goes to its ``"item"`` (``"1.1b"`` → item 1.1, sub-item b); without
  one, to the part's first item;
- a part without ``"rows"`` gets a fallback table under its first item: every scalar number (and
  every short list), labelled in words made from its key;
- a ``"validation"`` entry of the results (see `eikgeo.parts.validation`) fills the Validation
  section; without it, the section says it was not run and how to run it.
"""

import importlib.metadata
import math
import platform
import re
from dataclasses import dataclass, field
from pathlib import Path

from PIL import Image

from eikgeo.registry import report_parts
from eikgeo.report.answers import lookup
from eikgeo.runtime import print_size

# --------------------------------------------------------------------------- the model


@dataclass
class Paragraph:
    """Plain text (no markup); rendered escaped."""

    text: str


@dataclass
class Math:
    """A displayed formula: Typst math source and the same formula in MathML."""

    typst: str
    mathml: str


@dataclass
class Note:
    """A highlighted remark; ``kind`` is 'missing', 'failed', 'builtin', 'cache' or 'info'."""

    kind: str
    text: str


@dataclass
class Figure:
    """An image file (relative to the output folder), numbered in document order.

    ``placed_width_in`` is the width the PDF prints it at: the column its recorded drawn width is
    meant for (`eikgeo.runtime.print_size.placed_width_in`), or the full text width for an image
    without a record, narrower only when that would be taller than
    `print_size.MAX_PRINTED_HEIGHT_IN`. ``drawn_width_in`` and ``texts`` are the record
    (`print_size.read_record`; 0 and () without one). An ``html_only`` figure (an animation
    another figure stands for on paper) is left out of the PDF; it is numbered apart
    ("Animation 1", ...), so the figure numbers of the HTML and the PDF agree.
    """

    number: int
    file: str
    caption: str
    width: int = 0   # pixels, 0 when unknown
    height: int = 0
    readable: bool = True  # False when the file is missing or no image Pillow can read
    placed_width_in: float = print_size.FULL_WIDTH_IN
    drawn_width_in: float = 0.0
    texts: tuple = ()
    html_only: bool = False

    @property
    def recorded(self):
        """Whether the image records its texts and drawn width."""
        return self.drawn_width_in > 0

    @property
    def half_width(self):
        """Whether it is printed in one of two columns side by side."""
        return self.placed_width_in <= print_size.HALF_WIDTH_IN + 1e-9

    @property
    def scale(self):
        """Printed size / drawn size of its texts (1 without a record)."""
        return self.placed_width_in / self.drawn_width_in if self.recorded else 1.0

    @property
    def label(self):
        return f"{'Animation' if self.html_only else 'Figure'} {self.number}"


@dataclass
class Row:
    """One number: words, its text (rounded, with unit) and where it is in results.json."""

    label: str
    text: str
    unit: str
    path: list        # [part, key, key-or-index, ...] into results[part]["numbers"]
    value: object
    digits: int


@dataclass
class Table:
    caption: str
    rows: list


@dataclass
class Answer:
    question: str
    answer: str


@dataclass
class Answers:
    items: list


@dataclass
class Section:
    """A numbered section: ``number`` like "1", "1.1", "1.1a" or "3"; ``heading`` as printed."""

    number: str
    title: str
    level: int
    blocks: list = field(default_factory=list)
    children: list = field(default_factory=list)

    @property
    def anchor(self):
        return "sec-" + re.sub(r"[^0-9a-z]+", "-", self.number.lower()).strip("-")

    @property
    def heading(self):
        if self.level == 3:
            return f"({self.number[-1]}) {self.title}"
        return f"{self.number} {self.title}"

    def walk(self):
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class Document:
    title: str
    subtitle: str
    meta: list            # (label, value) pairs for the title page
    intro: list           # blocks
    sections: list        # level-1 sections

    def walk(self):
        for section in self.sections:
            yield from section.walk()

    def figures(self):
        return [b for s in self.walk() for b in s.blocks if isinstance(b, Figure)]

    def items(self):
        """The assignment's item sections (level 2) in order."""
        return [s for s in self.walk() if s.level == 2 and s.number[0] in "12"]


# --------------------------------------------------------------------------- the assignment
TITLE = "The Eikonal Equation & Spectral Geometry"
SUBTITLE = "Assignment 3: report generated by eikgeo"

#: level-1 groups of the assignment
GROUPS = (("1", "The Eikonal equation"), ("2", "Spectral geometry of shapes"))

#: item -> (title, sub-items {letter: title}, statement, formula or None)
ITEMS = {
    "1.1": ("Maze solutions (2D Euclidean domain)",
            {"a": "Discretized metric: fast marching distances",
             "b": "Shortest path by gradient descent, and symmetry",
             "c": "Discrete metric: Dijkstra on the pixel graph"},
            "The maze is a weighted Euclidean domain: the travel time T solves the Eikonal "
            "equation with slowness F = 1 in corridors and F = ∞ on walls (speed 0), the image "
            "border counted as wall. Paths follow −∇T from the target back to the source.",
            ("abs(nabla T(x, y)) = F(x, y)",
             "<mrow><mo>|</mo><mo>∇</mo><mi>T</mi><mo>(</mo><mi>x</mi><mo>,</mo><mi>y</mi><mo>)</mo>"
             "<mo>|</mo><mo>=</mo><mi>F</mi><mo>(</mo><mi>x</mi><mo>,</mo><mi>y</mi><mo>)</mo></mrow>")),
    "1.2": ("Optical path length (2D Euclidean domain)", {},
            "The optical path length between two points is the minimum over paths of the integral "
            "of the index of refraction n along the path; it is the travel time of the Eikonal "
            "equation with slowness n, and its minimisers obey Snell's law at the water surface.",
            ("\"OPL\"(p, q) = min_C integral_C n(C(s)) dif s, quad abs(nabla T) = n",
             "<mrow><mi>OPL</mi><mo>(</mo><mi>p</mi><mo>,</mo><mi>q</mi><mo>)</mo><mo>=</mo>"
             "<munder><mo>min</mo><mi>C</mi></munder><msub><mo>∫</mo><mi>C</mi></msub><mi>n</mi>"
             "<mo>(</mo><mi>C</mi><mo>(</mo><mi>s</mi><mo>)</mo><mo>)</mo><mi>d</mi><mi>s</mi>"
             "<mo>,</mo><mspace width=\"1em\"/><mo>|</mo><mo>∇</mo><mi>T</mi><mo>|</mo><mo>=</mo>"
             "<mi>n</mi></mrow>")),
    "1.3": ("Segmentation of objects (2D Euclidean domain)", {},
            "Four-pronged geodesic active contour: geodesics under the edge weight g join adjacent "
            "prongs, the prongs move to the midpoints of the geodesics (equal distance from both "
            "ends), until the energy ℰₜ stops changing.",
            ("g = 1 / (1 + norm(nabla K_sigma * I)), quad "
             "cal(E)_t = sum_(i=0)^3 integral_(p_i^t)^(p_j^t) g(C(s)) dif s",
             "<mrow><mi>g</mi><mo>=</mo><mfrac><mn>1</mn><mrow><mn>1</mn><mo>+</mo><mo>‖</mo><mo>∇</mo>"
             "<msub><mi>K</mi><mi>σ</mi></msub><mo>*</mo><mi>I</mi><mo>‖</mo></mrow></mfrac><mo>,</mo>"
             "<mspace "
             "width=\"1em\"/><msub><mi>ℰ</mi><mi>t</mi></msub><mo>=</mo><munderover><mo>∑</mo><mrow><mi>i</mi><mo>=</mo><mn>0</mn></mrow><mn>3</mn></munderover><msubsup><mo>∫</mo>"
             "<msubsup><mi>p</mi><mi>i</mi><mi>t</mi></msubsup><msubsup><mi>p</mi><mi>j</mi><mi>t</mi>"
             "</msubsup></msubsup><mi>g</mi><mo>(</mo><mi>C</mi><mo>(</mo><mi>s</mi><mo>)</mo><mo>)</mo>"
             "<mi>d</mi><mi>s</mi></mrow>")),
    "1.4": ("Canonical shapes via MDS (triangular meshes)", {},
            "Each mesh's geodesic distance matrix D is embedded by classical MDS into ℝ³ and by "
            "spherical MDS into S²; the geodesic distances D̂ of the embedding are measured again.",
            ("cal(E) = norm(D - hat(D))_F",
             "<mrow><mi>ℰ</mi><mo>=</mo><msub><mrow><mo>‖</mo><mi>D</mi><mo>−</mo><mover><mi>D</mi>"
             "<mo>^</mo></mover><mo>‖</mo></mrow><mi>F</mi></msub></mrow>")),
    "1.5": ("Farthest point sampling (triangular meshes)", {},
            "Starting from one vertex, repeatedly add the vertex farthest (geodesically) from the "
            "points chosen so far.",
            ("v_f = op(\"arg max\", limits: #true)_(v in cal(V)) min_(s_i in cal(S)) "
             "d_cal(X)(v, s_i)",
             "<mrow><msub><mi>v</mi><mi>f</mi></msub><mo>=</mo><munder><mrow><mo>arg</mo><mo>max</mo>"
             "</mrow><mrow><mi>v</mi><mo>∈</mo><mi>𝒱</mi></mrow></munder><munder><mo>min</mo><mrow>"
             "<msub><mi>s</mi><mi>i</mi></msub><mo>∈</mo><mi>𝒮</mi></mrow></munder><msub><mi>d</mi>"
             "<mi>𝒳</mi></msub><mo>(</mo><mi>v</mi><mo>,</mo><msub><mi>s</mi><mi>i</mi></msub><mo>)</mo>"
             "</mrow>")),
    "2.1": ("Discrete Laplace–Beltrami operators", {},
            "weighted_adjacency, laplacian and barycenter_vertex_mass_matrix: the half-cotangent "
            "weights (or the uniform adjacency), L = D − W with D the row sums of W, and M the "
            "diagonal of barycentric vertex areas (a third of the area of the faces around a "
            "vertex).",
            ("W_(i j) = 1/2 (cot alpha_(i j) + cot beta_(i j)), quad cal(L) = cal(D) - cal(W), "
             "quad cal(M)_(i i) = m_i",
             "<mrow><msub><mi>W</mi><mrow><mi>i</mi><mi>j</mi></mrow></msub><mo>=</mo><mfrac><mn>1</mn>"
             "<mn>2</mn></mfrac><mo>(</mo><mi>cot</mi><msub><mi>α</mi><mrow><mi>i</mi><mi>j</mi></mrow>"
             "</msub><mo>+</mo><mi>cot</mi><msub><mi>β</mi><mrow><mi>i</mi><mi>j</mi></mrow></msub>"
             "<mo>)</mo><mo>,</mo><mspace width=\"1em\"/><mi>ℒ</mi><mo>=</mo><mi>𝒟</mi><mo>−</mo>"
             "<mi>𝒲</mi><mo>,</mo><mspace width=\"1em\"/><msub><mi>ℳ</mi><mrow><mi>i</mi><mi>i</mi>"
             "</mrow></msub><mo>=</mo><msub><mi>m</mi><mi>i</mi></msub></mrow>")),
    "2.2": ("The Laplacian spectrum", {},
            "laplacian_spectrum solves the generalized eigenvalue problem below; eigenvalues and "
            "eigenvectors are rounded to 12 decimals.",
            ("cal(L) phi = lambda cal(M) phi",
             "<mrow><mi>ℒ</mi><mi>φ</mi><mo>=</mo><mi>λ</mi><mi>ℳ</mi><mi>φ</mi></mrow>")),
    "2.3": ("Isometry invariance of the Laplacian", {},
            "The first five eigenfunctions of both Laplacians on pairs of isometric shapes.", None),
    "2.4": ("The Laplacian and the mean curvature", {},
            "The area-normalized Laplacian applied to the vertex positions approximates the mean "
            "curvature normal; its sign comes from the vertex normals.",
            ("cal(H) bold(n) = cal(M)^(-1) cal(L) V",
             "<mrow><mi>ℋ</mi><mi "
             "mathvariant=\"bold\">n</mi><mo>=</mo><msup><mi>ℳ</mi><mrow><mo>−</mo><mn>1</mn></mrow></msup><mi>ℒ</mi><mi>V</mi></mrow>")),
    "2.5": ("Laplacian applications on scalar functions", {},
            "Band-limited approximations of scalar functions with k eigenfunctions, and the "
            "area-normalized Laplacian of a function.",
            ("hat(f) = Phi_k Phi_k^T cal(M) f, quad cal(M)^(-1) cal(L) f",
             "<mrow><mover><mi>f</mi><mo>^</mo></mover><mo>=</mo><msub><mi>Φ</mi><mi>k</mi></msub>"
             "<msubsup><mi>Φ</mi><mi>k</mi><mi>T</mi></msubsup><mi>ℳ</mi><mi>f</mi><mo>,</mo>"
             "<mspace "
             "width=\"1em\"/><msup><mi>ℳ</mi><mrow><mo>−</mo><mn>1</mn></mrow></msup><mi>ℒ</mi><mi>f</mi></mrow>")),
    "2.6": ("Non-rigid shape classification", {},
            "ShapeDNA (the first eigenvalues), the Global Point Signature and the Heat Kernel "
            "Signature, with the mean curvature, on every shape; pairwise L2 distances embedded "
            "into the plane by MDS and coloured by subject and by pose.",
            ("\"HKS\"(x, t) = sum_k e^(-lambda_k t) phi_k (x)^2, quad "
             "\"GPS\"(x) = (phi_1(x) / sqrt(lambda_1), phi_2(x) / sqrt(lambda_2), ...)",
             "<mrow><mi>HKS</mi><mo>(</mo><mi>x</mi><mo>,</mo><mi>t</mi><mo>)</mo><mo>=</mo><munder>"
             "<mo>∑</mo><mi>k</mi></munder><msup><mi>e</mi><mrow><mo>−</mo><msub><mi>λ</mi><mi>k</mi>"
             "</msub><mi>t</mi></mrow></msup><msub><mi>φ</mi><mi>k</mi></msub><msup><mrow><mo>(</mo>"
             "<mi>x</mi><mo>)</mo></mrow><mn>2</mn></msup><mo>,</mo><mspace "
             "width=\"1em\"/><mi>GPS</mi><mo>(</mo><mi>x</mi><mo>)</mo><mo>=</mo><mo>(</mo><mfrac><mrow><msub><mi>φ</mi><mn>1</mn>"
             "</msub><mo>(</mo><mi>x</mi><mo>)</mo></mrow><msqrt><msub><mi>λ</mi><mn>1</mn></msub>"
             "</msqrt></mfrac><mo>,</mo><mfrac><mrow><msub><mi>φ</mi><mn>2</mn></msub><mo>(</mo><mi>x</mi>"
             "<mo>)</mo></mrow><msqrt><msub><mi>λ</mi><mn>2</mn></msub></msqrt></mfrac><mo>,</mo>"
             "<mo>…</mo><mo>)</mo></mrow>")),
    "2.7": ("Scale invariant metric (bonus)", {},
            "The scale-invariant Laplace–Beltrami operator replaces the mass matrix by the angle "
            "defects (the discrete Gaussian curvature).",
            ("cal(M)_(i i) = 2 pi - sum theta_i",
             "<mrow><msub><mi>ℳ</mi><mrow><mi>i</mi><mi>i</mi></mrow></msub><mo>=</mo><mn>2</mn>"
             "<mi>π</mi><mo>−</mo><mo>∑</mo><msub><mi>θ</mi><mi>i</mi></msub></mrow>")),
}

#: sub-item -> what the assignment asks there
SUB_ITEMS = {
    "1.1a": "Distances inside the maze by fast marching from the source (x, y) = (814, 383), with "
            "the image border treated as wall.",
    "1.1b": "The shortest path from the source to the target (8, 233), traced along the negative "
            "gradient from target to source (finite differences), and the same with source and "
            "target swapped.",
    "1.1c": "The maze as a graph of neighbouring free pixels with unweighted edges, Dijkstra "
            "(networkx) in both directions, and the discrepancy with the fast-marching path.",
}

VALIDATION_NUMBER = "3"
VALIDATION_TITLE = "Validation against the reference packages"
#: The references are ordinary dependencies: the plain install brings them.
ORACLES_HINT = "pip install -e ."


# --------------------------------------------------------------------------- numbers as text
_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def format_quantity(value, digits=3):
    """The text of a number in a table: ``digits`` significant digits, ×10ⁿ when large or small.

    Integers print in full, booleans as yes/no, strings as they are, short lists comma-separated.
    """
    digits = max(1, int(digits))
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        if value == 0:
            return "0"
        if 10 ** digits <= abs(value) < 1e5:  # more integer digits than asked: the integer
            return str(round(value))
        if 1e-3 <= abs(value) < 1e5:
            return f"{value:.{digits}g}"
        mantissa, exponent = f"{value:.{digits - 1}e}".split("e")
        return f"{_minus(mantissa)} × 10{str(int(exponent)).translate(_SUPERSCRIPT)}"
    if isinstance(value, list):
        return ", ".join(format_quantity(v, digits) for v in value)
    if value is None:
        return "—"
    return str(value)


#: a number in scientific e-notation standing alone in prose: 1.5e-16, 4.543e+04 (not inside a word)
_E_NOTATION = re.compile(r"(?<![\w.])(-?\d+(?:\.\d+)?)[eE]([+-]?\d+)(?!\w|\.\d)")


def prose(text):
    """``text`` as printed: numbers written in e-notation by a part's template (``1.5e-16``) as a
    reader writes them (``1.5 × 10⁻¹⁶``), as :func:`format_quantity` does in tables."""
    def power(match):
        exponent = str(int(match.group(2))).translate(_SUPERSCRIPT)
        return f"{_minus(match.group(1))} × 10{exponent}"
    return _E_NOTATION.sub(power, text)


def _minus(mantissa):
    """A mantissa's sign as the minus sign (−) that its superscript exponent carries."""
    return "−" + mantissa[1:] if mantissa.startswith("-") else mantissa


def with_unit(text, unit):
    if not unit:
        return text
    return f"{text}{unit}" if unit in ("%", "°", "×") else f"{text} {unit}"


#: words for tokens of keys, used only for numbers a part does not describe in "rows"
_WORDS = {
    "fmm": "FMM", "rel": "relative", "diff": "difference", "s2t": "source → target",
    "t2s": "target → source", "hks": "HKS", "gps": "GPS", "dna": "ShapeDNA", "mds": "MDS",
    "iou": "IoU", "fps": "FPS", "opl": "optical path length", "rc": "(row, col)", "px": "(px)",
    "num": "number of", "n": "number of", "max": "maximum", "min": "minimum", "avg": "mean",
    "std": "standard deviation", "err": "error", "lbo": "LBO", "silbo": "SI-LBO", "knn": "k-NN",
    "loo": "leave-one-out", "nn": "nearest-neighbour", "dist": "distance", "vs": "vs",
    "graph4": "4-connected graph", "graph8": "8-connected graph",
    "graph8w": "8-connected √2-weighted graph", "eigsh": "eigsh", "cot": "cotangent",
}
_UNIT_SUFFIXES = (("_seconds", "s"), ("_s", "s"), ("_ms", "ms"), ("_px", "px"), ("_mb", "MB"),
                  ("_deg", "°"), ("_percent", "%"), ("_pct", "%"))


#: a key that names a file: two or more words joined by "_" and ending in a number
_FILE_NAME = re.compile(r"[A-Za-z]+(?:_[A-Za-z]+)+_?\d+")


def label_from_key(path):
    """(words, unit) for a number that has no row: ``("fmm_path_length_s",)`` → ("FMM path
    length", "s")."""
    parts = [str(p) for p in path]
    last = parts[-1]
    unit = ""
    for suffix, name in _UNIT_SUFFIXES:
        if last.lower().endswith(suffix) and len(last) > len(suffix):
            last, unit = last[: -len(suffix)], name
            break
    parts[-1] = last

    def words(key):
        if key.isdigit():
            return f"#{int(key) + 1}"
        if _FILE_NAME.fullmatch(key):  # a mesh or file name (tr_reg_000, sphero_cyl1) as written
            return key
        tokens = [t for t in re.split(r"[_\s]+", key) if t]
        return " ".join(_WORDS.get(t.lower(), t) for t in tokens)

    text = ": ".join(words(p) for p in parts)
    if text and not _FILE_NAME.match(parts[0]):  # a name keeps its case
        text = text[:1].upper() + text[1:]
    return text or "value", unit


#: lists longer than this are left to results.json in fallback tables
FALLBACK_LIST_MAX = 6


def _leaves(value, prefix=()):
    """(path, value) of every scalar and every list of scalars inside ``value``."""
    if isinstance(value, dict):
        out = []
        for key, sub in value.items():
            out.extend(_leaves(sub, prefix + (key,)))
        return out
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        out = []
        for i, sub in enumerate(value):
            out.extend(_leaves(sub, prefix + (i,)))
        return out
    return [(prefix, value)]


# --------------------------------------------------------------------------- building
def _split_item(item, known_items):
    """("1.1", "a") for "1.1a"/"1.1 (a)"/"1.1.a"; (None, None) if not an item of the assignment."""
    text = str(item or "").strip().lower()
    m = re.match(r"^(\d\.\d)\s*[.\s(]*([a-z]?)\)?$", text)
    if not m or m.group(1) not in known_items:
        return None, None
    return m.group(1), (m.group(2) or None)


def _image_size(path):
    """(width, height) in pixels, or None when the file is missing or not a readable image."""
    try:
        with Image.open(path) as image:
            image.verify()
            return image.size
    except Exception:  # an unreadable image is reported by the renderers, not here
        return None


def _part_items():
    return {part.name: tuple(part.items) for part in report_parts()}


def is_builtin(entry):
    """Whether a part ran on built-in data (no --assets / --faust file behind it)."""
    if "builtin" in entry:
        return bool(entry["builtin"])
    text = str(entry.get("data_source", "")).lower()
    return any(word in text
               for word in ("procedural", "built-in", "builtin", "synthetic", "skimage.data",
                                         "shape family", "stand-in"))


def versions():
    """Versions of python, numpy, scipy, numba and eikgeo (``"absent"`` when not installed)."""
    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "numba"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "absent"
    try:
        out["eikgeo"] = importlib.metadata.version("eikonal-geometry")
    except importlib.metadata.PackageNotFoundError:
        out["eikgeo"] = "source tree"
    return out


def cached_parts(results, meta):
    """Names of the parts whose results were read from the cache in this run."""
    listed = (meta or {}).get("cached_parts") or (meta or {}).get("from cache") or []
    if isinstance(listed, str):
        listed = [p.strip() for p in listed.split(",") if p.strip()]
    return [name for name, entry in results.items()
            if name in listed or entry.get("cached") is True]


def _title_meta(results, meta):
    meta = dict(meta or {})
    rows = []
    ids = meta.get("ids") or []
    if ids:  # the submission's authors first, as on a cover page
        rows.append(("Student IDs" if len(ids) > 1 else "Student ID", ", ".join(map(str, ids))))
    for key, label in (("command", "Command"), ("generated", "Date"), ("date", "Date"),
                       ("wall time", "Wall time")):
        if key in meta and not any(r[0] == label for r in rows):
            rows.append((label, str(meta[key])))
    data = meta.get("data")
    if data is None:  # a summary; each item states its own data in full
        builtin = [name for name, e in results.items() if e.get("data_source") and is_builtin(e)]
        files = [name for name, e in results.items() if e.get("data_source") and not is_builtin(e)]
        data = "; ".join(([f"from the given files: {', '.join(files)}"] if files else [])
                         + ([f"built-in data: {', '.join(builtin)}"]
                            if builtin else [])) or "—"
    rows.append(("Data", str(data)))
    ver = meta.get("versions") or versions()
    if isinstance(ver, dict):
        ver = ", ".join(f"{k} {v}" for k, v in ver.items())
    rows.append(("Versions", str(ver)))
    cached = cached_parts(results, meta)
    rows.append(("Read from the cache",
                 ", ".join(cached) if cached else "nothing (all computed in this run)"))
    status = ", ".join(f"{name} {entry.get('status', 'ok')}" for name, entry in results.items())
    rows.append(("Parts", status or "none"))
    skip = {"command", "generated", "date", "wall time", "data", "versions", "cached_parts",
            "from cache", "ids"}
    for key, value in meta.items():
        if key not in skip:
            rows.append((str(key)[:1].upper() + str(key)[1:], str(value)))
    return rows


def _intro(results):
    validation = results.get("validation")
    where = (f"Section {VALIDATION_NUMBER} (Validation) compares them with the reference packages, "
             "measured in this same run.")
    installed = ((validation or {}).get("numbers") or {}).get("references_installed") or {}
    if installed and not all(installed.values()):
        where = (f"Section {VALIDATION_NUMBER} (Validation) compares them, in this same run, with "
                 "the reference packages that are installed here ("
                 + (", ".join(k for k, v in installed.items() if v) or "none")
                 + f"); the others are missing, and {ORACLES_HINT} installs them.")
    if not validation or validation.get("status") not in ("ok", None):
        where = (f"Section {VALIDATION_NUMBER} (Validation) would compare them with the reference "
                 f"packages in this same run; it was not measured here ({ORACLES_HINT} "
                 "installs them).")
    return [
        Paragraph("The assignment prescribes black-box solvers: eikonalfm for the 2D Eikonal "
                  "equation, tvb-gdist for geodesic distances on meshes, and scipy's eigsh for "
                  "the Laplacian spectrum. This report instead uses the project's own "
                  "implementations: fmm.travel_time (fast marching on grids, first and second "
                  "order), fmm.geodesic_distance / fmm.geodesic_matrix (fast marching on triangle "
                  "meshes) and spectral.laplacian_spectrum (a sparse generalized eigensolver). "
                  + where),
        Paragraph("Every number below is read from results.json of the same run; figures are "
                  "numbered in order, and each of the assignment's questions is answered under "
                  "its item."),
    ]


def placement(width_px, height_px, record):
    """``(placed width, drawn width, texts)`` in inches of an image ``width_px × height_px`` with
    `print_size.read_record` ``record`` (or None): see :class:`Figure`."""
    drawn, texts = record if record is not None else (0.0, ())
    placed = print_size.placed_width_in(drawn) if drawn > 0 else print_size.FULL_WIDTH_IN
    if width_px and height_px:
        placed = min(placed, print_size.MAX_PRINTED_HEIGHT_IN * width_px / height_px)
    return placed, drawn, tuple(texts)


def _figure(fig, counter, out_dir):
    """A :class:`Figure`; ``counter`` holds the numbers used so far: [figures, animations]."""
    html_only = bool(fig.get("html_only"))
    while len(counter) < 2:
        counter.append(0)
    counter[html_only] += 1
    path = Path(out_dir) / fig["file"] if out_dir is not None else None
    size = _image_size(path) if path is not None else (0, 0)
    width, height = size or (0, 0)
    record = print_size.read_record(path) if size else None
    placed, drawn, texts = placement(width, height, record)
    return Figure(counter[html_only], str(fig["file"]), prose(str(fig.get("caption", ""))), width,
                  height, readable=size is not None, placed_width_in=placed, drawn_width_in=drawn,
                  texts=texts, html_only=html_only)


def _rows_table(name, entry, rows, caption):
    cached = entry.get("cached") is True
    out = []
    numbers = entry.get("numbers", {})
    for spec in rows:
        path = spec.get("path", [])
        try:
            value = lookup(numbers, path)
        except (KeyError, IndexError, TypeError):
            continue
        digits = int(spec.get("digits", 3))
        unit = str(spec.get("unit", ""))
        label = str(spec.get("label", "")) or label_from_key(path)[0]
        first = label.split(" ", 1)[0]
        if first.isalpha():  # table lines start with a capital, but names (man1, tr_reg_000) do not
            label = label[:1].upper() + label[1:]
        if cached and unit in ("s", "ms"):
            label += " (read from the cache, not computed in this run)"
        out.append(Row(label, with_unit(format_quantity(value, digits), unit), unit,
                       [name, *path], value, digits))
    return Table(caption, out) if out else None


def fallback_rows(numbers):
    """Row specs for numbers a part did not describe: scalars and short lists, labelled from
    keys."""
    specs = []
    for path, value in _leaves(numbers):
        if not path:
            continue
        if isinstance(value, list) and (len(value) > FALLBACK_LIST_MAX or not value):
            continue
        if isinstance(value, str) and len(value) > 80:
            continue
        label, unit = label_from_key(path)
        specs.append({"label": label, "path": list(path), "unit": unit, "digits": 4})
    return specs


def _status_note(name, entry):
    status = entry.get("status", "ok")
    if status == "missing":
        return Note("missing", f"Part '{name}' is missing from this run: {entry.get('note', '')}. "
                    "This item has no results.")
    if status == "failed":
        return Note("failed", f"Part '{name}' failed in this run: {entry.get('note', '')}. "
                    "What it produced before failing is shown, if anything.")
    if entry.get("note"):
        return Note("info", f"Note from part '{name}': {entry['note']}")
    return None


def _part_blocks(name, entry, items, sections, counter, out_dir):
    """Distribute one part's notes, figures, table and answers over its item sections."""
    first = items[0]

    def target(item):
        main, sub = _split_item(item, items)
        if main is None:
            return sections[first]
        section = sections[main]
        if sub:
            for child in section.children:
                if child.number == main + sub:
                    return child
        return section

    head = sections[first]
    note = _status_note(name, entry)
    others = ", ".join(items[1:])
    if note is not None:
        for item in items:
            sections[item].blocks.append(note)
    if entry.get("data_source"):
        seconds = entry.get("seconds")
        when = ""
        if isinstance(seconds, (int, float)):
            when = (f"; read from the cache in {seconds:.1f} s" if entry.get("cached") is True
                    else f"; {seconds:.1f} s")
        scope = f"part '{name}', items {', '.join(items)}" if others else f"part '{name}'"
        head.blocks.append(Paragraph(f"Data ({scope}): {entry['data_source']}{when}."))
    if is_builtin(entry) or entry.get("data_note"):
        text = entry.get("data_note") or (
            "This item ran on built-in data, not the assignment's files: pass --assets DIR (and "
            "--faust DIR for the FAUST meshes) to use them.")
        for item in items:
            sections[item].blocks.append(Note("builtin", str(text)))
    for fig in entry.get("figures", []):
        target(fig.get("item")).blocks.append(_figure(fig, counter, out_dir))
    rows = entry.get("rows") or []
    by_section = {}  # id(section) -> (section, its row specs), in first-appearance order
    if rows:
        for spec in rows:
            section = target(spec.get("item"))
            by_section.setdefault(id(section), (section, []))[1].append(spec)
        for section, specs in by_section.values():
            label = section.number if section.level == 2 else (f"{section.number[:-1]} "
                                                               f"({section.number[-1]})")
            table = _rows_table(name, entry, specs, f"Numbers of item {label}")
            if table is not None:
                section.blocks.append(table)
    elif entry.get("numbers"):
        table = _rows_table(name, entry, fallback_rows(entry["numbers"]),
                            f"Numbers of part '{name}'"
                            + (f" (items {', '.join(items)})" if others else ""))
        if table is not None:
            head.blocks.append(table)
    grouped = {}
    for qa in entry.get("answers", []):
        section = target(qa.get("item"))
        grouped.setdefault(id(section), (section, []))[1].append(
            Answer(str(qa.get("question", "")), prose(str(qa.get("answer", "")))))
    for section, answers in grouped.values():
        section.blocks.append(Answers(answers))


def item_is_empty(section):
    """Whether a section holds no figure, table or answer of a part."""
    return not any(isinstance(b, (Figure, Table, Answers)) for b in section.blocks)


def build_document(results, meta=None, out_dir=None):
    """The :class:`Document` of a run.

    Parameters
    ----------
    results : dict
        Part name -> entry, as written to ``results.json`` (may hold a ``"validation"`` entry).
    meta : dict, optional
        What was run: ``command``, ``generated`` (date), ``data``, ``versions`` (dict or str),
        ``cached_parts`` (names), ``wall time``; missing versions are measured here.
    out_dir : path, optional
        The output folder, to read image sizes (for layout only).
    """
    part_items = _part_items()
    counter = [0, 0]  # figures, animations
    groups = {number: Section(number, title, 1) for number, title in GROUPS}
    sections = {}
    for item, (title, subs, statement, formula) in ITEMS.items():
        section = Section(item, title, 2)
        section.blocks.append(Paragraph(statement))
        if formula is not None:
            section.blocks.append(Math(*formula))
        for letter, subtitle in subs.items():
            child = Section(item + letter, subtitle, 3)
            child.blocks.append(Paragraph(SUB_ITEMS.get(item + letter, "")))
            section.children.append(child)
        groups[item[0]].children.append(section)
        sections[item] = section

    covered = set()
    for name, entry in results.items():
        if name == "validation" or name not in part_items:
            continue
        items = [i for i in part_items[name] if i in sections]
        if not items:
            continue
        covered.update(items)
        _part_blocks(name, entry, items, sections, counter, out_dir)
    for section in sections.values():
        for child in section.children:
            if item_is_empty(child):
                child.blocks.append(Note("info", f"The part files its results for this sub-item "
                                         f"under {section.number} as a whole (above)."))
    for item, section in sections.items():
        if item not in covered:
            owner = [name for name, its in part_items.items() if item in its]
            section.blocks.append(Note("missing",
                                       f"Part '{owner[0] if owner else '?'}' was not run, "
                                       "so this item has no results in this report."))
    validation = Section(VALIDATION_NUMBER, VALIDATION_TITLE, 1)
    _validation_blocks(results.get("validation"), validation, counter, out_dir)
    extras = []  # entries that are no part of the assignment, after the validation
    for name, entry in results.items():
        if name != "validation" and not part_items.get(name) and isinstance(entry, dict):
            extra = Section(str(int(VALIDATION_NUMBER) + 1 + len(extras)), entry.get("title", name),
                            1)
            _extra_blocks(name, entry, extra, counter, out_dir)
            extras.append(extra)
    return Document(TITLE, SUBTITLE, _title_meta(results, meta), _intro(results),
                    [*groups.values(), validation, *extras])


def _extra_blocks(name, entry, section, counter, out_dir):
    note = _status_note(name, entry)
    if note:
        section.blocks.append(note)
    for fig in entry.get("figures", []):
        section.blocks.append(_figure(fig, counter, out_dir))
    rows = entry.get("rows") or fallback_rows(entry.get("numbers", {}))
    groups = {}
    for spec in rows:  # rows of a section without items are grouped by their "item" text
        groups.setdefault(str(spec.get("item") or ""), []).append(spec)
    for group, specs in groups.items():
        table = _rows_table(name, entry, specs, group or f"Numbers of {section.title}")
        if table:
            section.blocks.append(table)
    if entry.get("answers"):
        section.blocks.append(Answers([Answer(str(a.get("question", "")),
                                              prose(str(a.get("answer", ""))))
                                       for a in entry["answers"]]))


def _validation_blocks(entry, section, counter, out_dir):
    if not entry:
        section.blocks.append(Note("info", "The validation was not run in this report. eikgeo "
                                   "report measures the project's solvers against the reference "
                                   "packages (eikonalfm, tvb-gdist, libigl; dependencies of the "
                                   f"project, {ORACLES_HINT} installs them) in the same run."))
        return
    if entry.get("status") == "skipped":
        section.blocks.append(Note("info", str(entry.get("note", "The validation was skipped."))))
    if entry.get("data_source"):
        section.blocks.append(Paragraph(f"Data: {entry['data_source']}."))
    _extra_blocks("validation", {**entry, "status": entry.get("status", "ok")
                                 if entry.get("status") != "skipped" else "ok",
                                 "note": "" if entry.get("status") == "skipped"
                                 else entry.get("note", "")},
                  section, counter, out_dir)
