"""The judge: runs the checks and reports each part on stdout as one JSON line.

`hw2 grade` starts this file as a script. The judge imports the ``hw2lib`` of ``--judge ROOT`` --
the instructor's tree for `hw2 grade --hidden` (its checks, hidden tests included), the student's
own tree for the self-check -- and never runs a student's code itself: every student function is
replaced by a proxy (:mod:`hw2lib.handout.remote`) that runs it in a worker process over
``--worker-tree`` (the spliced submission), sandboxed with ``--sandbox``. The checks build their
ground truth here and decide from the values the worker returns. One worker serves the whole
submission; a worker that fails a call is replaced before the next.

With ``--serve`` (a class: `hw2 grade --class`, one per job) the judge loads its checks once and
judges one submission per line of stdin, each in a child forked for it (:func:`serve`); with
``--zygote-dir`` as well, the workers are forked by a pre-warmed zygote in one sandbox per job
(:class:`hw2lib.handout.remote.Zygote`), reset after every submission.

Events: ``{"event": "parts", "parts": [{"part", "timeout"}], "errors": [{"module", "error"}]}``, then
per part ``{"event": "start", "part"}`` and ``{"event": "result", "part", "status", "hint",
"verified", "seconds"}``, then ``{"event": "done"}`` with where the time went (:func:`judge_submission`).
Anything the checks print goes to stderr.
"""

import argparse
import faulthandler
import importlib
import json
import os
import re
import signal
import sys
import time


def printable(text: str, limit: int = 600) -> str:
    """``text`` with every control character (terminal escapes, carriage returns) a space."""
    return "".join(c if c.isprintable() else " " for c in str(text))[:limit]


def first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else ""


def describe(err: BaseException) -> str:
    line = first_line(err)
    return f"{type(err).__name__}: {line}" if line else type(err).__name__


# A check module (and what it imports) that takes longer to import is an error (HW2_MODULE_IMPORT_SECONDS).
MODULE_IMPORT_SECONDS = float(os.environ.get("HW2_MODULE_IMPORT_SECONDS", "60"))


class ImportTimedOut(Exception):
    pass


def _alarm(signum, frame):
    raise ImportTimedOut(f"its import took more than {MODULE_IMPORT_SECONDS:.0f} s")


def import_all(names) -> list[dict]:
    """Import ``names``; the errors (module, first line). A module whose import hangs (a loop at a
    self-checked tree's module level) is stopped after :data:`MODULE_IMPORT_SECONDS` and the others
    go on."""
    errors = []
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for name in names:
            signal.setitimer(signal.ITIMER_REAL, MODULE_IMPORT_SECONDS)
            try:
                importlib.import_module(name)
            except BaseException as err:  # noqa: BLE001 - a broken module is a result, not a crash
                errors.append({"module": name, "error": describe(err)})
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        signal.signal(signal.SIGALRM, previous)
    return errors


CHECK_DECORATOR = re.compile(r"""^@check\(\s*["'](P[0-5]) """, re.M)


def problems_of(root: str, module: str) -> set[str]:
    """The problems a check module registers parts of, read from its source."""
    path = os.path.join(root, *module.split(".")) + ".py"
    try:
        with open(path, encoding="utf-8") as f:
            return set(CHECK_DECORATOR.findall(f.read()))
    except OSError:
        return set()


def load(root: str, problems: list[str]):
    """The registry module and the import errors of the check modules (module, first line): those
    that register parts of ``problems`` (all when empty)."""
    reg = importlib.import_module("hw2lib.handout.checks")
    return reg, import_all(wanted_modules(reg, root, problems))


STUB_LABEL = re.compile(r"^(P[0-5] \((?:[ivx]+|[a-z])\)): ")


def label_of(part: str) -> str:
    """``"P1 (ii)"`` of ``"P1 (ii) estimateHomography"``."""
    return " ".join(part.split(" ")[:2])


def run_part(reg, checks, worker=None, timeout: float | None = None, part: str = "") -> tuple[str, str, str]:
    """(status, hint, verified) of one part: its checks in order, the first failure decides; a stub
    of another part met on the way makes it "blocked" (hint "blocked by P3 (v) ...")."""
    from hw2lib.handout.remote import StudentError, WorkerFailed

    verified = []
    if worker is not None:
        worker.deadline = None if timeout is None else time.monotonic() + timeout
        worker.limit = timeout
    try:
        for c in checks:
            try:
                verified.append(str(c.func()))
            except NotImplementedError as err:
                line = first_line(err) or "not written yet"
                other = STUB_LABEL.match(line)
                if other and other.group(1) != label_of(part):   # the check needs another, unwritten part
                    return "blocked", f"blocked by {other.group(1)} (not written yet)", ""
                return "not yet", line, ""
            except reg.CheckFailed as err:
                return "wrong", first_line(err) or "the check failed", ""
            except WorkerFailed as err:
                return "wrong", first_line(err), ""
            except StudentError as err:
                return "wrong", first_line(err), ""
            except KeyboardInterrupt:
                raise
            except BaseException as err:  # noqa: BLE001 - a result the check could not use is "wrong"
                return "wrong", describe(err), ""
    finally:
        if worker is not None:
            worker.deadline = None
    return "solved", "", "; ".join(verified)


def parse_args(argv=None):
    parser = argparse.ArgumentParser()
    parser.add_argument("--judge", required=True, help="the tree whose checks judge")
    parser.add_argument("--worker-tree", help="the tree the student's functions run from")
    parser.add_argument("--hidden", action="store_true", help="run the hidden tests as well")
    parser.add_argument("--sandbox", action="store_true")
    parser.add_argument("--hide", default="[]", help="folders the sandbox covers (JSON list)")
    parser.add_argument("--problems", default="")
    parser.add_argument("--skip", default="[]")
    parser.add_argument("--timeout", type=float, default=None)
    parser.add_argument("--list", action="store_true", help="report the parts and stop")
    parser.add_argument("--serve", action="store_true", help="judge the submissions named on stdin, one a line")
    parser.add_argument("--zygote-dir", default="", help="with --serve: the job folder of a zygote's sandbox")
    args = parser.parse_args(argv)
    if not args.serve and not args.worker_tree:
        parser.error("--worker-tree is required")
    return args


def job_args(line: str):
    """The arguments of one job of ``--serve``: a JSON list of this script's command-line words."""
    words = json.loads(line)
    if not (isinstance(words, list) and all(isinstance(w, str) for w in words)):
        raise ValueError("a job is a JSON list of strings")
    return parse_args(words)


def open_protocol():
    """The events' stream (a copy of stdout); stdout itself then goes to stderr, so that what the
    checks print never mixes with the events."""
    proto = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    os.dup2(2, 1)
    return proto


def emitter(proto):
    def emit(**event):
        for key in ("hint", "verified"):   # what reaches a terminal or a gradebook: printable text only
            if key in event:
                event[key] = printable(event[key])
        proto.write(json.dumps(event) + "\n")
        proto.flush()

    return emit


def enter_judge_tree(judge: str) -> None:
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    sys.path.insert(0, os.path.abspath(judge))


def origin_errors(judge: str) -> list[dict]:
    import hw2lib

    origin = os.path.dirname(os.path.realpath(hw2lib.__file__))
    if os.path.dirname(origin) != os.path.realpath(judge):
        return [{"module": "hw2lib", "error": f"imported hw2lib from {origin}, not from the judge's tree"}]
    return []


def cpu_seconds() -> float:
    """This process's user and system CPU time (a forked child's counts from its fork)."""
    times = os.times()
    return times.user + times.system


def judge_submission(args, emit, reg, errors: list[dict], worker, targets: list[str],
                     load_cpu: float = 0.0) -> None:
    """Judge the submission of ``args`` (its checks loaded in ``reg``, its worker started): the
    proxies of ``targets`` (:func:`remote.student_targets` of the judge's tree) bound to ``worker``,
    then the parts' events. The last, ``done``, says where the time
    went: ``judge_cpu`` (this process, ``load_cpu`` of it loading the checks), ``worker_cpu``,
    ``worker_ready`` (seconds from each worker's start to its first frame read),
    ``worker_starts`` and ``worker_forked`` (those of a zygote)."""
    from hw2lib.handout import remote

    errors = list(errors)
    try:   # a student module not imported yet gets its proxies when it is (no solution runs here)
        remote.install_lazily(remote.Remote(worker), targets + list(reg.REMOTE_LIBRARY))
    except BaseException as err:  # noqa: BLE001
        errors.append({"module": "(proxies)", "error": describe(err)})
    problems = [p for p in args.problems.split(",") if p]
    parts = {part: [c for c in checks if args.hidden or not c.hidden] for part, checks in reg.REGISTRY.items()
             if not problems or part.split(" ")[0] in problems}
    parts = {part: checks for part, checks in parts.items() if checks}
    limits = {p: args.timeout or sum(c.timeout for c in cs) for p, cs in parts.items()}
    emit(event="parts", parts=[{"part": p, "timeout": limits[p]} for p in parts], errors=errors)
    if args.list:
        worker.stop()
        return
    skip = set(json.loads(args.skip))
    try:
        for part, checks in parts.items():   # one warm worker for the whole submission, replaced after a failure
            if part in skip:
                continue
            emit(event="start", part=part)
            started = time.monotonic()
            status, hint, verified = run_part(reg, checks, worker, limits[part], part)
            worker.prune()
            emit(event="result", part=part, status=status, hint=hint, verified=verified,
                 seconds=round(time.monotonic() - started, 3))
    finally:
        worker.stop()
    emit(event="done", judge_cpu=round(cpu_seconds(), 3), load_cpu=round(load_cpu, 3),
         worker_cpu=round(worker.cpu_seconds, 3), worker_ready=round(worker.ready_seconds, 3),
         worker_starts=worker.starts, worker_forked=worker.forked)


def new_worker(args, targets: list[str], zygote=None):
    """The worker of ``args``' tree, started (unless ``--list``) with the modules of ``targets`` to import."""
    from hw2lib.handout import remote

    worker = remote.Worker(args.worker_tree, sandboxed=args.sandbox, hide=json.loads(args.hide), zygote=zygote)
    if not args.list:
        worker.preload = sorted({t.partition(":")[0] for t in targets})
        worker.start()   # the worker imports the student's modules while the judge goes on
    return worker


def main() -> None:
    args = parse_args()
    enter_judge_tree(args.judge)
    proto = open_protocol()
    faulthandler.enable()
    if args.serve:
        serve(args.judge, proto, args.zygote_dir, json.loads(args.hide))
        return
    from hw2lib.handout import remote

    targets = remote.student_targets(args.judge)
    worker = new_worker(args, targets)
    problems = [p for p in args.problems.split(",") if p]
    before = cpu_seconds()
    reg, errors = load(args.judge, problems)
    judge_submission(args, emitter(proto), reg, errors + origin_errors(args.judge), worker, targets,
                     load_cpu=cpu_seconds() - before)


def wanted_modules(reg, root: str, problems: list[str]) -> list[str]:
    """The check modules that register parts of ``problems`` (all when empty)."""
    return [m for m in reg.CHECK_MODULES if not problems or problems_of(root, m) & set(problems)
            or not problems_of(root, m)]


def serve(judge: str, proto, zygote_dir: str = "", hide: list[str] = ()) -> None:
    """``--serve``: load every check module once, then judge one submission per line of stdin (its
    arguments, :func:`job_args`) in a child forked for it, so that nothing one submission does in
    the judge reaches the next. The child's first event is ``{"event": "child", "pid"}`` (it leads
    its own process group); after it ends, ``{"event": "exit", "status", "worker_cpu"}`` (the
    child's exit status, negative for a signal; the CPU time of what the zygote's reset after it
    killed). Nothing of the student's runs here: the children hold the
    workers. With ``zygote_dir``, sandboxed workers are forked by a :class:`remote.Zygote` over
    that folder (the submissions' trees are in it), started here and reset after every
    submission; one that does not answer is started again before the next."""
    from hw2lib.handout import remote

    emit = emitter(proto)
    started = time.monotonic()
    zygote = remote.Zygote(zygote_dir, hide=list(hide)) if zygote_dir else None
    if zygote is not None:
        zygote.start()   # its imports while the checks load
    reg, errors = load(judge, [])
    errors += origin_errors(judge)
    targets = remote.student_targets(judge)   # of the judge's own tree, the same for every submission
    if zygote is not None:
        zygote.wait_ready()
    emit(event="ready", load_cpu=round(cpu_seconds(), 3), load_seconds=round(time.monotonic() - started, 3))
    for line in sys.stdin:
        try:
            args = job_args(line)
            if os.path.realpath(args.judge) != os.path.realpath(judge) or args.serve or not args.worker_tree:
                raise ValueError("a job names another judge's tree, or no worker tree")
        except (ValueError, SystemExit) as err:
            emit(event="exit", status=2, error=describe(err))
            continue
        if zygote is not None and zygote.request("ping") is None:
            zygote.stop()
            zygote.start()
            zygote.wait_ready()
        pid = os.fork()
        if pid == 0:
            os._exit(_child(args, proto, reg, errors, targets, zygote))
        _, code = os.waitpid(pid, 0)
        reset = zygote.request("reset") if zygote is not None else None   # whatever the child left in the sandbox
        emit(event="exit", status=os.waitstatus_to_exitcode(code), worker_cpu=(reset or {}).get("cpu", 0.0))


def _child(args, proto, reg, errors: list[dict], targets: list[str], zygote=None) -> int:
    """One forked judge: its own process group, no stdin, killed when the server dies; 0 once its
    events are all written."""
    try:
        from hw2lib.handout import sandbox

        server = os.getppid()
        os.setsid()
        sandbox.die_with_parent()
        if os.getppid() != server:   # the server died before that
            return 1
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        emit = emitter(proto)
        emit(event="child", pid=os.getpid())
        problems = [p for p in args.problems.split(",") if p]
        modules = set(wanted_modules(reg, args.judge, problems))
        worker = new_worker(args, targets, zygote)
        judge_submission(args, emit, reg, [e for e in errors if e["module"] not in reg.CHECK_MODULES
                                           or e["module"] in modules], worker, targets)
        proto.flush()
        sys.stderr.flush()
        return 0
    except BaseException:  # noqa: BLE001 - the parent reports the exit status
        import traceback

        traceback.print_exc()
        sys.stderr.flush()
        return 1


if __name__ == "__main__":
    main()
