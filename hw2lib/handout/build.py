"""The student version of the workbook, built from the one solution source (`hw2 handout OUTDIR`).

The student tree is the solution tree's committed files (``git ls-files``) less the instructor's
material (:data:`INSTRUCTOR_ONLY`; the README and Makefile are the student's own, from
:mod:`hw2lib.handout.student_docs`), with every marked region (:mod:`hw2lib.handout.markers`) of the
``.py`` files and notebooks replaced by its stub, hidden tests removed and notebook outputs
stripped, and :data:`MANIFEST` beside them (the handout's version and its student files). Students
hand in with `hw2 submit` (:mod:`hw2lib.handout.submit`). :func:`reinsert_tree` is the inverse (the
regions put back give the solution files byte for byte), and :func:`write_key` keeps the regions
for it.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from hw2lib.handout import markers, student_docs
from hw2lib.handout.markers import MarkerError, Region

# Not shipped to students: tests and benchmarks compare against the solutions, CI runs them.
INSTRUCTOR_ONLY = ("tests/", "benchmarks/", ".ci/")
NEVER = (".git/", "build/", "data/generated/")
MANIFEST = "handout.json"   # the handout's version and its student files as shipped (no answers)


@dataclass
class Handout:
    """What a build wrote: the student tree and its regions (the key to the inverse)."""

    out: Path
    files: list[str]
    regions: list[Region] = field(default_factory=list)

    def parts(self, kind: str | None = None) -> list[str]:
        seen = dict.fromkeys(r.part for r in self.regions if r.part and (kind is None or r.kind == kind))
        return list(seen)


def untracked_files(src: Path) -> list[str]:
    """Files of the library and notebooks that git does not know (so a build would not ship them)."""
    listed = subprocess.run(["git", "ls-files", "-z", "--others", "--exclude-standard", "hw2lib", "notebooks"],
                            cwd=src, capture_output=True, text=True)
    return sorted(n for n in listed.stdout.split("\0") if n)


def tracked_files(src: Path) -> list[str]:
    """The tree's committed files: ``git ls-files``, or in an autograder bundle (no git) the list
    the bundle recorded (:data:`hw2lib.handout.autograder.BUNDLE_RECORD`)."""
    record = Path(src) / "hw2-bundle.json"
    if not (Path(src) / ".git").exists() and record.is_file():
        try:
            names = json.loads(record.read_text(encoding="utf-8"))["files"]
            return sorted(n for n in names if (Path(src) / n).is_file())
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise MarkerError(f"{record}: does not read ({err})") from None
    try:
        listed = subprocess.run(["git", "ls-files", "-z"], cwd=src, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError) as err:
        raise MarkerError(f"{src}: not a git working tree (the handout ships its committed files): {err}") from err
    return sorted(n for n in listed.stdout.split("\0") if n and (Path(src) / n).is_file())


def shipped_files(src: Path) -> list[str]:
    """The solution tree's committed files (working-tree content) that a student receives as they are
    or with their regions stubbed (the README and Makefile are written for the student instead)."""
    return [n for n in tracked_files(src)
            if not n.startswith(INSTRUCTOR_ONLY + NEVER) and n not in student_docs.STUDENT_FILES]


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True)


def _cell_lines(cell: dict) -> list[str]:
    source = cell.get("source", "")
    return _lines("".join(source) if isinstance(source, list) else source)


def _set_cell(cell: dict, lines: list[str]) -> None:
    cell["source"] = lines if isinstance(cell.get("source"), list) else "".join(lines)


def dump_notebook(nb: dict) -> str:
    """Notebook JSON as Jupyter writes it (one-space indent, key order kept): a committed notebook
    reads and writes back byte for byte."""
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def _python_ok(text: str, where: str, regions: list[Region]) -> None:
    code = "".join(line if not line.lstrip().startswith(("%", "!")) else "\n" for line in _lines(text))
    try:
        ast.parse(code)
    except SyntaxError as err:
        near = ", ".join(r.where() for r in regions)
        raise MarkerError(f"{where} line {err.lineno}: the student version is not valid Python ({err.msg}); "
                          f"a region ({near}) must sit where one raise leaves valid code") from None


def student_python(text: str, path: str) -> tuple[str, list[Region]]:
    lines = _lines(text)
    regions = markers.parse(lines, path)
    out = "".join(markers.apply(lines, regions))
    if regions:
        _python_ok(out, path, regions)
    return out, regions


def _notebook(text: str, path: str) -> dict:
    """A notebook's JSON, checked to be one (a dict with a list of cells, each with a text source)."""
    try:
        nb = json.loads(text)
    except ValueError as err:
        raise MarkerError(f"{path} line {getattr(err, 'lineno', '?')}: not a notebook (not JSON: "
                          f"{getattr(err, 'msg', err)})") from None
    cells = nb.get("cells") if isinstance(nb, dict) else None
    if not isinstance(cells, list):
        raise MarkerError(f"{path}: not a notebook (expected a JSON object with a list of \"cells\")")
    for index, cell in enumerate(cells):
        source = cell.get("source", "") if isinstance(cell, dict) else None
        if not (isinstance(source, str) or (isinstance(source, list) and all(isinstance(s, str) for s in source))):
            raise MarkerError(f"{path} cell {index}: not a notebook cell (expected an object whose source is text)")
    return nb


def student_notebook(text: str, path: str) -> tuple[str, list[Region]]:
    nb = _notebook(text, path)
    found: list[Region] = []
    for index, cell in enumerate(nb.get("cells", [])):
        lines = _cell_lines(cell)
        regions = markers.parse(lines, path, markdown=cell.get("cell_type") == "markdown", cell=index)
        if regions:
            student = markers.apply(lines, regions)
            _set_cell(cell, student)
            if cell.get("cell_type") == "code":
                _python_ok("".join(student), f"{path} cell {index}", regions)
        if cell.get("cell_type") == "code":
            cell["outputs"], cell["execution_count"] = [], None
        found += regions
    return dump_notebook(nb), found


def _check_parts(regions: list[Region], known: set[str] | None) -> None:
    kinds: dict[str, tuple[str, Region]] = {}
    for r in regions:
        if r.part is None:
            continue
        if r.part in kinds and (kinds[r.part][0] != r.kind or r.kind == "answer"):
            raise MarkerError(f"{r.where()}: part {r.part!r} is marked again (first at {kinds[r.part][1].where()})")
        kinds.setdefault(r.part, (r.kind, r))
        if known is not None and r.kind == "solution" and r.part not in known:
            raise MarkerError(f"{r.where()}: unknown part {r.part!r} (no check is registered under that name in "
                              "hw2lib/handout/checks.py's CHECK_MODULES)")
    marked = {r.part for r in regions if r.kind == "solution"}
    unmarked = sorted(set(known or ()) - marked)
    if unmarked:
        raise MarkerError(f"part {unmarked[0]!r} has a registered check but no '### BEGIN SOLUTION [{unmarked[0]}]' "
                          "region in any shipped file: its solution would ship"
                          + (f" (also {', '.join(map(repr, unmarked[1:]))})" if unmarked[1:] else ""))


def _text(data: bytes, name: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[:err.start].count(b"\n") + 1
        raise MarkerError(f"{name} line {line}: not UTF-8 text (byte {data[err.start]:#04x}); save the file as "
                          "UTF-8") from None


def build(src: Path, out: Path, *, known_parts: set[str] | None = None, key: Path | None = None) -> Handout:
    """Write the student tree of the solution tree ``src`` into ``out`` (which must not exist or be
    empty) and the key to ``key`` when given; raise :class:`MarkerError` on a malformed
    marker, before writing anything. The tree is built in a temporary folder beside ``out`` and renamed
    to ``out`` when complete, so an interrupted build leaves nothing (and a rerun starts afresh)."""
    from hw2lib import safe_io

    src, out = Path(src).resolve(), Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise MarkerError(f"{out}: exists and is not a folder")
    if out.exists() and any(out.iterdir()):
        raise MarkerError(f"{out}: exists and is not empty (remove it first)")
    files = shipped_files(src)
    texts: dict[str, bytes] = {}
    regions: list[Region] = []
    for name in files:
        data = (src / name).read_bytes()
        if name.endswith((".py", ".ipynb")):
            text, found = (student_notebook if name.endswith(".ipynb") else student_python)(_text(data, name), name)
            data, regions = text.encode("utf-8"), regions + found
        texts[name] = data
    _check_parts(regions, known_parts)
    handout = Handout(out, files, regions)
    written = student_docs.student_files(regions, files)
    with safe_io.atomic_dir(out) as tmp:
        for name, data in texts.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_bytes(data)
            shutil.copymode(src / name, tmp / name)
        for name, data in written.items():
            (tmp / name).write_bytes(data)
        write_manifest(tmp, texts | written, regions)
        if key is not None:
            write_key(handout, key)
    return handout


def write_manifest(out: Path, texts: dict[str, bytes], regions: list[Region]) -> str:
    """Write :data:`MANIFEST`: a hash of the student tree (the handout's version), the student
    version of each file with a code region (what `hw2 grade` compares a student's file with to
    report edits outside the regions) and the library's modules (what `hw2 submit` checks imports
    against). Returns the version."""
    digest = hashlib.sha256()
    for name in sorted(texts):
        digest.update(name.encode() + b"\0" + texts[name] + b"\0")
    student = sorted({r.path for r in regions if r.kind == "solution" and r.path.endswith(".py")})
    version = digest.hexdigest()[:16]
    modules = sorted(".".join(Path(n).with_suffix("").parts) for n in texts if n.startswith("hw2lib/") and
                     n.endswith(".py"))
    record = {"version": version, "files": {n: texts[n].decode("utf-8") for n in student},
              "modules": [m.removesuffix(".__init__") for m in modules]}
    (out / MANIFEST).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    return version


def reinsert_file(text: str, path: str, regions: list[Region]) -> str:
    """The solution text of one student file: its regions put back where the build left their stubs."""
    if not path.endswith(".ipynb"):
        return "".join(markers.reinsert(_lines(text), regions, path))
    nb = json.loads(text)
    for index, cell in enumerate(nb.get("cells", [])):
        mine = [r for r in regions if r.cell == index]
        if mine:
            _set_cell(cell, markers.reinsert(_cell_lines(cell), mine, f"{path} cell {index}"))
    return dump_notebook(nb)


def reinsert_tree(student: Path, regions: list[Region], out: Path) -> list[str]:
    """Copy the student tree ``student`` into ``out`` with every region put back; return the files
    (the manifest, the student's README and Makefile, bytecode and a hand-in zip are left out).
    Committed notebooks have no outputs, so the result is the solution's shipped files byte for byte."""
    student, out = Path(student), Path(out)
    by_path: dict[str, list[Region]] = {}
    for r in regions:
        by_path.setdefault(r.path, []).append(r)
    written = []
    for path in sorted(p for p in student.rglob("*") if p.is_file()):
        name = path.relative_to(student).as_posix()
        if name in (MANIFEST, "hw2_submission.zip", *student_docs.STUDENT_FILES) or "__pycache__" in path.parts:
            continue
        target = out / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if name in by_path:
            text = reinsert_file(path.read_bytes().decode("utf-8"), name, by_path[name])
            target.write_bytes(text.encode("utf-8"))
        else:
            shutil.copyfile(path, target)
        written.append(name)
    return written


def write_key(handout: Handout, path: Path) -> None:
    """The regions as JSON (the instructor's key: keep it out of the student tree)."""
    from hw2lib import safe_io

    safe_io.write_text(path, json.dumps([dataclasses.asdict(r) for r in handout.regions], indent=1))


def read_key(path: Path) -> list[Region]:
    return [Region(**r) for r in json.loads(Path(path).read_text(encoding="utf-8"))]
