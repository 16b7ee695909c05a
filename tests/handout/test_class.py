"""From one student to a class (toy tree): `hw2 submit`, points and statuses, a class graded in
parallel into a gradebook and feedback, a TA's marks, exit statuses."""

import csv
import json
import os
import shutil
import subprocess
import sys
import zipfile

import pytest
from toy_tree import BS

from hw2lib.handout import grade, points, sandbox
from hw2lib.paths import REPO_ROOT

needs_sandbox = pytest.mark.skipif(sandbox.unavailable() is not None and not os.environ.get("CI"),
                                   reason=f"{sandbox.unavailable()}")
STUDENT = "hw2lib/toy/student.py"


def _hw2(args, cwd, tree=REPO_ROOT):
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([sys.executable, "-P", "-m", "hw2lib.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def _solve(tree, double=True, triple=True, answer=True):
    text = (tree / STUDENT).read_text()
    if double:
        text = text.replace('    raise NotImplementedError("P1 (i): multiply the array by two")',
                            "    return np.asarray(x) * 2")
    if triple:
        text = text.replace('    raise NotImplementedError("P1 (ii): multiply the array by \\"three\\"")',
                            "    return x * 3")
    (tree / STUDENT).write_text(text)
    if answer:
        nb = tree / "notebooks/P1_toy.ipynb"
        nb.write_text(nb.read_text().replace("<!-- ### END ANSWER -->", "Because.\\n<!-- ### END ANSWER -->", 1))


def test_points_share_each_problem_equally():
    parts = ["P1 (i) a", "P1 (ii) b", "P1 (iii) c", "P1 (iv) d", "P2 (i) e"]
    assert points.max_points(parts) == {"P1 (i) a": 2.5, "P1 (ii) b": 2.5, "P1 (iii) c": 2.5, "P1 (iv) d": 2.5,
                                        "P2 (i) e": 10.0}
    points.PART_POINTS["P1 (i) a"] = 4.0
    try:
        assert points.max_points(parts)["P1 (ii) b"] == 2.0
    finally:
        points.PART_POINTS.clear()


def test_submit_writes_one_zip_with_warnings(toy_handout, tmp_path):
    tree = tmp_path / "alice"
    shutil.copytree(toy_handout.out, tree)
    _solve(tree, triple=False, answer=False)
    text = (tree / STUDENT).read_text().replace("import numpy as np\n", "import numpy as np\nimport hw2lib.mine\n")
    (tree / STUDENT).write_text(text)
    (tree / "hw2lib/mine.py").write_text("HELP = 1\n")   # a helper of their own: the grader never sees it
    done = _hw2(["submit", "--json"], cwd=tree / "notebooks", tree=tree)
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout)
    assert info["out"] == str(tree / "hw2_submission.zip")
    with zipfile.ZipFile(tree / "hw2_submission.zip") as zf:
        assert sorted(zf.namelist()) == ["handout.json", STUDENT, "notebooks/P1_toy.ipynb"]
    warnings = "\n".join(info["warnings"])
    assert "P1 (ii) triple: not written yet" in warnings and "P1 (iii) why: the answer box is empty" in warnings
    assert "imports hw2lib.mine, which the handout does not have" in warnings
    assert f"{STUDENT} line 4: an edit outside the solution regions" in warnings
    assert {p["part"]: p["status"] for p in info["parts"]}["P1 (i) double"] == "solved"


def test_blocked_and_own_stub_statuses(toy_handout, tmp_path):
    tree = tmp_path / "blocked"
    shutil.copytree(toy_handout.out, tree)
    text = (tree / STUDENT).read_text().replace(
        '    raise NotImplementedError("P2 (i): square every element")', "    return double(x) * np.asarray(x) / 2")
    (tree / STUDENT).write_text(text)
    results = {r.part: r for r in grade.grade(tree, ["P1", "P2"])}
    assert (results["P2 (i) square"].status, results["P2 (i) square"].blocked_by) == ("blocked", "P1 (i)")
    assert results["P1 (i) double"].status == "not yet"


@needs_sandbox
def test_class_gradebook_feedback_marks_and_exit_status(toy_tree, toy_handout, tmp_path):
    klass = tmp_path / "class"
    for name, solve in [("alice", dict()), ("bob", dict(triple=False))]:
        tree = tmp_path / name
        shutil.copytree(toy_handout.out, tree)
        _solve(tree, **solve)
        (klass / name).parent.mkdir(exist_ok=True)
        with zipfile.ZipFile(klass / f"{name}.zip", "w") as zf:
            for member in (STUDENT, "notebooks/P1_toy.ipynb"):
                zf.write(tree / member, member)
    (klass / "carol.zip").write_bytes(b"not a zip")
    graded = {g.id: g for g in grade.grade_many(grade.class_submissions(klass), jobs=2, instructor=toy_tree)}
    assert set(graded) == {"alice", "bob", "carol"} and graded["carol"].error
    marks = tmp_path / "marks.csv"
    marks.write_text("id,part,points\nalice,P1 (iii) why,2\n")
    rows = [graded[k].as_json(points.read_marks(marks)) for k in ("alice", "bob", "carol")]
    alice, bob, carol = rows
    # P1: double, triple, inline (code) and why (written), 2.5 each; P2: square (code), essay (written), 5 each
    assert (alice["score"], alice["max_score"], alice["written_max"]) == (5.0, 12.5, 7.5)
    parts = {p["part"]: p for p in alice["parts"]}
    assert parts["P1 (iii) why"]["status"] == "marked" and parts["P1 (iii) why"]["points"] == 2.0
    assert alice["total"] == alice["score"] + 2.0
    assert {p["part"]: p["status"] for p in bob["parts"]}["P1 (ii) triple"] == "not yet" and bob["score"] == 2.5
    assert carol["score"] == 0.0 and "not a readable zip" in carol["error"]
    grade.write_csv(rows, tmp_path / "book.csv")
    book = list(csv.DictReader(open(tmp_path / "book.csv")))
    assert [r["id"] for r in book] == ["alice", "bob", "carol"] and book[1]["P1 (ii) triple"] == "0.0"
    md = grade.feedback_markdown(alice, graded["alice"].answers)
    assert "| P1 (i) double | solved | 2.5 / 2.5 |" in md and "> Because." in md


@needs_sandbox
def test_cli_class_on_the_real_tree(tmp_path):
    klass = tmp_path / "class"
    klass.mkdir()
    (klass / "empty").mkdir()
    (klass / "bad.zip").write_bytes(b"PK")
    done = _hw2(["grade", "P2", "--hidden", "--class", str(klass), "--csv", str(tmp_path / "g.csv"), "--feedback",
                 str(tmp_path / "fb"), "--json"], cwd=tmp_path)
    assert done.returncode == 1, done.stderr   # graded, not solved
    result = json.loads(done.stdout)
    assert [s["id"] for s in result["submissions"]] == ["bad", "empty"]
    empty = result["submissions"][1]
    assert {p["status"] for p in empty["parts"]} == {"missing"} and empty["max_score"] == 10.0
    assert sorted(p.name for p in (tmp_path / "fb").iterdir()) == ["bad.md", "empty.md"]
    assert BS not in (tmp_path / "fb" / "empty.md").read_text()
