"""A small synthetic workbook tree (git, two toy problems, a notebook) for the builder and grader.

The marker lines are put together from pieces so that this file holds no marker itself (the real
tree's handout build reads every .py it ships; tests/ is not shipped, but keep it unambiguous).
"""

import json
import re
import subprocess
from pathlib import Path

from hw2lib.paths import REPO_ROOT

BS, ES = "### BEGIN " + "SOLUTION", "### END " + "SOLUTION"
BH, EH = "### BEGIN " + "HIDDEN TESTS", "### END " + "HIDDEN TESTS"
MD_BS, MD_ES = f"<!-- {BS}", f"<!-- {ES} -->"

STUDENT = f'''"""Toy student file."""

import numpy as np


def double(x):
    """Twice x."""
    {BS} [P1 (i) double] multiply the array by two
    y = np.asarray(x) * 2
    return y
    {ES}


def triple(x):
    """Three times x."""
    x = np.asarray(x)
    {BS} [P1 (ii) triple] multiply the array by "three"
    return x + x + x
    {ES}


def square(x):
    {BS} [P2 (i) square] square every element
    return np.asarray(x) ** 2
    {ES}
'''

CHECKS = f'''"""Toy checks: ground truth by hand."""

import numpy as np

from hw2lib.handout import CheckFailed, check
from hw2lib.toy import student


@check("P1 (i) double")
def check_double():
    got = student.double(np.arange(4))
    if not np.array_equal(got, [0, 2, 4, 6]):
        raise CheckFailed("double(arange(4)) should be 0, 2, 4, 6 (element-wise)")
    return "double(arange(4)) element-wise"


@check("P1 (ii) triple")
def check_triple():
    if student.triple(2) != 6:
        raise CheckFailed("triple(2) should be 6")
    return "triple(2) = 6"


@check("P2 (i) square")
def check_square():
    if not np.array_equal(student.square([-1, 3]), [1, 9]):
        raise CheckFailed("square([-1, 3]) should be [1, 9]")
    return "square of [-1, 3]"


@check("P1 (iv) inline")
def check_inline():
    from hw2lib.handout import notebook

    # the graded tree's notebook, run in the grader's worker
    k = notebook.part_cell_values("notebooks/P1_toy.ipynb", "P1 (iv) inline", ["k"]).get("k")
    if k != 4:
        raise CheckFailed("k should be the number of P1 parts")
    return "k is the number of P1 parts"


{BH}
@check("P1 (ii) triple", hidden=True)
def hidden_triple_negative():
    if student.triple(-5) != -15:
        raise CheckFailed("triple(-5) should be -15 (hidden)")
    return "triple(-5) = -15 (hidden)"
{EH}
'''


def _cell(kind, text, **extra):
    cell = {"cell_type": kind, "metadata": {}, "source": text.splitlines(keepends=True)}
    if kind == "code":
        cell = {"cell_type": kind, "execution_count": None, "metadata": {}, "outputs": [],
                "source": cell["source"]}
    cell.update(extra)
    return cell


NOTEBOOK = {
    "cells": [
        _cell("markdown", "# Toy\n\n**P1 (iii).** Why double?\n\n"
                          f"{MD_BS} [P1 (iii) why] -->\nBecause two is *twice* one.\n{MD_ES}\n\nAfter."),
        _cell("code", "%matplotlib inline\nfrom hw2lib.toy import double\n"
                      f"{BS} [P1 (iv) inline] set k to the number of parts\nk = 4\n{ES}\nprint(double(k))"),
        _cell("markdown", f"{MD_BS} [P2 (ii) essay] -->\nAn essay.\n{MD_ES}"),
    ],
    "metadata": {"kernelspec": {"name": "python3"}},
    "nbformat": 4,
    "nbformat_minor": 5,
}


def registry_source(modules):
    text = (REPO_ROOT / "hw2lib" / "handout" / "checks.py").read_text()
    return re.sub(r"CHECK_MODULES: list\[str\] = \[.*?\]", f"CHECK_MODULES: list[str] = {modules!r}", text,
                  count=1, flags=re.S)


def write_tree(root: Path) -> Path:
    files = {
        "hw2lib/__init__.py": "",
        **{f"hw2lib/handout/{p.name}": p.read_text() for p in (REPO_ROOT / "hw2lib/handout").glob("*.py")},
        "hw2lib/handout/checks.py": registry_source(["hw2lib.toy.checks"]),
        "hw2lib/toy/__init__.py": "from hw2lib.toy.student import double, square, triple\n\n"
                                  '__all__ = ["double", "square", "triple"]\n',
        "hw2lib/toy/student.py": STUDENT,
        "hw2lib/toy/checks.py": CHECKS,
        "notebooks/P1_toy.ipynb": json.dumps(NOTEBOOK, indent=1, ensure_ascii=False) + "\n",
        "tests/test_toy.py": "def test_nothing():\n    pass\n",
        "data/scan.csv": "0,0\n0.1,1.0\n",
        ".gitignore": "data/generated/\nbuild/\n",
        "README.md": "Toy workbook.\n",
        "docs/notes.md": "Toy notes.\r\nWith a CRLF line.\r\n",
    }
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(text.encode())
    (root / "data/generated").mkdir()
    (root / "data/generated/big.bin").write_bytes(b"\0" * 100)
    (root / "build").mkdir()
    (root / "build/old.txt").write_text("old")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "init.defaultBranch=main"]
    subprocess.run(git + ["init", "-q"], cwd=root, check=True)
    subprocess.run(git + ["add", "."], cwd=root, check=True)
    subprocess.run(git + ["commit", "-qm", "toy"], cwd=root, check=True)
    return root
