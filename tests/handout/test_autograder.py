"""The Gradescope bundle: `hw2 autograder OUT.zip`, then run_autograder in a laid-out Gradescope
folder, graded from the bundle's own tree (no git), giving results.json in Gradescope's format and
the same score as `hw2 grade --hidden` on the same submission."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from hw2lib.handout import build, grade, sandbox
from hw2lib.paths import REPO_ROOT

pytestmark = pytest.mark.skipif(sandbox.unavailable() is not None and not os.environ.get("CI"),
                                reason=f"{sandbox.unavailable()}")

TEST_KEYS = {"name": str, "score": float, "max_score": float, "output": str, "visibility": str}


def _schema_ok(results: dict) -> None:
    assert set(results) == {"score", "output", "stdout_visibility", "tests"}
    assert isinstance(results["score"], float) and isinstance(results["output"], str)
    assert results["stdout_visibility"] in ("hidden", "visible", "after_due_date", "after_published")
    for t in results["tests"]:
        assert set(t) == set(TEST_KEYS) and all(isinstance(t[k], v) for k, v in TEST_KEYS.items()), t
        assert t["visibility"] in ("visible", "hidden", "after_due_date", "after_published")
        assert 0 <= t["score"] <= t["max_score"]


def test_bundle_grades_like_hw2_grade(tmp_path):
    bundle = tmp_path / "autograder.zip"
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    made = subprocess.run([sys.executable, "-P", "-m", "hw2lib.cli", "autograder", str(bundle), "--json"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    root = tmp_path / "gs"
    with zipfile.ZipFile(bundle) as zf:
        names = zf.namelist()
        assert {"setup.sh", "run_autograder"} <= set(names) and "hw2/hw2lib/handout/grade.py" in names
        assert not [n for n in names if n.startswith(("hw2/tests/", "hw2/.git/", "hw2/build/"))]
        zf.extractall(root / "source")
    for script in ("setup.sh", "run_autograder"):
        os.chmod(root / "source" / script, 0o755)
    # a submission: P2 solved, the rest stubs (what hw2 submit writes)
    base = grade.student_base(REPO_ROOT)
    build.reinsert_tree(base.root, [r for r in base.regions if r.part and r.part.startswith("P2")], tmp_path / "w")
    (root / "submission").mkdir()
    sub = root / "submission" / "hw2_submission.zip"
    with zipfile.ZipFile(sub, "w") as zf:
        for name in sorted({r.path for r in base.regions if r.kind != "hidden"}):
            zf.write(tmp_path / "w" / name, name)
    # Gradescope copies run_autograder elsewhere and runs it from another folder
    (root / "run_autograder").write_bytes((root / "source" / "run_autograder").read_bytes())
    os.chmod(root / "run_autograder", 0o755)
    bin_dir = Path(sys.executable).parent
    gs_env = dict(os.environ, GRADESCOPE_ROOT=str(root), PATH=f"{bin_dir}:{os.environ.get('PATH', '')}")
    gs_env.pop("PYTHONPATH", None)
    ran = subprocess.run([str(root / "run_autograder")], cwd=tmp_path, env=gs_env, capture_output=True, text=True,
                         timeout=600)
    assert ran.returncode == 0, ran.stderr[-2000:]
    results = json.loads((root / "results" / "results.json").read_text())
    _schema_ok(results)
    direct = grade.grade_submission(sub).as_json()
    assert results["score"] == direct["score"] > 0
    by_name = {t["name"]: t for t in results["tests"]}
    code = [p for p in direct["parts"] if p["part"] not in {r.part for r in base.regions if r.kind == "answer"}]
    assert set(by_name) == {p["part"] for p in code}
    for p in code:
        assert by_name[p["part"]]["score"] == p["points"] and by_name[p["part"]]["max_score"] == p["max_points"]
    assert by_name["P2 (i) FitLine"]["visibility"] == "after_published"   # it has hidden tests
    assert by_name["P2 (i) FindSplit"]["visibility"] == "visible"
    assert "bundle" not in results["output"] and "Written parts" in results["output"]
