"""A submission, taken region by region: read safely, spliced into the handout's student version.

A submission is a zip (what `hw2 submit` writes) or a folder laid out like the student tree. From
it only these are taken: the text between the markers of each solution region of each student file
and notebook code cell, and the notebooks' answer boxes. They are put into the *student version*
of the instructor's files (:func:`splice`): a region the submission does not supply keeps its stub
and is reported "missing". Everything else -- other files, edits outside the regions -- is
ignored and reported, one line each (:attr:`Taken.notes`).

A student file whose markers were deleted is matched line by line against the student version
(difflib): the region is what stands between the lines around the stub.

Zip members are read, never extracted: absolute paths, ``..``, symlinks and members whose size or
compression ratio is out of bounds are skipped with a note; one top-level folder is accepted.
"""

from __future__ import annotations

import difflib
import json
import os
import stat
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from hw2lib.handout import markers

MAX_MEMBER = 32 << 20        # bytes: a notebook with its figures is a few MB
MAX_TOTAL = 256 << 20
MAX_RATIO = 200              # uncompressed / compressed, for members over 1 MB
MAX_MEMBERS = 5000
MAX_NOTES = 30


class SubmissionError(Exception):
    """The submission cannot be read at all (one line)."""


@dataclass
class Taken:
    """What was read of a submission: its files (relative path -> text) and the notes."""

    id: str
    files: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def add(self, rel: str, data: bytes) -> int:
        """Take the file ``rel`` if it is UTF-8 text (else a note); return its size."""
        try:
            self.files[rel] = data.decode("utf-8")
        except UnicodeDecodeError:
            self.note(f"{rel}: not UTF-8 text; skipped")
        return len(data)

    def note(self, line: str) -> None:
        line = "".join(c if c.isprintable() else "?" for c in line)[:300]   # names from a zip are anyone's
        if len(self.notes) < MAX_NOTES:
            self.notes.append(line)
        elif len(self.notes) == MAX_NOTES:
            self.notes.append("(more notes left out)")


def submission_id(path: Path) -> str:
    path = Path(path)
    return path.name[:-4] if path.name.lower().endswith(".zip") else path.name


def _safe_name(name: str) -> str | None:
    """The member's relative POSIX path, or None when it is absolute or climbs out."""
    if "\\" in name or name.startswith("/") or (len(name) > 1 and name[1] == ":"):
        return None
    parts = PurePosixPath(name).parts
    if not parts or any(p in ("..", "") for p in parts):
        return None
    return PurePosixPath(*parts).as_posix()


def _strip_top(names: list[str]) -> str:
    """The one top-level folder to strip ("" when the tree is at the root)."""
    tops = {n.split("/", 1)[0] for n in names if "/" in n}
    at_root = any(n.split("/", 1)[0] in ("hw2lib", "notebooks") for n in names)
    if at_root or len(tops) != 1 or any("/" not in n for n in names):
        return ""
    return tops.pop() + "/"


def read_zip(path: Path, wanted: set[str]) -> Taken:
    """The ``wanted`` files of a zip submission (member paths relative to the tree)."""
    taken = Taken(submission_id(path))
    try:
        zf = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile, ValueError) as err:
        raise SubmissionError(f"{path}: not a readable zip ({err})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_MEMBERS:
            raise SubmissionError(f"{path}: {len(infos)} members (at most {MAX_MEMBERS})")
        entries = []
        for info in infos:
            if info.is_dir():
                continue
            name = _safe_name(info.filename)
            mode = info.external_attr >> 16
            if name is None:
                taken.note(f"{info.filename}: an absolute or '..' path; skipped")
            elif stat.S_ISLNK(mode):
                taken.note(f"{info.filename}: a symbolic link; skipped")
            else:
                entries.append((name, info))
        top = _strip_top([n for n, _ in entries])
        total = 0
        for name, info in entries:
            rel = name[len(top):] if top and name.startswith(top) else name
            if rel not in wanted:
                taken.note(f"{rel}: not a file of the handout; ignored")
                continue
            big = info.file_size > MAX_MEMBER
            ratio = info.file_size / max(info.compress_size, 1)
            if big or (info.file_size > (1 << 20) and ratio > MAX_RATIO) or total + info.file_size > MAX_TOTAL:
                taken.note(f"{rel}: {info.file_size} bytes (ratio {ratio:.0f}) is out of bounds; skipped")
                continue
            try:
                with zf.open(info) as member:
                    data = member.read(MAX_MEMBER + 1)
            except (OSError, zipfile.BadZipFile, RuntimeError, ValueError, EOFError) as err:
                taken.note(f"{rel}: does not read ({err}); skipped")
                continue
            if len(data) > MAX_MEMBER:
                taken.note(f"{rel}: larger than its header says; skipped")
                continue
            total += taken.add(rel, data)
    return taken


def read_folder(path: Path, wanted: set[str]) -> Taken:
    """The ``wanted`` files of a folder submission (symbolic links are not followed). Only the
    folders a wanted file lives in are looked at (a tree beside its virtual environment is fine)."""
    path = Path(path)
    taken = Taken(submission_id(path))
    real = Path(os.path.realpath(path))   # the folder the instructor named; nothing below it is followed
    tops = {w.split("/", 1)[0] for w in wanted}
    entries = list(os.scandir(real))
    root = real
    if not {e.name for e in entries} & tops and len(entries) == 1:
        if entries[0].is_symlink():
            raise SubmissionError(f"{path}: its one folder {entries[0].name} is a symbolic link (not followed)")
        if entries[0].is_dir(follow_symlinks=False):
            root = real / entries[0].name   # one top-level folder
    total = 0
    for rel in sorted(wanted):
        full = root / rel
        try:
            info = os.lstat(full)
        except OSError:
            continue
        if stat.S_ISLNK(info.st_mode) or not stat.S_ISREG(info.st_mode):
            taken.note(f"{rel}: not a regular file (a link?); skipped")
            continue
        linked = any(os.path.islink(root / Path(rel).parents[k]) for k in range(len(Path(rel).parents) - 1))
        if linked or not os.path.realpath(full).startswith(str(root) + os.sep):
            taken.note(f"{rel}: inside a linked folder; skipped")
            continue
        if info.st_size > MAX_MEMBER or total + info.st_size > MAX_TOTAL:
            taken.note(f"{rel}: {info.st_size} bytes is out of bounds; skipped")
            continue
        try:
            with open(full, "rb") as f:
                data = f.read(MAX_MEMBER + 1)
        except OSError as err:
            taken.note(f"{rel}: does not read ({err.strerror}); skipped")
            continue
        total += taken.add(rel, data)
    return taken


def read(path: Path, wanted: set[str]) -> Taken:
    path = Path(path)
    if path.is_dir():
        return read_folder(path, wanted)
    if path.is_file():
        return read_zip(path, wanted)
    raise SubmissionError(f"{path}: no such zip or folder")


# -- splicing ---------------------------------------------------------------------------------

def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True)


def marked_regions(lines: list[str]) -> dict[str, tuple[int, int]]:
    """{part: (first, end)} of the lines between each solution region's markers (markers excluded);
    a BEGIN without its END is left out."""
    found: dict[str, tuple[int, int]] = {}
    i = 0
    while i < len(lines):
        m = markers.SOLUTION_BEGIN.match(lines[i].rstrip("\r\n"))
        if m:
            for j in range(i + 1, len(lines)):
                text = lines[j].rstrip("\r\n")
                if markers.SOLUTION_END.match(text):
                    found.setdefault(m.group("part").strip(), (i + 1, j))
                    i = j
                    break
                if markers.SOLUTION_BEGIN.match(text):
                    break
        i += 1
    return found


def _located(student: list[str], sub: list[str], start: int, end: int) -> tuple[int, int] | None:
    """Where the lines ``student[start:end]`` (a stub) stand in ``sub``, by the unchanged lines
    around them; None when the lines around cannot be found."""
    matcher = difflib.SequenceMatcher(None, student, sub, autojunk=False)

    def where(i: int) -> int | None:
        for a, b, size in matcher.get_matching_blocks():
            if a <= i < a + size:
                return b + (i - a)
        return None

    before = where(start - 1) if start > 0 else -1
    after = where(end) if end < len(student) else len(sub)
    if before is None or after is None or after < before + 1:
        return None
    return before + 1, after


@dataclass
class Spliced:
    text: str
    supplied: set[str] = field(default_factory=set)     # parts whose region the submission gave
    outside: list[int] = field(default_factory=list)    # submission line numbers edited outside regions


def splice_lines(student: list[str], sub: list[str] | None, parts: list[str], *, report_outside: bool) -> Spliced:
    """The student version ``student`` with the stub body of each of ``parts`` replaced by the
    submission's region of that name."""
    if sub is None:
        return Spliced("".join(student))
    own = marked_regions(student)
    theirs = marked_regions(sub)
    replace: list[tuple[int, int, list[str]]] = []
    supplied: set[str] = set()
    taken_spans: list[tuple[int, int]] = []
    student_spans = list(own.values())
    for part in parts:
        if part not in own:
            continue
        s0, s1 = own[part]
        if part in theirs:
            t0, t1 = theirs[part]
        else:
            span = _located(student, sub, s0 - 1, s1 + 1)   # the stub with its markers
            if span is None:
                continue
            t0, t1 = span
            student_spans.append((s0 - 1, s1 + 1))
        replace.append((s0, s1, sub[t0:t1]))
        taken_spans.append((t0, t1))
        supplied.add(part)
    out = list(student)
    for s0, s1, body in sorted(replace, reverse=True):
        out[s0:s1] = body
    outside = _outside_edits(student, sub, student_spans, taken_spans + list(theirs.values())) if report_outside else []
    return Spliced("".join(out), supplied, outside)


def _outside_edits(student, sub, student_spans, taken_spans) -> list[int]:
    """Line numbers (1-based, in the submission) of edits outside the regions."""
    keep_s = [i for i in range(len(student)) if not any(a <= i < b for a, b in student_spans)]
    keep_t = [i for i in range(len(sub)) if not any(a <= i < b for a, b in taken_spans)]
    a = [student[i].rstrip() for i in keep_s]
    b = [sub[i].rstrip() for i in keep_t]
    lines = []
    for tag, _i1, _i2, j1, j2 in difflib.SequenceMatcher(None, a, b, autojunk=False).get_opcodes():
        if tag == "equal":
            continue
        changed = [keep_t[j] for j in range(j1, j2) if b[j].strip()]
        removed = tag in ("delete", "replace") and not changed
        if changed:
            lines.append(changed[0] + 1)
        elif removed and any(x.strip() for x in a[_i1:_i2]):
            lines.append(keep_t[j1] + 1 if j1 < len(keep_t) else len(sub))
    return lines


def _cells(text: str) -> list[dict] | None:
    try:
        nb = json.loads(text)
    except ValueError:
        return None
    cells = nb.get("cells") if isinstance(nb, dict) else None
    return cells if isinstance(cells, list) else None


def _cell_source(cell) -> str:
    source = cell.get("source", "") if isinstance(cell, dict) else ""
    return "".join(source) if isinstance(source, list) else str(source)


def splice_notebook(student_text: str, sub_text: str | None, regions: list[markers.Region]) -> Spliced:
    """The student notebook with each code-cell region taken from the submitted notebook (found in
    whichever of its code cells holds the part's markers)."""
    nb = json.loads(student_text)
    supplied: set[str] = set()
    sub_cells = _cells(sub_text) if sub_text is not None else None
    sub_sources = [_lines(_cell_source(c)) for c in sub_cells or [] if isinstance(c, dict)
                   and c.get("cell_type") == "code"]
    for index, cell in enumerate(nb.get("cells", [])):
        mine = [r for r in regions if r.cell == index and r.kind == "solution"]
        if not mine:
            continue
        lines = _lines(_cell_source(cell))
        for region in mine:
            for src in sub_sources:
                if region.part in marked_regions(src):
                    lines = _lines(splice_lines(lines, src, [region.part], report_outside=False).text)
                    supplied.add(region.part)
                    break
        cell["source"] = lines
    from hw2lib.handout.build import dump_notebook

    return Spliced(dump_notebook(nb), supplied)


def answers(text: str | None) -> dict[str, str] | None:
    """The answer boxes of a submitted notebook ({part: answer}); None when it does not read."""
    if text is None:
        return None
    cells = _cells(text)
    if cells is None:
        return None
    found: dict[str, str] = {}
    for cell in cells:
        if isinstance(cell, dict) and cell.get("cell_type") == "markdown":
            for part, answer in markers.answer_boxes(_lines(_cell_source(cell))).items():
                found.setdefault(part, answer)
    return found
