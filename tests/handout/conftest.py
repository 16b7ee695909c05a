"""Fixtures: the synthetic workbook tree of toy_tree.py and its handout."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))   # --import-mode=importlib: make toy_tree importable

from toy_tree import write_tree  # noqa: E402


@pytest.fixture(scope="session")
def toy_tree(tmp_path_factory):
    return write_tree(tmp_path_factory.mktemp("toy") / "solution")


@pytest.fixture(scope="session")
def toy_handout(toy_tree, tmp_path_factory):
    from hw2lib.handout import build

    return build.build(toy_tree, tmp_path_factory.mktemp("toy_handout") / "student",
                       known_parts={"P1 (i) double", "P1 (ii) triple", "P2 (i) square", "P1 (iv) inline"})
