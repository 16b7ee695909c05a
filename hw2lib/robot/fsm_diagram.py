"""The supervisor's state diagram laid out by Graphviz, drawn from a transition table.

`dot_source(table)` writes the table as a Graphviz `digraph`: one node per mode, one edge per
(source, target) pair labelled with its events (a self-transition is a real loop on its mode).
`render_png(table)` runs the `dot` program on it; `has_dot()` says whether `dot` is installed.
Graphviz places the nodes and routes the edges and their labels so that none overlap.
"""

import shutil
import subprocess

from hw2lib.robot.supervisor import Mode

# Fill colours of the modes, matplotlib's tab10 (the colours of the mode timeline in `robot.plots`).
MODE_FILL = {Mode.IDLE: "#7f7f7f", Mode.POSE: "#9467bd", Mode.STOP: "#d62728", Mode.CROSS: "#ff7f0e",
             Mode.NAV: "#1f77b4", Mode.MANUAL: "#2ca02c"}
DOT_TIMEOUT = 30  # s


class DiagramError(RuntimeError):
    """`dot` is missing or failed on the diagram."""


def edges(table) -> dict:
    """{(source, target): [event, ...]} of a transition table, in the table's order."""
    pairs: dict = {}
    for source, event, target in table:
        pairs.setdefault((source, target), []).append(event)
    return pairs


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dot_source(table, title: str = "") -> str:
    """The Graphviz `digraph` of a transition table (rows source, event, target)."""
    pairs = edges(table)
    modes = list(dict.fromkeys(m for pair in pairs for m in pair))
    lines = ["digraph supervisor {",
             "  rankdir=LR; nodesep=0.5; ranksep=0.9; pad=0.2;",
             '  node [shape=circle, style=filled, fontname="Helvetica-Bold", fontcolor=white, '
             "fontsize=12, width=1.05, fixedsize=true];",
             '  edge [fontname="Helvetica", fontsize=10, arrowsize=0.8];']
    if title:
        lines.append(f'  labelloc=t; fontname="Helvetica"; fontsize=13; label={_quote(title)};')
    for mode in modes:
        lines.append(f"  {mode.name} [fillcolor={_quote(MODE_FILL.get(mode, '#444444'))}];")
    for (source, target), events in pairs.items():
        label = "\\n".join(_quote(e.value)[1:-1] for e in events)
        lines.append(f'  {source.name} -> {target.name} [label="{label}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


def has_dot() -> bool:
    """Whether Graphviz's `dot` program is on the PATH."""
    return shutil.which("dot") is not None


def render_png(table, title: str = "", dpi: int = 96) -> bytes:
    """PNG bytes of the diagram, laid out by `dot`; DiagramError when `dot` is missing or fails."""
    dot = shutil.which("dot")
    if dot is None:
        raise DiagramError("Graphviz `dot` not found on the PATH")
    result = subprocess.run([dot, "-Tpng", f"-Gdpi={dpi}"], input=dot_source(table, title).encode(),
                            capture_output=True, timeout=DOT_TIMEOUT, check=False)
    if result.returncode != 0 or not result.stdout.startswith(b"\x89PNG"):
        message = result.stderr.decode(errors="replace").strip().splitlines()
        raise DiagramError(f"dot failed: {message[0] if message else f'exit status {result.returncode}'}")
    return result.stdout
