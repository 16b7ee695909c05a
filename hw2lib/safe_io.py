"""Safe writes: nothing half-written, nothing stale without a word.

Every file or folder the workbook writes goes through this module:

    from hw2lib import safe_io

    safe_io.check_output_path(path, option="--plot", suffixes=(".png", ".pdf"))  # before the work
    safe_io.write_text(path, text)                 # or write_bytes(path, data)
    with safe_io.atomic_path(path) as tmp:         # for libraries that take a file name
        fig.savefig(tmp)                           # (tmp keeps the suffix: formats by extension work)
    with safe_io.atomic_dir(out_dir, owned=("board_*.png", "ground_truth.json")) as tmp_dir:
        ...write every file into tmp_dir...
        safe_io.write_manifest(tmp_dir, "chessboards", version=1, seed=seed, params={...})
    manifest = safe_io.check_manifest(out_dir, "chessboards", version=1)      # readers

- A file is written to a temporary name in its own folder and renamed over the target with
  os.replace only when complete, so a reader sees the old file or the new one, never a part.
- A generated folder is built in a temporary sibling folder and swapped in when complete; an
  interrupted generator leaves the old folder as it was. `owned` names what the generator makes,
  so a folder holding anything else (a user's files) is refused rather than replaced.
- `manifest.json` beside generated data records the generator, its version, the seed, the
  parameters and a SHA-256 of every file; `check_manifest` names the files that are missing,
  changed or extra and a version that differs, so a mixed or stale set is detected.

Interrupts: `interrupts_raise()` (the CLI wraps every command in it) turns SIGTERM and SIGINT into
an `Interrupted` exception (a KeyboardInterrupt) raised into the running code, so `finally` blocks
close bags and videos; code that must not be cut in the middle (one frame into the encoder, one
message into a bag) runs inside `with safe_io.critical():`, which holds the exception back until
the block is done. Writers that record while something runs should close in a `finally`.

Errors are `SafeIOError` (a `hw2lib.validate.InputError`): one line naming the path, which the CLI
prints as `hw2 CMD: error: ...` with exit status 2.
"""

import contextlib
import fnmatch
import hashlib
import json
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path

from hw2lib.validate import InputError

MANIFEST = "manifest.json"


class SafeIOError(InputError):
    """An output path that cannot be written, or generated data that does not match its manifest."""


def _tmp_prefix(path: Path) -> str:
    return f".{path.stem}.partial-"


def check_output_path(path, option: str = "output", suffixes=None, *, folder: bool = False,
                      make_parents: bool = False, not_inside=None) -> Path:
    """`path` as a Path if it can be written there; else a SafeIOError naming `option`.

    The one check of every output path (--plot, --out, --yaml, --video, --bag, --logdir, --model,
    OUTDIR, --key), called before the work starts:

    - not empty; with `folder` False a file name (not an existing folder) whose suffix is one of
      `suffixes` (case-insensitive) when given; with `folder` True not an existing file;
    - no file in the way: every existing ancestor is a folder;
    - the folder it goes in exists (it is never created, so a typo leaves no folders behind) unless
      `make_parents`, and then the nearest existing ancestor is writable;
    - `not_inside` ({what: path}): the output is not one of those paths nor inside them (an input
      folder or file, the student tree for the instructor's key).
    """
    text = str(path)
    if not text.strip():
        raise SafeIOError(f"{option} {text!r}: expected a {'folder' if folder else 'file'} name, got an empty string")
    path = Path(path).expanduser()
    if folder and path.exists() and not path.is_dir():
        raise SafeIOError(f"{option} {path}: is a file, not a folder; give a folder name")
    if not folder and path.is_dir():
        raise SafeIOError(f"{option} {path}: is a folder; give a file name")
    if not folder and suffixes is not None and path.suffix.lower() not in suffixes:
        kind = f"file type {path.suffix!r}" if path.suffix else "a name without a file type"
        raise SafeIOError(f"{option} {path}: unsupported {kind}; expected a name ending in {', '.join(suffixes)}")
    target = path.resolve()
    for what, other in (not_inside or {}).items():
        if other is None:
            continue
        other = Path(other).expanduser().resolve()
        if target == other or other in target.parents:
            raise SafeIOError(f"{option} {path}: {'is' if target == other else 'inside'} {what} {other}; write it "
                              "somewhere else")
    existing = target.parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise SafeIOError(f"{option} {path}: {existing} is a file, not a folder")
    if existing != target.parent and not make_parents:
        raise SafeIOError(f"{option} {path}: folder {target.parent} does not exist; create it first")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise SafeIOError(f"{option} {path}: folder {existing} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise SafeIOError(f"{option} {path}: exists and is not writable")
    return path


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path` (same suffix); rename it to `path` when the block ends
    without an error, delete it otherwise."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(path), suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        if not tmp.exists() or tmp.stat().st_size == 0:
            raise SafeIOError(f"{path}: nothing was written")
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def save_figure(fig, path, **savefig_kwargs) -> Path:
    """`fig.savefig` to `path` atomically, in the format its suffix names (one of FIGURE_SUFFIXES)."""
    path = check_output_path(path, "figure", FIGURE_SUFFIXES)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lower().lstrip(".").replace("jpg", "jpeg"), **savefig_kwargs)
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes(path, data: bytes) -> Path:
    """Write `data` to `path` atomically (temporary file in the same folder, then os.replace)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    return path


def write_text(path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    return write_bytes(path, text.encode())


def _unowned(directory: Path, owned) -> list[str]:
    names = [p.name for p in directory.iterdir()]
    patterns = [MANIFEST, *owned]
    return sorted(n for n in names if not any(fnmatch.fnmatch(n, pat) for pat in patterns))


@contextlib.contextmanager
def atomic_dir(path, owned=("*",)):
    """Yield a new temporary folder beside `path`; swap it in for `path` when the block ends
    without an error, delete it otherwise (the old folder is untouched until then).

    `owned`: glob patterns of the files the generator makes. An existing folder holding anything
    else is refused up front (SafeIOError), so a user's files are never swapped away.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SafeIOError(f"{path}: exists and is not a folder")
    if path.is_dir():
        stray = _unowned(path, owned)
        if stray:
            raise SafeIOError(f"{path}: holds files this generator does not make ({', '.join(stray[:5])}); "
                              "choose another folder or move them")
    parent = path.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.partial-", dir=parent))
    old = None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        if path.is_dir():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old-", dir=parent))
            os.replace(path, old / path.name)
        os.replace(tmp, path)
    except BaseException:
        if old is not None and not path.exists():  # put the old folder back
            os.replace(old / path.name, path)
        raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(directory, generator: str, version: int | str, seed: int, params: dict | None = None) -> dict:
    """Record generator, version, seed, params and the SHA-256 of every file in `directory`
    (call it last, inside `atomic_dir`). Returns the manifest."""
    directory = Path(directory)
    files = {p.name: _sha256(p) for p in sorted(directory.iterdir()) if p.is_file() and p.name != MANIFEST}
    manifest = {"generator": generator, "version": version, "seed": seed, "params": params or {},
                "files": files}
    write_text(directory / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return manifest


def read_manifest(directory) -> dict | None:
    """The manifest of `directory`, or None when it has none."""
    path = Path(directory) / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise SafeIOError(f"{path}: unreadable manifest ({err})") from None


def manifest_problems(directory, generator: str | None = None, version=None) -> list[str]:
    """What is wrong with `directory` against its manifest (empty when it matches, or has none)."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    if manifest is None:
        return []
    problems = []
    if generator is not None and manifest.get("generator") != generator:
        problems.append(f"made by generator {manifest.get('generator')!r}, not {generator!r}")
    if version is not None and manifest.get("version") != version:
        problems.append(f"made by {manifest.get('generator')} version {manifest.get('version')}, "
                        f"this code writes version {version}")
    files = manifest.get("files", {})
    present = {p.name for p in directory.iterdir() if p.is_file() and p.name != MANIFEST}
    missing = sorted(set(files) - present)
    extra = sorted(n for n in present - set(files) if not n.startswith("."))
    changed = sorted(n for n in set(files) & present if _sha256(directory / n) != files[n])
    for label, names in (("missing", missing), ("changed since generated", changed), ("not generated", extra)):
        if names:
            more = f" and {len(names) - 3} more" if len(names) > 3 else ""
            problems.append(f"{label}: {', '.join(names[:3])}{more}")
    return problems


def check_manifest(directory, generator: str | None = None, version=None) -> dict | None:
    """The manifest of `directory` (None without one); a SafeIOError when its files or version do
    not match, naming them and saying how to regenerate (seed included)."""
    problems = manifest_problems(directory, generator, version)
    if problems:
        manifest = read_manifest(directory)
        raise SafeIOError(f"{directory}: a mixed or stale set ({'; '.join(problems)}); regenerate it with "
                          f"`hw2 data {manifest.get('generator')} --seed {manifest.get('seed')}`")
    return read_manifest(directory)


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGINT arrived while `interrupts_raise` was active; `signum` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_STATE = {"depth": 0, "pending": None, "raised": False}


@contextlib.contextmanager
def critical():
    """Hold back an `Interrupted` until the block ends (a frame or message is written whole)."""
    _STATE["depth"] += 1
    try:
        yield
    finally:
        _STATE["depth"] -= 1
        pending = _STATE["pending"]
        if _STATE["depth"] == 0 and pending is not None:
            _STATE["pending"] = None
            raise Interrupted(pending)


def _handler(signum, frame):
    if _STATE["raised"] or _STATE["pending"] is not None:
        return  # a second signal while closing: ignored, so the files being closed stay whole
    if _STATE["depth"]:
        _STATE["pending"] = signum
        return
    _STATE["raised"] = True
    raise Interrupted(signum)


@contextlib.contextmanager
def interrupts_raise():
    """While the block runs, SIGTERM and SIGINT raise `Interrupted` once (outside `critical`
    blocks); a second signal during the clean-up is ignored. A no-op outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STATE.update(depth=0, pending=None, raised=False)
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _STATE.update(depth=0, pending=None, raised=False)
