"""Shared plotting helpers (matplotlib only): each problem's plots.py draws over them, and
algorithms never import plotting."""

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
