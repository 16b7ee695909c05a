"""The real workbook as a handout, over whatever markers and checks exist:

1. the solution tree: `hw2 grade` reports every part solved;
2. the student tree builds, imports, and `hw2 grade` there reports every part "not yet";
3. the regions put back into the student tree give the solution's files byte for byte;
4. no line of a solution region or a hidden test appears in the student tree;
5. a wrong answer planted in one part is "wrong" with a hint, the other parts stay solved.

"A line" in 4: a region's line, whitespace-stripped, longer than 25 characters (LEAK_MIN_CHARS), found
as a substring of any .py, .ipynb or .md file of the student tree or its zips; no allow-list and no
exception for one-line regions.
"""

import ast
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from hw2lib.handout import build, grade
from hw2lib.paths import REPO_ROOT


@pytest.fixture(scope="module")
def registered():
    parts, errors = grade.registered_parts(REPO_ROOT)
    assert not errors, errors
    return parts


@pytest.fixture(scope="module")
def handout(registered, tmp_path_factory):
    return build.build(REPO_ROOT, tmp_path_factory.mktemp("handout") / "hw2", known_parts=set(registered))


# Problems to grade (all by default; HW2_HANDOUT_PROBLEMS="P0 P1 P2" restricts a slow full grade).
PROBLEMS = os.environ.get("HW2_HANDOUT_PROBLEMS", "").split() or None


def in_scope(part: str) -> bool:
    return PROBLEMS is None or part.split(" ")[0] in PROBLEMS


@pytest.fixture(scope="module")
def solution_grade():
    return grade.grade(REPO_ROOT, PROBLEMS)


def test_every_part_has_a_check_and_a_region(handout, registered):
    code = set(handout.parts("solution"))
    assert code == set(registered), ("parts with checks but no region: "
                                     f"{sorted(set(registered) - code)}; regions without checks: "
                                     f"{sorted(code - set(registered))}")


def test_solution_tree_every_part_solved(solution_grade, handout):
    print("\n" + grade.table(solution_grade))
    written = set(handout.parts("answer"))
    assert [r.part for r in solution_grade if r.status != ("to mark" if r.part in written else "solved")] == []
    assert {r.part for r in solution_grade} == {p for p in handout.parts() if in_scope(p)}
    assert all(r.verified for r in solution_grade)


def test_student_tree_imports_its_own_hw2lib(handout):
    code = (f"import importlib, pkgutil, hw2lib; assert hw2lib.__file__.startswith({str(handout.out)!r}), "
            "hw2lib.__file__; "
            "[importlib.import_module(m.name) for m in pkgutil.walk_packages(hw2lib.__path__, 'hw2lib.') "
            "if not m.name.endswith('__main__')]")
    env = dict(os.environ, PYTHONPATH=str(handout.out), MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, "-P", "-c", code], cwd=handout.out, env=env, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]


def test_student_tree_every_part_not_yet(handout):
    results = grade.grade(handout.out, PROBLEMS)
    print("\n" + grade.table(results))
    assert {r.part: r.status for r in results} == dict.fromkeys(filter(in_scope, handout.parts()), "not yet")
    assert all(r.hint for r in results)


def test_regions_put_back_give_the_solution_byte_for_byte(handout, tmp_path):
    written = build.reinsert_tree(handout.out, handout.regions, tmp_path)
    assert written == handout.files
    differ = [name for name in written if (tmp_path / name).read_bytes() != (REPO_ROOT / name).read_bytes()]
    assert differ == []


# A region's line (whitespace-stripped) longer than this may occur nowhere in the student tree: not in
# another library file, a check, a notebook or the docs. No allow-list, no exception for one-line regions.
LEAK_MIN_CHARS = 25
SEARCHED = (".py", ".ipynb", ".md")


def _region_lines(handout) -> dict[str, str]:
    """Stripped lines of every solution region and hidden test longer than LEAK_MIN_CHARS -> where."""
    inside: dict[str, str] = {}
    for r in handout.regions:
        body = r.lines if r.kind == "hidden" else r.lines[1:-1]
        for line in body:
            if len(line.strip()) > LEAK_MIN_CHARS:
                inside.setdefault(line.strip(), r.where())
    return inside


def _searchable(name: str, data: bytes) -> str:
    """A shipped file's text as searched: a notebook's cell sources (and its raw JSON), else the file."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return ""
    if name.endswith(".ipynb"):
        cells = json.loads(text)["cells"]
        return "\n".join("".join(c["source"]) for c in cells) + "\n" + text
    return text


def _student_texts(handout):
    """(name, text) of every .py, .ipynb and .md file of the student tree and of its zips."""
    for path in sorted(p for p in handout.out.rglob("*") if p.is_file()):
        name = path.relative_to(handout.out).as_posix()
        if name.endswith(".zip"):
            with zipfile.ZipFile(path) as zf:
                for member in zf.namelist():
                    if member.endswith(SEARCHED):
                        yield f"{name}:{member}", _searchable(member, zf.read(member))
        elif name.endswith(SEARCHED):
            yield name, _searchable(name, path.read_bytes())


def test_no_solution_line_in_the_student_tree_or_zips(handout):
    inside = _region_lines(handout)
    assert len(inside) > 100, f"only {len(inside)} region lines: the markers were not found"
    leaks = [(name, line, where) for name, text in _student_texts(handout) for line, where in inside.items()
             if line in text]
    assert leaks == []


def test_the_leak_search_finds_a_planted_line(handout, tmp_path):
    """The search above is not vacuous: a region's line copied into a shipped docstring is found."""
    line, where = next(iter(_region_lines(handout).items()))
    planted = f'"""Notes.\n\n    {line}\n"""\n'
    assert line in _searchable("notes.py", planted.encode()) and where


# -- 5. planted wrong answers -------------------------------------------------------------------

PERTURB = '''"""Planted by tests/handout/test_tree.py: a deliberately wrong answer."""

import numpy as np


def perturb(value):
    if isinstance(value, bool | np.bool_):
        return not value
    if isinstance(value, int | np.integer):
        return value + 1
    if isinstance(value, float | np.floating):
        return value + 0.37 * (1 + abs(value))
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
        value = value + (0.37 * (1 + np.abs(value)) if value.dtype.kind == "f" else 1)
        return value[::-1].copy() if value.ndim and len(value) > 1 else value  # and rows out of order
    if isinstance(value, tuple | list):
        return type(value)(perturb(v) for v in value)
    if isinstance(value, dict):
        return {k: perturb(v) for k, v in value.items()}
    if isinstance(value, str):
        return value + "\\nwrong: 1\\n"
    if type(value).__module__.startswith("torch") and getattr(value, "is_floating_point", lambda: False)():
        value = value + 0.37 * (1 + value.abs())  # a torch tensor (Problem 3's SVM)
        return value.flip(0) if value.dim() and len(value) > 1 else value
    return value
'''


def _plant(handout, part: str, tree: Path) -> bool:
    """Perturb the value the last one-line ``return`` of ``part``'s first code region returns."""
    region = next(r for r in handout.regions if r.part == part and r.kind == "solution" and r.cell is None)
    indent = len(region.lines[0]) - len(region.lines[0].lstrip())
    for k in range(len(region.lines) - 2, 0, -1):
        line = region.lines[k]
        if line.strip().startswith("return ") and len(line) - len(line.lstrip()) == indent:
            expr = line.strip()[len("return "):]
            try:
                ast.parse(expr, mode="eval")
            except SyntaxError:
                return False
            path = tree / region.path
            lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
            at = region.start + k
            assert lines[at] == line
            lines[at] = f"{line[:indent]}return __import__('hw2lib._plant', fromlist=['p']).perturb(({expr}))\n"
            path.write_text("".join(lines), encoding="utf-8")
            (tree / "hw2lib" / "_plant.py").write_text(PERTURB)
            return True
    return False


def _enclosing_function(region) -> str:
    lines = (REPO_ROOT / region.path).read_text(encoding="utf-8").splitlines()
    indent = len(lines[region.start]) - len(lines[region.start].lstrip())
    for line in reversed(lines[:region.start]):
        stripped = line.lstrip()
        if stripped.startswith("def ") and len(line) - len(stripped) < indent:
            return stripped[4:].split("(")[0]
    return ""


def _references() -> dict[str, set[str]]:
    """Every function of hw2lib by (simple) name -> the names its body uses."""
    refs: dict[str, set[str]] = {}
    for path in (REPO_ROOT / "hw2lib").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef):
                used = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}
                used |= {n.attr for n in ast.walk(node) if isinstance(n, ast.Attribute)}
                refs.setdefault(node.name, set()).update(used)
            elif isinstance(node, ast.ClassDef):  # a class used (or called: nn.Module runs forward) reaches its methods
                methods = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
                refs.setdefault(node.name, set()).update(methods)
    return refs


def _check_functions() -> dict[str, set[str]]:
    """part -> names of its check functions (read from the check modules' decorators)."""
    found: dict[str, set[str]] = {}
    for path in (REPO_ROOT / "hw2lib").rglob("checks.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef):
                for d in node.decorator_list:
                    if isinstance(d, ast.Call) and getattr(d.func, "id", "") == "check" and d.args \
                            and isinstance(d.args[0], ast.Constant):
                        found.setdefault(d.args[0].value, set()).add(node.name)
    return found


def dependants(part: str, function: str, parts: list[str]) -> set[str]:
    """Parts whose checks may run ``function`` (a static over-approximation: names, transitively)."""
    refs, checks = _references(), _check_functions()
    out = set()
    for other in parts:
        seen, stack = set(), list(checks.get(other, ()))
        while stack:
            name = stack.pop()
            if name not in seen:
                seen.add(name)
                stack.extend(refs.get(name, ()))
        if other != part and other.split(" ")[0] == part.split(" ")[0] and function in seen:
            out.add(other)
    return out


def _plantable(handout):
    """Per problem, the code part (of a library file, ending in a one-line return) whose function
    the fewest other parts' checks may run: a wrong answer there must leave the most parts solved."""
    parts = handout.parts()
    best: dict[str, tuple] = {}
    for r in handout.regions:
        if r.kind != "solution" or r.cell is not None:
            continue
        body = [ln for ln in r.lines[1:-1] if ln.strip()]
        if not (body and body[-1].strip().startswith("return ")):
            continue
        problem = r.part.split(" ")[0]
        n = len(dependants(r.part, _enclosing_function(r), parts))
        if problem not in best or n < best[problem][0]:
            best[problem] = (n, r.part)
    return sorted(part for _, part in best.values())


def pytest_generate_tests(metafunc):
    if "planted" in metafunc.fixturenames:
        # The parts are known only from the tree: parse the regions here, cheaply, without a build.
        regions = []
        for name in build.shipped_files(REPO_ROOT):
            if name.endswith(".py") and name.startswith("hw2lib/"):
                regions += build.student_python((REPO_ROOT / name).read_text(encoding="utf-8"), name)[1]
        parts = [p for p in _plantable(build.Handout(REPO_ROOT, [], regions)) if in_scope(p)]
        metafunc.parametrize("planted", parts or [pytest.param(None, marks=pytest.mark.skip("no code part yet"))])


def test_planted_wrong_answer_is_wrong_with_a_hint(handout, solution_grade, planted, tmp_path):
    tree = tmp_path / "tree"
    for name in handout.files:
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(REPO_ROOT / name, tree / name)
    assert _plant(handout, planted, tree)
    problem = planted.split(" ")[0]
    results = {r.part: r for r in grade.grade(tree, [problem])}
    assert results[planted].status == "wrong" and results[planted].hint, results[planted]
    print(f"\n{planted}: wrong, hint: {results[planted].hint}")
    region = next(r for r in handout.regions if r.part == planted and r.kind == "solution")
    may_fail = dependants(planted, _enclosing_function(region), handout.parts())
    expected = {r.part: r.status for r in solution_grade
                if r.part.startswith(problem + " ") and r.part != planted and r.part not in may_fail}
    # every other part may run the planted function (P2's pieces all fit lines): then only the planted one is judged
    assert {p: r.status for p, r in results.items() if p in expected} == expected
    print(f"{len(expected)} other parts stay solved; {sorted(may_fail)} may run the planted function")


# -- the student tree runs until its first unsolved part ---------------------------------------

def _stubs(handout, problem: str) -> list[str]:
    """The NotImplementedError messages of a problem's code parts, in file order."""
    found = []
    for r in handout.regions:
        if r.kind == "solution" and r.part.startswith(problem + " "):
            stub = r.stub[1].strip()   # the line between the markers
            found.append(stub[len('raise NotImplementedError("'):-2].replace('\\"', '"'))
    return found


@pytest.mark.parametrize("command, problem", [(["lines"], "P2"), (["calibrate"], "P1")])
def test_student_cli_stops_at_the_part_it_needs(handout, command, problem):
    if not _stubs(handout, problem):
        pytest.skip(f"{problem} has no code parts yet")
    env = dict(os.environ, PYTHONPATH=str(handout.out), MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, "-P", "-m", "hw2lib.cli", *command], cwd=handout.out, env=env,
                            capture_output=True, text=True, timeout=300)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr[-2000:]
    assert any(message in lines[0] for message in _stubs(handout, problem)), lines[0]


@pytest.mark.parametrize("notebook, problem", [("P0_turtlebot_lab.ipynb", "P0"), ("P1_camera_calibration.ipynb", "P1"),
                                               ("P2_line_extraction.ipynb", "P2"), ("P5_stop_sign_fsm.ipynb", "P5")])
def test_student_notebook_stops_at_its_first_unsolved_part(handout, notebook, problem, monkeypatch):
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    stubs = _stubs(handout, problem)
    if not stubs:
        pytest.skip(f"{problem} has no code parts yet")
    path = handout.out / "notebooks" / notebook
    nb = nbformat.read(path, as_version=4)
    monkeypatch.setenv("PYTHONPATH", str(handout.out))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    client = NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}})
    with pytest.raises(CellExecutionError) as info:
        client.execute()
    assert info.value.ename == "NotImplementedError", (info.value.ename, info.value.evalue)
    first = min(stubs, key=lambda m: grade.part_key(m.split(":")[0] + " x"))
    assert info.value.evalue.split(":")[0] == first.split(":")[0] and info.value.evalue in stubs, info.value.evalue


def test_hidden_tests_run_from_the_instructors_tree_on_a_submission(handout, tmp_path):
    hidden = {r.path for r in handout.regions if r.kind == "hidden"}
    if not hidden:
        pytest.skip("no hidden tests yet")
    submission = tmp_path / "submission"
    build.reinsert_tree(handout.out, [r for r in handout.regions if r.kind != "hidden"], submission)
    assert "HIDDEN" not in "".join((submission / p).read_text() for p in hidden)
    results = grade.grade(submission, ["P1", "P2"], instructor=REPO_ROOT)
    assert {r.status for r in results} <= {"solved", "to mark"}, grade.table(results)
    assert any("(hidden)" in r.verified for r in results), grade.table(results)
