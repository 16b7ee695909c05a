"""Fixtures: the synthetic workbook tree of toy_tree.py and its handout."""

import pytest
from toy_tree import write_tree


@pytest.fixture(scope="session")
def toy_tree(tmp_path_factory):
    return write_tree(tmp_path_factory.mktemp("toy") / "solution")


@pytest.fixture(scope="session")
def toy_handout(toy_tree, tmp_path_factory):
    from hw2lib.handout import build

    return build.build(toy_tree, tmp_path_factory.mktemp("toy_handout") / "student",
                       known_parts={"P1 (i) double", "P1 (ii) triple", "P2 (i) square", "P1 (iv) inline"})
