"""One set of checks for the notebooks' check cells and for `hw2 grade`.

Each student part of the handout has a name, such as ``"P1 (ii) estimateHomography"``, and one or
more check functions registered under it with :func:`check`. A check

* is callable with no arguments (the grader calls it that way and builds its own ground truth
  from the generators, OpenCV or geometry, never from a copy of the solution); optional keyword
  arguments let a notebook pass results it has already computed;
* returns one line saying what it verified;
* raises :class:`CheckFailed` with a hint (what was expected: shape, tolerance, the sanity check
  that failed, never the answer) when the student's code is wrong;
* lets ``NotImplementedError`` from a student stub through: that part is "not yet".

Problem packages keep their checks in ``hw2lib/<package>/checks.py``; :data:`CHECK_MODULES` lists
them so the grader can import them all.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass

# Import paths of the modules that register checks, in problem order (the grader imports them all).
CHECK_MODULES: list[str] = ["hw2lib.robot.checks", "hw2lib.calibration.checks", "hw2lib.lines.checks",
                             "hw2lib.pedestrians.checks", "hw2lib.transfer.checks"]

# Library functions that run student code in ways a proxy per call cannot carry (autograd through
# the student's loss, a notebook cell of the student's): the judge sends them to the worker whole.
REMOTE_LIBRARY: list[str] = ["hw2lib.handout.notebook:part_cell_values", "hw2lib.handout.probes:svm_loss_gradients",
                             "hw2lib.handout.probes:unicycle_rollout", "hw2lib.handout.probes:commands_at",
                             "hw2lib.handout.probes:train_steps",
                             "hw2lib.pedestrians.svm:train"]

PART_RE = re.compile(r"^(P[0-5]) \(([ivx]+|[a-z])\)( .+)?$")


class CheckFailed(AssertionError):
    """A student's answer is wrong; the message is the hint."""


@dataclass(frozen=True)
class Check:
    part: str
    func: Callable[..., str]
    timeout: float
    hidden: bool

    @property
    def problem(self) -> str:
        return self.part.split(" ", 1)[0]


REGISTRY: dict[str, list[Check]] = {}


def check(part: str, *, timeout: float = 120.0, hidden: bool = False):
    """Register the decorated function as a check of ``part`` (e.g. ``"P1 (ii) estimateHomography"``)."""
    if not PART_RE.match(part):
        raise ValueError(f"part name {part!r} is not of the form 'P1 (ii) name'")

    def register(func: Callable[..., str]) -> Callable[..., str]:
        REGISTRY.setdefault(part, []).append(Check(part, func, timeout, hidden))
        return func

    return register


def load_all() -> dict[str, list[Check]]:
    """Import every check module and return the registry."""
    for name in CHECK_MODULES:
        importlib.import_module(name)
    return REGISTRY


def verify(part: str, **results) -> None:
    """Run the (visible) checks of ``part`` in a notebook: print one line per passing check.

    A wrong answer raises ``AssertionError`` with the hint (so nbval fails on a wrong result); a
    stub's ``NotImplementedError`` propagates with the part's own message.
    """
    for name in CHECK_MODULES:   # the check modules register on import: load them until the part is found
        if part in REGISTRY:
            break
        importlib.import_module(name)
    checks = [c for c in REGISTRY.get(part, []) if not c.hidden]
    if not checks:
        raise KeyError(f"no checks registered for part {part!r}")
    for c in checks:
        message = c.func(**results) if results else c.func()
        print(f"\u2713 {part}: {message}")
