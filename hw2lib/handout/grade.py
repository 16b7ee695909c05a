"""`hw2 grade`: every student part of a tree, solved / not yet / wrong, with a hint.

Code parts run their registered checks (:mod:`hw2lib.handout.checks`) in a subprocess over the
tree's own ``hw2lib`` (:mod:`hw2lib.handout.runner`), with a time limit per part: a part that hangs
is stopped and marked wrong, a crash marks the running part wrong, and the remaining parts go on in
a fresh process. Written parts (notebook answer boxes) count as solved once filled and are read
straight from the notebooks. ``hidden=True`` runs the instructor's checks, hidden tests included,
from the tree this module belongs to.
"""

from __future__ import annotations

import atexit
import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from hw2lib.handout import markers, points, sandbox
from hw2lib.handout.checks import PART_RE
from hw2lib.handout.markers import part_key

RUNNER = Path(__file__).with_name("runner.py")
INSTRUCTOR_ROOT = Path(__file__).resolve().parents[2]
IMPORT_TIMEOUT = 420.0   # s: the judge stops each check module's import after 60 s itself
SUBMISSION_SECONDS = 900.0   # s: one submission's whole grade; parts not reached by then are wrong
JUDGE_MARGIN = 60.0   # s: the judge stops a part's worker at its limit; this is for the judge itself
PROBLEMS = ("P0", "P1", "P2", "P3", "P4", "P5")
STATUSES = ("solved", "not yet", "wrong", "blocked", "missing", "to mark", "marked")
BLOCKED_BY = re.compile(r"^blocked by (P[0-5] \((?:[ivx]+|[a-z])\))")


@dataclass
class Result:
    part: str
    status: str          # one of STATUSES
    hint: str = ""
    verified: str = ""
    seconds: float = 0.0   # the judge's time on this part
    blocked_by: str = ""   # status "blocked": the unwritten part its check needs
    points: float | None = None
    max_points: float | None = None

    def __post_init__(self):
        m = BLOCKED_BY.match(self.hint) if self.status == "blocked" else None
        if m and not self.blocked_by:
            self.blocked_by = m.group(1)


def find_tree(start: Path) -> Path | None:
    """The workbook tree holding ``start``: the nearest folder up with ``hw2lib/handout/``."""
    start = Path(start).resolve()
    for folder in (start, *start.parents):
        if (folder / "hw2lib" / "__init__.py").is_file() and (folder / "hw2lib" / "handout").is_dir():
            return folder
    return None


def written_parts(tree: Path) -> dict[str, Result]:
    """Written parts of the tree's notebooks: "to mark" (by a TA) when the box has an answer, else
    "not yet"."""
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
                found[part] = (Result(part, "to mark", verified=f"answered in {path.name}") if answer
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


def stub_parts(texts: dict[str, str]) -> dict[str, str]:
    """{part: its stub's message} of the code regions of ``texts`` (path -> file text) that still
    hold only their stub."""
    from hw2lib.handout import submission as S

    found: dict[str, str] = {}
    for path, text in texts.items():
        sources = [text]
        if path.endswith(".ipynb"):
            try:
                cells = json.loads(text).get("cells", [])
            except (ValueError, AttributeError):
                continue
            sources = ["".join(c.get("source", "")) for c in cells if isinstance(c, dict)
                       and c.get("cell_type") == "code"]
        for source in sources:
            lines = source.splitlines()
            for part, (a, b) in S.marked_regions(lines).items():
                body = [ln.strip() for ln in lines[a:b] if ln.strip()]
                if len(body) == 1 and markers.STUB_RE.match(body[0]):
                    found[part] = body[0][len('raise NotImplementedError("'):].rstrip(')').rstrip('"')
    return found


def _own_stubs_not_yet(results: dict, stubs: dict[str, str]) -> None:
    """A part whose own region is still its stub is "not yet", whatever its check met first."""
    for part, message in stubs.items():
        if part in results and results[part].status in ("blocked", "solved"):
            results[part] = Result(part, "not yet", message.replace('\\"', '"'))


def _blocked_by_stubs(results: dict, stubs: dict[str, str]) -> None:
    """A written part whose check stopped at another part's stub is "blocked" by that part: by its
    label ("P3 (v)"), or by its full name when it shares the blocked part's label ("P5 (vi) stop sign
    close"). The judge sees only the stub's message; the stubs of the graded tree say whose it is."""
    by_message = {message.replace('\\"', '"'): part for part, message in stubs.items()}
    for part, result in list(results.items()):
        other = by_message.get(result.hint) if result.status == "not yet" and part not in stubs else None
        if other is None or other == part:
            continue
        label = markers.label_of(other)
        blocker = other if label == markers.label_of(part) else label
        results[part] = Result(part, "blocked", f"blocked by {blocker} (not written yet)", blocked_by=blocker)


def tree_texts(tree: Path) -> dict[str, str]:
    """The code files and notebooks of a tree (path -> text) that hold a solution region marker."""
    texts = {}
    for path in sorted((Path(tree) / "hw2lib").rglob("*.py")) + sorted((Path(tree) / "notebooks").glob("*.ipynb")):
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        if "### BEGIN SOLUTION" in text and any(
                (m := markers.SOLUTION_BEGIN.match(line.strip().strip('",').replace('\\n', ''))) and
                PART_RE.match(m.group("part").strip()) for line in text.splitlines()):
            texts[path.relative_to(tree).as_posix()] = text
    return texts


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


_ACTIVE: set = set()                # the judges running now (a class grades several at once)
_CANCELLED = threading.Event()      # set on Ctrl-C: no judge starts any more


def _judge_words(judge: Path, worker_tree: Path, problems, skip, *, hidden: bool, sandboxed: bool, hide=(),
                 timeout: float | None = None, list_only: bool = False) -> list[str]:
    """The judge's command-line words (:mod:`hw2lib.handout.runner`) for one submission."""
    words = ["--judge", str(judge), "--worker-tree", str(worker_tree), "--problems", ",".join(problems or []),
             "--skip", json.dumps(sorted(skip)), "--hide", json.dumps([str(h) for h in hide])]
    words += (["--hidden"] if hidden else []) + (["--sandbox"] if sandboxed else [])
    return words + (["--timeout", repr(float(timeout))] if timeout else []) + (["--list"] if list_only else [])


def _judge_env(judge: Path) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(judge), MPLBACKEND="Agg", TQDM_DISABLE="1",
               PYTHONDONTWRITEBYTECODE="1")   # grading writes nothing into the graded tree
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _parse_event(line):
    if line is None:
        return None
    try:
        event = json.loads(line)
    except ValueError:
        return None
    return event if isinstance(event, dict) else None


def _read_lines(stream, events: queue.Queue) -> None:
    for line in stream:
        events.put(line.decode("utf-8", errors="replace"))
    events.put(None)


class _Run:
    """One judge process and its event stream."""

    def __init__(self, judge: Path, worker_tree: Path, problems, skip, **how):
        cmd = [sys.executable, str(RUNNER), *_judge_words(judge, worker_tree, problems, skip, **how)]
        self.stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(cmd, cwd=judge, env=_judge_env(judge), stdout=subprocess.PIPE,
                                     stderr=self.stderr, stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=sandbox.die_with_parent)
        self.events: queue.Queue = queue.Queue()
        threading.Thread(target=_read_lines, args=(self.proc.stdout, self.events), daemon=True).start()
        _ACTIVE.add(self)

    def next(self, timeout: float):
        """The next event, None at the end, or "timeout"."""
        try:
            line = self.events.get(timeout=max(timeout, 0.0))
        except queue.Empty:
            return "timeout"
        return _parse_event(line)

    def kill(self):
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait()
        _ACTIVE.discard(self)

    def crash_line(self) -> str:
        self.proc.wait()
        return _crash_line(self.proc.returncode, self.stderr, 0)


def _crash_line(code, stderr, offset: int) -> str:
    stderr.seek(offset)
    lines = [ln.strip() for ln in stderr.read().decode("utf-8", errors="replace").splitlines() if ln.strip()]
    fatal = [ln for ln in lines if ln.startswith("Fatal Python error")]
    detail = fatal[0] if fatal else (lines[-1] if lines else "")
    return f"the judge crashed (exit status {code}){': ' + detail if detail else ''}"


class JudgeServer:
    """A judge that loads its checks once and forks a fresh child per submission (``runner.py
    --serve``): one per job of a class. The server never runs a student's code, and each child
    (with its worker) is a copy of the server as it was before any submission, so nothing one
    submission does reaches the next. Started on the first submission; a server that dies is
    started again for the next."""

    def __init__(self, judge: Path, *, zygote: bool = False):
        self.judge = Path(judge).resolve()
        self.proc: subprocess.Popen | None = None
        self.events: queue.Queue = queue.Queue()
        self.folder: Path | None = None   # with a zygote: the job folder the submissions' trees are made in
        if zygote:
            self.folder = Path(tempfile.mkdtemp(prefix="hw2-job-"))
            os.chmod(self.folder, 0o755)

    def _start(self) -> None:
        self.stderr = tempfile.TemporaryFile()
        zygote = ["--zygote-dir", str(self.folder), "--hide", json.dumps([str(h) for h in hidden_folders(self.judge)])]
        self.proc = subprocess.Popen([sys.executable, str(RUNNER), "--judge", str(self.judge), "--serve",
                                      *(zygote if self.folder else [])],
                                     cwd=self.judge, env=_judge_env(self.judge), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.stderr, start_new_session=True,
                                     preexec_fn=sandbox.die_with_parent)
        self.events = queue.Queue()
        threading.Thread(target=_read_lines, args=(self.proc.stdout, self.events), daemon=True).start()

    def run(self, judge: Path, worker_tree: Path, problems, skip, **how) -> _ServedRun:
        """Judge one submission in a forked child: a run with :class:`_Run`'s interface."""
        if Path(judge).resolve() != self.judge:
            raise ValueError(f"this judge server judges with {self.judge}, not {judge}")
        line = json.dumps(_judge_words(self.judge, worker_tree, problems, skip, **how)) + "\n"
        for _ in range(2):   # a server that died since the last submission is started again
            if self.proc is None or self.proc.poll() is not None:
                self.stop()
                self._start()
            try:
                self.proc.stdin.write(line.encode("utf-8"))
                self.proc.stdin.flush()
                break
            except (BrokenPipeError, OSError):
                self.stop()
        return _ServedRun(self)

    def stop(self) -> None:
        if self.proc is None:
            return
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait()
        self.proc = None

    def close(self) -> None:
        """Stop the server (its zygote dies with it) and remove its job folder."""
        self.stop()
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)


class _ServedRun:
    """One submission judged by a :class:`JudgeServer`'s child: its events, up to the child's exit."""

    KILL_WAIT = 30.0   # s: a killed child's exit is reported by then, or the server is stopped too

    def __init__(self, server: JudgeServer):
        self.server, self.pid, self.returncode, self.ended, self.loaded = server, None, None, False, None
        self.exited: dict | None = None   # the server's exit event
        self.proc = server.proc
        self.offset = os.fstat(server.stderr.fileno()).st_size
        _ACTIVE.add(self)

    def next(self, timeout: float):
        """The next event, None at the end, or "timeout"."""
        deadline = time.monotonic() + max(timeout, 0.0)
        while not self.ended:
            try:
                line = self.server.events.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                return "timeout"
            event = _parse_event(line)
            kind = event.get("event") if event else None
            if line is None or kind == "exit":
                self.ended, self.exited = True, event
                self.returncode = event.get("status") if event else self.proc.poll()
                if line is None:
                    self.server.stop()
                return None
            if kind == "child":
                self.pid = event.get("pid")
            elif kind == "ready":   # the server's load, counted once: to the run that waited for it
                self.loaded = event
            else:
                return event
        return None

    def kill(self):
        if not self.ended and _CANCELLED.is_set():   # Ctrl-C: the server goes too, without waiting
            self.server.stop()
            self.ended = True
        if not self.ended:
            if isinstance(self.pid, int) and self.pid > 1:
                try:
                    os.killpg(self.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            else:
                self.server.stop()
            wait_until = time.monotonic() + self.KILL_WAIT
            while not self.ended and time.monotonic() < wait_until:
                self.next(wait_until - time.monotonic())
            if not self.ended:
                self.server.stop()
                self.ended = True
        _ACTIVE.discard(self)

    def crash_line(self) -> str:
        return _crash_line(self.returncode, self.server.stderr, self.offset)


def registered_parts(tree: Path, *, hidden: bool = False) -> tuple[list[str], list[dict]]:
    """The parts with checks registered in ``tree`` and the check modules' import errors."""
    tree = Path(tree).resolve()
    run = _Run(tree, tree, None, (), hidden=hidden, sandboxed=False, list_only=True)
    event = run.next(IMPORT_TIMEOUT)
    if not isinstance(event, dict):
        crash = run.crash_line() if event is None else f"timed out after {IMPORT_TIMEOUT:.0f} s"
        run.kill()
        return [], [{"module": "(runner)", "error": crash}]
    run.kill()
    return [p["part"] for p in event["parts"]], event["errors"]


def _over_budget(done: dict, limits: dict, budget: float) -> dict:
    for part in limits:
        done.setdefault(part, Result(part, "wrong", f"not run: the submission's time budget of {budget:.0f} s was "
                                                    "spent on earlier parts"))
    return done


class _Progress:
    """What the judges of one run have reported: the parts' time limits, the check modules' import
    errors, the part under way and whether the last judge finished."""

    def __init__(self):
        self.limits: dict[str, float] = {}
        self.errors: list[dict] = []
        self.current: str | None = None
        self.finished = False
        self.deadline = time.monotonic() + IMPORT_TIMEOUT

    def apply(self, event: dict, done: dict, timings: dict | None) -> None:
        kind = event.get("event")
        if kind == "parts":
            self.limits = {p["part"]: float(p["timeout"]) for p in event["parts"]}
            self.errors = event["errors"]
        elif kind == "start":
            self.current = event["part"]
            self.deadline = time.monotonic() + self.limits[self.current] + JUDGE_MARGIN
        elif kind == "result":
            done[event["part"]] = Result(event["part"], event["status"], event["hint"], event["verified"],
                                         float(event.get("seconds", 0.0)))
            self.current, self.deadline = None, time.monotonic() + IMPORT_TIMEOUT
        elif kind == "done":
            self.finished = True
            _add_timings(timings, event)


def _run_timings(run, timings: dict | None) -> None:
    if getattr(run, "loaded", None):
        _add_timings(timings, {"server_load_cpu": run.loaded.get("load_cpu", 0.0)})
    if getattr(run, "exited", None):
        _add_timings(timings, {"worker_cpu": run.exited.get("worker_cpu", 0.0)})


def _follow(run, done: dict, progress: _Progress, spent_by: float | None, timings: dict | None) -> str:
    """Follow one judge until it ends: "over" (the budget ran out between parts), "stop" (the run
    cannot go on: the import timed out or the judge crashed before its first part) or "ended"."""
    while True:
        deadline = progress.deadline
        event = run.next(min(deadline, spent_by or deadline) - time.monotonic())
        if event == "timeout" and spent_by is not None and time.monotonic() > spent_by and progress.current is None:
            return "over"
        if event == "timeout":
            run.kill()
            if progress.current is None:
                progress.errors.append({"module": "(import)", "error": f"timed out after {IMPORT_TIMEOUT:.0f} s"})
                return "stop"
            done[progress.current] = Result(progress.current, "wrong", f"timed out after "
                                            f"{progress.limits[progress.current]:.0f} s (the time limit of this part)")
            return "ended"
        if event is None:
            crash = run.crash_line()
            if progress.current is not None:
                done[progress.current] = Result(progress.current, "wrong", crash)
            elif not progress.finished:
                progress.errors.append({"module": "(runner)", "error": crash})
                return "stop"
            return "ended"
        progress.apply(event, done, timings)


def run_checks(judge: Path, worker_tree: Path, problems=None, *, hidden: bool = False, sandboxed: bool = False,
               hide=(), timeout: float | None = None, budget: float | None = None,
               server: JudgeServer | None = None, timings: dict | None = None):
    """Results of the registered code parts and the check modules' import errors. With ``budget``
    (seconds for the whole run), the parts not reached by then are wrong. With ``server``, its
    forked children judge instead of a judge process started for this run. ``timings`` (a dict),
    when given, gets where the time went: the ``done`` events' figures, summed over the judges
    run (:func:`hw2lib.handout.runner.judge_submission`), and ``server_load_cpu`` when this run
    waited for a server to load its checks."""
    done: dict[str, Result] = {}
    progress = _Progress()
    spent_by = None if budget is None else time.monotonic() + budget
    while True:
        if _CANCELLED.is_set():
            raise KeyboardInterrupt
        if spent_by is not None and time.monotonic() > spent_by:
            return _over_budget(done, progress.limits, budget), progress.errors, progress.limits
        start = server.run if server is not None else _Run
        run = start(judge, worker_tree, problems, done, hidden=hidden, sandboxed=sandboxed, hide=hide,
                    timeout=timeout)
        before = len(done)
        progress.current, progress.finished = None, False
        progress.deadline = time.monotonic() + IMPORT_TIMEOUT
        try:
            how = _follow(run, done, progress, spent_by, timings)
        finally:
            run.kill()
            _run_timings(run, timings)
        if how == "stop":
            return done, progress.errors, progress.limits
        if how == "over":
            continue   # the budget check above marks the parts not reached
        if progress.finished or len(done) == before or all(p in done for p in progress.limits):
            return done, progress.errors, progress.limits


TIMINGS = ("judge_cpu", "load_cpu", "worker_cpu", "worker_ready", "worker_starts", "worker_forked",
           "server_load_cpu")


def _add_timings(timings: dict | None, event: dict) -> None:
    if timings is None:
        return
    for key in TIMINGS:
        value = event.get(key)
        if isinstance(value, int | float) and not isinstance(value, bool):
            timings[key] = timings.get(key, 0) + value


CHECK_DECORATOR = re.compile(r"""^@check\(\s*(["'])(?P<part>.+?)\1(?P<rest>.*)$""", re.M)


def _declared_parts(root: Path, module: str, *, hidden: bool) -> list[str]:
    """Parts a check module registers, read from its source (for a module that does not import)."""
    path = Path(root, *module.split(".")).with_suffix(".py")
    if not path.is_file():
        return []
    found = CHECK_DECORATOR.finditer(path.read_text(encoding="utf-8", errors="replace"))
    return list(dict.fromkeys(m.group("part") for m in found if hidden or "hidden=True" not in m.group("rest")))


def _merge(results: dict, errors: list[dict], judge: Path, tree: Path, problems, *, hidden: bool) -> None:
    """Parts whose checks did not load, and code parts with no check at all, as "wrong"."""
    broken = (f"{errors[0]['module']}: {errors[0]['error']}" + (f"; {len(errors) - 1} more" if len(errors) > 1 else "")
              if errors else "")
    for error in errors:
        for part in _declared_parts(judge, error["module"], hidden=hidden):
            if part not in results and (not problems or part.split(" ")[0] in problems):
                results[part] = Result(part, "wrong", f"its checks did not load ({error['module']}: {error['error']})")
    covered = set(results) | {markers.label_of(p) for p in results}
    for name in code_parts(tree):
        if name in covered or (problems and name.split(" ")[0] not in problems):
            continue
        hint = (f"its checks did not load ({broken})" if broken else
                "no check is registered for this part (instructor: add one to the problem's checks.py)")
        results[name] = Result(name, "wrong", hint)


def grade(tree: Path, problems=None, *, instructor: Path | None = None, timeout: float | None = None) -> list[Result]:
    """Every part of ``tree`` (of ``problems``, default all), in handout order: the tree's own
    (visible) checks judge, its student functions run in an unsandboxed worker. With ``instructor``
    the tree is graded as a submission (:func:`grade_submission`)."""
    if instructor is not None:
        return grade_submission(tree, problems, instructor=instructor, timeout=timeout).parts
    tree = Path(tree).resolve()
    problems = list(problems or [])
    done, errors, _ = run_checks(tree, tree, problems, timeout=timeout)
    results = dict(done)
    _merge(results, errors, tree, tree, problems, hidden=False)
    stubs = stub_parts(tree_texts(tree))
    _own_stubs_not_yet(results, stubs)
    _blocked_by_stubs(results, stubs)
    for part, result in written_parts(tree).items():
        if not problems or part.split(" ")[0] in problems:
            results[part] = result
    return [results[p] for p in sorted(results, key=part_key)]


def self_check_notes(tree: Path) -> list[str]:
    """Edits outside the solution regions of a student tree, one line each, found against the
    handout's student version that `hw2 handout` wrote beside it (none without that record)."""
    from hw2lib.handout import build
    from hw2lib.handout import submission as S

    try:
        record = json.loads((Path(tree) / build.MANIFEST).read_text(encoding="utf-8"))
        files = dict(record["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return []
    notes = []
    for name, student in sorted(files.items()):
        try:
            mine = (Path(tree) / name).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            notes.append(f"{name}: missing or unreadable; its parts cannot be graded")
            continue
        lines = str(student).splitlines(keepends=True)
        parts = list(S.marked_regions(lines))
        spliced = S.splice_lines(lines, mine.splitlines(keepends=True), parts, report_outside=True)
        notes += [f"{name} line {n}: an edit outside the solution regions is not graded" for n in spliced.outside]
        notes += [f"{name}: no region [{p}] found (keep its BEGIN / END SOLUTION lines)"
                  for p in parts if p not in spliced.supplied]
    return notes


class GradeError(Exception):
    """`hw2 grade` cannot grade at all (one line)."""


@dataclass
class Graded:
    """One graded submission: its id, its parts in handout order, and what was ignored."""

    id: str
    parts: list[Result]
    notes: list[str] = field(default_factory=list)
    max_points: dict[str, float] = field(default_factory=dict)
    written: set[str] = field(default_factory=set)
    grader: str = ""
    handout: str = ""
    error: str = ""
    answers: dict[str, str] = field(default_factory=dict)   # written parts' answers, for feedback
    timings: dict[str, float] = field(default_factory=dict)   # where the time went (run_checks)

    def as_json(self, marks=None) -> dict:
        from hw2lib.handout import points

        out = {"id": self.id, "grader": self.grader, "handout": self.handout,
               "parts": [asdict(r) for r in self.parts], "notes": list(self.notes)}
        if self.error:
            out["error"] = self.error
        return points.score(out, self.max_points, self.written, marks)


@dataclass
class Base:
    """The handout's student version of an instructor tree, built once per grading run."""

    root: Path
    regions: list
    texts: dict[str, str]           # student files and notebooks: their student-version text
    files: list[str]
    version: str = ""               # the handout's version (its manifest's hash)

    @property
    def wanted(self) -> set[str]:
        """The files read of a submission: code and notebooks (data files are never taken)."""
        return {f for f in self.files if f.endswith((".py", ".ipynb"))}


_BASES: dict[Path, Base] = {}


def student_base(instructor: Path) -> Base:
    """The student version of ``instructor`` (cached for this process, in a temporary folder)."""
    from hw2lib.handout import build

    instructor = Path(instructor).resolve()
    if instructor not in _BASES:
        folder = Path(tempfile.mkdtemp(prefix="hw2-base-"))
        atexit.register(shutil.rmtree, folder, True)
        handout = build.build(instructor, folder / "tree")
        names = sorted({r.path for r in handout.regions if r.kind != "hidden"})
        texts = {n: (folder / "tree" / n).read_text(encoding="utf-8") for n in names}
        version = json.loads((folder / "tree" / build.MANIFEST).read_text(encoding="utf-8"))["version"]
        _BASES[instructor] = Base(folder / "tree", handout.regions, texts, handout.files, version)
    return _BASES[instructor]


def _link_tree(src: Path, dst: Path) -> None:
    """A copy of ``src`` at ``dst`` made of hard links (read-only to the worker either way)."""
    for path in src.rglob("*"):
        target = dst / path.relative_to(src)
        if path.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(path, target)
        except OSError:
            shutil.copyfile(path, target)


def splice_submission(base: Base, taken, out: Path) -> tuple[set[str], dict[str, str]]:
    """Write the spliced tree of ``taken`` into ``out``; return (parts supplied, part -> file) and add
    the notes about what is ignored to ``taken``."""
    from hw2lib.handout import submission as S

    _link_tree(base.root, out)
    supplied: set[str] = set()
    where: dict[str, str] = {}
    by_file: dict[str, list] = {}
    for r in base.regions:
        if r.kind in ("solution", "answer"):
            by_file.setdefault(r.path, []).append(r)
            where.setdefault(r.part, r.path)
    for name, regions in by_file.items():
        student = base.texts[name]
        sub = taken.files.get(name)
        if name.endswith(".ipynb"):
            spliced = S.splice_notebook(student, sub, regions)
        else:
            spliced = S.splice_lines(student.splitlines(keepends=True), None if sub is None else
                                     sub.splitlines(keepends=True),
                                     [r.part for r in regions if r.kind == "solution"], report_outside=True)
            for line in spliced.outside:
                taken.note(f"{name} line {line}: an edit outside the solution regions is not graded")
        supplied |= spliced.supplied
        target = out / name
        target.unlink()
        target.write_text(spliced.text, encoding="utf-8")
    for name, text in taken.files.items():
        if name in by_file:
            continue
        ours = base.root / name
        try:
            same = ours.read_text(encoding="utf-8") == text
        except (OSError, UnicodeDecodeError):
            same = False
        if not same:
            taken.note(f"{name}: not a student file; the handout's version is graded")
    return supplied, where


def _written(base: Base, taken) -> dict[str, Result]:
    from hw2lib.handout import submission as S

    found: dict[str, Result] = {}
    for r in base.regions:
        if r.kind != "answer":
            continue
        boxes = S.answers(taken.files.get(r.path))
        name = Path(r.path).name
        if boxes is None or r.part not in boxes:
            hint = f"{name} is not in the submission" if r.path not in taken.files else \
                f"no answer box for this part in {name}" if boxes is not None else f"{name} does not read as a notebook"
            found[r.part] = Result(r.part, "missing", hint)
        elif boxes[r.part]:
            found[r.part] = Result(r.part, "to mark", verified=f"answered in {name}")
        else:
            found[r.part] = Result(r.part, "not yet", f"write your answer in the box in {name}")
    return found


def hidden_folders(instructor: Path) -> list[Path]:
    """Folders of the instructor's code inside what the sandbox binds (an installed hw2lib)."""
    roots = [Path(sys.prefix).resolve(), Path(sys.base_prefix).resolve()]
    lib = (Path(instructor) / "hw2lib").resolve()
    return [lib] if any(lib.is_relative_to(r) for r in roots) else []


def grade_submission(path: Path, problems=None, *, instructor: Path = INSTRUCTOR_ROOT,
                     timeout: float | None = None, server: JudgeServer | None = None) -> Graded:
    """Grade one submission (a zip or a folder) with ``instructor``'s checks, hidden tests included:
    its regions spliced into the student version, its functions run in the sandboxed worker. With
    ``server`` (a :class:`JudgeServer` of ``instructor``), its child judges."""
    from hw2lib.handout import sandbox
    from hw2lib.handout import submission as S

    why = sandbox.unavailable()
    if why:
        raise GradeError(f"hw2 grade --hidden refuses to run student code unsandboxed: {why}")
    instructor = Path(instructor).resolve()
    real = Path(os.path.realpath(path))
    if real == instructor or real.is_relative_to(instructor) or instructor.is_relative_to(real):
        raise GradeError(f"{path}: is (or holds, or is inside) the instructor's tree {instructor}; grade a copy")
    problems = list(problems or [])
    base = student_base(instructor)
    try:
        taken = S.read(Path(path), base.wanted)
    except S.SubmissionError as err:
        raise GradeError(str(err)) from None
    timings: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="hw2-sub-", dir=server.folder if server is not None else None) as tmp:
        tree = Path(tmp) / "tree"
        supplied, where = splice_submission(base, taken, tree)
        spliced_texts = {name: (tree / name).read_text(encoding="utf-8") for name in base.texts}
        os.chmod(tmp, 0o755)
        done, errors, _ = run_checks(instructor, tree, problems, hidden=True, sandboxed=True,
                                     hide=hidden_folders(instructor), timeout=timeout, budget=SUBMISSION_SECONDS,
                                     server=server, timings=timings)
        results = dict(done)
        _merge(results, errors, instructor, tree, problems, hidden=True)
    stubs = stub_parts(spliced_texts)
    _own_stubs_not_yet(results, stubs)
    _blocked_by_stubs(results, stubs)
    for part in list(results):
        if part in where and part not in supplied and where[part] != "":
            results[part] = Result(part, "missing", f"the submission has no region [{part}] in {where[part]}")
    for part, result in _written(base, taken).items():
        results[part] = result
    results = {p: r for p, r in results.items() if not problems or p.split(" ")[0] in problems}
    every = [r.part for r in base.regions if r.kind in ("solution", "answer")]
    answers = {}
    for name in sorted({r.path for r in base.regions if r.kind == "answer"}):
        for part, text in (S.answers(taken.files.get(name)) or {}).items():
            if text and (not problems or part.split(" ")[0] in problems):
                answers[part] = text
    return Graded(taken.id, [results[p] for p in sorted(results, key=part_key)], taken.notes,
                  points.max_points(list(dict.fromkeys(every))), {r.part for r in base.regions if r.kind == "answer"},
                  grader_version(instructor), base.version, answers=answers, timings=timings)


def class_submissions(folder: Path) -> list[Path]:
    """The submissions of a class folder: every ``*.zip`` and every folder in it, by name."""
    entries = sorted(Path(folder).iterdir(), key=lambda p: p.name)
    return [p for p in entries if (p.is_file() and p.suffix.lower() == ".zip") or (p.is_dir() and not p.is_symlink()
                                                                                  and not p.name.startswith("."))]


def grade_many(paths: list[Path], problems=None, *, jobs: int = 1, timeout: float | None = None,
               progress: bool = False, instructor: Path = INSTRUCTOR_ROOT, serve: bool = True,
               zygote: bool = True) -> list[Graded]:
    """Grade submissions ``jobs`` at a time (each its own judge and sandboxed worker: with ``serve``
    the judge is a child forked by one :class:`JudgeServer` per job, which loads the checks once,
    and with ``zygote`` as well the worker is forked by the server's pre-warmed zygote); one that
    cannot be read is a :class:`Graded` with ``error`` and no parts, and never stops the others."""
    from hw2lib.handout import submission as S

    student_base(instructor)   # built once, before the threads
    servers: queue.Queue = queue.Queue()
    for _ in range(max(jobs, 1) if serve else 0):
        servers.put(JudgeServer(Path(instructor).resolve(), zygote=zygote))

    def one(path: Path) -> Graded:
        server = servers.get() if serve else None
        try:
            return grade_submission(path, problems, timeout=timeout, instructor=instructor, server=server)
        except GradeError as err:
            return Graded(S.submission_id(path), [], error=str(err))
        finally:
            if server is not None:
                servers.put(server)

    try:
        return _in_parallel(one, paths, jobs, progress)
    finally:
        while not servers.empty():
            servers.get().close()


def _in_parallel(one, paths: list[Path], jobs: int, progress: bool) -> list[Graded]:
    from concurrent.futures import ThreadPoolExecutor

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(paths), desc="grading", unit="submission", file=sys.stderr)
    if jobs <= 1:
        out = []
        for p in paths:
            out.append(one(p))
            if bar is not None:
                bar.update()
        return out
    pool = ThreadPoolExecutor(max_workers=jobs)
    try:
        futures = [pool.submit(one, p) for p in paths]
        for f in futures:
            f.result()
            if bar is not None:
                bar.update()
        return [f.result() for f in futures]
    except BaseException:   # Ctrl-C or SIGTERM: stop every judge, start no other
        _CANCELLED.set()
        for run in list(_ACTIVE):
            run.kill()
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
        if bar is not None:
            bar.close()


def write_csv(rows: list[dict], path: Path) -> None:
    """The gradebook: one row per submission (id, each part's points, score, max_score, written and
    total), written atomically."""
    import csv
    import io

    parts = list(dict.fromkeys(p["part"] for r in rows for p in r.get("parts", [])))
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["id", *parts, "score", "max_score", "written_max", "total", "error"])
    for r in rows:
        got = {p["part"]: p["points"] for p in r.get("parts", [])}
        writer.writerow([r["id"], *[got.get(p, "") for p in parts], r.get("score", ""), r.get("max_score", ""),
                         r.get("written_max", ""), r.get("total", ""), r.get("error", "")])
    _atomic_write(Path(path), buf.getvalue())


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def feedback_markdown(result: dict, answers: dict[str, str] | None = None) -> str:
    """One submission's feedback: the table with points and hints, the notes, and its written
    answers quoted for a TA to mark."""
    lines = [f"# Submission {result['id']}", ""]
    if result.get("error"):
        return "\n".join(lines + [f"Could not be graded: {result['error']}", ""])
    lines += [f"Score {result['score']} / {result['max_score']} (code parts); written parts "
              f"{result['written_max']} points, marked by hand. Grader {result['grader']}, handout "
              f"{result['handout']}.", "", "| part | status | points | hint |", "|---|---|---|---|"]
    for p in result["parts"]:
        hint = (p["hint"] or p["verified"]).replace("|", "\\|")
        lines.append(f"| {p['part']} | {p['status']} | {p['points']} / {p['max_points']} | {hint} |")
    if result.get("notes"):
        lines += ["", "Not graded:", ""] + [f"- {n}" for n in result["notes"]]
    if answers:
        lines += ["", "## Written answers", ""]
        for part, text in answers.items():
            lines += [f"### {part}", ""] + [f"> {ln}" if ln.strip() else ">" for ln in text.splitlines()] + [""]
    return "\n".join(lines) + "\n"


def grader_version(root: Path) -> str:
    """The grader's version: the git commit of its tree (with "+changes" when the tree differs), in
    an autograder bundle the commit it was made from, else the installed package's version."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True, text=True,
                              timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
        if head.returncode == 0:
            return head.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        return str(json.loads((Path(root) / "hw2-bundle.json").read_text(encoding="utf-8"))["commit"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    try:
        from importlib.metadata import version

        return f"hw2lib {version('hw2lib')}"
    except Exception:  # noqa: BLE001 - no metadata: say so
        return "unknown"


def table(results: list[Result]) -> str:
    """The grade as a table: part, status, and the hint (what was verified, for solved parts)."""
    width = max([len(r.part) for r in results] + [4])
    scored = any(r.max_points is not None for r in results)
    pts = (lambda r: f"{r.points:>6.2f} / {r.max_points:<6.2f}  ") if scored else (lambda r: "")  # noqa: E731
    head = f"{'points':^17}  " if scored else ""
    rows = [f"{'part':<{width}}  {'status':<8}  {head}hint", f"{'-' * width}  {'-' * 8}  {'-' * len(head)}{'-' * 4}"]
    for r in results:
        note = r.hint if r.status not in ("solved", "to mark") else r.verified
        rows.append(f"{r.part:<{width}}  {r.status:<8}  {pts(r)}{note}".rstrip())
    counts = {s: sum(r.status == s for r in results) for s in STATUSES}
    rows.append(", ".join(f"{n} {s}" for s, n in counts.items() if n or s in ("solved", "not yet", "wrong"))
                + f" (of {len(results)} parts)")
    return "\n".join(rows)


def as_json(results: list[Result]) -> dict:
    return {"parts": [asdict(r) for r in results]}

