"""Rendering triangle meshes with matplotlib (Agg): per-vertex colours, equal aspect, fixed views.

Meshes are drawn as a ``Poly3DCollection`` of their faces, each face coloured by the mean of its
three vertex values and shaded by a headlight (Lambert), with the axes box scaled to the data
ranges so a mesh is never squashed. World coordinates are mapped to the plot so that the mesh's
"up" axis (``y`` for FAUST and the shape family, ``z`` for the assignment's meshes) is vertical
on the page and the viewer looks at the front (``+z`` for y-up meshes).

The module also holds what the mesh parts share about their inputs and outputs: a user's mesh file
read and cleaned one way (:func:`read_user_mesh`), missing files named before any work
(:func:`require_inputs`), output files named from the input's stem inside the output folder only
(:func:`output_file`), and the rigid alignment of a corresponding mesh for display
(:func:`aligned_for_display`).
"""

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

import fmm  # noqa: E402
import meshgeo  # noqa: E402
import spectral  # noqa: E402
from eikgeo.parts.shared.datasets import (  # noqa: E402  (GEODESICS, LAPLACIANS: re-exported)
    GEODESICS,
    LAPLACIANS,
    is_point_cloud_file,
    load_mesh_file,
)
from eikgeo.runtime.io import InputError  # noqa: E402
from eikgeo.runtime.print_size import FULL_WIDTH_IN  # noqa: E402
from meshgeo.intrinsic import N_NEIGHBORS  # noqa: E402

#: World axis -> plotted (X, Y, Z) with Z vertical; the default view looks along +Y.
_UP = {
    "y": lambda p: np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1),
    "z": lambda p: np.stack([p[..., 0], p[..., 1], p[..., 2]], axis=-1),
}
#: Default camera per up axis: (elevation, azimuth) in degrees.
_VIEWS = {"y": (8.0, -90.0), "z": (12.0, -60.0)}


def to_plot(points, up="y"):
    """World coordinates ``(..., 3)`` as plotted coordinates (vertical = ``up``)."""
    if up not in _UP:
        raise ValueError(f"`up` must be one of {sorted(_UP)}; got {up!r}")
    return _UP[up](np.asarray(points, dtype=np.float64))


#: The share of its panel's width or height a mesh fills (the other is what the shape leaves)
FILL = 0.95
#: The tallest a figure may be printed (inches): under 22 cm, a page less its caption.
MAX_HEIGHT_IN = 21.5 / 2.54


@dataclass(frozen=True)
class Margins:
    """Room (inches) around a grid of mesh panels: ``left`` for row labels, ``right`` for colour
    bars, ``top`` for a title or column titles, ``bottom`` for horizontal colour bars; ``row_gap``
    between rows (the panel titles of the row below), ``col_gap`` between columns."""

    left: float = 0.0
    right: float = 0.0
    top: float = 0.0
    bottom: float = 0.0
    row_gap: float = 0.0
    col_gap: float = 0.0


def mesh_figure(n_rows, n_cols, *, width=FULL_WIDTH_IN, aspect=1.5, margins=Margins(),
                max_panel_height=2.3, max_height=MAX_HEIGHT_IN):
    """A figure ``width`` inches wide (the width it is printed at) with ``n_rows × n_cols`` 3-D
    axes placed edge to edge inside ``margins``; returns ``fig, axes (n_rows, n_cols)``.

    A panel is ``aspect`` times as tall as it is wide (tall for standing figures), but at most
    ``max_panel_height`` inches, and shortened so the figure is at most ``max_height`` tall.
    Draw inside :func:`eikgeo.runtime.print_size.print_style`, so that the lettering is the size
    it is printed at.
    """
    m = margins
    panel_w = (width - m.left - m.right - (n_cols - 1) * m.col_gap) / n_cols
    if panel_w <= 0:
        raise ValueError(f"{n_cols} panels do not fit in {width:.2f} in with margins {m}")
    fixed = m.top + m.bottom + (n_rows - 1) * m.row_gap
    panel_h = min(panel_w * aspect, max_panel_height, (max_height - fixed) / n_rows)
    height = fixed + n_rows * panel_h
    fig = plt.figure(figsize=(width, height))
    axes = np.empty((n_rows, n_cols), dtype=object)
    for i in range(n_rows):
        for j in range(n_cols):
            x = m.left + j * (panel_w + m.col_gap)
            y = height - m.top - (i + 1) * panel_h - i * m.row_gap
            axes[i, j] = fig.add_axes((x / width, y / height, panel_w / width, panel_h / height),
                                      projection="3d")
    return fig, axes


def row_label(fig, axes_row, text, **kwargs):
    """``text`` written upwards at the left edge of the figure, centred on a row of axes."""
    box = _union_box(axes_row)
    kwargs.setdefault("fontsize", plt.rcParams["axes.labelsize"])
    return fig.text(0.004, (box.y0 + box.y1) / 2, text, rotation=90, ha="left", va="center",
                    **kwargs)


def column_titles(axes_row, titles):
    """One title per column over the top row of axes, above their box (leave room for it in
    :class:`Margins`' ``top``)."""
    for ax, title in zip(np.ravel(axes_row), titles):
        panel_title(ax, title)


def panel_title(ax, title, **kwargs):
    """``ax.set_title`` above the box of a 3-D axis (matplotlib puts it at 0.92 of its height,
    over the mesh); leave room for it in :class:`Margins`' ``top`` or ``row_gap``."""
    ax.set_title(title, pad=1.5, y=1.0, **kwargs)  # a given y: not moved when drawn
    # matplotlib draws a 3-D axis in the largest square of its panel: the top of the panel, in
    # the square's coordinates
    ax.apply_aspect()
    panel, square = ax.get_position(original=True), ax.get_position()
    ax.title.set_y((panel.y1 - square.y0) / square.height)


def _union_box(axes):
    from matplotlib.transforms import Bbox

    return Bbox.union([ax.get_position(original=True) for ax in np.ravel(axes)])


def equal_aspect(ax, points, *, margin=0.02, zoom=1.0):
    """Limits and box aspect from the data ranges of plotted ``points`` (n, 3): no squashing.

    ``zoom`` enlarges the box inside its panel (matplotlib leaves wide margins around 3-D axes;
    :func:`fit_to_panel` chooses it).
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 1e-12 * max(1.0, np.abs(points).max()))
    pad = margin * span.max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_zlim(lo[2] - pad, hi[2] + pad)
    ax.set_box_aspect(span + 2 * pad, zoom=zoom)


def _projected_extent(ax, points):
    """Width and height (pixels) of plotted ``points`` (n, 3) as the axis projects them."""
    from mpl_toolkits.mplot3d import proj3d

    x, y, _ = proj3d.proj_transform(points[:, 0], points[:, 1], points[:, 2], ax.get_proj())
    xy = ax.transData.transform(np.column_stack([x, y]))
    return np.ptp(xy, axis=0)


def fit_to_panel(ax, points, *, fill=FILL):
    """Zoom the 3-D box of ``ax`` so that plotted ``points`` (n, 3) fill ``fill`` of the panel's
    width or height, whichever they reach first: the mesh is as large as its panel allows and
    never cut off by it (matplotlib clips 3-D artists at the axes). The limits and the view must
    be set first.

    Matplotlib projects a 3-D axis into the largest square of its panel, centred, and clips at
    the square: :func:`plot_mesh` and :func:`plot_points` turn the clipping off, so that a mesh
    reaches beyond the square to the panel's edges (a standing figure in a tall panel)."""
    ax.apply_aspect()
    box = ax.get_position(original=True).transformed(ax.get_figure().transFigure)
    aspect = [np.ptp(limits) for limits in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    zoom = 1.0
    for _ in range(3):  # the perspective projection is close to linear in the zoom
        ax.set_box_aspect(aspect, zoom=zoom)
        w, h = _projected_extent(ax, points)
        zoom *= fill * min(box.width / max(w, 1e-9), box.height / max(h, 1e-9))
    ax.set_box_aspect(aspect, zoom=zoom)
    return zoom


def _camera(elev, azim):
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def value_norm(values, *, symmetric=False, vmin=None, vmax=None, robust=0.0):
    """A colour normalisation for ``values``: symmetric about 0 for signed fields.

    ``robust`` in ``[0, 50)`` clips that percentile at both ends (for fields with a few extreme
    vertices, such as mean curvature at sharp creases).
    """
    values = np.asarray(values, float)
    finite = values[np.isfinite(values)]
    lo = np.percentile(finite, robust) if vmin is None else vmin
    hi = np.percentile(finite, 100 - robust) if vmax is None else vmax
    if symmetric:
        m = max(abs(lo), abs(hi), 1e-300)
        return colors.Normalize(-m, m)
    if hi <= lo:
        hi = lo + max(1e-12, abs(lo) * 1e-12)
    return colors.Normalize(lo, hi)


def plot_mesh(ax, v, f, values=None, *, cmap="viridis", norm=None, color="#c8c8c8", up="y",
              view=None, title=None, shade=True, axis_off=True):
    """Draw mesh ``(v, f)`` on a 3-D axis, coloured by per-vertex ``values`` (or one ``color``).

    Returns the ``ScalarMappable`` for a colour bar (``None`` without ``values``).
    """
    p = to_plot(v, up)
    f = np.asarray(f)
    tri = p[f]
    elev, azim = view if view is not None else _VIEWS[up]
    if values is not None:
        values = np.asarray(values, float)
        norm = norm if norm is not None else value_norm(values)
        cmap_obj = plt.get_cmap(cmap)
        rgba = cmap_obj(norm(values[f].mean(axis=1)))
    else:
        rgba = np.tile(colors.to_rgba(color), (len(f), 1))
    if shade:
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
        light = np.abs(normal @ _camera(elev, azim))  # two-sided headlight
        rgba = rgba.copy()
        rgba[:, :3] *= (0.35 + 0.65 * light)[:, None]
    collection = Poly3DCollection(tri, facecolors=rgba, edgecolors="none", linewidths=0.0)
    ax.add_collection3d(collection)
    collection.set_clip_on(False)  # it may reach beyond the axis' square (see fit_to_panel)
    ax.computed_zorder = False  # the mesh stays behind points drawn later (see plot_points)
    collection.set_zorder(1)
    return finish_panel(ax, p, elev, azim, axis_off=axis_off, title=title,
                        mappable=None if values is None else (norm, cmap))


def finish_panel(ax, p, elev, azim, *, axis_off, title, mappable):
    """Equal aspect, the view, the panel's fit and title of a 3-D panel showing points ``p``;
    the colour bar's ``ScalarMappable`` for ``mappable = (norm, cmap)``, or None."""
    equal_aspect(ax, p)
    ax.view_init(elev=elev, azim=azim)
    fit_to_panel(ax, p)
    if axis_off:
        ax.set_axis_off()
    if title:
        panel_title(ax, title, fontsize=plt.rcParams["font.size"])
    if mappable is None:
        return None
    norm, cmap = mappable
    return cm.ScalarMappable(norm=norm, cmap=cmap)


def plot_points(ax, points, *, up="y", size=6.0, color="#d62728", normals=None, view=None,
                **style):
    """Scatter world ``points`` (k, 3) over a mesh drawn by :func:`plot_mesh`.

    The points are drawn on top of the mesh; with ``normals`` (k, 3) (the vertex normals of the
    sampled vertices) those facing away from the camera are left out, so points on the far side
    do not show through. Occlusion by other parts of the mesh is not resolved.
    """
    p = to_plot(points, up)
    if normals is not None:
        elev, azim = view if view is not None else _VIEWS[up]
        p = p[to_plot(normals, up) @ _camera(elev, azim) > 0]
    style.setdefault("depthshade", False)
    return ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=size, c=color, edgecolors="black",
                      linewidths=0.2, zorder=5, clip_on=False, **style)


def colorbar(fig, mappable, axes, *, label=None, shrink=0.7, side="right", pad=0.04,
             thickness=0.08, **kwargs):
    """A colour bar for ``mappable`` outside the box of ``axes`` (one axis or several): on their
    ``side`` (``"right"``, ``"left"`` or ``"bottom"``), ``pad`` inches away, ``thickness`` inches
    thick and ``shrink`` times their height (width for ``"bottom"``). The axes keep their size:
    leave room for the bar in the figure's :class:`Margins`."""
    box = _union_box(axes)
    w, h = fig.get_size_inches()
    if side == "bottom":
        length = shrink * box.width
        rect = (box.x0 + (box.width - length) / 2, box.y0 - (pad + thickness) / h, length,
                thickness / h)
        kwargs.setdefault("orientation", "horizontal")
    else:
        length = shrink * box.height
        x = box.x1 + pad / w if side == "right" else box.x0 - (pad + thickness) / w
        rect = (x, box.y0 + (box.height - length) / 2, thickness / w, length)
    bar = fig.colorbar(mappable, cax=fig.add_axes(rect), **kwargs)
    if side == "left":
        bar.ax.yaxis.set_ticks_position("left")
        bar.ax.yaxis.set_label_position("left")
    if label:
        bar.set_label(label)
    return bar


# -------------------------------------------------------------------------- user meshes and outputs
# Shared by the mesh parts (mds, fps, spectral, classify, scale-invariance): a user's mesh file
# read and cleaned the same way everywhere, missing inputs named before any work, and output files
# named from the input's stem inside the output folder only.
@dataclass(frozen=True)
class UserMesh:
    """A mesh read from a file (or built in) and cleaned, with what cleaning changed.

    Attributes
    ----------
    name : str
        The file's stem (or the built-in name); output files are named after it.
    v : (n, 3) float64 array
    f : (m, 3) int64 array
    source : str
        Where it came from and what was removed, one line for the report.
    up : str
        The axis pointing up in the mesh (``'y'`` or ``'z'``), for drawing.
    cleaning : dict
        ``{change: count}`` of :meth:`meshgeo.CleanReport.counts` (all zero for built-ins).
    kind : str
        ``'mesh'``, or ``'cloud'`` for a point cloud (``f`` empty, shape ``(0, 3)``).
    non_manifold : int
        Non-manifold edges kept as they are (served by the robust Laplacian and the marcher).
    """

    name: str
    v: np.ndarray
    f: np.ndarray
    source: str
    up: str = "z"
    cleaning: dict = field(default_factory=dict)
    kind: str = "mesh"
    non_manifold: int = 0

    @property
    def is_cloud(self):
        """Whether this is a point cloud (``f`` is then empty)."""
        return self.kind == "cloud"

    @property
    def laplacian(self):
        """The Laplacian its spectra use: a key of :data:`LAPLACIANS`."""
        return "point_cloud" if self.is_cloud else ("robust" if self.non_manifold else
                                                   "cotangent")

    @property
    def geodesics(self):
        """How its geodesic distances are computed: a key of :data:`GEODESICS`."""
        return "cloud" if self.is_cloud else "mesh"


def guess_up(v):
    """``'y'`` when the mesh is tallest along y (FAUST's convention), else ``'z'``."""
    span = np.ptp(np.asarray(v, dtype=np.float64), axis=0)
    return "y" if span[1] >= span[2] and span[1] >= span[0] else "z"


def require_inputs(paths, what):
    """Raise `eikgeo.InputError` naming every path of ``paths`` that is not a file, before work.

    ``what`` says what the files are for (``"--mesh"``, ``"FAUST mesh"``), so the one line reads
    e.g. ``--mesh not found: /x/a.ply, /x/b.off do not exist``.
    """
    missing = [Path(p) for p in paths if not Path(p).is_file()]
    if missing:
        listed = ", ".join(str(p) for p in missing)
        verb = "does" if len(missing) == 1 else "do"
        raise InputError(f"{what} not found: {listed} {verb} not exist (or are not regular files)")


def read_user_cloud(path, what="--mesh", *, up=None, n_neighbors=N_NEIGHBORS):
    """A point cloud from a file as a ``UserMesh`` of kind ``'cloud'`` (``f`` empty).

    Raises
    ------
    InputError
        The file is missing or not a usable cloud (:func:`meshgeo.read_point_cloud`'s message:
        the file, what was expected and what was found).
    """
    path = Path(path)
    try:
        p = meshgeo.read_point_cloud(path, n_neighbors=n_neighbors)
    except meshgeo.PointCloudFileError as exc:
        raise InputError(f"{what} unusable: {exc}") from None
    return UserMesh(path.stem, p, np.zeros((0, 3), dtype=np.int64),
                    f"{path} (point cloud of {len(p)} points)", up or guess_up(p), {},
                    kind="cloud")


def read_user_mesh(path, what="--mesh", *, up=None, non_manifold=None, clouds=False,
                   n_neighbors=N_NEIGHBORS, cut_because=None):
    """Read a ``.ply``/``.off``/``.obj`` file with :func:`meshgeo.read_mesh` and clean it, or a
    point cloud (``clouds=True``) with :func:`read_user_cloud`.

    Cleaning is :func:`meshgeo.clean_mesh`: duplicated and degenerate faces removed,
    unreferenced vertices dropped; the counts land in ``UserMesh.cleaning`` and ``source``.
    Non-manifold edges and pinched vertices are cut (``make_manifold=True``) unless
    ``non_manifold`` says how the caller serves them as they are (e.g. ``"spectra from the
    robust Laplacian"``): then they are kept, counted in ``UserMesh.non_manifold``, and one
    :class:`meshgeo.MeshWarning` says what was done. ``cut_because`` (when they are cut) says
    why the command cannot serve them, in one warning.

    Raises
    ------
    InputError
        The file is missing, unreadable, or left with no faces after cleaning; a point cloud
        where ``clouds`` is False (the message says why the command needs a mesh).
    """
    path = Path(path)
    if is_point_cloud_file(path):
        if clouds is True:
            return read_user_cloud(path, what, up=up, n_neighbors=n_neighbors)
        reason = clouds if isinstance(clouds, str) and clouds else "it needs a triangle mesh"
        raise InputError(f"{what} {path}: a point cloud, which this command cannot take: "
                         f"{reason}")
    v, f, notes, defects = load_mesh_file(path, what, return_defects=True)
    keep = non_manifold is not None
    with warnings.catch_warnings():  # the defects are counted by the report below
        warnings.simplefilter("ignore", meshgeo.MeshWarning)
        v2, f2, _, report = meshgeo.clean_mesh(v, f, make_manifold=not keep, return_report=True,
                                               defects=defects)
    if len(f2) == 0:
        raise InputError(f"{what} unusable: {path} has no faces left after cleaning "
                         f"({report.summary()})")
    if not keep:
        kept = 0
    elif report.changed:  # faces were removed: count on what is left
        kept = int(len(meshgeo.non_manifold_edges(f2)))
    else:  # the reader's defects are of these very faces (about 1 s of CPU at 1.3M faces)
        kept = int(len(defects.non_manifold_edges))
    if not keep and cut_because:
        cut = int(len(defects.non_manifold_edges))  # judged without duplicated/degenerate faces
        if cut:
            warnings.warn(f"{what} {path.name}: {cut} non-manifold edge{'s' if cut > 1 else ''} "
                          f"{cut_because}", meshgeo.MeshWarning, stacklevel=2)
    source = f"{path} ({len(v)} vertices, {len(f)} faces)"
    source += (f"; cleaned: {report.summary()} → {len(v2)} vertices, {len(f2)} faces"
               if report.changed else "; clean as stored")
    if kept:
        source += f"; {kept} non-manifold edges kept"
        warnings.warn(f"{what} {path.name}: {kept} non-manifold edge{'s' if kept > 1 else ''} "
                      f"kept: {non_manifold}", meshgeo.MeshWarning, stacklevel=2)
    return UserMesh(path.stem, v2, f2, source, up or guess_up(v2), report.counts(),
                    non_manifold=kept)


def user_laplacian(m):
    """``(L, M)`` of ``m`` with the Laplacian it names (``m.laplacian``): the cotangent one with
    the barycentric mass, :func:`spectral.robust_laplacian`, or
    :func:`spectral.point_cloud_laplacian`. ``M`` is returned as its diagonal ``(n,)``."""
    if m.is_cloud:
        L, M = spectral.point_cloud_laplacian(m.v)
    elif m.non_manifold:
        L, M = spectral.robust_laplacian(m.v, m.f)
    else:
        L = spectral.laplacian(m.v, m.f, "half_cotangent")
        M = spectral.barycenter_vertex_mass_matrix(m.v, m.f)
    return L.tocsr(), np.asarray(M.diagonal(), dtype=np.float64)


def user_spectrum(m, k, cache_dir=None, *, n_jobs=None):
    """The first ``k`` eigenpairs of ``m`` with the Laplacian it names; ``(evals, evecs)``.

    Cached under ``cache_dir/spectra`` as :func:`eikgeo.runtime.mesh_cache.spectrum`.
    """
    directory = None if cache_dir is None else Path(cache_dir) / "spectra"
    if m.is_cloud:
        return spectral.point_cloud_spectrum(m.v, int(k), cache_dir=directory, n_jobs=n_jobs)
    cls = "robust" if m.non_manifold else "half_cotangent"
    return spectral.laplacian_spectrum(m.v, m.f, int(k), cls, cache_dir=directory,
                                       n_jobs=n_jobs)


def user_area(m):
    """Surface area: the faces' (a mesh) or the point-cloud Laplacian's total mass (a cloud)."""
    if m.is_cloud:
        return float(user_laplacian(m)[1].sum())
    return float(meshgeo.face_areas(m.v, m.f).sum())


def user_marcher(m, *, progress=False):
    """A geodesic marcher of ``m`` (``distance``, ``distances``, ``farthest_points``):
    :class:`fmm.PointCloudMarcher` for a cloud, :class:`fmm.MeshMarcher` (any triangle soup)
    for a mesh, whose construction ``progress`` shows."""
    if m.is_cloud:
        return fmm.PointCloudMarcher(m.v)
    return fmm.MeshMarcher(m.v, m.f, progress=progress)


def unsigned_mean_curvature(m):
    """``|H| = ½ |M⁻¹ L V|`` per vertex with ``m``'s own Laplacian (orientation-free, so it
    serves non-manifold meshes and clouds, whose faces have no consistent orientation)."""
    L, mass = user_laplacian(m)
    hn = (L @ m.v) / np.maximum(mass, 1e-300)[:, None]
    return 0.5 * np.linalg.norm(hn, axis=1)


def describe(m):
    """One line naming the Laplacian and the geodesic method used on ``m``."""
    return f"{m.name}: {LAPLACIANS[m.laplacian]}; geodesics by {GEODESICS[m.geodesics]}"


def plot_cloud(ax, points, values=None, *, cmap="viridis", norm=None, color="#7f7f7f", up="y",
               view=None, title=None, size=None, axis_off=True):
    """Draw a point cloud ``(n, 3)`` as points, coloured by per-point ``values`` (or ``color``).

    Returns the ``ScalarMappable`` for a colour bar (``None`` without ``values``).
    """
    p = to_plot(points, up)
    elev, azim = view if view is not None else _VIEWS[up]
    size = size if size is not None else max(0.3, 60.0 / np.sqrt(len(p)))
    if values is not None:
        values = np.asarray(values, float)
        norm = norm if norm is not None else value_norm(values)
        c = plt.get_cmap(cmap)(norm(values))
    else:
        c = color
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=size, c=c, edgecolors="none", depthshade=True,
               clip_on=False)
    return finish_panel(ax, p, elev, azim, axis_off=axis_off, title=title,
                        mappable=None if values is None else (norm, cmap))


def plot_user(ax, m, values=None, **kwargs):
    """:func:`plot_cloud` for a point cloud, :func:`plot_mesh` for a mesh (``UserMesh`` ``m``)."""
    kwargs.setdefault("up", m.up)
    if m.is_cloud:
        kwargs.pop("shade", None)
        return plot_cloud(ax, m.v, values, **kwargs)
    return plot_mesh(ax, m.v, m.f, values, **kwargs)


def output_file(out_dir, stem, suffix):
    """``out_dir / (stem + suffix)``, refusing a name that would leave ``out_dir``.

    Raises
    ------
    ValueError
        ``stem`` is empty, absolute, has a path separator or is ``.``/``..``.
    """
    stem = str(stem)
    if (not stem or stem in (".", "..") or "/" in stem or "\\" in stem or "\x00" in stem
            or Path(stem).is_absolute()):
        raise ValueError(f"output name {stem!r} would leave the output folder {out_dir}; "
                         f"use a plain file stem")
    path = Path(out_dir) / f"{stem}{suffix}"
    if path.resolve().parent != Path(out_dir).resolve():
        raise ValueError(f"output name {stem!r} would leave the output folder {out_dir}")
    return path


def unique_names(meshes):
    """Refuse two inputs with one stem (their output files would overwrite each other)."""
    seen = {}
    for mesh in meshes:
        if mesh.name in seen:
            raise InputError(f"two input meshes share the name {mesh.name!r} ({seen[mesh.name]} "
                             f"and {mesh.source.split(' (')[0]}): outputs are named after the file "
                             "stem; rename one")
        seen[mesh.name] = mesh.source.split(" (")[0]


def aligned_for_display(points, reference):
    """``points`` (n, 3) rigidly rotated and moved onto ``reference`` (n, 3), vertex i to vertex i.

    Kabsch: the proper rotation (no reflection) minimising ``‖(P − p̄) R − (Q − q̄)‖_F``. For
    drawing the second mesh of a corresponding pair from the same side as the first.
    """
    P = np.asarray(points, dtype=np.float64)
    Q = np.asarray(reference, dtype=np.float64)
    p0, q0 = P.mean(axis=0), Q.mean(axis=0)
    u, _, wt = np.linalg.svd((P - p0).T @ (Q - q0))
    d = np.sign(np.linalg.det(u @ wt)) or 1.0
    R = u @ np.diag([1.0, 1.0, d]) @ wt
    return (P - p0) @ R + q0
