"""`hw2 grade` on the synthetic tree: solved / not yet / wrong, hangs and crashes, hidden tests, the
tree the grader runs in, written answers."""

import json
import os
import shutil
import subprocess
import sys

import pytest
from toy_tree import MD_ES

from hw2lib.handout import grade
from hw2lib.paths import REPO_ROOT

CODE = ["P1 (i) double", "P1 (ii) triple", "P1 (iv) inline", "P2 (i) square"]
WRITTEN = ["P1 (iii) why", "P2 (ii) essay"]
ALL = ["P1 (i) double", "P1 (ii) triple", "P1 (iii) why", "P1 (iv) inline", "P2 (i) square", "P2 (ii) essay"]


def statuses(results):
    return {r.part: r.status for r in results}


def copy(tree, tmp_path, name):
    shutil.copytree(tree, tmp_path / name, ignore=shutil.ignore_patterns(".git"))
    return tmp_path / name


def edit(path, old, new):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))


def test_solution_tree_every_part_solved(toy_tree):
    results = grade.grade(toy_tree)
    assert [r.part for r in results] == ALL
    assert {p: s for p, s in statuses(results).items() if p not in WRITTEN} == dict.fromkeys(set(ALL) - set(WRITTEN),
                                                                                              "solved")
    assert {p: s for p, s in statuses(results).items() if p in WRITTEN} == dict.fromkeys(WRITTEN, "to mark")
    assert all(r.verified for r in results)   # one line saying what each check verified


def test_student_tree_every_part_not_yet(toy_handout):
    results = {r.part: r for r in grade.grade(toy_handout.out)}
    assert list(results) == ALL and {r.status for r in results.values()} == {"not yet"}
    assert results["P1 (i) double"].hint == "P1 (i): multiply the array by two"
    assert results["P1 (iii) why"].hint == "write your answer in the box in P1_toy.ipynb"


def test_planted_wrong_answer_is_wrong_with_a_hint_others_solved(toy_tree, tmp_path):
    tree = copy(toy_tree, tmp_path, "wrong")
    edit(tree / "hw2lib/toy/student.py", "np.asarray(x) * 2", "np.asarray(x) * 3")
    results = {r.part: r for r in grade.grade(tree)}
    assert results["P1 (i) double"].status == "wrong"
    assert results["P1 (i) double"].hint == "double(arange(4)) should be 0, 2, 4, 6 (element-wise)"
    others = {p: r.status for p, r in results.items() if p != "P1 (i) double"}
    assert others == {p: "to mark" if p in WRITTEN else "solved" for p in set(ALL) - {"P1 (i) double"}}


def test_a_hang_and_a_crash_are_wrong_and_the_rest_is_graded(toy_handout, tmp_path):
    tree = copy(toy_handout.out, tmp_path, "broken")
    student = tree / "hw2lib/toy/student.py"
    edit(student, 'raise NotImplementedError("P1 (ii): multiply the array by \\"three\\"")',
         "while True:\n        pass")
    edit(student, 'raise NotImplementedError("P2 (i): square every element")',
         "import ctypes\n    ctypes.string_at(0)")
    edit(student, 'raise NotImplementedError("P1 (i): multiply the array by two")', "return 2 * np.asarray(x)")
    results = {r.part: r for r in grade.grade(tree, timeout=3)}
    assert results["P1 (ii) triple"].status == "wrong" and "timed out after 3 s" in results["P1 (ii) triple"].hint
    assert results["P2 (i) square"].status == "wrong" and results["P2 (i) square"].hint.startswith("crashed")
    assert "Segmentation fault" in results["P2 (i) square"].hint
    assert results["P1 (i) double"].status == "solved" and results["P1 (iv) inline"].status == "not yet"


def test_other_errors_are_wrong_with_the_errors_first_line(toy_handout, tmp_path):
    tree = copy(toy_handout.out, tmp_path, "error")
    edit(tree / "hw2lib/toy/student.py", 'raise NotImplementedError("P1 (i): multiply the array by two")',
         'raise ValueError("bad shape\\nsecond line")')
    result = {r.part: r for r in grade.grade(tree, ["P1"])}["P1 (i) double"]
    assert (result.status, result.hint) == ("wrong", "ValueError: bad shape")


def test_a_file_that_does_not_import_makes_its_parts_wrong(toy_handout, tmp_path):
    tree = copy(toy_handout.out, tmp_path, "syntax")
    edit(tree / "hw2lib/toy/student.py", "def double(x):", "def double(x)")
    results = {r.part: r for r in grade.grade(tree, ["P1"])}
    assert results["P1 (i) double"].status == "wrong" and "SyntaxError" in results["P1 (i) double"].hint
    assert results["P1 (iii) why"].status == "not yet"   # written parts do not depend on the code


def test_hidden_tests_come_from_the_instructors_tree(toy_tree, toy_handout, tmp_path):
    tree = copy(toy_handout.out, tmp_path, "hidden")
    edit(tree / "hw2lib/toy/student.py", 'raise NotImplementedError("P1 (ii): multiply the array by \\"three\\"")',
         "return 6 if x == 2 else 0")
    assert statuses(grade.grade(tree, ["P1"]))["P1 (ii) triple"] == "solved"   # the visible check passes
    result = {r.part: r for r in grade.grade(tree, ["P1"], instructor=toy_tree)}["P1 (ii) triple"]
    assert (result.status, result.hint) == ("wrong", "triple(-5) should be -15 (hidden)")


def test_filled_answer_box_counts_solved(toy_handout, tmp_path):
    tree = copy(toy_handout.out, tmp_path, "written")
    nb_path = tree / "notebooks/P1_toy.ipynb"
    nb = json.loads(nb_path.read_text())
    src = "".join(nb["cells"][0]["source"]).replace("<!-- ### END ANSWER -->", "Because.\n<!-- ### END ANSWER -->")
    nb["cells"][0]["source"] = src
    nb_path.write_text(json.dumps(nb))
    assert statuses(grade.grade(tree, ["P1"]))["P1 (iii) why"] == "to mark"   # for a TA
    assert MD_ES not in src


def _hw2(args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    return subprocess.run([sys.executable, "-P", "-m", "hw2lib.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


def test_cli_grades_the_tree_of_the_current_folder(toy_handout):
    # The hw2 that runs is this repository's; the code graded is the folder's own (the toy parts).
    result = _hw2(["grade", "P2", "--json"], cwd=toy_handout.out / "notebooks")
    assert result.returncode == 1, result.stderr   # graded; not every code part solved
    parts = json.loads(result.stdout)["parts"]
    assert [(p["part"], p["status"]) for p in parts] == [("P2 (i) square", "not yet"), ("P2 (ii) essay", "not yet")]
    assert set(parts[0]) >= {"part", "status", "hint"}
    table = _hw2(["grade", "P2"], cwd=toy_handout.out).stdout.splitlines()
    assert table[0] == f"tree {toy_handout.out}"   # which tree is graded
    assert table[1].split() == ["part", "status", "hint"]
    assert table[3].split()[:5] == ["P2", "(i)", "square", "not", "yet"]
    assert table[-1] == "0 solved, 2 not yet, 0 wrong (of 2 parts)"


@pytest.mark.parametrize("args, message", [(["grade"], "not a workbook tree"), (["grade", "P9"], "unknown problem"),
                                           (["handout", "out", "--src", "."], "not a workbook tree")])
def test_cli_errors_are_one_line(tmp_path, args, message):
    result = _hw2(args, cwd=tmp_path)
    assert result.returncode == 2 and message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_cli_handout_then_grade(toy_tree, tmp_path):
    out = tmp_path / "handout"
    built = _hw2(["handout", str(out), "--src", str(toy_tree), "--json"], cwd=tmp_path)
    assert built.returncode == 0, built.stderr
    info = json.loads(built.stdout)
    assert info["code_parts"] == ["P1 (i) double", "P1 (ii) triple", "P2 (i) square", "P1 (iv) inline"]
    assert info["written_parts"] == WRITTEN and info["hidden_regions"] == 1
    graded = _hw2(["grade", "--json", "--tree", str(out)], cwd=tmp_path)
    assert graded.returncode == 1, graded.stderr   # graded; nothing solved yet
    assert {p["status"] for p in json.loads(graded.stdout)["parts"]} == {"not yet"}
