"""Points: the one table an instructor edits, and a graded submission's score.

By default every problem is worth :data:`PROBLEM_TOTAL` points, shared equally among its parts
(code and written). :data:`PART_POINTS` overrides single parts (the rest of the problem still
shares what is left); :data:`PROBLEM_POINTS` changes a problem's total. Points are rounded to 0.01.

A code part earns its points when "solved"; ``score`` and ``max_score`` count the code parts (the
autograded ones). Written parts have their own ``written_max`` and earn points only from a TA's
marks (:func:`read_marks`: a CSV of ``id, part, points``), their status then "marked"; ``total``
adds those marks to ``score``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

PROBLEM_TOTAL = 10.0
PROBLEM_POINTS: dict[str, float] = {}        # e.g. {"P0": 5.0}
PART_POINTS: dict[str, float] = {}           # e.g. {"P2 (ii) parameters": 4.0}


class MarksError(ValueError):
    """A marks file that does not read (one line naming the file, the row and the problem)."""


def r2(x: float) -> float:
    return round(float(x) + 0.0, 2)


def max_points(parts: list[str]) -> dict[str, float]:
    """{part: its points} for the parts of a handout (all of them, so problems share correctly)."""
    by_problem: dict[str, list[str]] = {}
    for part in parts:
        by_problem.setdefault(part.split(" ")[0], []).append(part)
    out = {}
    for problem, names in by_problem.items():
        total = PROBLEM_POINTS.get(problem, PROBLEM_TOTAL)
        fixed = {p: PART_POINTS[p] for p in names if p in PART_POINTS}
        rest = [p for p in names if p not in fixed]
        share = max(total - sum(fixed.values()), 0.0) / len(rest) if rest else 0.0
        for p in names:
            out[p] = r2(fixed.get(p, share))
    return out


def read_marks(path: Path) -> dict[tuple[str, str], float]:
    """{(id, part): points} of a TA's marks CSV (header ``id,part,points``)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise MarksError(f"{path}: does not read ({err})") from None
    marks = {}
    for n, row in enumerate(rows, start=2):
        try:
            key = (row["id"].strip(), row["part"].strip())
            value = float(row["points"])
        except (KeyError, AttributeError, TypeError, ValueError):
            raise MarksError(f"{path} line {n}: expected columns id, part, points (a number)") from None
        if not math.isfinite(value) or value < 0:
            raise MarksError(f"{path} line {n}: points must be a finite number >= 0, got {row['points']!r}")
        marks[key] = value
    return marks


def score(submission: dict, parts_max: dict[str, float], written: set[str], marks=None) -> dict:
    """Add points to a submission's JSON (``{"id", "parts": [...]}``) in place, and return it."""
    marks = marks or {}
    score_ = max_score = written_max = written_got = 0.0
    for p in submission["parts"]:
        mx = parts_max.get(p["part"], 0.0)
        p["max_points"] = mx
        if p["part"] in written:
            written_max += mx
            got = marks.get((submission["id"], p["part"]))
            if got is not None and p["status"] in ("to mark", "not yet", "marked"):
                p["status"], p["points"] = "marked", r2(min(got, mx))
                written_got += p["points"]
            else:
                p["points"] = 0.0
        else:
            max_score += mx
            p["points"] = mx if p["status"] == "solved" else 0.0
            score_ += p["points"]
    submission.update(score=r2(score_), max_score=r2(max_score), written_max=r2(written_max),
                      total=r2(score_ + written_got))
    return submission
