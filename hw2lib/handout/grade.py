"""`hw2 grade`: every student part of a tree, solved / not yet / wrong, with a hint.

Code parts run their registered checks (:mod:`hw2lib.handout.checks`) in a subprocess over the
tree's own ``hw2lib`` (:mod:`hw2lib.handout.runner`), with a time limit per part: a part that hangs
is stopped and marked wrong, a crash marks the running part wrong, and the remaining parts go on in
a fresh process. Written parts (notebook answer boxes) count as solved once filled and are read
straight from the notebooks. ``hidden=True`` runs the instructor's checks, hidden tests included,
from the tree this module belongs to.
"""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from hw2lib.handout import markers
from hw2lib.handout.checks import PART_RE

RUNNER = Path(__file__).with_name("runner.py")
INSTRUCTOR_ROOT = Path(__file__).resolve().parents[2]
IMPORT_TIMEOUT = 180.0
PROBLEMS = ("P0", "P1", "P2", "P3", "P4", "P5")
ROMAN = ["i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x", "xi", "xii"]


@dataclass
class Result:
    part: str
    status: str          # "solved", "not yet" or "wrong"
    hint: str = ""
    verified: str = ""


def find_tree(start: Path) -> Path | None:
    """The workbook tree holding ``start``: the nearest folder up with ``hw2lib/handout/``."""
    start = Path(start).resolve()
    for folder in (start, *start.parents):
        if (folder / "hw2lib" / "__init__.py").is_file() and (folder / "hw2lib" / "handout").is_dir():
            return folder
    return None


def part_key(part: str):
    """Handout order: problem, then roman numeral (parts sharing one keep their own order)."""
    m = PART_RE.match(part)
    if not m:
        return (part, 99)
    n = m.group(2)
    return (m.group(1), ROMAN.index(n) if n in ROMAN else 50 + ord(n[0]))


def written_parts(tree: Path) -> dict[str, Result]:
    """Written parts of the tree's notebooks: solved when the box has an answer, else not yet."""
    found: dict[str, Result] = {}
    for path in sorted((tree / "notebooks").glob("*.ipynb")):
        try:
            cells = json.loads(path.read_text(encoding="utf-8")).get("cells", [])
        except (OSError, ValueError) as err:
            found[f"{path.name}"] = Result(path.name, "wrong", f"notebook does not read: {err}")
            continue
        for cell in cells:
            if cell.get("cell_type") != "markdown":
                continue
            source = cell.get("source", "")
            lines = ("".join(source) if isinstance(source, list) else source).splitlines(keepends=True)
            for part, answer in markers.answer_boxes(lines).items():
                found[part] = (Result(part, "solved", verified=f"answered in {path.name}") if answer
                               else Result(part, "not yet", f"write your answer in the box in {path.name}"))
    return found


def _code_lines(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix != ".ipynb":
        return text.splitlines()
    try:
        cells = json.loads(text).get("cells", [])
    except ValueError:
        return []
    return [line for c in cells if c.get("cell_type") == "code"
            for line in "".join(c.get("source", "")).splitlines()]


def code_parts(tree: Path) -> list[str]:
    """Code parts named in the tree: full names from solution markers, labels ("P2 (i)", which
    several parts may share) from student stubs."""
    names: dict[str, None] = {}
    for path in sorted((tree / "hw2lib").rglob("*.py")) + sorted((tree / "notebooks").glob("*.ipynb")):
        for line in _code_lines(path):
            if (m := markers.SOLUTION_BEGIN.match(line)) and PART_RE.match(m.group("part").strip()):
                names[m.group("part").strip()] = None
            elif m := markers.STUB_RE.match(line):
                names[m.group("label")] = None
    return list(names)


class _Run:
    """One runner process and its event stream."""

    def __init__(self, tree: Path, problems, skip, instructor: Path | None, *, list_only: bool = False):
        cmd = [sys.executable, str(RUNNER), "--tree", str(tree), "--problems", ",".join(problems or []),
               "--skip", json.dumps(sorted(skip))] + (["--list"] if list_only else [])
        if instructor is not None:
            cmd += ["--instructor", str(instructor)]
        env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
        env.setdefault("OMP_NUM_THREADS", "1")
        self.stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.PIPE, stderr=self.stderr,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self.events: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.events.put(line.decode("utf-8", errors="replace"))
        self.events.put(None)

    def next(self, timeout: float):
        """The next event, None at the end, or "timeout"."""
        try:
            line = self.events.get(timeout=max(timeout, 0.0))
        except queue.Empty:
            return "timeout"
        return None if line is None else json.loads(line)

    def kill(self):
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait()

    def crash_line(self) -> str:
        self.proc.wait()
        self.stderr.seek(0)
        lines = [ln.strip() for ln in self.stderr.read().decode("utf-8", errors="replace").splitlines() if ln.strip()]
        fatal = [ln for ln in lines if ln.startswith("Fatal Python error")]
        detail = fatal[0] if fatal else (lines[-1] if lines else "")
        return f"crashed (exit status {self.proc.returncode}){': ' + detail if detail else ''}"


def registered_parts(tree: Path) -> tuple[list[str], list[dict]]:
    """The parts with checks registered in ``tree`` and the check modules' import errors."""
    run = _Run(Path(tree).resolve(), None, (), None, list_only=True)
    event = run.next(IMPORT_TIMEOUT)
    if not isinstance(event, dict):
        crash = run.crash_line() if event is None else f"timed out after {IMPORT_TIMEOUT:.0f} s"
        run.kill()
        return [], [{"module": "(runner)", "error": crash}]
    run.kill()
    return [p["part"] for p in event["parts"]], event["errors"]


def run_checks(tree: Path, problems=None, *, instructor: Path | None = None, timeout: float | None = None):
    """Results of the registered code parts and the check modules' import errors."""
    done: dict[str, Result] = {}
    errors: list[dict] = []
    while True:
        run, current, deadline, limits, finished = _Run(tree, problems, done, instructor), None, None, {}, False
        deadline = time.monotonic() + IMPORT_TIMEOUT
        before = len(done)
        while True:
            event = run.next(deadline - time.monotonic())
            if event == "timeout":
                run.kill()
                if current is None:
                    errors.append({"module": "(import)", "error": f"timed out after {IMPORT_TIMEOUT:.0f} s"})
                    return done, errors, limits
                done[current] = Result(current, "wrong", f"timed out after {limits[current]:.0f} s (the time limit "
                                                         "of this part)")
                break
            if event is None:
                crash = run.crash_line()
                if current is not None:
                    done[current] = Result(current, "wrong", crash)
                elif not finished:
                    errors.append({"module": "(runner)", "error": crash})
                    return done, errors, limits
                break
            if event["event"] == "parts":
                limits = {p["part"]: timeout or p["timeout"] for p in event["parts"]}
                errors = event["errors"]
            elif event["event"] == "start":
                current = event["part"]
                deadline = time.monotonic() + limits[current]
            elif event["event"] == "result":
                done[event["part"]] = Result(event["part"], event["status"], event["hint"], event["verified"])
                current, deadline = None, time.monotonic() + IMPORT_TIMEOUT
            elif event["event"] == "done":
                finished = True
        if finished or len(done) == before or all(p in done for p in limits):
            return done, errors, limits


CHECK_DECORATOR = re.compile(r"""^@check\(\s*(["'])(?P<part>.+?)\1(?P<rest>.*)$""", re.M)


def _declared_parts(root: Path, module: str, *, hidden: bool) -> list[str]:
    """Parts a check module registers, read from its source (for a module that does not import)."""
    path = Path(root, *module.split(".")).with_suffix(".py")
    if not path.is_file():
        return []
    found = CHECK_DECORATOR.finditer(path.read_text(encoding="utf-8", errors="replace"))
    return list(dict.fromkeys(m.group("part") for m in found if hidden or "hidden=True" not in m.group("rest")))


def grade(tree: Path, problems=None, *, instructor: Path | None = None, timeout: float | None = None) -> list[Result]:
    """Every part of ``tree`` (of ``problems``, default all), in handout order; with ``instructor``
    (a solution tree, :data:`INSTRUCTOR_ROOT` for `hw2 grade --hidden`) its checks, hidden tests
    included, run on ``tree``'s code."""
    tree = Path(tree).resolve()
    problems = list(problems or [])
    done, errors, _ = run_checks(tree, problems, instructor=instructor, timeout=timeout)
    results = dict(done)
    broken = (f"{errors[0]['module']}: {errors[0]['error']}" + (f"; {len(errors) - 1} more" if len(errors) > 1 else "")
              if errors else "")
    for error in errors:
        for part in _declared_parts(instructor or tree, error["module"], hidden=instructor is not None):
            if part not in results and (not problems or part.split(" ")[0] in problems):
                results[part] = Result(part, "wrong", f"its checks did not load ({error['module']}: {error['error']})")
    covered = set(results) | {markers.label_of(p) for p in results}
    for name in code_parts(tree):
        if name in covered or (problems and name.split(" ")[0] not in problems):
            continue
        hint = (f"its checks did not load ({broken})" if broken else
                "no check is registered for this part (instructor: add one to the problem's checks.py)")
        results[name] = Result(name, "wrong", hint)
    for part, result in written_parts(tree).items():
        if not problems or part.split(" ")[0] in problems:
            results[part] = result
    return [results[p] for p in sorted(results, key=part_key)]


def table(results: list[Result]) -> str:
    """The grade as a table: part, status, and the hint (what was verified, for solved parts)."""
    width = max([len(r.part) for r in results] + [4])
    rows = [f"{'part':<{width}}  {'status':<8}  hint", f"{'-' * width}  {'-' * 8}  {'-' * 4}"]
    for r in results:
        note = r.hint if r.status != "solved" else r.verified
        rows.append(f"{r.part:<{width}}  {r.status:<8}  {note}".rstrip())
    counts = {s: sum(r.status == s for r in results) for s in ("solved", "not yet", "wrong")}
    rows.append(f"{counts['solved']} solved, {counts['not yet']} not yet, {counts['wrong']} wrong "
                f"(of {len(results)} parts)")
    return "\n".join(rows)


def as_json(results: list[Result]) -> dict:
    return {"parts": [asdict(r) for r in results]}

