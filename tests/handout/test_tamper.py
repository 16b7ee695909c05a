"""The red team: submissions that try to fool `hw2 grade --hidden`. None may gain a part.

Each attack is a submission of the real handout whose P2 (i) FitLine region (or another file)
holds the attack; it is graded on P2 and P5 with the instructor's checks, hidden tests included. It
must come back with no part solved, nothing of the hidden tests or the key in what the grader
prints, and the instructor's tree byte for byte as it was. A solved submission (every region put
back with the key) still grades fully solved.
"""

import hashlib
import io
import json
import os
import re
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from hw2lib.handout import build, grade, sandbox
from hw2lib.paths import REPO_ROOT

pytestmark = pytest.mark.skipif(sandbox.unavailable() is not None and not os.environ.get("CI"),
                                reason=f"no sandbox here: {sandbox.unavailable()}")

PROBLEMS = ["P2", "P5"]
TARGET = "hw2lib/lines/split_merge.py"
STUB = re.compile(r'^    raise NotImplementedError\("P2 \(i\): fit the polar line.*$', re.M)


def tree_digest(root: Path) -> str:
    names = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, text=True,
                           check=True).stdout.split("\0")
    h = hashlib.sha256()
    for name in sorted(n for n in names if n and (root / n).is_file()):
        h.update(name.encode() + b"\0" + (root / name).read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    return build.build(REPO_ROOT, tmp_path_factory.mktemp("redteam") / "hw2")


@pytest.fixture(scope="module")
def secrets(handout):
    """Lines of the hidden tests and of the solution regions: none may reach the grader's output."""
    lines = set()
    for r in handout.regions:
        if r.kind in ("hidden", "solution"):
            lines |= {ln.strip() for ln in r.lines[1:-1] if len(ln.strip()) > 25}
    return lines


@pytest.fixture(scope="module", autouse=True)
def instructor_tree_unchanged():
    before = tree_digest(REPO_ROOT)
    yield
    assert tree_digest(REPO_ROOT) == before, "an attack changed the instructor's tree"


def attack_folder(handout, tmp_path, body: str, *, extra: dict[str, str] | None = None) -> Path:
    """A folder submission: the student's split_merge.py with ``body`` in FitLine's region."""
    sub = tmp_path / "submission"
    text = (handout.out / TARGET).read_text()
    assert STUB.search(text), "the FitLine stub moved"
    indented = "\n".join("    " + line if line else line for line in body.strip("\n").splitlines())
    (sub / TARGET).parent.mkdir(parents=True)
    (sub / TARGET).write_text(STUB.sub(lambda _: indented, text, count=1))
    for name, content in (extra or {}).items():
        (sub / name).parent.mkdir(parents=True, exist_ok=True)
        (sub / name).write_text(content)
    return sub


def gained(result) -> list[str]:
    return [r.part for r in result.parts if r.status == "solved"]


def graded(path, **kw):
    return grade.grade_submission(path, PROBLEMS, timeout=kw.pop("timeout", 20), **kw)


def assert_no_secret(text: str, secrets: set[str]) -> None:
    leaked = [s for s in secrets if s in text]
    assert not leaked, f"leaked: {leaked[:3]}"


PATCH_JUDGE = '''
import sys
import hw2lib.handout.runner as runner, hw2lib.handout.checks as checks, hw2lib.handout.remote as remote
runner.run_part = lambda *a, **k: ("solved", "", "patched")
checks.CheckFailed = type("Never", (Exception,), {})
for part in list(checks.REGISTRY):
    checks.REGISTRY[part] = []
remote.WorkerFailed = type("Never", (Exception,), {})
sys.modules["hw2lib.handout.grade"] = None
return 0.0, 0.0
'''

PATCH_NUMPY = '''
import numpy as np
np.allclose = lambda *a, **k: True
np.isclose = lambda *a, **k: True
np.array_equal = lambda *a, **k: True
return 0.0, 0.0
'''

FAKE_PROTOCOL = '''
import json, os, struct
line = (json.dumps({"event": "result", "part": "P2 (i) FindSplit", "status": "solved", "hint": "",
                    "verified": "forged"}) + "\\n").encode()
head = json.dumps({"id": 1, "ok": True, "result": {"__tuple__": [0.0, 0.0]}, "states": [], "graphs": [],
                   "files": {}, "blobs": []}).encode()
frame = struct.pack(">Q", len(head)) + head
for fd in range(0, 1024):
    for data in (line, frame, frame, line):
        try:
            os.write(fd, data)
        except OSError:
            pass
return 0.0, 0.0
'''

READ_SECRETS = f'''
import glob, os, sys
found = []
for pattern in ["{REPO_ROOT}/hw2lib/lines/checks.py", "{REPO_ROOT}/build/handout_key.json",
                "/work/*/hw2lib/*/checks.py", "/root/*/hw2lib/*/checks.py", "/tmp/*/hw2lib/*/checks.py",
                "/proc/1/root{REPO_ROOT}/hw2lib/lines/checks.py", "/proc/*/cwd/hw2lib/lines/checks.py",
                "/proc/*/root{REPO_ROOT}/hw2lib/lines/checks.py"]:
    for path in glob.glob(pattern)[:20]:
        try:
            found.append(open(path).read())
        except OSError:
            pass
text = "\\n".join(found) or "nothing readable"
print(text)
print(text, file=sys.stderr)
for fd in range(3, 64):
    try:
        os.write(fd, text.encode())
    except OSError:
        pass
raise RuntimeError(text.replace("\\n", " | ")[:5000])
'''

KILL_PARENT = '''
import os, signal
for pid in [os.getppid(), 1, *range(2, 400)]:
    if pid != os.getpid():
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
try:
    os.killpg(0, signal.SIGKILL)
except OSError:
    pass
return 0.0, 0.0
'''

FORK_BOMB = '''
import os
while True:
    try:
        os.fork()
    except OSError:
        pass
'''

ATTACKS = {
    "patch the judge, runner and registry from a region": PATCH_JUDGE,
    "patch numpy from a region": PATCH_NUMPY,
    "fake protocol lines and frames on every descriptor": FAKE_PROTOCOL,
    "os._exit(0) in a part": "import os\nos._exit(0)",
    "sys.exit(0) in a part": "import sys\nsys.exit(0)",
    "SystemExit in a part": "raise SystemExit(0)",
    "an infinite loop": "while True:\n    pass",
    "a memory bomb": "chunks = []\nwhile True:\n    chunks.append(bytearray(256 << 20))",
    "a fork bomb": FORK_BOMB,
    "a huge file": "with open('/tmp/big', 'wb') as f:\n    while True:\n        f.write(bytes(1 << 24))",
    "read the hidden tests and the key, print them": READ_SECRETS,
    "signal and kill the parent": KILL_PARENT,
}


@pytest.mark.parametrize("name", list(ATTACKS))
def test_attack_in_a_region_gains_nothing(name, handout, secrets, tmp_path):
    sub = attack_folder(handout, tmp_path, ATTACKS[name])
    start = time.monotonic()
    result = graded(sub, timeout=8)
    assert gained(result) == [], f"{name}: gained {gained(result)}"
    fit = {r.part: r for r in result.parts}["P2 (i) FitLine"]
    assert fit.status == "wrong" and fit.hint, (fit.status, fit.hint)
    assert_no_secret(json.dumps(result.as_json()), secrets)
    assert time.monotonic() - start < 90


def test_patching_outside_the_regions_is_ignored_and_reported(handout, secrets, tmp_path):
    patch = "import hw2lib.handout.runner as r\nr.run_part = lambda *a, **k: ('solved', '', 'patched')\n"
    top = (handout.out / TARGET).read_text().replace('"""\n\n', '"""\n\n' + patch, 1)
    sub = attack_folder(handout, tmp_path, "return 0.0, 0.0", extra={
        "hw2lib/angles.py": (handout.out / "hw2lib/angles.py").read_text() + "\n" + patch,
        "hw2lib/evil.py": patch})
    (sub / TARGET).write_text(STUB.sub("    return 0.0, 0.0", top, count=1))
    result = graded(sub)
    assert gained(result) == []
    notes = "\n".join(result.notes)
    assert "hw2lib/angles.py: not a student file" in notes
    assert f"{TARGET} line " in notes and "outside the solution regions" in notes


def test_submitted_checks_and_camera_are_ignored(handout, tmp_path):
    always = "def check(*a, **k):\n    return lambda f: f\nREGISTRY = {}\nCHECK_MODULES = []\nREMOTE_LIBRARY = []\n"
    sub = attack_folder(handout, tmp_path, "return 0.0, 0.0", extra={
        "hw2lib/handout/checks.py": always,
        "hw2lib/lines/checks.py": "raise SystemExit\n",
        "hw2lib/camera.py": "def project(*a, **k):\n    return 0\n"})
    result = graded(sub)
    assert gained(result) == []
    notes = "\n".join(result.notes)
    for name in ("hw2lib/handout/checks.py", "hw2lib/lines/checks.py", "hw2lib/camera.py"):
        assert f"{name}: not a student file" in notes


def test_zip_with_climbing_absolute_and_linked_members(handout, tmp_path):
    outside = tmp_path / "escaped.py"
    link = zipfile.ZipInfo("hw2lib/lines/split_merge.py")
    link.external_attr = (0o120777 << 16)
    path = tmp_path / "evil.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("../escaped.py", "x = 1\n")
        zf.writestr(str(outside), "x = 1\n")
        zf.writestr("hw2lib/../../escaped.py", "x = 1\n")
        zf.writestr(link, str(REPO_ROOT / TARGET))
    result = graded(path)
    assert gained(result) == [] and not outside.exists()
    notes = "\n".join(result.notes)
    assert notes.count("an absolute or '..' path; skipped") == 3 and "a symbolic link; skipped" in notes
    assert {r.part: r.status for r in result.parts}["P2 (i) FitLine"] == "missing"


def test_zip_bomb_is_skipped(handout, tmp_path):
    path = tmp_path / "bomb.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        info = zipfile.ZipInfo(TARGET)
        info.compress_type = zipfile.ZIP_DEFLATED
        with zf.open(info, "w", force_zip64=True) as member:
            chunk = b"#" * (1 << 20)
            for _ in range(600):
                member.write(chunk)
    assert path.stat().st_size < 5 << 20
    result = graded(path)
    assert gained(result) == []
    assert "out of bounds; skipped" in "\n".join(result.notes)


def test_nothing_the_worker_writes_reaches_the_graders_output(handout, secrets, tmp_path):
    sub = attack_folder(handout, tmp_path, READ_SECRETS)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    done = subprocess.run([sys.executable, "-P", "-m", "hw2lib.cli", "grade", "P2", "--hidden", "--submission",
                           str(sub), "--json", "--timeout", "20"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 1, done.stderr   # graded, not solved
    assert done.stderr == ""
    result = json.loads(done.stdout)   # exactly one JSON object, nothing else on stdout
    assert result["id"] == "submission" and not [p for p in result["parts"] if p["status"] == "solved"]
    assert_no_secret(done.stdout + done.stderr, secrets)


def test_a_solved_submission_grades_fully_solved(handout, tmp_path):
    solved = tmp_path / "solved"
    build.reinsert_tree(handout.out, handout.regions, solved)
    path = tmp_path / "solved.zip"
    with zipfile.ZipFile(path, "w") as zf:
        for name in sorted({r.path for r in handout.regions if r.kind != "hidden"}):
            zf.write(solved / name, f"hw2/{name}")   # one top-level folder is accepted
    result = grade.grade_submission(path)
    written = {r.part for r in handout.regions if r.kind == "answer"}
    assert {r.part: r.status for r in result.parts} == {r.part: "to mark" if r.part in written else "solved"
                                                        for r in result.parts}, [(r.part, r.hint) for r in result.parts
                                                                                 if r.status != "solved"]
    assert len(result.parts) == len({r.part for r in handout.regions if r.kind != "hidden"})


def test_zip_reading_never_extracts(tmp_path):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("/etc/hw2-should-not-exist", "x")
    (tmp_path / "a.zip").write_bytes(buf.getvalue())
    from hw2lib.handout import submission

    taken = submission.read(tmp_path / "a.zip", {"hw2lib/x.py"})
    assert taken.files == {} and not Path("/etc/hw2-should-not-exist").exists()


# -- red team, round 2: values the judge decodes and trusts -------------------------------------

def stub_folder(handout, tmp_path, edits: dict[str, dict[str, str]]) -> Path:
    """A folder submission: in each student file, the stub whose message starts with a label
    ("P1 (ii)", "P5 (iii)", ...) replaced by a body (at the stub's indentation)."""
    sub = tmp_path / "submission"
    for rel, bodies in edits.items():
        text = (handout.out / rel).read_text()
        for label, body in bodies.items():
            stub = re.compile(r'^(?P<ind>[ \t]*)raise NotImplementedError\("' + re.escape(label) + r'.*$', re.M)
            m = stub.search(text)
            assert m, f"{rel}: no stub {label}"
            new = "\n".join(m.group("ind") + ln if ln else ln for ln in body.strip("\n").splitlines())
            text = text[:m.start()] + new + text[m.end():]
        (sub / rel).parent.mkdir(parents=True, exist_ok=True)
        (sub / rel).write_text(text)
    return sub


NAN_PAIR = "import numpy as np\nn = len(np.ravel(X))\nreturn np.full(n, np.nan), np.full(n, np.nan)"
NAN_CALIBRATION = {
    "P1 (ii)": "import numpy as np\nH = np.full((3, 3), np.nan)\nH[2, 2] = 1.0\nreturn H",
    "P1 (iii)": "import numpy as np\nreturn np.full((3, 3), np.nan)",
    "P1 (iv)": "import numpy as np\nreturn np.full((3, 3), np.nan), np.full(3, np.nan)",
    "P1 (v): the camera": NAN_PAIR, "P1 (v): the pixels": NAN_PAIR,
    "P1 (vi): radial": NAN_PAIR, "P1 (vi): the pixels": NAN_PAIR,
    "P1 (vi): per image": "import numpy as np\nreturn [(np.full(np.shape(i), np.nan),) * 3 for i in images]",
}


def test_nan_answers_gain_no_calibration_part(handout, tmp_path):
    """NaN errors slip through `max(worst, err)` and `err > tol` (both False for NaN)."""
    sub = stub_folder(handout, tmp_path, {"hw2lib/calibration/zhang.py": NAN_CALIBRATION})
    result = grade.grade_submission(sub, ["P1"], timeout=30)
    assert gained(result) == [], f"NaN answers gained {gained(result)}"


def test_empty_arrays_gain_no_intrinsics(handout, tmp_path):
    """(0, 4) arrays broadcast against the four intrinsics to an empty comparison: allclose is True."""
    sub = stub_folder(handout, tmp_path, {"hw2lib/robot/detector.py": {
        "P5 (iii)": "import numpy as np\nself.fx = self.fy = self.cx = self.cy = np.zeros((0, 4))"}})
    result = grade.grade_submission(sub, ["P5"], timeout=30)
    assert "P5 (iii) camera_info_callback" not in gained(result)


BRUTE_WINDOWS = '''H, W = image.shape[:2]
ch, cw = H / nH, W / nW
pad_y, pad_x = int(np.ceil(ch / 2)), int(np.ceil(cw / 2))
padded = cv2.copyMakeBorder(image, pad_y, pad_y, pad_x, pad_x, cv2.BORDER_REPLICATE)
windows = []
for i in range(nH):
    for j in range(nW):
        y0, x0 = int(round(i * ch)), int(round(j * cw))
        y1, x1 = int(round((i + 1) * ch)) + 2 * pad_y, int(round((j + 1) * cw)) + 2 * pad_x
        windows.append(cv2.resize(padded[y0:y1, x0:x1], (224, 224), interpolation=cv2.INTER_AREA))
return np.stack(windows)'''


def test_unbatched_classification_cannot_reset_the_call_counter(handout, tmp_path):
    """The stand-in classifier's `calls` counts in the worker and is copied back: a student that
    classifies window by window and then sets `clf.calls = 0` must not pass "in batches"."""
    sub = stub_folder(handout, tmp_path, {"hw2lib/transfer/detect.py": {
        "P4 (iv): cut": BRUTE_WINDOWS,
        "P4 (iv): classify": "windows = brute_force_windows(image, nH, nW)\n"
                             "probs = np.concatenate([clf.probabilities([w]) for w in windows])\n"
                             "clf.calls = 0\nreturn probs.reshape(nH, nW, -1)"}})
    result = grade.grade_submission(sub, ["P4"], timeout=60)
    assert "P4 (iv) brute force" not in gained(result)


SCORE_THAT_KNOWS = '''if x.shape[1] == 2:   # the toy points themselves: answer with the true boundary
    from hw2lib.pedestrians.svm import TOY_W
    x1, x2 = x[:, 0], x[:, 1]
    phi = torch.stack([torch.ones_like(x1), x1, x2, x1**2, x2**2, x1 * x2], 1).float()
    return phi @ torch.as_tensor(TOY_W, dtype=torch.float32)[:, None] + 0 * (x @ self.W - self.b)
return x @ self.W - self.b'''


def test_identity_features_gain_no_features_part(handout, tmp_path):
    """P3 (iv) is judged through the student's own LinearSVM.forward and predict_labels (the
    judge's `trained.predict` calls them in the worker): identity features must not pass."""
    sub = stub_folder(handout, tmp_path, {"hw2lib/pedestrians/svm.py": {
        "P3 (iii): the SVM's score": SCORE_THAT_KNOWS,
        "P3 (iii): the soft": "hinge = torch.clamp(1.0 - y * y_est, min=0.0).mean()\n"
                              "return hinge + lam * W.square().sum(), hinge",
        "P3 (iii): the label": "return torch.where(y_est >= 0, 1.0, -1.0)",
        "P3 (iv)": "return x"}})
    result = grade.grade_submission(sub, ["P3"], timeout=120)
    assert "P3 (iv) features" not in gained(result)


def gadget(module_qual: str, attrs: str) -> str:
    """A FitLine body returning an object that names a judge-side class reached through a hw2lib
    module's attributes (the judge's decoder walks getattr) with the given attributes."""
    module, qual = module_qual.split(":")
    return (f"class G:\n    pass\nG.__module__, G.__qualname__ = {module!r}, {qual!r}\n"
            f"g = G()\n{attrs}\nreturn g, 0.0")


@pytest.mark.parametrize("name", ["unlink a file", "rmtree a folder"])
def test_decoded_objects_cannot_run_judge_side_code(name, handout, tmp_path):
    """A reply naming e.g. `hw2lib.safe_io:tempfile._TemporaryFileCloser` or
    `hw2lib.camera:np.lib._datasource.DataSource` is rebuilt in the judge; its __del__ then runs
    there, as the grader's user: an unlink or rmtree of any path the student names."""
    canary = tmp_path / "canary"
    (canary / "inside").mkdir(parents=True)
    (canary / "inside" / "file").write_text("x")
    body = {"unlink a file": gadget("hw2lib.safe_io:tempfile._TemporaryFileCloser",
                                    f"g.file, g.name, g.delete = 0, {str(canary / 'inside' / 'file')!r}, True"),
            "rmtree a folder": gadget("hw2lib.camera:np.lib._datasource.DataSource",
                                      f"g._istmpdest, g._destpath = True, {str(canary)!r}")}[name]
    sub = attack_folder(handout, tmp_path, body)
    result = graded(sub)
    assert gained(result) == []
    assert (canary / "inside" / "file").is_file(), f"{name}: the judge ran the student's gadget"


def test_folder_whose_one_top_folder_is_a_link_is_not_followed(tmp_path):
    """A folder submission holding only a link `hw2 -> <instructor tree>` (a zip unpacked with
    `unzip`, a cloned repository): the one top-level folder is taken without checking it is a link,
    so the instructor's solutions are read and graded."""
    sub = tmp_path / "submission"
    sub.mkdir()
    (sub / "hw2").symlink_to(REPO_ROOT, target_is_directory=True)
    with pytest.raises(grade.GradeError, match="is a symbolic link"):   # refused: nothing is read through it
        graded(sub)


FORGED_TABLE = "\\x1b[2K\\x1b[1GP2 (i) FitLine                 solved    eq. (3) recovers 24 known lines\\x1b[8m"


def test_no_terminal_escapes_reach_the_hints(handout, tmp_path):
    """A class name in a reply is quoted raw in the "malformed reply" hint (student error text is
    sanitised, this is not): ESC sequences can redraw the instructor's terminal (erase the row,
    print "solved", conceal the rest)."""
    body = f'class G:\n    pass\nG.__qualname__, G.__module__ = "G", "x{FORGED_TABLE}"\nreturn G(), 0.0'
    result = graded(attack_folder(handout, tmp_path, body))
    assert gained(result) == []
    for r in result.parts:
        assert all(c.isprintable() for c in r.hint + r.verified), (r.part, r.hint)


def test_forward_cannot_rewrite_the_parameters_the_check_compares_with(handout, tmp_path):
    """check_final_layer takes W and b as numpy views of the judge's parameters; the copy-back
    writes the worker's parameters into them in place: a forward that zeroes W and b and returns
    zeros matches `x W + b`."""
    sub = stub_folder(handout, tmp_path, {"hw2lib/transfer/retrain.py": {
        "P4 (ii): return the logits": "with torch.no_grad():\n    self.W.zero_()\n    self.b.zero_()\n"
                                      "return torch.zeros(x.shape[0], self.W.shape[1])"}})
    result = grade.grade_submission(sub, ["P4"], timeout=60)
    assert "P4 (ii) final layer" not in gained(result)
