"""The student handout: marker-based student-version builder, shared checks and the grader."""

from hw2lib.handout.checks import CheckFailed, check, verify

__all__ = ["CheckFailed", "check", "verify"]
