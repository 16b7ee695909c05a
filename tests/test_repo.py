"""Repository hygiene: notebooks without outputs, ruff clean, committed data small."""

import json
import subprocess
import sys

import pytest

from hw2lib.paths import REPO_ROOT

NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    dirty = [i for i, cell in enumerate(nb["cells"]) if cell["cell_type"] == "code"
             and (cell.get("outputs") or cell.get("execution_count") is not None)]
    assert not dirty, f"{path.name}: cells {dirty} have outputs or execution counts; strip them"


def _sections(path):
    """(title, code sources) of each '## ' section of a notebook."""
    sections = []
    for cell in json.loads(path.read_text())["cells"]:
        source = "".join(cell["source"])
        if cell["cell_type"] == "markdown":
            sections += [(line[3:].strip(), []) for line in source.splitlines() if line.startswith("## ")]
        elif sections:
            sections[-1][1].append(source)
    return sections


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_part_of_a_notebook_ends_with_a_check(path):
    sections = [(title, code) for title, code in _sections(path) if code and title != "Key figures"]
    assert sections, f"{path.name} has no '## ' sections with code"
    unchecked = [title for title, code in sections if not any("assert" in src for src in code)]
    assert not unchecked, f"{path.name}: sections without a check cell: {unchecked}"


def test_ruff_clean():
    result = subprocess.run([sys.executable, "-m", "ruff", "check", str(REPO_ROOT)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_committed_data_is_small():
    files = subprocess.run(["git", "ls-files", "data"], cwd=REPO_ROOT, capture_output=True,
                           text=True).stdout.split()
    total = sum((REPO_ROOT / f).stat().st_size for f in files if (REPO_ROOT / f).exists())
    assert total < 8 * 2**20, f"committed data is {total / 2**20:.1f} MB; keep it to a few MB"
    assert not [f for f in files if f.startswith("data/generated/")]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_draws_inline(path):
    # Without it a kernel started with MPLBACKEND=Agg (CI, make run) shows no figure at all.
    first_code = next(c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code")
    assert "%matplotlib inline" in "".join(first_code["source"]), f"{path.name}: start with %matplotlib inline"
