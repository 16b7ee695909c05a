"""Run a tree's checks in this process and report each part on stdout as one JSON line.

`hw2 grade` starts this file as a script (``python runner.py --tree DIR ...``) so that the tree's own
``hw2lib`` is imported, whichever ``hw2`` started it; nothing from hw2lib is imported before the
tree is first on ``sys.path``. With ``--instructor ROOT`` the registry and the check modules are
the instructor's files (hidden tests included), executed over the tree's ``hw2lib``.

Events: ``{"event": "parts", "parts": [{"part", "timeout"}], "errors": [{"module", "error"}]}``, then
per part ``{"event": "start", "part"}`` and ``{"event": "result", "part", "status", "hint",
"verified"}``, then ``{"event": "done"}``. Anything the checks print goes to stderr.
"""

import argparse
import faulthandler
import importlib
import importlib.util
import json
import os
import sys


def first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else ""


def describe(err: BaseException) -> str:
    line = first_line(err)
    return f"{type(err).__name__}: {line}" if line else type(err).__name__


def _load_file(name: str, path: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    parent, _, leaf = name.rpartition(".")
    if parent in sys.modules:
        setattr(sys.modules[parent], leaf, module)
    return module


def load(instructor: str | None):
    """The registry module and the import errors of the check modules (module, first line)."""
    errors = []
    if instructor is None:
        reg = importlib.import_module("hw2lib.handout.checks")
        for name in reg.CHECK_MODULES:
            try:
                importlib.import_module(name)
            except BaseException as err:  # noqa: BLE001 - a student's broken file is a result, not a crash
                errors.append({"module": name, "error": describe(err)})
        return reg, errors
    importlib.import_module("hw2lib")
    reg = _load_file("hw2lib.handout.checks", os.path.join(instructor, "hw2lib", "handout", "checks.py"))
    importlib.import_module("hw2lib.handout")
    loaded = []
    for name in reg.CHECK_MODULES:
        try:
            importlib.import_module(name.rpartition(".")[0])
            loaded.append(name)
        except BaseException as err:  # noqa: BLE001
            errors.append({"module": name, "error": describe(err)})
    reg.REGISTRY.clear()   # a student package that imported its own checks registered them: ours only
    for name in loaded:
        try:
            _load_file(name, os.path.join(instructor, *name.split(".")) + ".py")
        except BaseException as err:  # noqa: BLE001
            errors.append({"module": name, "error": describe(err)})
    return reg, errors


def run_part(reg, checks) -> tuple[str, str, str]:
    """(status, hint, verified) of one part: its checks in order, the first failure decides."""
    verified = []
    for c in checks:
        try:
            verified.append(str(c.func()))
        except NotImplementedError as err:
            return "not yet", first_line(err) or "not written yet", ""
        except reg.CheckFailed as err:
            return "wrong", first_line(err) or "the check failed", ""
        except KeyboardInterrupt:
            raise
        except BaseException as err:  # noqa: BLE001 - any error in the student's code is "wrong"
            return "wrong", describe(err), ""
    return "solved", "", "; ".join(verified)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tree", required=True)
    parser.add_argument("--problems", default="")
    parser.add_argument("--skip", default="[]")
    parser.add_argument("--instructor")
    parser.add_argument("--list", action="store_true", help="report the parts and stop")
    args = parser.parse_args()
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    sys.path.insert(0, os.path.abspath(args.tree))
    proto = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    os.dup2(2, 1)   # what the checks print must not mix with the events
    faulthandler.enable()

    def emit(**event):
        proto.write(json.dumps(event) + "\n")
        proto.flush()

    reg, errors = load(args.instructor)
    import hw2lib

    origin = os.path.dirname(os.path.realpath(hw2lib.__file__))
    if os.path.dirname(origin) != os.path.realpath(args.tree):
        errors.append({"module": "hw2lib", "error": f"imported hw2lib from {origin}, not from the tree"})
    problems = [p for p in args.problems.split(",") if p]
    parts = {part: [c for c in checks if args.instructor or not c.hidden] for part, checks in reg.REGISTRY.items()
             if not problems or part.split(" ")[0] in problems}
    parts = {part: checks for part, checks in parts.items() if checks}
    emit(event="parts", parts=[{"part": p, "timeout": sum(c.timeout for c in cs)} for p, cs in parts.items()],
         errors=errors)
    if args.list:
        return
    skip = set(json.loads(args.skip))
    for part, checks in parts.items():
        if part in skip:
            continue
        emit(event="start", part=part)
        status, hint, verified = run_part(reg, checks)
        emit(event="result", part=part, status=status, hint=hint, verified=verified)
    emit(event="done")


if __name__ == "__main__":
    main()
