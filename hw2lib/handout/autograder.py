"""The Gradescope autograder: a bundle of this tree (`hw2 autograder OUT.zip`) and its results.

The bundle holds, at its root, ``setup.sh`` (run once by Gradescope when the autograder is built:
Python 3.11, Mesa, bubblewrap, a virtual environment with the pinned dependencies and this tree's
``hw2lib``) and ``run_autograder`` (run per submission), and the tree itself under ``hw2/`` with
:data:`BUNDLE_RECORD` (the commit it was made from and its file list, since the bundle has no git).

``run_autograder`` grades ``$GRADESCOPE_ROOT/submission`` (default ``/autograder``; Gradescope puts
the student's upload there, ``hw2_submission.zip`` itself or its members) with ``hw2 grade
--hidden`` and writes ``$GRADESCOPE_ROOT/results/results.json`` (:func:`results`): one test per
code part, its points and hint; parts with hidden tests are shown after the grades are published.
"""

from __future__ import annotations

import argparse
import json
import os
import stat
import sys
import zipfile
from pathlib import Path

BUNDLE_RECORD = "hw2-bundle.json"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
DEPENDENCY_FILES = ("requirements.txt", "pyproject.toml")

SETUP = r"""#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image.
set -euo pipefail
# PyTorch's CPU wheels: set TORCH_INDEX to PyTorch's CPU wheel index URL to get the CPU build
# (the default index serves a multi-GB CUDA build on Linux).
TORCH_INDEX="${TORCH_INDEX:-}"
HERE="$(cd "$(dirname "$0")" && pwd)"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq software-properties-common >/dev/null
if ! apt-cache show python3.11 >/dev/null 2>&1; then add-apt-repository -y universe; apt-get update -qq; fi
apt-get install -y -qq python3.11 python3.11-venv bubblewrap util-linux git \
    libegl1 libgl1-mesa-dri libosmesa6 libglib2.0-0 >/dev/null
python3.11 -m venv /autograder/venv
/autograder/venv/bin/pip install --quiet --upgrade pip
if [ -n "$TORCH_INDEX" ]; then
    /autograder/venv/bin/pip install --quiet torch==2.13.0 --index-url "$TORCH_INDEX"
fi
/autograder/venv/bin/pip install --quiet -r "$HERE/hw2/requirements.txt"
/autograder/venv/bin/pip install --quiet --no-deps -e "$HERE/hw2"
"""

RUN = r"""#!/usr/bin/env bash
# Gradescope runs this per submission (from any folder; it copies it to /autograder/run_autograder).
set -uo pipefail
ROOT="${GRADESCOPE_ROOT:-/autograder}"
SOURCE="$ROOT/source/hw2"
[ -d "$SOURCE" ] || SOURCE="$(cd "$(dirname "$0")" && pwd)/hw2"
if [ -x "$ROOT/venv/bin/python" ]; then
    PY="$ROOT/venv/bin/python"
elif command -v hw2 >/dev/null; then
    PY="$(dirname "$(command -v hw2)")/python"
else
    PY=python3
fi
SUB="$ROOT/submission"
[ -f "$SUB/hw2_submission.zip" ] && SUB="$SUB/hw2_submission.zip"
mkdir -p "$ROOT/results"
OUT="$(mktemp -d)"
export PYTHONPATH="$SOURCE" MPLBACKEND=Agg MUJOCO_GL="${MUJOCO_GL:-egl}"
(cd "$SOURCE" && "$PY" -P -m hw2lib.cli grade --hidden --submission "$SUB" --json >"$OUT/graded.json" 2>"$OUT/err.txt")
(cd "$SOURCE" && "$PY" -P -m hw2lib.handout.autograder results "$OUT/graded.json" "$OUT/err.txt" \
    >"$ROOT/results/results.json.partial") && mv "$ROOT/results/results.json.partial" "$ROOT/results/results.json"
"""


def bundle_files(tree: Path) -> list[str]:
    """What the bundle ships of ``tree``: its committed files less build output and caches (tests
    and benchmarks stay out: they are for developing the workbook, not for grading)."""
    from hw2lib.handout import build

    names = build.tracked_files(tree)
    return [n for n in names if not n.startswith(("tests/", "benchmarks/", ".ci/") + build.NEVER)]


def write_bundle(tree: Path, out: Path) -> list[str]:
    """Write the Gradescope bundle of ``tree`` to the zip ``out`` (atomically); return its members."""
    from hw2lib.handout import grade

    names = bundle_files(tree)
    record = {"commit": grade.grader_version(tree), "files": names}
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    members = ["setup.sh", "run_autograder", f"hw2/{BUNDLE_RECORD}"] + [f"hw2/{n}" for n in names]
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, data, mode in [("setup.sh", SETUP.encode(), 0o755), ("run_autograder", RUN.encode(), 0o755),
                                     (f"hw2/{BUNDLE_RECORD}", json.dumps(record, indent=1).encode(), 0o644)]:
                _write(zf, name, data, mode)
            for name in names:
                path = Path(tree) / name
                _write(zf, f"hw2/{name}", path.read_bytes(), 0o755 if os.stat(path).st_mode & stat.S_IXUSR else 0o644)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    return members


def _write(zf: zipfile.ZipFile, name: str, data: bytes, mode: int) -> None:
    info = zipfile.ZipInfo(name, ZIP_DATE)
    info.compress_type, info.external_attr = zipfile.ZIP_DEFLATED, (stat.S_IFREG | mode) << 16
    zf.writestr(info, data)


def hidden_parts() -> set[str]:
    """The parts of this tree with hidden tests (shown on Gradescope after publishing)."""
    from hw2lib.handout import checks

    checks.load_all()
    return {part for part, cs in checks.REGISTRY.items() if any(c.hidden for c in cs)}


def results(graded: dict | None, error: str = "", hidden: set[str] | frozenset = frozenset()) -> dict:
    """Gradescope's results.json of one graded submission (`hw2 grade --hidden --json`)."""
    if not graded or "parts" not in graded:
        why = (graded or {}).get("error") or error or "the grader gave no result"
        return {"score": 0.0, "output": f"The submission could not be graded: {why}", "stdout_visibility": "hidden",
                "tests": []}
    tests, written = [], []
    for p in graded["parts"]:
        if p["status"] in ("to mark", "marked") or (p["status"] == "not yet" and p["hint"].startswith("write your")):
            written.append(p)
            continue
        text = p["hint"] if p["status"] != "solved" else p["verified"]
        tests.append({"name": p["part"], "score": float(p["points"]), "max_score": float(p["max_points"]),
                      "output": f"{p['status']}: {text}" if text else p["status"],
                      "visibility": "after_published" if p["part"] in hidden else "visible"})
    lines = [f"Autograded: {graded['score']} / {graded['max_score']} points (grader {graded['grader']}, handout "
             f"{graded['handout']})."]
    if written:
        lines.append(f"Written parts ({graded['written_max']} points) are marked by hand: "
                     + ", ".join(f"{p['part']} ({p['status']})" for p in written) + ".")
    lines += [f"Not graded: {n}" for n in graded.get("notes", [])]
    return {"score": float(graded["score"]), "output": "\n".join(lines), "stdout_visibility": "hidden", "tests": tests}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hw2lib.handout.autograder")
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("results", help="results.json of `hw2 grade --hidden --json` output")
    r.add_argument("graded", type=Path)
    r.add_argument("stderr", type=Path, nargs="?")
    args = parser.parse_args(argv)
    try:
        graded = json.loads(args.graded.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        graded = None
    error = ""
    if args.stderr is not None and args.stderr.is_file():
        error = (args.stderr.read_text(encoding="utf-8", errors="replace").strip().splitlines() or [""])[-1]
    try:
        hidden = hidden_parts() if graded and "parts" in graded else set()
    except Exception:  # noqa: BLE001 - the visibility is a nicety; the grade must still be written
        hidden = set()
    print(json.dumps(results(graded, error, hidden), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
