"""The handout's region markers: parse them in a list of lines, make each region's student stub.

Three kinds of region, the same in library files and notebook cells (nbgrader's markers):

* ``solution`` in code: a line ``<indent>### BEGIN SOLUTION [P1 (ii) estimateHomography] what to do``
  up to ``<indent>### END SOLUTION``. The student stub keeps both marker lines around one line at the
  marker's indentation, ``raise NotImplementedError("P1 (ii): what to do")``: the student writes
  between the markers, and the grader takes exactly that text.
* ``answer`` in notebook markdown: ``<!-- ### BEGIN SOLUTION [P0 (i) odom] -->`` up to
  ``<!-- ### END SOLUTION -->``. The stub is an empty answer box (:func:`answer_box`) whose
  markers say ``ANSWER``; the grader counts it solved once something is written inside.
* ``hidden``: ``### BEGIN HIDDEN TESTS`` up to ``### END HIDDEN TESTS``, removed from the student tree.

A line whose text (after indentation) starts with ``### BEGIN``/``### END`` or ``<!-- ### BEGIN``/
``<!-- ### END`` and is not one of these exact forms, a line that looks like a marker mistyped (any
case, another number of ``#``, other whitespace such as a no-break space: :data:`NEAR_MARKER`), an END
without its BEGIN, a BEGIN inside an open region and a region left open are errors
(:class:`MarkerError`, naming the file and line).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from hw2lib.handout.checks import PART_RE

_B, _E = "### BEGIN", "### END"
SOLUTION_BEGIN = re.compile(r"^(?P<indent>[ \t]*)" + _B
                            + r" SOLUTION \[(?P<part>[^\]]*)\](?:[ \t]+(?P<what>\S.*?))?[ \t]*$")
SOLUTION_END = re.compile(r"^[ \t]*" + _E + r" SOLUTION[ \t]*$")
HIDDEN_BEGIN = re.compile(r"^(?P<indent>[ \t]*)" + _B + r" HIDDEN TESTS[ \t]*$")
HIDDEN_END = re.compile(r"^[ \t]*" + _E + r" HIDDEN TESTS[ \t]*$")
ANSWER_BEGIN = re.compile(r"^(?P<indent>[ \t]*)<!-- " + _B
                          + r" (?P<kind>SOLUTION|ANSWER) \[(?P<part>[^\]]*)\] -->[ \t]*$")
ANSWER_END = re.compile(r"^[ \t]*<!-- " + _E + r" (?P<kind>SOLUTION|ANSWER) -->[ \t]*$")
# Anything that looks like a marker (checked against the exact forms above).
MARKER_LIKE = re.compile(r"^[ \t]*(<!--[ \t]*)?###[ \t]*(BEGIN|END)\b")
# ... and what a marker mistyped looks like: any case, any number of #, any (Unicode) whitespace,
# a no-break space included. Such a line is an error: otherwise its region's solution would ship.
NEAR_MARKER = re.compile(r"^\s*(?:<!--\s*)?#+\s*(?:BEGIN|END)[\s_-]*(?:SOLUTION|HIDDEN|ANSWER)", re.IGNORECASE)
STUB_RE = re.compile(r"""^[ \t]*raise NotImplementedError\("(?P<label>P[0-5] \((?:[ivx]+|[a-z])\)): """)

ANSWER_PLACEHOLDER = "*Write your answer here, in place of this line (`hw2 grade` counts the part once it is filled).*"


ROMAN = ["i", "ii", "iii", "iv", "v", "vi", "vii", "viii", "ix", "x", "xi", "xii"]


def part_key(part: str):
    """Handout order of a part name or label ("P1 (iv) getExtrinsics", "P1 (iv)"): problem, then
    roman numeral (parts sharing one keep their own order)."""
    m = PART_RE.match(part)
    if not m:
        return (part, 99)
    n = m.group(2)
    return (m.group(1), ROMAN.index(n) if n in ROMAN else 50 + ord(n[0]))


def label_of(part: str) -> str:
    """``"P1 (ii)"`` of ``"P1 (ii) estimateHomography"``."""
    m = PART_RE.match(part)
    return f"{m.group(1)} ({m.group(2)})" if m else part


class MarkerError(ValueError):
    """A malformed marker: the message names the file and line."""


@dataclass
class Region:
    """One marked region of a file (or of one notebook cell: ``cell`` is its index)."""

    path: str
    kind: str                  # "solution", "answer" or "hidden"
    part: str | None           # "P1 (ii) estimateHomography"; None for hidden tests
    what: str                  # what to do (code parts)
    start: int                 # line index of the BEGIN marker in the solution text (0-based)
    lines: list[str] = field(default_factory=list)   # the region, markers included, as in the source
    cell: int | None = None
    student_start: int = 0     # where its stub starts in the student text
    stub: list[str] = field(default_factory=list)

    @property
    def label(self) -> str:
        return label_of(self.part or "")

    def where(self) -> str:
        cell = f" cell {self.cell}" if self.cell is not None else ""
        return f"{self.path}{cell} line {self.start + 1}"


def _check_part(part: str, where: str) -> None:
    m = PART_RE.match(part)
    if not m or not m.group(3) or not m.group(3).strip():
        raise MarkerError(f"{where}: part name {part!r} is not of the form 'P1 (ii) name' (P0-P5, a roman "
                          "numeral or letter, then the part's name)")


def parse(lines: list[str], path: str, *, markdown: bool = False, cell: int | None = None) -> list[Region]:
    """The regions of ``lines`` (with line ends), checking every marker-like line."""
    regions: list[Region] = []
    open_: Region | None = None
    for i, line in enumerate(lines):
        text = line.rstrip("\r\n")
        where = f"{path}{f' cell {cell}' if cell is not None else ''} line {i + 1}"
        if not MARKER_LIKE.match(text):
            if NEAR_MARKER.match(text):
                raise MarkerError(f"{where}: looks like a marker but is not one exactly ({text.strip()!r}); write "
                                  "'### BEGIN SOLUTION [P1 (ii) name] ...', '### END SOLUTION' (capitals, three #, "
                                  "plain single spaces)")
            if open_ is not None:
                open_.lines.append(line)
            continue
        begin = _match_begin(text, markdown)
        if begin is not None:
            if open_ is not None:
                raise MarkerError(f"{where}: BEGIN inside the region opened at line {open_.start + 1} (nested or "
                                  "unclosed region)")
            kind, part, what = begin
            if part is not None:
                _check_part(part, where)
            open_ = Region(path, kind, part, what, i, [line], cell)
            continue
        end = _match_end(text, markdown)
        if end is None:
            raise MarkerError(f"{where}: malformed marker {text.strip()!r}")
        if open_ is None:
            raise MarkerError(f"{where}: {text.strip()!r} without its BEGIN")
        if end != open_.kind:
            raise MarkerError(f"{where}: {text.strip()!r} closes the {open_.kind} region opened at line "
                              f"{open_.start + 1}")
        open_.lines.append(line)
        regions.append(open_)
        open_ = None
    if open_ is not None:
        end_of = f"{path} cell {cell}" if cell is not None else path
        raise MarkerError(f"{end_of} line {open_.start + 1}: region opened here is never closed")
    return regions


def _match_begin(text: str, markdown: bool):
    if m := SOLUTION_BEGIN.match(text):
        if markdown:
            return None
        return "solution", m.group("part").strip(), (m.group("what") or "").strip()
    if HIDDEN_BEGIN.match(text):
        return "hidden", None, ""
    if (m := ANSWER_BEGIN.match(text)) and markdown and m.group("kind") == "SOLUTION":
        return "answer", m.group("part").strip(), ""
    return None


def _match_end(text: str, markdown: bool):
    if SOLUTION_END.match(text) and not markdown:
        return "solution"
    if HIDDEN_END.match(text):
        return "hidden"
    if (m := ANSWER_END.match(text)) and markdown and m.group("kind") == "SOLUTION":
        return "answer"
    return None


def _indent(line: str) -> str:
    return line[: len(line) - len(line.lstrip(" \t"))]


def _eol(line: str) -> str:
    return line[len(line.rstrip("\r\n")):]


def stub_lines(region: Region) -> list[str]:
    """The student's lines in place of ``region`` (line ends as the region's own)."""
    eol, last = _eol(region.lines[0]) or "\n", _eol(region.lines[-1])
    indent = _indent(region.lines[0])
    if region.kind == "hidden":
        return []
    if region.kind == "solution":
        what = region.what or f"write {region.part.split(' ', 2)[-1]}"
        message = f"{region.label}: {what}".replace("\\", "\\\\").replace('"', '\\"')
        return [region.lines[0], f'{indent}raise NotImplementedError("{message}"){eol}', region.lines[-1]]
    return [f"{indent}<!-- ### BEGIN ANSWER [{region.part}] -->{eol}",
            f"{indent}{ANSWER_PLACEHOLDER}{eol}",
            f"{indent}<!-- ### END ANSWER -->{last}"]


def apply(lines: list[str], regions: list[Region]) -> list[str]:
    """The student's lines: each region replaced by its stub (sets ``student_start`` and ``stub``)."""
    out: list[str] = []
    at = 0
    for region in regions:
        out += lines[at:region.start]
        region.student_start, region.stub = len(out), stub_lines(region)
        out += region.stub
        at = region.start + len(region.lines)
    return out + lines[at:]


def reinsert(lines: list[str], regions: list[Region], path: str) -> list[str]:
    """The inverse of :func:`apply`: each stub (found where the build put it) replaced by its region."""
    out = list(lines)
    for region in sorted(regions, key=lambda r: r.student_start, reverse=True):
        span = out[region.student_start:region.student_start + len(region.stub)]
        if span != region.stub:
            raise MarkerError(f"{path} line {region.student_start + 1}: the stub of {region.part or 'hidden tests'} "
                              "is not where the build left it")
        out[region.student_start:region.student_start + len(region.stub)] = region.lines
    return out


def answer_boxes(lines: list[str]) -> dict[str, str]:
    """Written parts of a markdown cell and their answers (student ANSWER boxes and SOLUTION regions).

    The placeholder line does not count as an answer.
    """
    found: dict[str, str] = {}
    part, body = None, []
    for line in lines:
        text = line.rstrip("\r\n")
        if part is None:
            if m := ANSWER_BEGIN.match(text):
                part, body = m.group("part").strip(), []
        elif ANSWER_END.match(text):
            found[part] = "".join(body).strip()
            part = None
        elif text.strip() != ANSWER_PLACEHOLDER:
            body.append(line)
    return found
