"""`hw2 submit`: one zip of a student tree's work, with the self-grade and the warnings first.

The zip holds every student file (the files with a solution region), all the notebooks and the
handout's record (:data:`hw2lib.handout.build.MANIFEST`, which says which handout it answers), and
nothing else; it is written atomically at the tree's root (``hw2_submission.zip``) or ``--out``.
Warnings, one line each: parts not yet written, empty answer boxes, edits outside the solution
regions (the grader takes only the regions), and imports of modules the handout does not have (a
helper file the grader will never see).
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import zipfile
from pathlib import Path

from hw2lib.handout import build, grade

DEFAULT_NAME = "hw2_submission.zip"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def members(tree: Path) -> list[str]:
    """What the zip holds: the student files, the notebooks and the handout's record."""
    tree = Path(tree)
    names = set(grade.tree_texts(tree))
    try:
        names |= set(json.loads((tree / build.MANIFEST).read_text(encoding="utf-8"))["files"])
        names.add(build.MANIFEST)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    names |= {p.relative_to(tree).as_posix() for p in (tree / "notebooks").glob("*.ipynb")}
    return sorted(n for n in names if (tree / n).is_file())


def foreign_imports(tree: Path, names: list[str]) -> list[str]:
    """One line per import in the student files of a module the handout does not have."""
    try:
        known = set(json.loads((Path(tree) / build.MANIFEST).read_text(encoding="utf-8"))["modules"])
    except (OSError, ValueError, KeyError, TypeError):
        known = None
    lines = []
    for name in names:
        if not name.endswith(".py"):
            continue
        try:
            syntax = ast.parse((Path(tree) / name).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, SyntaxError):
            continue
        for node in ast.walk(syntax):
            mods = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                    [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else [])
            for mod in mods:
                if mod.split(".")[0] == "hw2lib":
                    missing = known is not None and mod not in known and not any(
                        k.startswith(mod + ".") for k in known)
                else:
                    missing = importlib.util.find_spec(mod.split(".")[0]) is None
                if missing:
                    lines.append(f"{name} line {node.lineno}: imports {mod}, which the handout does not have "
                                 "(the grader will not see it)")
    return lines


def write_zip(tree: Path, names: list[str], out: Path) -> None:
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for name in names:
                info = zipfile.ZipInfo(name, ZIP_DATE)
                info.compress_type, info.external_attr = zipfile.ZIP_DEFLATED, 0o644 << 16
                zf.writestr(info, (Path(tree) / name).read_bytes())
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()


def warnings(tree: Path, results: list[grade.Result], names: list[str]) -> list[str]:
    lines = []
    for r in results:
        if r.status == "not yet" and r.hint.startswith("write your answer"):
            lines.append(f"{r.part}: the answer box is empty")
        elif r.status in ("not yet", "missing"):
            lines.append(f"{r.part}: not written yet")
    return lines + grade.self_check_notes(tree) + foreign_imports(tree, names)
