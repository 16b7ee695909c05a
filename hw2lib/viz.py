"""Shared plotting helpers (matplotlib only): each problem's plots.py draws over them, and
algorithms never import plotting."""

import numpy as np
from matplotlib.patches import Circle


def draw_room(ax, room=None, color="0.6"):
    """The true geometry of the 10 m room (or any `hw2lib.room.Room`) in thin grey."""
    from hw2lib.room import ROOM

    room = room or ROOM
    for x1, y1, x2, y2 in room.segments:
        ax.plot([x1, x2], [y1, y2], color=color, lw=0.8, zorder=1)
    for x, y, r in room.circles:
        ax.add_patch(Circle((x, y), r, fill=False, ec=color, lw=0.8, zorder=1))
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 10.3)
    ax.set_ylim(-0.3, 10.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def show_source(obj):
    """The library's own source of `obj`, syntax-highlighted in Jupyter (the notebook never copies code)."""
    import inspect

    from IPython.display import Code

    return Code(inspect.getsource(obj), language="python")


class ComparisonTable:
    """Rows of named figures side by side (ours, OpenCV, truth ...); HTML in Jupyter, text elsewhere."""

    def __init__(self, columns, rows, digits: int = 4):
        self.columns = list(columns)
        self.rows = rows  # {row name: [value per column]}
        self.digits = digits

    def _cell(self, value) -> str:
        if value is None:
            return "-"
        if isinstance(value, float):
            return f"{value:.{self.digits}g}"
        return str(value)

    def __repr__(self) -> str:
        width = max(len(r) for r in self.rows)
        w = max(14, *(len(c) + 2 for c in self.columns))
        lines = [" " * width + "".join(f"{c:>{w}}" for c in self.columns)]
        for name, values in self.rows.items():
            lines.append(f"{name:<{width}}" + "".join(f"{self._cell(v):>{w}}" for v in values))
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        head = "".join(f"<th>{c}</th>" for c in ["", *self.columns])
        body = "".join("<tr><td>" + name + "</td>" + "".join(f"<td>{self._cell(v)}</td>" for v in values)
                       + "</tr>" for name, values in self.rows.items())
        return f"<table><tr>{head}</tr>{body}</table>"


def draw_hog_glyphs(ax, cells, pixels_in_cell=8, color="yellow", lw=1.0, scale=None, alpha=1.0):
    """HOG cell histograms (Hc, Wc, B) as glyphs: per cell and bin a segment along the edge direction.

    Bin k stands for the gradient orientation theta_k = k pi / B (theta from the column axis towards
    the row axis); its segment runs along the edge, perpendicular to the gradient, centred on the cell,
    with a length proportional to the bin's value (``scale``: the value drawn as a full cell; default
    the largest value). Drawn in pixel coordinates over ``ax.imshow`` of the window.
    """
    from matplotlib.collections import LineCollection

    cells = np.asarray(cells, float)
    hc, wc, nb = cells.shape
    theta = np.arange(nb) * np.pi / nb
    edge = np.stack([-np.sin(theta), np.cos(theta)], -1)  # (B, 2) as (x, y) = (col, row)
    rows, cols = np.mgrid[:hc, :wc]
    centres = np.stack([(cols + 0.5) * pixels_in_cell - 0.5, (rows + 0.5) * pixels_in_cell - 0.5], -1)
    top = scale if scale is not None else max(cells.max(), 1e-12)
    half = (cells / top * pixels_in_cell / 2)[..., None] * edge  # (Hc, Wc, B, 2)
    segments = np.stack([centres[:, :, None] - half, centres[:, :, None] + half], -2).reshape(-1, 2, 2)
    ax.add_collection(LineCollection(segments, colors=color, linewidths=lw, alpha=alpha))
    ax.set_xlim(-0.5, wc * pixels_in_cell - 0.5)
    ax.set_ylim(hc * pixels_in_cell - 0.5, -0.5)
    ax.set_aspect("equal")


def draw_confusion(ax, matrix, labels=("person", "background"), title=None, cmap="Blues"):
    """A 2 x 2 (or n x n) confusion matrix: rows true class, columns predicted, counts and row shares."""
    matrix = np.asarray(matrix)
    share = matrix / np.maximum(matrix.sum(1, keepdims=True), 1)
    ax.imshow(share, cmap=cmap, vmin=0, vmax=1)
    for (i, j), count in np.ndenumerate(matrix):
        ax.text(j, i, f"{count}\n{share[i, j]:.1%}", ha="center", va="center",
                color="white" if share[i, j] > 0.6 else "black", fontsize=9)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    if title:
        ax.set_title(title, fontsize=9)
