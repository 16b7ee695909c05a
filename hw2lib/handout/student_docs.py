"""The student tree's README.md and Makefile, written by the handout build in place of the instructor's.

The README's table of parts is made from the handout's own regions (the parts `hw2 grade` reports),
so it names every part and the file it is written in without a second list to keep in step. Neither
file says anything about keys, hidden tests or benchmarks: they are the student's.
"""

from __future__ import annotations

import re

from hw2lib.handout.markers import Region, part_key

STUDENT_FILES = ("README.md", "Makefile")   # replaced in the student tree; the instructor's are not shipped
NOTEBOOK = re.compile(r"notebooks/(P\d)_[^/]*\.ipynb")

MAKEFILE = """\
# The workbook's commands. Everything runs inside .venv, created on first use.
PY      := .venv/bin/python
HW2     := $(PY) -m hw2lib.cli
STAMP   := .venv/.installed
SEED    ?= 0

.PHONY: venv data lab test notebooks grade submit clean

venv: $(STAMP)
$(STAMP): requirements.txt requirements-dev.txt pyproject.toml
\ttest -x $(PY) || python3 -m venv .venv
\t$(PY) -m pip install --quiet --upgrade pip
\t$(PY) -m pip install --quiet -r requirements.txt -r requirements-dev.txt
\t$(PY) -m pip install --quiet --no-deps -e .
\ttouch $(STAMP)

# The rendered datasets of Problems 3 and 4 (the scans and chessboards come with the workbook).
data: venv
\t$(HW2) data pedestrians --seed $(SEED)
\t$(HW2) data signs --seed $(SEED)

lab: venv
\t$(PY) -m jupyter lab notebooks/ --KernelManager.transport_encryption=auto

# Every notebook run top to bottom, then every part graded; fails if either does.
test: data
\tstatus=0; MPLBACKEND=Agg $(PY) -m pytest notebooks/ || status=1; $(HW2) grade || status=1; exit $$status

notebooks: data
\tMPLBACKEND=Agg $(PY) -m pytest notebooks/

grade: venv
\t$(HW2) grade

submit: venv
\t$(HW2) submit

clean:
\trm -rf data/generated hw2_submission.zip
"""


def part_rows(regions: list[Region]) -> list[tuple[str, str, str]]:
    """(part, what to write, where) for every part the student writes, in the handout's order; the
    regions of one part label and kind in one file share a row (P1 (v)'s two functions are one row)."""
    rows: dict[tuple[str, str, str], list[str]] = {}
    for r in regions:
        if r.part is None or r.kind not in ("solution", "answer"):
            continue
        in_notebook = r.path.endswith(".ipynb")
        where = f"`{r.path}`" + ((", its code cell" if r.kind == "solution" else ", its answer box") if in_notebook
                                 else "")
        function = r.part[len(r.label):].strip()
        what = r.what or "a written answer"
        rows.setdefault((r.label, r.kind, where), []).append(what if in_notebook else f"`{function}`: {what}")
    return [(label, "; ".join(dict.fromkeys(whats)), where) for (label, _, where), whats in rows.items()]


def parts_table(regions: list[Region], files: list[str]) -> str:
    """The README's table: one section per problem (its notebook), one row per part."""
    notebooks = {m.group(1): name for name in files if (m := NOTEBOOK.fullmatch(name))}
    rows = sorted(part_rows(regions), key=lambda row: part_key(row[0]))
    out: list[str] = []
    for problem in dict.fromkeys(label.split(" ")[0] for label, _, _ in rows):
        out += ["", f"**{problem}**" + (f" (`{notebooks[problem]}`)" if problem in notebooks else ""), "",
                "| part | what to write | where |", "|---|---|---|"]
        out += [f"| {label} | {what.replace('|', chr(92) + '|')} | {where} |" for label, what, where in rows
                if label.split(" ")[0] == problem]
    return "\n".join(out).lstrip("\n") + "\n"


README = """\
# AA274 Problem Set 2: Perception (student workbook)

Six problems, one notebook each in `notebooks/`, over a small library `hw2lib/`. You write the
missing parts (the regions between `### BEGIN SOLUTION` and `### END SOLUTION`, and the answer boxes
in the notebooks); the notebooks run your code and check it as you go.

## Getting started

You need Python 3.11 or newer and `make`; the first `make` creates `.venv` and installs the
workbook's pinned dependencies into it.

    make lab      # opens the notebooks in JupyterLab
    make data     # renders the datasets of Problems 3 and 4 (once; it takes a while)

torch is pinned to 2.13.0; to get its CPU build (much smaller), install it first:
`.venv/bin/pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu`.

## What to write, and where

Write only inside the regions (between the markers, in place of the `raise NotImplementedError`)
and in the answer boxes; anything you change outside them is not graded. Each part below is
checked by the notebook cell after it and by `hw2 grade`.

{table}
## Checking your work

    make grade            # every part: done, wrong (with a hint) or not yet
    make test             # every notebook run top to bottom, then make grade

`.venv/bin/hw2 grade P1` grades one problem, `--json` gives the same as JSON. A notebook's check
cell and `hw2 grade` run the same check on a part.

## Handing in

    make submit           # writes hw2_submission.zip: your files, the notebooks and handout.json

`hw2 submit` warns, one line each, about parts not yet written, empty answer boxes, edits outside
the regions and imports of files the handout does not have; upload `hw2_submission.zip` to
Gradescope. Keep `handout.json`: it says which version of the handout you are answering.
"""


def readme(regions: list[Region], files: list[str]) -> str:
    """The student README: how to start, the parts and where each is written, grading and handing in."""
    return README.replace("{table}", parts_table(regions, files))


def student_files(regions: list[Region], files: list[str]) -> dict[str, bytes]:
    """The student tree's README.md and Makefile as bytes, keyed by their path in the tree."""
    return {"README.md": readme(regions, files).encode("utf-8"), "Makefile": MAKEFILE.encode("utf-8")}
