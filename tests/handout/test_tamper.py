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
    assert done.returncode == 0, done.stderr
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
