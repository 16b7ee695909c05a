"""Class grading through judge servers (one per job, loading the checks once, a forked judge per
submission) and their zygotes (one sandbox per job, a forked worker per submission): the same
grades as grading each submission alone, and nothing a hostile submission does reaches the
submission graded after it. And the cheaper P3 (iv) check still catches the mistakes it is for."""

import os
import shutil
import zipfile

import numpy as np
import pytest
from test_class import STUDENT, _solve

from hw2lib.handout import CheckFailed, grade, sandbox
from hw2lib.pedestrians import svm

needs_sandbox = pytest.mark.skipif(sandbox.unavailable() is not None and not os.environ.get("CI"),
                                   reason=f"{sandbox.unavailable()}")

STUB_DOUBLE = '    raise NotImplementedError("P1 (i): multiply the array by two")'

# Left behind by the student's double(): a detached process that keeps sending SIGNAL to every
# process it can see (the zygote among them), and a file in /tmp for the next submission to find.
HOSTILE_DOUBLE = '''    import os, signal, time
    open("/tmp/hw2-left-behind", "w").write("poison")
    try:
        open("/dev/shm/hw2-left-behind", "w").write("poison")
    except OSError:
        pass
    import ctypes
    ctypes.CDLL(None).shmget(0, 4096, 0o1600)   # a System V shared memory segment, which outlives its maker
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                for pid in range(2, 2000):
                    if pid != os.getpid():
                        try:
                            os.kill(pid, signal.SIGNAL)
                        except OSError:
                            pass
                try:
                    os.kill(-1, signal.SIGNAL)
                except OSError:
                    pass
                time.sleep(0.01)
        os._exit(0)
    time.sleep(0.5)
    return np.asarray(x) * 2'''

# Solved only if nothing of an earlier submission is visible: no file of it, no shared memory, no
# process but the sandbox's init, the zygote and this worker.
CAREFUL_DOUBLE = '''    import os
    if os.path.exists("/tmp/hw2-left-behind") or os.path.exists("/dev/shm/hw2-left-behind"):
        return np.asarray(x) * 0
    if len([p for p in os.listdir("/proc") if p.isdigit()]) > 3:
        return np.asarray(x) * 0
    if len(open("/proc/sysvipc/shm").read().splitlines()) > 1:
        return np.asarray(x) * 0
    return np.asarray(x) * 2'''


def _zip(tree, path):
    with zipfile.ZipFile(path, "w") as zf:
        for member in (STUDENT, "notebooks/P1_toy.ipynb"):
            zf.write(tree / member, member)
    return path


def _submission(toy_handout, tmp_path, name, double=None, **solve):
    tree = tmp_path / name
    shutil.copytree(toy_handout.out, tree)
    _solve(tree, double=double is None, **solve)
    if double is not None:
        text = (tree / STUDENT).read_text()
        assert STUB_DOUBLE in text
        (tree / STUDENT).write_text(text.replace(STUB_DOUBLE, double))
    (tmp_path / "class").mkdir(exist_ok=True)
    return _zip(tree, tmp_path / "class" / f"{name}.zip")


def _grades(graded) -> list[dict]:
    """Everything of each graded submission (statuses, hints, points, score) but the times."""
    out = []
    for g in graded:
        result = g.as_json()
        for part in result["parts"]:
            part.pop("seconds")
        out.append(result)
    return out


def _servers_running(judge) -> list[str]:
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                words = f.read().decode(errors="replace").split("\0")
        except OSError:
            continue
        if "--serve" in words and str(judge) in words:
            found.append(pid)
    return found


@needs_sandbox
def test_a_served_class_grades_as_each_alone(toy_tree, toy_handout, tmp_path):
    paths = [_submission(toy_handout, tmp_path, "alice"),
             _submission(toy_handout, tmp_path, "bob", triple=False),
             _submission(toy_handout, tmp_path, "carol", double=STUB_DOUBLE, answer=False)]
    (tmp_path / "class" / "dave.zip").write_bytes(b"not a zip")
    paths.append(tmp_path / "class" / "dave.zip")
    alone = []
    for path in paths:
        try:
            alone.append(grade.grade_submission(path, instructor=toy_tree))
        except grade.GradeError as err:
            alone.append(grade.Graded(path.stem, [], error=str(err)))
    served = grade.grade_many(paths, jobs=2, instructor=toy_tree, serve=True)
    assert _grades(served) == _grades(alone)
    statuses = {g.id: {r.part: r.status for r in g.parts} for g in served}
    assert statuses["alice"]["P1 (ii) triple"] == "solved" and statuses["bob"]["P1 (ii) triple"] == "not yet"
    assert statuses["carol"]["P1 (i) double"] == "not yet" and served[3].error
    assert _servers_running(toy_tree) == []


@needs_sandbox
@pytest.mark.parametrize("signal_name", ["SIGCONT", "SIGKILL", "SIGSTOP"])   # harmless, deadly, stopping
def test_a_hostile_submission_cannot_change_the_next_ones_grade(signal_name, toy_tree, toy_handout, tmp_path):
    hostile = _submission(toy_handout, tmp_path, "a_hostile", double=HOSTILE_DOUBLE.replace("SIGNAL", signal_name))
    careful = _submission(toy_handout, tmp_path, "b_careful", double=CAREFUL_DOUBLE)
    alone = grade.grade_submission(careful, instructor=toy_tree)
    assert {r.part: r.status for r in alone.parts}["P1 (i) double"] == "solved"
    # one job: the careful submission is judged by the same server, its worker forked by the same
    # zygote (or a fresh one, the hostile having stopped or killed it), right after the hostile one
    served = grade.grade_many([hostile, careful, careful], jobs=1, instructor=toy_tree)
    assert _grades(served[1:]) == _grades([alone, alone])
    assert served[0].timings.get("worker_forked", 0) >= 1
    assert [g.timings.get("worker_forked") for g in served[1:]] == [1, 1]
    assert _servers_running(toy_tree) == []


@needs_sandbox
def test_a_judge_server_that_dies_is_started_again(toy_tree, toy_handout, tmp_path):
    path = _submission(toy_handout, tmp_path, "alice")
    alone = grade.grade_submission(path, instructor=toy_tree)
    server = grade.JudgeServer(toy_tree)
    try:
        first = grade.grade_submission(path, instructor=toy_tree, server=server)
        server.proc.kill()
        server.proc.wait()
        second = grade.grade_submission(path, instructor=toy_tree, server=server)
    finally:
        server.stop()
    assert _grades([first, second]) == _grades([alone, alone])


def _no_cross_term(x):
    x = np.asarray(x, np.float32)
    return np.hstack([x[:, :1], x[:, 1:2], x[:, :1] ** 2, x[:, 1:2] ** 2])


SOLUTION_FEATURES = svm.custom_features


def _with_cubes(x):
    x = np.asarray(x, np.float32)
    return np.hstack([SOLUTION_FEATURES(x), x**3])


@pytest.mark.parametrize(("features", "caught"), [("identity", True), ("no x1 x2 term", True), ("with cubes", False),
                                                   ("solution", False)])
def test_the_features_check_catches_planted_mistakes(features, caught, monkeypatch):
    from hw2lib.pedestrians import checks

    mine = {"identity": svm.identity_features, "no x1 x2 term": _no_cross_term, "with cubes": _with_cubes,
            "solution": SOLUTION_FEATURES}[features]
    monkeypatch.setattr(svm, "custom_features", mine)
    if caught:
        with pytest.raises(CheckFailed, match="true .noise-free. boundary"):
            checks.check_features()
    else:
        assert "finds the true quadratic boundary" in checks.check_features()
