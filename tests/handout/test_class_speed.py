"""Class grading through judge servers (one per job, loading the checks once, a forked judge per
submission) and their zygotes (one sandbox per job, a forked worker per submission): the same
grades as grading each submission alone, and nothing a hostile submission does reaches the
submission graded after it. The cheaper checks still catch the mistakes they are for (P3 (iv)'s
features, P1 (vi)'s undistortion on half-resolution views), and the zygote has imported every
third-party module a worker needs."""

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


def _triples(k_of):
    """undistortImages with the distortion of its A-and-k panel replaced by ``k_of(dist_k)``."""
    from hw2lib.calibration.undistort import undistort_image

    def undistort_images(images, A, dist_k, A_new=None):
        return [(image, undistort_image(image, A, [0.0, 0.0], A_new), undistort_image(image, A, k_of(dist_k), A_new))
                for image in images]

    return undistort_images


def _panels_swapped(images, A, dist_k, A_new=None):
    from hw2lib.calibration.undistort import undistort_image

    return [(image, undistort_image(image, A, dist_k, A_new), undistort_image(image, A, [0.0, 0.0], A_new))
            for image in images]


UNDISTORT_VARIANTS = {"solution": _triples(lambda k: k), "panels swapped": _panels_swapped,
                      "k's sign": _triples(lambda k: [-v for v in k]),
                      "k1 and k2 swapped": _triples(lambda k: k[::-1]),
                      "k2 left out": _triples(lambda k: [k[0], 0.0]),
                      "k halved": _triples(lambda k: [v / 2 for v in k])}


@pytest.mark.parametrize("variant", list(UNDISTORT_VARIANTS))
def test_the_half_resolution_undistort_check_catches_planted_mistakes(variant, monkeypatch):
    """The probe at 320 x 240 still fails every wrong distortion, the subtlest (k2 = -0.03 left out,
    1.2-1.4 grey levels off against 1.6-1.7 at full size) included, and passes the solution."""
    from hw2lib.calibration import checks, zhang

    monkeypatch.setattr(zhang, "undistortImages", UNDISTORT_VARIANTS[variant])
    if variant == "solution":
        assert "equal cv2.undistort" in checks.check_undistort_images()
    else:
        with pytest.raises(CheckFailed, match="differs from cv2.undistort"):
            checks.check_undistort_images()


def test_the_half_resolution_probe_is_the_same_camera_at_half_the_pixels():
    """The half image's camera sees the full image's field of view: the four corner pixels' rays
    (normalised coordinates) agree to half a full-size pixel, and the principal point is the same
    place in the picture."""
    from hw2lib.calibration import boards, checks

    image = np.zeros((480, 640), np.uint8)
    small, A_half = checks._half_scale(image, boards.K_TRUE)
    assert small.shape == (240, 320)
    corners_full = np.array([[-0.5, -0.5, 1], [639.5, -0.5, 1], [-0.5, 479.5, 1], [639.5, 479.5, 1]]).T
    corners_half = np.array([[-0.5, -0.5, 1], [319.5, -0.5, 1], [-0.5, 239.5, 1], [319.5, 239.5, 1]]).T
    rays_full = np.linalg.solve(boards.K_TRUE, corners_full)
    rays_half = np.linalg.solve(A_half, corners_half)
    np.testing.assert_allclose(rays_half, rays_full, atol=1e-12)


def test_the_zygote_warms_every_third_party_module_a_worker_imports(tmp_path):
    """The worker of a full hidden grade of the solution (P0-P5) has imported, by its end, no
    third-party module that the zygote had not (remote.WARM and what they import): each fork imports
    hw2lib and the standard library only. The worker is a copy of the repository's, made to write
    its ``sys.modules`` when its judge closes the pipe."""
    import json
    import subprocess
    import sys

    from hw2lib.handout import remote
    from hw2lib.paths import REPO_ROOT

    tree = tmp_path / "tree"
    shutil.copytree(REPO_ROOT / "hw2lib", tree / "hw2lib", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO_ROOT / "notebooks", tree / "notebooks", ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    worker = tree / "hw2lib" / "handout" / "worker.py"
    text = worker.read_text()
    eof = "        except EOFError:\n            return\n"
    assert text.count(eof) == 1
    worker.write_text(text.replace(eof, "        except EOFError:\n            with open(os.path.join(tree, "
                                         "'modules.txt'), 'a') as f:\n                f.write('\\n'.join(sys.modules)"
                                         " + '\\n')\n            return\n"))
    done, errors, _ = grade.run_checks(REPO_ROOT, tree, hidden=True, sandboxed=False)
    assert not errors and {r.status for r in done.values()} == {"solved"}
    imported = set((tree / "modules.txt").read_text().split())
    zygote = subprocess.run([sys.executable, "-I", "-B", "-c", "import importlib, json, sys\n"
                             f"for m in {remote.WARM!r}: importlib.import_module(m)\n"
                             "print(json.dumps(sorted(sys.modules)))"],
                            capture_output=True, text=True, env={"PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "1"},
                            timeout=300, check=True)
    warm = set(json.loads(zygote.stdout))
    generated = {"rosbags.usertypes"}   # rosbags writes it from hw2lib's own message definitions
    third_party = sorted({m for m in imported - warm - generated if m.split(".")[0] not in sys.stdlib_module_names
                          and m.split(".")[0] != "hw2lib" and not m.startswith("_")})
    assert third_party == [], third_party
