"""Submissions taken region by region (toy tree): markers kept or deleted, edits outside the regions,
missing regions, one top-level folder, the self-check's notes."""

import json
import shutil
import zipfile

import pytest
from toy_tree import BS, ES

from hw2lib.handout import build, grade, sandbox
from hw2lib.handout import submission as S

STUDENT = "hw2lib/toy/student.py"
needs_sandbox = pytest.mark.skipif(sandbox.unavailable() is not None, reason=f"{sandbox.unavailable()}")


def _student(toy_handout) -> list[str]:
    return (toy_handout.out / STUDENT).read_text().splitlines(keepends=True)


def test_region_between_markers_is_taken(toy_handout):
    lines = _student(toy_handout)
    text = "".join(lines).replace('    raise NotImplementedError("P1 (i): multiply the array by two")\n',
                                  "    return np.asarray(x) * 2\n")
    got = S.splice_lines(lines, text.splitlines(keepends=True), ["P1 (i) double", "P1 (ii) triple"],
                         report_outside=True)
    assert got.supplied == {"P1 (i) double", "P1 (ii) triple"} and got.outside == []
    assert "    return np.asarray(x) * 2\n" in got.text and got.text.count(BS) == 3


def test_deleted_markers_are_matched_line_by_line(toy_handout):
    lines = _student(toy_handout)
    text = "".join(lines)
    text = text.replace(f"    {BS} [P1 (ii) triple] multiply the array by \"three\"\n", "")
    text = text.replace('    raise NotImplementedError("P1 (ii): multiply the array by \\"three\\"")\n'
                        f"    {ES}\n", "    return 3 * x\n")
    got = S.splice_lines(lines, text.splitlines(keepends=True), ["P1 (ii) triple"], report_outside=True)
    assert got.supplied == {"P1 (ii) triple"}
    assert f"    {BS} [P1 (ii) triple] multiply the array by \"three\"\n    return 3 * x\n    {ES}\n" in got.text
    assert got.outside == []


def test_edits_outside_the_regions_are_reported_one_line_each(toy_handout):
    lines = _student(toy_handout)
    text = "".join(lines).replace("import numpy as np\n", "import numpy as np\nimport scipy\n")
    text += "\n\ndef helper():\n    return 1\n"
    got = S.splice_lines(lines, text.splitlines(keepends=True), ["P1 (i) double"], report_outside=True)
    sub = text.splitlines()
    assert [sub[n - 1] for n in got.outside] == ["import scipy", "def helper():"]
    assert "import scipy" not in got.text and "def helper" not in got.text   # not graded


def test_a_region_that_cannot_be_found_is_not_supplied(toy_handout):
    lines = _student(toy_handout)
    got = S.splice_lines(lines, ["print('something else entirely')\n"], ["P1 (i) double"], report_outside=False)
    assert got.supplied == set() and got.text == "".join(lines)


def test_one_top_level_folder_and_non_handout_files(toy_handout, tmp_path):
    path = tmp_path / "alice.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.write(toy_handout.out / STUDENT, f"alice_hw2/{STUDENT}")
        zf.writestr("alice_hw2/notes.txt", "hi")
    taken = S.read(path, {STUDENT, "notebooks/P1_toy.ipynb"})
    assert taken.id == "alice" and list(taken.files) == [STUDENT]
    assert taken.notes == ["notes.txt: not a file of the handout; ignored"]


def test_folder_links_are_not_followed(toy_handout, tmp_path):
    sub = tmp_path / "bob"
    (sub / "hw2lib/toy").mkdir(parents=True)
    (sub / STUDENT).symlink_to(toy_handout.out / STUDENT)
    taken = S.read(sub, {STUDENT})
    assert taken.files == {} and "not a regular file" in taken.notes[0]


def test_self_check_reports_edits_outside_the_regions(toy_handout, tmp_path):
    tree = tmp_path / "mine"
    shutil.copytree(toy_handout.out, tree)
    record = json.loads((tree / build.MANIFEST).read_text())
    assert set(record["files"]) == {STUDENT} and len(record["version"]) == 16
    text = (tree / STUDENT).read_text().replace("import numpy as np\n", "import numpy as np\nimport os\n")
    (tree / STUDENT).write_text(text)
    assert grade.self_check_notes(tree) == [f"{STUDENT} line 4: an edit outside the solution regions is not graded"]


@needs_sandbox
def test_submission_grades_regions_and_reports_missing(toy_tree, toy_handout, tmp_path):
    sub = tmp_path / "carol"
    (sub / "hw2lib/toy").mkdir(parents=True)
    text = (toy_handout.out / STUDENT).read_text()
    text = text.replace('    raise NotImplementedError("P1 (i): multiply the array by two")\n',
                        "    return np.asarray(x) * 2\n")
    text = text.replace(f"    {BS} [P2 (i) square] square every element\n", "")   # markers deleted, stub kept
    (sub / STUDENT).write_text(text)
    result = grade.grade_submission(sub, instructor=toy_tree)
    status = {r.part: r.status for r in result.parts}
    assert status["P1 (i) double"] == "solved" and status["P1 (ii) triple"] == "not yet"
    assert status["P2 (i) square"] == "not yet"          # found line by line: still the stub
    assert status["P1 (iv) inline"] == "missing" and status["P1 (iii) why"] == "missing"   # no notebook
    assert result.id == "carol"
