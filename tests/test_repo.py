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


def test_every_notebook_ends_parts_with_checks():
    for path in NOTEBOOKS:
        sources = ["".join(c["source"]) for c in json.loads(path.read_text())["cells"]
                   if c["cell_type"] == "code"]
        assert any("assert" in s for s in sources), f"{path.name} has no check cell"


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
