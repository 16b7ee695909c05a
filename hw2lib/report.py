"""Key figures of each problem, shown in the notebook and collected by `make run`.

A notebook ends with `key_figures("P2", {...})`. The call returns a small table for display and,
when HW2_SUMMARY_DIR is set (as `python -m hw2lib.build` does), writes `<problem>.json` there.
"""

import json
import os
from pathlib import Path

from hw2lib import safe_io


class FigureTable:
    """A two-column table that renders as HTML in Jupyter and as text elsewhere."""

    def __init__(self, problem: str, figures: dict):
        self.problem = problem
        self.figures = figures

    def __repr__(self) -> str:
        width = max((len(k) for k in self.figures), default=0)
        lines = [f"{self.problem} key figures"]
        lines += [f"  {k:<{width}}  {_fmt(v)}" for k, v in self.figures.items()]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><td>{k}</td><td>{_fmt(v)}</td></tr>" for k, v in self.figures.items())
        return f"<table><caption>{self.problem} key figures</caption>{rows}</table>"


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def key_figures(problem: str, figures: dict) -> FigureTable:
    """Record a problem's headline numbers (JSON-serialisable values) and return them as a table."""
    out_dir = os.environ.get("HW2_SUMMARY_DIR")
    if out_dir:
        path = Path(out_dir) / f"{problem}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        safe_io.write_text(path, json.dumps(figures, indent=2, default=float))
    return FigureTable(problem, figures)
