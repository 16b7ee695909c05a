"""The student-version builder on the synthetic tree: stubs, answer boxes, hidden tests, the manifest,
malformed markers, and the inverse (regions put back give the solution files byte for byte)."""

import json

import pytest
from toy_tree import BH, BS, EH, ES, MD_BS, write_tree

from hw2lib.handout import build, markers
from hw2lib.handout.markers import MarkerError


def test_code_regions_become_a_raise_at_the_markers_indentation(toy_handout):
    text = (toy_handout.out / "hw2lib/toy/student.py").read_text()
    assert '    raise NotImplementedError("P1 (i): multiply the array by two")\n' in text
    assert '    raise NotImplementedError("P1 (ii): multiply the array by \\"three\\"")\n' in text
    assert "np.asarray(x) * 2" not in text and "x + x + x" not in text
    # the student writes between the markers, which stay around the stub
    assert (f"    {BS} [P1 (i) double] multiply the array by two\n"
            '    raise NotImplementedError("P1 (i): multiply the array by two")\n'
            f"    {ES}\n") in text
    assert '    """Twice x."""\n' in text and "    x = np.asarray(x)\n" in text   # outside the regions: kept
    compile(text, "student.py", "exec")


def test_hidden_tests_removed_and_answer_boxes_empty(toy_handout):
    checks = (toy_handout.out / "hw2lib/toy/checks.py").read_text()
    assert "hidden_triple_negative" not in checks and BH not in checks and EH not in checks
    nb = json.loads((toy_handout.out / "notebooks/P1_toy.ipynb").read_text())
    md = "".join(nb["cells"][0]["source"])
    assert "twice" not in md and "After." in md and "Why double?" in md
    assert markers.answer_boxes(md.splitlines(keepends=True)) == {"P1 (iii) why": ""}
    code = "".join(nb["cells"][1]["source"])
    assert 'raise NotImplementedError("P1 (iv): set k to the number of parts")\n' in code and "k = 4" not in code


def test_tree_is_the_committed_files_less_the_instructors(toy_handout):
    files = sorted(p.relative_to(toy_handout.out).as_posix() for p in toy_handout.out.rglob("*") if p.is_file())
    assert "data/scan.csv" in files and "docs/notes.md" in files and ".gitignore" in files
    assert not [f for f in files if f.startswith(("tests/", ".git/", "build/", "data/generated/"))]
    assert (toy_handout.out / "docs/notes.md").read_bytes() == b"Toy notes.\r\nWith a CRLF line.\r\n"


def test_no_zips_of_stubs_ship(toy_handout):
    assert not list(toy_handout.out.glob("*.zip"))   # students hand in with hw2 submit


def test_regions_put_back_give_the_solution_byte_for_byte(toy_tree, toy_handout, tmp_path):
    written = build.reinsert_tree(toy_handout.out, toy_handout.regions, tmp_path)
    assert written == build.shipped_files(toy_tree)
    for name in written:
        assert (tmp_path / name).read_bytes() == (toy_tree / name).read_bytes(), name


def test_key_round_trip(toy_tree, toy_handout, tmp_path):
    build.write_key(toy_handout, tmp_path / "key.json")
    regions = build.read_key(tmp_path / "key.json")
    build.reinsert_tree(toy_handout.out, regions, tmp_path / "back")
    assert (tmp_path / "back/hw2lib/toy/student.py").read_bytes() == (toy_tree / "hw2lib/toy/student.py").read_bytes()


def test_build_refuses_a_non_empty_outdir(toy_tree, toy_handout):
    with pytest.raises(MarkerError, match="not empty"):
        build.build(toy_tree, toy_handout.out)


BAD = {
    "unclosed": (f"def f():\n    {BS} [P1 (i) f] do it\n    return 1\n",
                 "f.py line 2: region opened here is never closed"),
    "nested": (f"def f():\n    {BS} [P1 (i) f] a\n    {BS} [P1 (ii) g] b\n    {ES}\n    {ES}\n",
               "f.py line 3: BEGIN inside the region opened at line 2"),
    "end_alone": (f"x = 1\n{ES}\n", "f.py line 2: .* without its BEGIN"),
    "bad_name": (f"def f():\n    {BS} [P7 (i) f] a\n    return 1\n    {ES}\n", "f.py line 2: part name 'P7 \\(i\\) f'"),
    "no_name": (f"def f():\n    {BS} [P1 (i)] a\n    return 1\n    {ES}\n", "f.py line 2: part name"),
    "typo": (f"def f():\n    ### BEGIN SOLUTON [P1 (i) f]\n    return 1\n    {ES}\n", "f.py line 2: malformed marker"),
    "crossed": (f"{BH}\nx = 1\n{ES}\n", "f.py line 3: .* closes the hidden region opened at line 1"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_markers_name_file_and_line(case):
    source, message = BAD[case]
    with pytest.raises(MarkerError, match=message):
        build.student_python(source, "f.py")


def test_region_leaving_invalid_code_is_an_error():
    source = f"def f(x):\n    {BS} [P1 (i) f] a\n    if x:\n    {ES}\n        y = 1\n"   # the body is left behind
    with pytest.raises(MarkerError, match="f.py line .*not valid Python"):
        build.student_python(source, "f.py")


def test_notebook_markers_name_the_cell():
    nb = {"cells": [{"cell_type": "markdown", "metadata": {}, "source": ["ok\n"]},
                    {"cell_type": "markdown", "metadata": {}, "source": [f"{MD_BS} [P0 (i) odom] -->\n", "text\n"]}]}
    with pytest.raises(MarkerError, match="P0.ipynb cell 1 line 1: region opened here is never closed"):
        build.student_notebook(json.dumps(nb), "P0.ipynb")


def test_unknown_part_is_a_build_error(tmp_path):
    tree = write_tree(tmp_path / "src")
    with pytest.raises(MarkerError, match=r"hw2lib/toy/student.py line \d+: unknown part 'P1 \(ii\) triple'"):
        build.build(tree, tmp_path / "out", known_parts={"P1 (i) double", "P2 (i) square", "P1 (iv) inline"})
    assert not (tmp_path / "out").exists()   # nothing written
