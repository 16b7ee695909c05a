"""Student parts that live in a notebook code cell: run that cell alone for its check."""

from __future__ import annotations

import json
from pathlib import Path

from hw2lib.handout import markers


def part_cell(notebook: Path, part: str) -> str:
    """Source of the code cell of ``notebook`` holding ``part`` (its solution or its stub)."""
    label = markers.label_of(part)
    for cell in json.loads(Path(notebook).read_text(encoding="utf-8"))["cells"]:
        if cell.get("cell_type") != "code":
            continue
        source = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        for line in source.splitlines():
            begin, stub = markers.SOLUTION_BEGIN.match(line), markers.STUB_RE.match(line)
            if (begin and begin.group("part").strip() == part) or (stub and stub.group("label") == label):
                return source
    raise LookupError(f"{Path(notebook).name}: no code cell holds {part} (its markers or stub were removed)")


def run_part_cell(notebook: Path, part: str) -> dict:
    """Execute the cell of ``part`` (IPython magics and shell lines skipped) and return its names.

    A stub's NotImplementedError propagates (the part is "not yet").
    """
    source = part_cell(notebook, part)
    code = "".join("\n" if line.lstrip().startswith(("%", "!")) else line for line in source.splitlines(True))
    namespace: dict = {"__name__": "__hw2_cell__"}
    exec(compile(code, f"{Path(notebook).name}[{part}]", "exec"), namespace)  # noqa: S102 - the student's cell
    return namespace


def part_cell_values(notebook: str, part: str, names: list[str]) -> dict:
    """The values of ``names`` after running the cell of ``part`` of ``notebook`` (a path relative
    to the workbook tree: the judge runs this in the worker, over the graded tree)."""
    import hw2lib

    root = Path(hw2lib.__file__).resolve().parents[1]
    namespace = run_part_cell(root / notebook, part)
    return {name: namespace[name] for name in names if name in namespace}
