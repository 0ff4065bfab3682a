"""Rendering triangle meshes with matplotlib (Agg): per-vertex colours, equal aspect, fixed views.

Meshes are drawn as a ``Poly3DCollection`` of their faces, each face coloured by the mean of its
three vertex values and shaded by a headlight (Lambert), with the axes box scaled to the data
ranges so a mesh is never squashed. World coordinates are mapped to the plot so that the mesh's
"up" axis (``y`` for FAUST and the shape family, ``z`` for the assignment's meshes) is vertical
on the page and the viewer looks at the front (``+z`` for y-up meshes).
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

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


def mesh_figure(n_rows, n_cols, *, panel=(2.3, 3.0), colorbar_width=0.0):
    """A figure with ``n_rows × n_cols`` 3-D axes; returns ``fig, axes (n_rows, n_cols)``."""
    fig = plt.figure(figsize=(panel[0] * n_cols + colorbar_width, panel[1] * n_rows))
    axes = np.empty((n_rows, n_cols), dtype=object)
    for i in range(n_rows):
        for j in range(n_cols):
            axes[i, j] = fig.add_subplot(n_rows, n_cols, i * n_cols + j + 1, projection="3d")
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.93, wspace=0.0, hspace=0.08)
    return fig, axes


def equal_aspect(ax, points, *, margin=0.02, zoom=1.1):
    """Limits and box aspect from the data ranges of plotted ``points`` (n, 3): no squashing.

    ``zoom`` enlarges the box inside its panel (matplotlib leaves wide margins around 3-D axes).
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 1e-12 * max(1.0, np.abs(points).max()))
    pad = margin * span.max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_zlim(lo[2] - pad, hi[2] + pad)
    ax.set_box_aspect(span + 2 * pad, zoom=zoom)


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
    ax.computed_zorder = False  # the mesh stays behind points drawn later (see plot_points)
    collection.set_zorder(1)
    equal_aspect(ax, p)
    ax.view_init(elev=elev, azim=azim)
    if axis_off:
        ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=8, pad=0)
    if values is None:
        return None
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
                      linewidths=0.2, zorder=5, **style)


def colorbar(fig, mappable, axes, *, label=None, shrink=0.7, **kwargs):
    """A colour bar for ``mappable`` beside ``axes`` (one axis or a list)."""
    axes = list(np.ravel(axes))
    bar = fig.colorbar(mappable, ax=axes, shrink=shrink, pad=0.01, fraction=0.04, **kwargs)
    if label:
        bar.set_label(label, fontsize=8)
    bar.ax.tick_params(labelsize=7)
    return bar
