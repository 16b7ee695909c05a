"""The student tree's README and Makefile: the student's own (no instructor material), a part table that
matches the handout's parts, and Makefile targets that all work in the student tree (`make -n`)."""

import re
import subprocess

import pytest

from hw2lib.cli import COMMANDS
from hw2lib.handout import build, grade
from hw2lib.handout.markers import label_of
from hw2lib.paths import REPO_ROOT

TARGETS = {"venv", "data", "lab", "test", "notebooks", "grade", "submit", "clean"}
# What only an instructor has: the key, hidden tests, benchmarks, the grader's Gradescope bundle, the
# handout build itself and the HOG-table implementation note of the instructor's README.
INSTRUCTOR_ONLY = re.compile(r"\bkey\b|--key|hidden|bench|handout_key|autograder|hw2 handout|tests/|"
                             r"HOG table|lookup table|instructor", re.IGNORECASE)


@pytest.fixture(scope="module")
def student(tmp_path_factory):
    """The real workbook's student tree and the parts with registered checks."""
    parts, errors = grade.registered_parts(REPO_ROOT)
    assert not errors, errors
    handout = build.build(REPO_ROOT, tmp_path_factory.mktemp("student") / "hw2", known_parts=set(parts))
    handout.registered = parts
    return handout


def _table_rows(readme: str) -> list[list[str]]:
    return [[c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]] for line in readme.splitlines()
            if re.match(r"\| P\d \(", line)]


def test_toy_readme_names_each_part_with_its_file(toy_handout):
    rows = _table_rows((toy_handout.out / "README.md").read_text())
    where = {(label, place) for label, _, place in rows}
    assert where == {("P1 (i)", "`hw2lib/toy/student.py`"), ("P1 (ii)", "`hw2lib/toy/student.py`"),
                     ("P2 (i)", "`hw2lib/toy/student.py`"),
                     ("P1 (iii)", "`notebooks/P1_toy.ipynb`, its answer box"),
                     ("P1 (iv)", "`notebooks/P1_toy.ipynb`, its code cell"),
                     ("P2 (ii)", "`notebooks/P1_toy.ipynb`, its answer box")}
    assert dict((r[0], r[1]) for r in rows)["P1 (ii)"] == '`triple`: multiply the array by "three"'


def test_readme_and_makefile_replace_the_instructors(toy_tree, toy_handout):
    assert (toy_tree / "README.md").read_bytes() != (toy_handout.out / "README.md").read_bytes()
    assert "README.md" not in toy_handout.files and "Makefile" not in toy_handout.files
    assert (toy_handout.out / "Makefile").is_file()


def test_readme_table_lists_every_registered_part(student):
    rows = _table_rows((student.out / "README.md").read_text())
    assert {label_of(p) for p in student.registered} <= {r[0] for r in rows}
    for label, _, where in rows:
        path = re.match(r"`([^`]+)`", where).group(1)
        assert (student.out / path).is_file(), f"{label}: the README sends the student to {path}, not in the tree"


@pytest.mark.parametrize("name", ["README.md", "Makefile"])
def test_student_files_name_no_instructor_material(student, toy_handout, name):
    for tree in (student.out, toy_handout.out):
        found = INSTRUCTOR_ONLY.findall((tree / name).read_text())
        assert not found, f"{tree / name} names instructor-only material: {sorted(set(found))}"


def test_makefile_has_exactly_the_student_targets(student):
    text = (student.out / "Makefile").read_text()
    rules = set(re.findall(r"^([a-z][\w.-]*):(?!=)", text, re.MULTILINE))
    phony = set(re.search(r"^\.PHONY:(.*)$", text, re.MULTILINE).group(1).split())
    assert rules == phony == TARGETS


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_make_dry_run_of_each_target_is_sane(student, target):
    dry = subprocess.run(["make", "-n", target], cwd=student.out, capture_output=True, text=True, timeout=60)
    assert dry.returncode == 0, dry.stderr
    commands = dry.stdout
    for sub in re.findall(r"-m hw2lib\.cli (\w+)", commands):
        assert sub in COMMANDS, f"make {target} runs `hw2 {sub}`, which is no command"
    for folder in re.findall(r"-m (?:pytest|jupyter lab) (\S+)", commands):
        assert (student.out / folder).is_dir(), f"make {target} runs on {folder}, not in the student tree"
    for req in re.findall(r"-r (\S+)", commands):
        assert (student.out / req).is_file(), f"make {target} installs {req}, not in the student tree"
    data = ["-m hw2lib.cli data pedestrians", "-m hw2lib.cli data signs"]
    expected = {"test": [*data, "-m pytest notebooks/", "-m hw2lib.cli grade"],
                "notebooks": [*data, "-m pytest notebooks/"],
                "grade": ["-m hw2lib.cli grade"], "submit": ["-m hw2lib.cli submit"], "data": data,
                "lab": ["-m jupyter lab notebooks/"], "venv": ["pip install"], "clean": ["rm -rf"]}[target]
    assert all(e in commands for e in expected), commands
