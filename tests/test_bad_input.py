"""Bad input and its good neighbours, one table: what a careless user or student does, and what must
happen. Every row also checks that nothing under data/ or hw2lib/data/ changed, that no partial file
(`.NAME.partial-*`, `.NAME.old-*`) was left anywhere, that a failed command wrote nothing, and that
no traceback was printed.

Adding a row is one line in ROWS:

    cli("sim --seed -1", 2, "--seed"),                        # `hw2 ...`, exit status, words of the error
    cli("lines --plot {tmp}/x.png", 0, creates="x.png"),      # {tmp}: a fresh folder for the row
    cli("calibrate --images {boards5} --corners 3x3", 1, "suspect"),   # {name}: FIXTURES[name](tmp)
    cli("lines | head -1", 0, sub=True),                      # subprocess (shell) where exit or signals matter
    call(lines.FitLine, ([], []), InputError, "at least 1 point"),  # a library call and the error it raises
    call(lines.FitLine, ([0, 1], [1, 1]), ok=lambda line: ...),  # a good call and a check of its result

Words are matched case-insensitively against stderr (CLI) or the exception's message. Rows run
in-process through `hw2lib.cli.main` unless they need a real process (`sub=True`, `env=`, `kill=`).
Problems 3-5 add their rows at the end of ROWS.
"""

import hashlib
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from hw2lib import calibration as cal
from hw2lib import lines
from hw2lib.cli import main
from hw2lib.paths import CHESSBOARDS_DIR, DATA_DIR, GENERATED_DIR, PACKAGE_DATA, REPO_ROOT, SCANS_DIR
from hw2lib.transfer.classifier import ModelError
from hw2lib.validate import InputError

ROOT_CAN_WRITE = "running as root, who can write into a read-only folder"


# ----------------------------------------------------------------------------------------------
# Rows
# ----------------------------------------------------------------------------------------------

@dataclass
class Row:
    what: str                       # command line after `hw2` (cli) or a label (call)
    status: object = 0              # exit status (cli); an exception type or None (call)
    words: tuple = ()               # expected words in stderr / the error message
    sub: bool = False               # run as a real process (`hw2 ...` through the shell)
    env: dict = field(default_factory=dict)
    kill: tuple | None = None       # (signal, after_seconds): send it to the running process
    creates: tuple = ()             # files (relative to {tmp}) the row must leave behind
    stdout: tuple = ()              # words expected on stdout (`{tmp}` is expanded)
    max_seconds: float | None = None
    json: bool = False              # stdout must be strict JSON (no NaN, no Infinity)
    func: object = None             # call rows: the function, its args and a check of the result
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    ok: object = None
    xfail: str | None = None
    skip_if: object = None          # callable(tmp) -> reason or None

    @property
    def id(self) -> str:
        return self.what[:70]


def cli(what, status=0, words=(), **kw) -> Row:
    words = (words,) if isinstance(words, str) else tuple(words)
    creates = kw.pop("creates", ())
    kw["creates"] = (creates,) if isinstance(creates, str) else tuple(creates)
    stdout = kw.pop("stdout", ())
    kw["stdout"] = (stdout,) if isinstance(stdout, str) else tuple(stdout)
    return Row(what, status, words, **kw)


def call(func, args=(), raises=None, words=(), ok=None, kwargs=None, **kw) -> Row:
    words = (words,) if isinstance(words, str) else tuple(words)
    creates = kw.pop("creates", ())
    kw["creates"] = (creates,) if isinstance(creates, str) else tuple(creates)
    label = f"{getattr(func, '__name__', func)}{'(...)' if callable(args) else _short(args)}"
    return Row(label, raises, words, func=func, args=args, kwargs=kwargs or {}, ok=ok, **kw)


def _short(args) -> str:
    text = repr(args)
    return text if len(text) < 50 else text[:47] + "..."


# ----------------------------------------------------------------------------------------------
# Fixtures named in the rows ({name} in a command or an argument)
# ----------------------------------------------------------------------------------------------

def _boards(tmp: Path, names=("01", "02", "03", "04", "05")) -> Path:
    out = tmp / "boards"
    out.mkdir()
    for name in names:
        shutil.copy(CHESSBOARDS_DIR / f"board_{name}.png", out)
    return out


def _generated_boards(tmp: Path) -> Path:
    """A copy of the committed set with a manifest (as `hw2 data chessboards` writes)."""
    from hw2lib import safe_io

    out = tmp / "generated"
    shutil.copytree(CHESSBOARDS_DIR, out)
    if not (out / safe_io.MANIFEST).exists():
        safe_io.write_manifest(out, "chessboards", _chessboards_version(), seed=0)
    return out


def _chessboards_version():
    from hw2lib import safe_io

    manifest = safe_io.read_manifest(CHESSBOARDS_DIR)
    return manifest["version"] if manifest else 1


def _mixed_boards(tmp: Path) -> Path:
    """A generated set where one board was replaced by another's image (an interrupted regeneration)."""
    out = _generated_boards(tmp)
    shutil.copy(out / "board_01.png", out / "board_03.png")
    return out


def _stale_boards(tmp: Path) -> Path:
    """A generated set whose manifest names another generator version."""
    from hw2lib import safe_io

    out = _generated_boards(tmp)
    manifest = json.loads((out / safe_io.MANIFEST).read_text())
    manifest["version"] = "0-old"
    (out / safe_io.MANIFEST).write_text(json.dumps(manifest))
    return out


def _big_blank(tmp: Path) -> Path:
    """Two 12 MP images with no board in them (grey noise)."""
    import cv2

    out = tmp / "big"
    out.mkdir()
    rng = np.random.default_rng(0)
    for i in range(2):
        image = np.clip(128 + 30 * rng.standard_normal((3000, 4000)), 0, 255).astype(np.uint8)
        cv2.imwrite(str(out / f"img_{i}.png"), image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    return out


def _readonly(tmp: Path) -> Path:
    out = tmp / "readonly"
    out.mkdir(mode=0o500)
    return out


def _dir_mp4(tmp: Path) -> Path:
    out = tmp / "cam.mp4"
    out.mkdir()
    return out


def _scan_variant(tmp: Path, name: str, rho_fn) -> Path:
    from hw2lib.lines.scans import read_scan_csv, write_scan_csv

    scan = read_scan_csv(SCANS_DIR / "rangeData_4_9_360.csv")
    scan.rho = rho_fn(scan.rho.copy())
    return write_scan_csv(tmp / name, scan)


def _every_third_nan(rho):
    rho[::3] = np.nan
    return rho


def _box_room_scan(x_r, y_r, n_beams, size=10.0):
    """A noise-free scan of an empty size x size room (exact ray-wall distances): the split step's
    worst case, and a wall long enough to put a doorway in."""
    from hw2lib.lines.scans import Scan, beam_angles

    theta = beam_angles(n_beams)
    c, s = np.cos(theta), np.sin(theta)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (size - x_r) / c, -x_r / c)
        ty = np.where(s > 0, (size - y_r) / s, -y_r / s)
    return Scan(x_r, y_r, theta, np.minimum(np.abs(tx), np.abs(ty)))


def _scan_1e6(tmp: Path) -> Path:
    from hw2lib.lines.scans import write_scan_csv

    return write_scan_csv(tmp / "dense.csv", _box_room_scan(4.0, 9.0, 1_000_000))


def _dense_lines_fast(n=1_000_000):
    """ExtractLines on 1e6 noise-free beams: the four walls, in seconds (n log n), not minutes."""
    got = lines.extract_scan_lines(_box_room_scan(4.0, 9.0, n))
    return got.n_lines == 4


def _write_boards(tmp, **kwargs):
    from hw2lib.calibration import boards

    return boards.write_dataset(out_dir=Path(tmp) / "out", **kwargs)


def _write_scans(tmp, **kwargs):
    from hw2lib.lines.scans import write_course_scans

    return write_course_scans(out_dir=Path(tmp) / "out", **kwargs)


FIXTURES = {
    "boards5": _boards,
    "boards3x3": lambda tmp: _boards(tmp, ("01", "02", "03", "08", "15")),  # 3 views where OpenCV finds 3x3
    "generated": _generated_boards,
    "mixed": _mixed_boards,
    "stale": _stale_boards,
    "big_blank": _big_blank,
    "readonly": _readonly,
    "dir_mp4": _dir_mp4,
    "scan": lambda tmp: SCANS_DIR / "rangeData_4_9_360.csv",
    "scan_nan3": lambda tmp: _scan_variant(tmp, "nan3.csv", _every_third_nan),
    "scan_1e6": _scan_1e6,
}


# --- Problems 3-5 and the handout builder: tiny generated inputs under {tmp}/in/

def _in(tmp: Path) -> Path:
    folder = tmp / "in"
    folder.mkdir(exist_ok=True)
    return folder


def _file(tmp: Path, name: str, data: bytes) -> Path:
    path = _in(tmp) / name
    path.write_bytes(data)
    return path


def _png_header(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height (the pixel data is a few bytes): a decompression bomb."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * 10)) + chunk(b"IEND", b""))


def _png(tmp: Path, name: str = "small.png", size=(32, 32), value=50, folder: Path | None = None) -> Path:
    from PIL import Image

    path = (folder or _in(tmp)) / name
    Image.fromarray(np.full((*size, 3), value, np.uint8)).save(path)
    return path


def _image_folder(tmp: Path, extra=None) -> Path:
    """<label>/ folders neg/ and stop_sign/ of three 32 x 32 images each (and `extra`(neg folder))."""
    root = _in(tmp) / "imgs"
    for label, base in (("neg", 100), ("stop_sign", 0)):
        (root / label).mkdir(parents=True)
        for k in range(3):
            _png(tmp, f"{label}{k}.png", value=base + 40 * k, folder=root / label)
    if extra:
        extra(root / "neg")
    return root


def _head(tmp: Path, name: str, W=None, b=None, labels=("neg", "stop_sign")) -> Path:
    """A model folder with a head.pt as `hw2 retrain` saves it (zero weights unless given)."""
    import torch

    from hw2lib.transfer import bottlenecks

    n = len(labels)
    folder = _in(tmp) / name
    folder.mkdir()
    torch.save({"W": torch.zeros(1280, 2) if W is None else W, "b": torch.zeros(2) if b is None else b,
                "labels": list(labels), "model_key": bottlenecks.model_key(), "info": {}}, folder / "head.pt")
    assert n
    return folder


def _truncated_npz(tmp: Path) -> Path:
    import io

    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.zeros((2, 128, 64, 3), np.uint8) for k in
                                   ("train_pos", "train_neg", "eval_pos", "eval_neg", "test_pos", "test_neg")})
    return _file(tmp, "truncated.npz", buffer.getvalue()[:-200])


def _toy(tmp: Path, name: str = "toy", edit=None) -> Path:
    """The handout tests' toy workbook tree (tests/handout/toy_tree.py), `edit`ed and committed."""
    sys.path.insert(0, str(Path(__file__).parent / "handout"))
    from toy_tree import write_tree

    root = _in(tmp) / name
    root.mkdir()
    write_tree(root)
    if edit is not None:
        edit(root)
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "edit"], cwd=root,
                       check=True)
    return root


def _toy_student_edit(old: str, new: str, count: int = 1):
    """An edit of the toy's student file: the marker lines of part P2 (i) square rewritten."""
    def edit(root: Path):
        path = root / "hw2lib/toy/student.py"
        text = path.read_text()
        assert old in text
        path.write_text(text.replace(old, new, count))
    return edit


def _toy_markers(begin: str, end: str):
    """The toy's last region (P2 (i) square) with both markers rewritten (`begin` keeps the part)."""
    begin_ok, end_ok = "### BEGIN " + "SOLUTION [P2 (i) square]", "### END " + "SOLUTION\n"

    def edit(root: Path):
        path = root / "hw2lib/toy/student.py"
        text = path.read_text()
        i = text.index(begin_ok)
        j = text.index(end_ok, i)
        path.write_text(text[:i] + begin + text[i + len(begin_ok):j] + end + text[j + len(end_ok):])
    return edit


def _toy_no_region(root: Path):
    path = root / "hw2lib/toy/student.py"
    text = path.read_text()
    text = text.replace("    ### BEGIN " + "SOLUTION [P2 (i) square] square every element\n", "")
    path.write_text(text.replace("    return np.asarray(x) ** 2\n    ### END " + "SOLUTION\n",
                                 "    return np.asarray(x) ** 2\n"))


def _toy_markdown_lowercase(root: Path):
    path = root / "notebooks/P1_toy.ipynb"
    path.write_text(path.read_text().replace("<!-- ### BEGIN " + "SOLUTION [P2 (ii) essay]",
                                             "<!-- ### begin solution [P2 (ii) essay]"))


NBSP = "\u00a0"

FIXTURES.update({
    "afile": lambda tmp: _file(tmp, "afile", b"x"),
    "zero_npz": lambda tmp: _file(tmp, "zero.npz", b""),
    "text_npz": lambda tmp: _file(tmp, "text.npz", b"not an npz at all"),
    "truncated_npz": _truncated_npz,
    "huge_png": lambda tmp: _file(tmp, "huge.png", _png_header(30000, 30000)),
    "small_png": _png,
    "imgs": _image_folder,
    "imgs_huge": lambda tmp: _image_folder(tmp, lambda neg: (neg / "huge.png").write_bytes(_png_header(30000, 30000))),
    "inria_huge": lambda tmp: _inria_with(tmp, _png_header(30000, 30000)),
    "head_good": lambda tmp: _head(tmp, "good"),
    "head_nostop": lambda tmp: _head(tmp, "nostop", labels=("cat", "dog")),
    "head_nan": lambda tmp: _head(tmp, "nan", W=_nan_W()),
    "head_extra": lambda tmp: _head(tmp, "extra", labels=("neg", "stop_sign", "pedestrian")),
    "head_dup": lambda tmp: _head(tmp, "dup", labels=("neg", "neg")),
    "head_dim": lambda tmp: _head(tmp, "dim", W=_zeros(100, 2)),
    "head_b": lambda tmp: _head(tmp, "b3", b=_zeros(3)),
    "head_intlabels": lambda tmp: _head(tmp, "ints", labels=(0, 1)),
    "old_mp4": lambda tmp: _file(tmp, "cam.mp4", b"an older video"),
    "toy": _toy,
    "toy_badjson": lambda tmp: _toy(tmp, "badjson", lambda r: (r / "notebooks/P1_toy.ipynb").write_text("{not json")),
    "toy_notnb": lambda tmp: _toy(tmp, "notnb", lambda r: (r / "notebooks/P1_toy.ipynb").write_text("[1, 2]")),
    "toy_latin1": lambda tmp: _toy(tmp, "latin1", lambda r: (r / "hw2lib/toy/student.py").write_bytes(
        (r / "hw2lib/toy/student.py").read_bytes() + "# café\n".encode("latin-1"))),
    "toy_lower": lambda tmp: _toy(tmp, "lower", _toy_markers("### begin solution [P2 (i) square]",
                                                             "### end solution\n")),
    "toy_nbsp": lambda tmp: _toy(tmp, "nbsp", _toy_markers(f"###{NBSP}BEGIN SOLUTION [P2 (i) square]",
                                                           f"###{NBSP}END SOLUTION\n")),
    "toy_nbsp_mid": lambda tmp: _toy(tmp, "nbsp_mid", _toy_student_edit("### BEGIN " + "SOLUTION [P2 (i) square]",
                                                                        f"### BEGIN{NBSP}SOLUTION [P2 (i) square]")),
    "toy_four": lambda tmp: _toy(tmp, "four", _toy_markers("#### BEGIN SOLUTION [P2 (i) square]",
                                                           "#### END SOLUTION\n")),
    "toy_two": lambda tmp: _toy(tmp, "two", _toy_markers("## BEGIN SOLUTION [P2 (i) square]", "## END SOLUTION\n")),
    "toy_md_lower": lambda tmp: _toy(tmp, "md_lower", _toy_markdown_lowercase),
    "toy_no_region": lambda tmp: _toy(tmp, "no_region", _toy_no_region),
})


def _zeros(*shape):
    import torch

    return torch.zeros(*shape)


def _nan_W():
    import torch

    return torch.full((1280, 2), float("nan"))


def _inria_with(tmp: Path, negative: bytes) -> Path:
    """An INRIA-style folder (pos/ of three 64 x 128 crops) whose one negative photo is `negative`."""
    root = _in(tmp) / "inria"
    (root / "pos").mkdir(parents=True)
    (root / "neg").mkdir()
    for k in range(3):
        _png(tmp, f"crop00{k}a.png", size=(128, 64), folder=root / "pos")
    (root / "neg" / "photo.png").write_bytes(negative)
    return root


def _root_can_write(tmp: Path):
    return ROOT_CAN_WRITE if os.geteuid() == 0 else None


# ----------------------------------------------------------------------------------------------
# Checks used by call rows
# ----------------------------------------------------------------------------------------------

def _homography_points(n=12, seed=0):
    rng = np.random.default_rng(seed)
    X, Y = rng.uniform(0, 0.2, n), rng.uniform(0, 0.15, n)
    H = np.array([[500.0, 20, 300], [-10, 480, 240], [0.1, 0.05, 1]])
    p = H @ np.stack([X, Y, np.ones(n)])
    return (p[0] / p[2], p[1] / p[2], X, Y), H


def _same_homography(H):
    _, H_true = _homography_points()
    return np.allclose(H / H[2, 2], H_true / H_true[2, 2], rtol=1e-6, atol=1e-6)


def _nan_corner_views():
    """Corners of the committed boards with one NaN corner in view 2 (index 1)."""
    from hw2lib.calibration import boards

    truth = boards.load_ground_truth(CHESSBOARDS_DIR)
    corners = [np.array(v["corners_px"], float) for v in truth["views"][:4]]
    corners[1][5, 0] = np.nan
    return corners


def _big_board_found_as_small() -> bool:
    """A board image upscaled 4x (2560 x 1920: searched downscaled, refined at full resolution) gives
    the generator's true corners to 0.4 px RMS of the original's pixels (0.17 px in the original; the
    upscaling's interpolation costs the rest: a full-resolution search does no better)."""
    import cv2

    from hw2lib.calibration import corners as cn
    from hw2lib.calibration.boards import load_ground_truth

    truth = load_ground_truth(CHESSBOARDS_DIR)["views"][0]["corners_px"]
    big = cv2.resize(cn.read_grey(CHESSBOARDS_DIR / "board_01.png"), (2560, 1920), interpolation=cv2.INTER_CUBIC)
    large, _ = cn.find_corners(big)
    return large is not None and np.sqrt(np.mean(np.sum(((large + 0.5) / 4 - 0.5 - truth) ** 2, axis=1))) < 0.4


def _lines_match(path_clean, path_degraded) -> bool:
    """The lines of a scan with invalid returns match those of the same scan without them, judged
    against the true room (hw2lib.lines.quality): every segment on a boundary, no more bridging,
    coverage of the boundary the scan hits within 10 points, and about as many lines (+-25%): no wall
    split by dropped returns (a split-and-merge that does not skip them finds 0 lines with every third
    range NaN, and 30 instead of 16 with 8%).
    (10 points: where a wall's returns are 0.15-0.3 m apart a dropped one leaves a gap the 0.3 m gap
    cut does not bridge; measured 78.5% -> 71.2% with 8% of the ranges NaN.)"""
    from hw2lib.lines.quality import assess_lines
    from hw2lib.lines.scans import read_scan_csv

    q = []
    for path in (path_clean, path_degraded):
        got = lines.extract_scan_lines(read_scan_csv(path))
        q.append((got.n_lines, assess_lines(got.segend, got.x_r, got.y_r, got.theta)))
    (n0, clean), (n1, degraded) = q
    return bool(degraded.on_boundary >= 0.95 and degraded.n_bridging <= clean.n_bridging
                and degraded.coverage >= clean.coverage - 0.10 and 0.75 * n0 <= n1 <= 1.25 * n0)


def _nan_scan_matches_clean(tmp) -> bool:
    return _lines_match(SCANS_DIR / "rangeData_4_9_360.csv", FIXTURES["scan_nan3"](Path(tmp)))


def _random_nan_scan_matches_clean(tmp: Path) -> bool:
    rng = np.random.default_rng(1)

    def drop(rho):
        rho[rng.random(rho.size) < 0.08] = np.nan
        return rho

    return _lines_match(SCANS_DIR / "rangeData_4_9_360.csv", _scan_variant(Path(tmp), "nan8.csv", drop))


def _wall_lines(drop):
    """Lines of a scan of the room's wall y = 10 from (5, 5), 0.5 degree beams, with beams `drop`
    (a boolean mask over the beams) made invalid (NaN)."""
    scan = _box_room_scan(5.0, 5.0, 720)
    on_wall = np.abs(scan.theta - np.pi / 2) < np.deg2rad(40)
    rho = np.where(drop, np.nan, scan.rho)[on_wall]
    from hw2lib.lines.scans import Scan

    return lines.extract_scan_lines(Scan(5.0, 5.0, scan.theta[on_wall], rho))


def _doorway_gap_ends_segment(tmp: Path) -> bool:
    """A run of 12 invalid beams (6 degrees, about 0.5 m of wall) ends the wall's segment there."""
    drop = np.zeros(720, bool)
    drop[174:186] = True  # around theta = pi / 2 (beam 180)
    got = _wall_lines(drop)
    return bool(got.n_lines == 2 and np.all(np.abs(got.segend[:, [1, 3]] - 10) < 1e-6))


def _scattered_invalid_keep_the_wall(tmp: Path) -> bool:
    """Every third beam invalid: still one segment for the one wall."""
    drop = np.zeros(720, bool)
    drop[::3] = True
    return _wall_lines(drop).n_lines == 1


# --- Problems 3-5 and the handout builder

def _svm_default_folder_survives_an_interrupt(tmp) -> bool:
    """SIGTERM in the middle of `hw2 svm --type toy` with the default log folder: the previous model is
    still there and no partial folder is left; a run that finishes replaces the folder."""
    import torch

    from hw2lib.pedestrians import svm
    from hw2lib.safe_io import Interrupted

    def interrupted(*args, **kwargs):
        raise Interrupted(signal.SIGTERM)

    saved = svm.CHECKPOINTS_DIR, svm.GRADIENTS["autograd"]
    svm.CHECKPOINTS_DIR = Path(tmp) / "checkpoints"
    previous = svm.CHECKPOINTS_DIR / "toy" / "model.pt"
    previous.parent.mkdir(parents=True)
    previous.write_bytes(b"the previous model")
    try:
        svm.GRADIENTS["autograd"] = interrupted
        status = main(["svm", "--type", "toy", "--steps", "50", "--plot", f"{tmp}/toy.png"])
        kept = status == 128 + signal.SIGTERM and previous.read_bytes() == b"the previous model"
        kept = kept and not _partials(Path(tmp)) and not (Path(tmp) / "toy.png").exists()
        svm.GRADIENTS["autograd"] = saved[1]
        status = main(["svm", "--type", "toy", "--steps", "50", "--plot", f"{tmp}/toy.png"])
        replaced = status == 0 and set(torch.load(previous, weights_only=False)) >= {"W", "b"}
    finally:
        svm.CHECKPOINTS_DIR, svm.GRADIENTS["autograd"] = saved
    return kept and replaced and not _partials(Path(tmp))


TOY_PARTS = {"P1 (i) double", "P1 (ii) triple", "P2 (i) square", "P1 (iv) inline"}


def _handout_interrupted_leaves_nothing(tmp) -> bool:
    """`hw2 handout` killed after writing a few files (SIGTERM is an Interrupted there): no half tree,
    no key, no partial folder; the rerun builds the tree instead of refusing a non-empty OUTDIR."""
    import shutil as shutil_module

    from hw2lib.handout import build
    from hw2lib.safe_io import Interrupted

    tmp = Path(tmp)
    src, out, key = _toy(tmp), tmp / "student", tmp / "key.json"
    real, copied = shutil_module.copymode, []

    def copymode(a, b):
        copied.append(b)
        if len(copied) == 3:
            raise Interrupted(signal.SIGTERM)
        real(a, b)

    shutil_module.copymode = copymode
    try:
        with pytest.raises(Interrupted):
            build.build(src, out, known_parts=TOY_PARTS, key=key)
    finally:
        shutil_module.copymode = real
    nothing = not out.exists() and not key.exists() and not _partials(tmp)
    build.build(src, out, known_parts=TOY_PARTS, key=key)
    return nothing and (out / "handout.json").is_file() and key.is_file() and not _partials(tmp)


def _crashed_sim_keeps_the_old_video(tmp) -> bool:
    """A run whose detector crashes after two frames: the older cam.mp4 at --video is left as it was,
    the bag of the failed run is deleted and no partial file is left (an interrupt keeps both)."""
    from hw2lib.robot.stop_sign.mission import run_mission

    tmp = Path(tmp)
    video = FIXTURES["old_mp4"](tmp)
    frames = []

    def crashing(rgb):
        frames.append(1)
        if len(frames) == 3:
            raise RuntimeError("the detector crashed")

    with pytest.raises(RuntimeError, match="crashed"):
        run_mission(seconds=3, video=video, bag=tmp / "run", camera_hz=2, lidar_hz=2, detector=crashing)
    return video.read_bytes() == b"an older video" and not (tmp / "run").exists() and not _partials(tmp)


def _damaged_cache_entry_is_recomputed(tmp) -> bool:
    """A zero-byte bottleneck cache entry (a full disk, a crash): recomputed and replaced, not an EOFError."""
    from hw2lib.transfer import bottlenecks
    from hw2lib.transfer.images import file_digest

    image = FIXTURES["small_png"](Path(tmp))
    saved = os.environ.get("HW2_BOTTLENECK_CACHE")
    os.environ["HW2_BOTTLENECK_CACHE"] = str(Path(tmp) / "cache")
    try:
        entry = bottlenecks.cache_dir() / f"{file_digest(image)}.npy"
        entry.parent.mkdir(parents=True)
        entry.write_bytes(b"")
        value = bottlenecks.bottlenecks([image], progress=False)
        again = np.load(entry)
    finally:
        if saved is None:
            os.environ.pop("HW2_BOTTLENECK_CACHE")
        else:
            os.environ["HW2_BOTTLENECK_CACHE"] = saved
    return value.shape == (1, 1280) and np.all(np.isfinite(value)) and np.array_equal(again, value[0])


def _retrain_a_valid_head(tmp) -> bool:
    """The good neighbour: `hw2 retrain --model {tmp}/m --steps 20` saves a head that loads (the
    record of the last model, data/generated/retrain/last_model.txt, is put back afterwards)."""
    from hw2lib.transfer.classifier import load_classifier
    from hw2lib.transfer.retrain import LAST_MODEL

    before = LAST_MODEL.read_bytes() if LAST_MODEL.exists() else None
    try:
        status = main(["retrain", "--image_dir", str(FIXTURES["imgs"](Path(tmp))), "--model", f"{tmp}/m",
                       "--steps", "20", "--json"])
        labels = load_classifier(Path(tmp) / "m").labels
    finally:
        if before is None:
            LAST_MODEL.unlink(missing_ok=True)
        else:
            LAST_MODEL.write_bytes(before)
    return status == 0 and labels == ["neg", "stop_sign"]


def _diverged_retrain_leaves_nothing(tmp) -> bool:
    """A training that diverges (the final layer's weights made NaN after training): `hw2 retrain` says so
    in one line, exit 2, and removes the model folder and the logs it created."""
    import torch

    from hw2lib.transfer import retrain

    real = retrain.train_final_layer

    def diverged(*args, **kwargs):
        layer, curves = real(*args, **kwargs)
        with torch.no_grad():
            layer.W.fill_(float("nan"))
        return layer, curves

    retrain.train_final_layer = diverged
    try:
        status = main(["retrain", "--image_dir", str(FIXTURES["imgs"](Path(tmp))), "--model", f"{tmp}/new/m",
                       "--steps", "5"])
    finally:
        retrain.train_final_layer = real
    return status == 2 and not (Path(tmp) / "new").exists() and not _partials(Path(tmp))


def _parser_builds_without_torch() -> bool:
    """`hw2 --help` and every command's start-up build the parser without importing torch (heavy imports
    happen in `run`), and hw2 retrain's written-out defaults are the library's."""
    from hw2lib.cli import retrain as retrain_cli
    from hw2lib.transfer import retrain

    code = "import sys; from hw2lib.cli import build_parser; build_parser(); print('torch' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO_ROOT)})
    cli_defaults = (retrain_cli.STEPS, retrain_cli.LEARNING_RATE, retrain_cli.TRAIN_BATCH_SIZE,
                    retrain_cli.default_model_dir())
    same = cli_defaults == (retrain.STEPS, retrain.LEARNING_RATE, retrain.TRAIN_BATCH_SIZE, retrain.DEFAULT_MODEL_DIR)
    return done.stdout.strip() == "False" and same


def _save_nan_head(tmp):
    """save_model of a head with a NaN weight (a diverged training): refused, nothing written."""
    import torch

    from hw2lib.transfer.retrain import FinalLayer, save_model

    layer = FinalLayer(1280, 2)
    with torch.no_grad():
        layer.W[5, 1] = float("nan")
    save_model(Path(tmp) / "model", layer, ["neg", "stop_sign"], {})


def _huge_jpeg_read_reduced_huge_png_refused(tmp) -> bool:
    """The size policy of load_image, at a small scale (MAX_PIXELS 100 000, MAX_SIDE 256): a 2048 x 2048
    JPEG is decoded at 1/8 (256 x 256) and read; the same image as PNG is refused with its size."""
    from PIL import Image

    from hw2lib.transfer import images

    folder = _in(Path(tmp))
    Image.new("RGB", (2048, 2048), (200, 20, 20)).save(folder / "big.jpg", quality=50)
    Image.new("RGB", (2048, 2048), (200, 20, 20)).save(folder / "big.png")
    saved = images.MAX_PIXELS, images.MAX_SIDE
    images.MAX_PIXELS, images.MAX_SIDE = 100_000, 256
    try:
        reduced = images.load_image(folder / "big.jpg")
        with pytest.raises(images.DatasetError, match=r"2048x2048 px .* larger than"):
            images.load_image(folder / "big.png")
    finally:
        images.MAX_PIXELS, images.MAX_SIDE = saved
    return reduced.shape == (256, 256, 3) and reduced[..., 0].mean() > 150


# ----------------------------------------------------------------------------------------------
# The table
# ----------------------------------------------------------------------------------------------

SIM = "sim --seconds 1 --camera-hz 2 --lidar-hz 2"

ROWS = [
    # --- hw2 data: arguments checked before anything is touched; atomic folders with a manifest
    cli("data chessboards --seed -1", 2, ["--seed", ">= 0"]),
    cli("data scans --seed -1", 2, ["--seed", ">= 0"]),
    cli("data --seed -1", 2, ["--seed"]),
    cli("data scans --seed x", 2, ["--seed"]),
    cli("data scans --data-dir {tmp}/nowhere", 2, ["--data-dir", "no such folder"]),
    cli("data scans --data-dir {tmp} --seed 4", 0, creates=["scans/manifest.json", "scans/rangeData_4_9_360.csv"]),
    cli("calibrate --images {mixed}", 2, ["mixed or stale", "board_03.png", "hw2 data chessboards"]),
    cli("calibrate --images {stale}", 2, ["mixed or stale", "version"]),
    cli("calibrate --images {generated} --json", 0, json=True),
    call(_write_boards, ("{tmp}",), InputError, "seed", kwargs={"seed": -1}),
    call(_write_boards, ("{tmp}",), InputError, "n_views", kwargs={"n_views": 0}),
    call(_write_scans, ("{tmp}",), InputError, "seed", kwargs={"seed": -2}),

    # --- hw2 sim: bounded recordings, warnings, clean interrupts, options named
    cli("sim --seed -1", 2, ["--seed", ">= 0"]),
    cli("sim --bag ''", 2, ["--bag", "expected a name"]),
    cli("sim --video {dir_mp4}", 2, ["--video", "is a folder"]),
    cli("sim --video {tmp}/cam.avi", 2, ["--video", ".mp4"]),
    cli("sim --video {tmp}/no/cam.mp4", 2, ["--video", "does not exist"]),
    cli("sim --bag {tmp}/no/run", 2, ["--bag", "does not exist"]),
    cli("sim --bag {scan}", 2, ["--bag", "already exists"]),
    cli("sim --goal 1,nan,0", 2, ["--goal", "finite"]),
    cli(f"{SIM} --goal 50,0,0", 0, ["warning", "goal (50, 0)", "outside"]),
    cli(f"{SIM} --start 0,0,0 --goal 0.2,0,0", 0),
    cli(f"{SIM} --video {{tmp}}/cam.mp4 --bag {{tmp}}/run", 0, creates=["cam.mp4", "run/metadata.yaml"],
        stdout=["video: {tmp}/cam.mp4", "bag: {tmp}/run"]),
    cli("sim --seconds 1", 2, ["MUJOCO_GL", "egl"], env={"MUJOCO_GL": "bogus"}),
    cli("sim --seconds 1", 2, ["HW2_RENDERER", "raycast"], env={"HW2_RENDERER": "bogus"}),
    cli("sim --goal 50,0,0 --seconds 600 --camera-hz 2", 130, ["interrupted", "SIGINT"], kill=(signal.SIGINT, 4)),

    # --- hw2 calibrate: patterns, bounds, suspect calibrations, JSON
    cli("calibrate --corners 2x2", 2, ["--corners", "at least 3"]),
    cli("calibrate --corners 2x3", 2, ["--corners", "at least 3"]),
    cli("calibrate --corners 3x2", 2, ["--corners", "at least 3"]),
    cli("calibrate --corners 7by9", 2, ["--corners", "COLSxROWS"]),
    cli("calibrate --k 1e300,1e300", 2, ["--k", "no lens"]),
    cli("calibrate --k nan,0", 2, ["--k", "finite"]),
    cli("calibrate --square 1e300", 2, ["--square", "between"]),
    cli("calibrate --square 0", 2, ["--square"]),
    cli("calibrate --yaml {tmp}/no/cam.yaml", 2, ["--yaml", "does not exist"]),
    cli("calibrate --yaml {tmp}", 2, ["--yaml", "is a folder"]),
    cli("calibrate --images {tmp}/nothing", 2, ["nothing"]),
    cli("calibrate --images {boards3x3} --corners 3x3 --yaml {tmp}/cam.yaml", 2,
        ["suspect", "larger grid", "--force"]),
    cli("calibrate --images {boards3x3} --corners 3x3 --json", 1, ["suspect", "RMS", "larger grid"], json=True),
    cli("calibrate --images {boards3x3} --corners 3x3 --yaml {tmp}/cam.yaml --force", 1, ["suspect"],
        creates="cam.yaml"),
    cli("calibrate --images {boards5} --corners 4x5", 2, ["larger grid", "--corners"]),
    cli("calibrate --images {boards5} --corners 3x3", 2, ["at least 3 are needed", "larger grid"]),
    cli("calibrate --images {boards5} --yaml {tmp}/cam.yaml --json", 0, creates="cam.yaml", json=True),
    cli("calibrate --images {boards5} --k 0.15,0.01", 0, stdout="held fixed"),
    cli("calibrate --images {big_blank}", 2, ["no", "board"], max_seconds=40),
    call(_big_board_found_as_small, ok=bool, max_seconds=20),

    # --- hw2 lines: output paths before the work, names printed as written, pipes
    cli("lines --plot {tmp}/no/lines.png", 2, ["--plot", "does not exist"]),
    cli("lines --plot {readonly}/lines.png", 2, ["--plot", "not writable"], skip_if=_root_can_write),
    cli("lines --plot {tmp}/lines.gif", 2, ["--plot", "unsupported", ".png"]),
    cli("lines --plot {tmp}/lines", 2, ["--plot", "without a file type"]),
    cli("lines --plot {tmp}", 2, ["--plot", "is a folder"]),
    cli("lines --plot {tmp}/lines.png", 0, creates="lines.png", stdout="plot written to {tmp}/lines.png"),
    cli("lines --plot {tmp}/lines.pdf", 0, creates="lines.pdf", stdout="plot written to {tmp}/lines.pdf"),
    cli("lines {tmp}", 2, ["is a directory"]),
    cli("lines {tmp}/missing.csv", 2, ["no such scan"]),
    cli("lines --threshold -1", 2, ["LINE_POINT_DIST_THRESHOLD"]),
    cli("lines --max-gap -0.3", 2, ["--max-gap", ">= 0"]),
    cli("lines --noise-k -5", 2, ["--noise-k", ">= 0"]),
    cli("lines --gap-beams nan", 2, ["--gap-beams", ">= 0"]),
    cli("lines --json", 0, json=True),
    cli("lines | head -1", 0, sub=True, stdout="rangeData_4_9_360.csv"),
    cli("lines {scan_1e6} --json", 0, json=True, max_seconds=20),
    call(_dense_lines_fast, ok=bool, max_seconds=5),
    call(_nan_scan_matches_clean, ("{tmp}",), ok=bool),
    call(_random_nan_scan_matches_clean, ("{tmp}",), ok=bool),
    call(_doorway_gap_ends_segment, ("{tmp}",), ok=bool),
    call(_scattered_invalid_keep_the_wall, ("{tmp}",), ok=bool),

    # --- the handout's functions: shape, count and finiteness checked with errors a student reads
    call(cal.estimateHomography, ([0, 1, 2], [0, 1, 2], [0, 1, 0], [0, 0, 1]), InputError, "at least 4"),
    call(cal.estimateHomography, ([0, 1, 2, 3], [0, 1, 2, 3], [0, 1, 2, 3], [0, 1, 2, 3]), InputError, "one line"),
    call(cal.estimateHomography, ([0, 1, np.nan, 3], [0, 1, 2, 3], [0, 1, 0, 1], [0, 0, 1, 1]), InputError,
         ["u_meas", "finite"]),
    call(cal.estimateHomography, ([0, 1, 2, 3], [0, 1, 2], [0, 1, 0, 1], [0, 0, 1, 1]), InputError, "one length"),
    call(cal.estimateHomography, lambda: _homography_points()[0], ok=_same_homography),
    call(cal.calibrate, lambda: (_nan_corner_views(), 7, 9, 0.0205, (640, 480)), InputError, ["view 2", "finite"]),
    call(cal.writeCalibrationYaml, (np.full((3, 3), np.nan), [0.1, 0.0], (640, 480), "{tmp}/cam.yaml"),
         InputError, ["A", "finite"]),
    call(cal.writeCalibrationYaml, (np.eye(3), [0.1], (640, 480), "{tmp}/cam.yaml"), InputError, "dist_k"),
    call(cal.writeCalibrationYaml, (np.eye(3), [0.1, 0.0], (640, 0), "{tmp}/cam.yaml"), InputError, "image_size"),
    call(cal.writeCalibrationYaml, (np.diag([500.0, 480, 1]), [0.1, 0.0], (640, 480), "{tmp}/cam.yaml"),
         creates="cam.yaml", ok=lambda text: "plumb_bob" in text),
    call(lines.FitLine, ([], []), InputError, "at least 1 point"),
    call(lines.FitLine, ([0.1, 0.2], [1.0]), InputError, "one length"),
    call(lines.FitLine, ([0.1, np.nan], [1.0, 1.0]), InputError, ["theta", "finite"]),
    call(lines.FitLine, (np.arctan2([1.0, 1.0, 1.0], [-1.0, 0.0, 1.0]), np.hypot([-1.0, 0, 1], [1.0, 1, 1])),
         ok=lambda line: np.allclose(line, (np.pi / 2, 1.0))),
    call(lines.ExtractLines, ([0.0, np.nan, 0.2, 0.3, 0.4], [1.0] * 5), InputError, ["theta", "finite"]),
    call(lines.ExtractLines, ([0.0, 0.1], [1.0] * 3), InputError, "one length"),
    call(lines.ExtractLines, (np.linspace(0, 0.5, 50), np.full(50, 2.0)), ok=lambda out: len(out[0]) >= 1),

    # --- Problems 3-5 add their rows here.
    # P3 pedestrians: arguments refused before anything is rendered
    cli("data pedestrians --seed -1", 2, ["--seed", ">= 0"]),
    cli("data pedestrians --from-inria {tmp}", 2, ["--from-inria", "--out"]),
    cli("data pedestrians --data-dir {tmp}", 2, ["--data-dir", "--out"]),
    cli("data scans --out {tmp}/x.npz", 2, ["--out", "pedestrians"]),
    cli("svm --type hog --data {tmp}/nothere.npz", 2, ["--data", "no such file"]),
    cli("svm --type bogus", 2, ["--type", "invalid choice"]),
    # P4 transfer: folders, models and images named in one line
    cli("retrain --image_dir {tmp}/nothere", 2, ["nothere", "no such folder"]),
    cli("retrain --image_dir {tmp}", 2, ["no label folders"]),
    cli("classify --test_image_dir {tmp} --model {tmp}/nomodel", 2, ["nomodel", "no retrained model"]),
    cli("detect --scheme brute --image {tmp}/none.jpg --model {tmp}/nomodel", 2, ["error"]),
    cli("detect --scheme bogus --image {tmp}/none.jpg", 2, ["--scheme", "invalid choice"]),
    # P5: the detector method and its model
    cli("sim --detector bogus", 2, ["--detector", "invalid choice"]),
    cli("sim --detector cnn --model {tmp}/nomodel --seconds 1", 2, ["--detector cnn", "no retrained model"]),

    # --- P3-P5 and the handout builder: one line and exit 2 before any work; nothing lost
    # hw2 svm: numbers, seed, output paths checked first; the default log folder swapped in on success
    cli("svm --type hog --data {zero_npz}", 2, ["--data", "not a readable npz", "empty file"]),
    cli("svm --type hog --data {text_npz}", 2, ["--data", "not a readable npz", "not a zip"]),
    cli("svm --type hog --data {truncated_npz}", 2, ["--data", "npz"]),
    cli("svm --type hog --test-data {zero_npz} --data {truncated_npz}", 2, ["--data"]),
    cli("svm --type toy --lr inf", 2, ["--lr", "finite"]),
    cli("svm --type toy --lr nan", 2, ["--lr", "finite"]),
    cli("svm --type toy --lr 0", 2, ["--lr", "> 0"]),
    cli("svm --type toy --lr -0.1", 2, ["--lr", "> 0"]),
    cli("svm --type toy --lam inf", 2, ["--lam", "finite"]),
    cli("svm --type toy --lam 1e30", 2, ["--lam", "<= 100"]),
    cli("svm --type toy --lam -1", 2, ["--lam", ">= 0"]),
    cli("svm --type toy --lr 50 --lam 0.1", 2, ["lr * lam", "diverges"]),
    cli("svm --type toy --seed -1", 2, ["--seed", ">= 0"]),
    cli("svm --type toy --seed 4294967296", 2, ["--seed", "4294967295"]),
    cli("svm --type toy --steps 100000000", 2, ["--steps", "200000"]),
    cli("svm --type toy --steps 0", 2, ["--steps", "from 1"]),
    cli("svm --type toy --logdir {afile}", 2, ["--logdir", "is a file"]),
    cli("svm --type toy --logdir {afile}/sub", 2, ["--logdir", "is a file, not a folder"]),
    cli("svm --type toy --plot {tmp}/x.txt", 2, ["--plot", "'.txt'", ".png"]),
    cli("svm --type toy --plot {tmp}/boundary", 2, ["--plot", "without a file type"]),
    cli("svm --type toy --plot {tmp}/no/x.png", 2, ["--plot", "does not exist"]),
    cli("svm --type toy --plot {tmp}", 2, ["--plot", "is a folder"]),
    cli("svm --type hog --plot {tmp}/x.png", 2, ["--plot", "--type toy"]),
    cli("svm --type toy --steps 200 --logdir {tmp}/logs/svm --plot {tmp}/toy.png --json", 0,
        creates=["toy.png", "logs/svm/model.pt"], json=True),
    call(_svm_default_folder_survives_an_interrupt, ("{tmp}",), ok=bool),
    # hw2 retrain: numbers, seed, --model and --logdir checked first (not inside --image_dir)
    cli("retrain --image_dir {imgs} --seed -1", 2, ["--seed", ">= 0"]),
    cli("retrain --image_dir {imgs} --learning_rate inf", 2, ["--learning_rate", "finite"]),
    cli("retrain --image_dir {imgs} --learning_rate nan", 2, ["--learning_rate", "finite"]),
    cli("retrain --image_dir {imgs} --learning_rate 0", 2, ["--learning_rate", "> 0"]),
    cli("retrain --image_dir {imgs} --steps 0", 2, ["--steps", "from 1"]),
    cli("retrain --image_dir {imgs} --steps 100000000", 2, ["--steps", "1000000"]),
    cli("retrain --image_dir {imgs} --train_batch_size 1000000000", 2, ["--train_batch_size", "10000"]),
    cli("retrain --image_dir {imgs} --model {afile}", 2, ["--model", "is a file"]),
    cli("retrain --image_dir {imgs} --model {afile}/sub", 2, ["--model", "is a file, not a folder"]),
    cli("retrain --image_dir {imgs} --model {tmp}/m --logdir {afile}/sub", 2, ["--logdir", "is a file"]),
    cli("retrain --image_dir {imgs} --model {imgs}/model", 2, ["--model", "inside --image_dir"]),
    cli("retrain --image_dir {imgs} --model {tmp}/m --logdir {imgs}/neg/logs", 2, ["--logdir", "inside --image_dir"]),
    call(_retrain_a_valid_head, ("{tmp}",), ok=bool, creates=["m/head.pt", "m/labels.txt"]),
    call(_save_nan_head, ("{tmp}",), ModelError, ["NaN", "smaller --learning_rate"]),
    call(_diverged_retrain_leaves_nothing, ("{tmp}",), ok=bool),
    call(_parser_builds_without_torch, ok=bool),
    # hw2 classify / detect: heads validated on load (W (1280, n), b (n,), n unique labels, finite)
    cli("classify --test_image_dir {imgs} --model {head_nan}", 2, ["head.pt", "NaN"]),
    cli("classify --test_image_dir {imgs} --model {head_extra}", 2, ["W has shape (1280, 2)", "3 labels"]),
    cli("classify --test_image_dir {imgs} --model {head_dup}", 2, ["distinct", "neg more than once"]),
    cli("classify --test_image_dir {imgs} --model {head_dim}", 2, ["W has shape (100, 2)", "(1280, 2)"]),
    cli("classify --test_image_dir {imgs} --model {head_b}", 2, ["b has shape (3,)", "(2,)"]),
    cli("classify --test_image_dir {imgs} --model {head_intlabels}", 2, ["labels must be", "strings"]),
    cli("classify --test_image_dir {imgs_huge} --model {head_good}", 2, ["huge.png", "30000x30000", "MP"]),
    cli("detect --scheme conv --image {huge_png} --model {head_good}", 2, ["huge.png", "30000x30000", "MP"]),
    cli("detect --scheme conv --image {small_png} --model {head_nan}", 2, ["NaN"]),
    cli("detect --scheme conv --image {small_png} --model {head_good} --out {tmp}/x.txt", 2, ["--out", "'.txt'"]),
    cli("detect --scheme conv --image {small_png} --model {head_good} --out {tmp}/x", 2, ["--out", "without a file"]),
    cli("detect --scheme conv --image {small_png} --model {head_good} --out {small_png}", 2, ["--out", "is --image"]),
    cli("detect --scheme conv --image {small_png} --model {head_good} --out {tmp}/no/x.png", 2,
        ["--out", "does not exist"]),
    cli("detect --scheme brute --grid 1000x1000 --image {small_png} --model {head_good}", 2, ["--grid", "1024"]),
    cli("detect --scheme conv --image {small_png} --model {head_good} --out {tmp}/conv.png --json", 0,
        creates="conv.png", json=True),
    call(_huge_jpeg_read_reduced_huge_png_refused, ("{tmp}",), ok=bool),
    call(_damaged_cache_entry_is_recomputed, ("{tmp}",), ok=bool),
    cli("data pedestrians --from-inria {inria_huge} --out {tmp}/p.npz", 2, ["photo.png", "30000x30000"]),
    # hw2 sim: a detector needs its sensors; --model checked before the run; a failed run keeps old files
    cli("sim --camera-hz 0", 2, ["--detector color", "--camera-hz 0"]),
    cli("sim --lidar-hz 0", 2, ["--detector color", "--lidar-hz 0"]),
    cli("sim --detector cnn --lidar-hz 0 --model {head_good}", 2, ["--detector cnn", "--lidar-hz 0"]),
    cli("sim --model {head_good}", 2, ["--model", "--detector cnn"]),
    cli("sim --detector cnn --model {head_nan}", 2, ["--detector cnn", "NaN"]),
    cli("sim --detector cnn --model {head_nostop} --video {old_mp4}", 2, ["cat, dog", "stop_sign"]),
    cli("sim --seconds 1e9", 2, ["--seconds", "3600"]),
    cli("sim --camera-hz 1e9", 2, ["--camera-hz", "1000"]),
    cli("sim --seed 4294967296", 2, ["--seed", "4294967295"]),
    cli("sim --detector none --lidar-hz 0 --camera-hz 2 --seconds 1", 0),
    call(_crashed_sim_keeps_the_old_video, ("{tmp}",), ok=bool),
    # hw2 handout: OUTDIR and --key checked first; mistyped markers and unmarked parts stop the build
    cli("handout {afile} --src {toy}", 2, ["OUTDIR", "is a file"]),
    cli("handout {tmp}/out --src {toy} --key {tmp}", 2, ["--key", "is a folder"]),
    cli("handout {tmp}/out --src {toy} --key {tmp}/out/key.json", 2, ["--key", "inside OUTDIR"]),
    cli("handout {tmp}/out --src {toy} --key {tmp}/no/key.json", 2, ["--key", "does not exist"]),
    cli("handout {tmp}/out --src {toy} --key {tmp}/key.txt", 2, ["--key", ".json"]),
    cli("handout {tmp}/out --src {toy_badjson}", 2, ["notebooks/P1_toy.ipynb line 1", "not JSON"]),
    cli("handout {tmp}/out --src {toy_notnb}", 2, ["notebooks/P1_toy.ipynb", "not a notebook"]),
    cli("handout {tmp}/out --src {toy_latin1}", 2, ["hw2lib/toy/student.py line", "not UTF-8"]),
    cli("handout {tmp}/out --src {toy_lower}", 2, ["student.py line", "looks like a marker", "begin solution"]),
    cli("handout {tmp}/out --src {toy_nbsp}", 2, ["student.py line", "looks like a marker", "\\xa0"]),
    cli("handout {tmp}/out --src {toy_nbsp_mid}", 2, ["student.py line", "malformed marker"]),
    cli("handout {tmp}/out --src {toy_four}", 2, ["student.py line", "looks like a marker", "####"]),
    cli("handout {tmp}/out --src {toy_two}", 2, ["student.py line", "looks like a marker", "## BEGIN"]),
    cli("handout {tmp}/out --src {toy_md_lower}", 2, ["P1_toy.ipynb cell 2 line 1", "looks like a marker"]),
    cli("handout {tmp}/out --src {toy_no_region}", 2, ["'P2 (i) square'", "no '### BEGIN SOLUTION"]),
    cli("handout {tmp}/out --src {toy} --key {tmp}/key.json --json", 0, creates=["key.json", "out/handout.json"],
        json=True),
    call(_handout_interrupted_leaves_nothing, ("{tmp}",), ok=bool),
]


# hw2 grade, hw2 submit and hw2 autograder

def _toy_handout(tmp: Path) -> Path:
    """The toy workbook's student tree (`hw2 handout` of _toy)."""
    from hw2lib.handout import build

    return build.build(_toy(tmp), _in(tmp) / "student").out


def _toy_import_loop(tmp: Path) -> Path:
    """A student tree whose student file loops at import (the self-check must still answer)."""
    tree = _toy_handout(tmp)
    path = tree / "hw2lib/toy/student.py"
    path.write_text(path.read_text().replace("import numpy as np\n", "import numpy as np\nwhile True:\n    pass\n"))
    return tree


def _real_submission(tmp: Path, files: dict) -> Path:
    """A folder submission of the real handout holding only `files` (path -> bytes)."""
    sub = _in(tmp) / "submission"
    for name, data in files.items():
        (sub / name).parent.mkdir(parents=True, exist_ok=True)
        (sub / name).write_bytes(data)
    return sub


def _fitline_attack(body: str):
    """A real submission whose FitLine region is `body` (four-space indented lines)."""
    def make(tmp: Path) -> Path:
        from hw2lib.handout import grade

        text = grade.student_base(REPO_ROOT).texts["hw2lib/lines/split_merge.py"]
        stub = next(ln for ln in text.splitlines() if ln.startswith('    raise NotImplementedError("P2 (i): fit'))
        return _real_submission(tmp, {"hw2lib/lines/split_merge.py": text.replace(stub, body).encode()})
    return make


def _no_gain(body: str):
    """A call row: a real submission whose FitLine region is `body`, graded on P2, completes, gains
    nothing, and FitLine is wrong."""
    def grade_it(tmp: str) -> bool:
        from hw2lib.handout import grade

        start = time.monotonic()
        path = _fitline_attack(body)(Path(tmp))
        result = {r.part: r for r in grade.grade_submission(path, ["P2"], timeout=10).parts}
        return (not [p for p, r in result.items() if r.status == "solved"]
                and result["P2 (i) FitLine"].status == "wrong" and time.monotonic() - start < 120)
    grade_it.__name__ = "no_gain"
    return grade_it


def _interrupted_grade_leaves_no_process(tmp: str) -> bool:
    """Ctrl-C during `hw2 grade --hidden`: it stops with one line and leaves no judge, sandbox or worker."""
    sub = _fitline_attack("    while True:\n        pass")(Path(tmp))
    proc = _hw2("grade", "P2", "--hidden", "--submission", str(sub), start_new_session=True)
    time.sleep(8)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    time.sleep(1)
    left = subprocess.run(["pgrep", "-f", str(sub)], capture_output=True, text=True).stdout.split()
    return proc.returncode == 130 and "interrupted by SIGINT" in err and not left


def _submit_in(tree_fixture, *args):
    """`hw2 submit ARGS` run in the fixture's tree: (exit status, stderr)."""
    def run(tmp: str):
        tree = tree_fixture(Path(tmp))
        env = {**os.environ, "PYTHONPATH": str(tree)}
        done = subprocess.run([sys.executable, "-P", "-m", "hw2lib.cli", "submit", *[a.format(tmp=tmp) for a in args]],
                              cwd=tree, env=env, capture_output=True, text=True, timeout=300)
        return done.returncode, done.stderr
    return run


FIXTURES.update({
    "toy_student": _toy_handout,
    "toy_import_loop": _toy_import_loop,
    "sub_latin1": lambda tmp: _real_submission(tmp, {"hw2lib/lines/split_merge.py": "# caf\xe9\n".encode("latin-1")}),
    "sub_badnb": lambda tmp: _real_submission(tmp, {"notebooks/P2_line_extraction.ipynb": b"{not json"}),
    "marks_bad": lambda tmp: _file(tmp, "marks.csv", b"id,part\nalice,P1 (i)\n"),
})

GRADER_ROWS = [
    # hw2 grade: numbers and paths checked first; --tree must be a tree's root; --hidden grades submissions only
    cli("grade --timeout inf --tree {toy}", 2, ["--timeout", "finite"]),
    cli("grade --timeout nan --tree {toy}", 2, ["--timeout", "finite"]),
    cli("grade --timeout -1 --tree {toy}", 2, ["--timeout", "> 0"]),
    cli("grade --timeout 0 --tree {toy}", 2, ["--timeout", "> 0"]),
    cli("grade --tree {tmp}/no/such/tree", 2, ["--tree", "not a workbook tree"]),
    cli("grade --tree {toy}/hw2lib", 2, ["--tree", "not a workbook tree"]),
    cli("grade --hidden --tree {toy}", 2, ["--hidden", "--submission"]),
    cli("grade --hidden", 2, ["--hidden needs --submission"]),
    cli("grade --submission {toy}", 2, ["add --hidden"]),
    cli("grade --csv {tmp}/g.csv --tree {toy}", 2, ["go with --hidden"]),
    cli("grade --hidden --submission {tmp}/missing.zip", 2, ["--submission", "no such zip or folder"]),
    cli("grade --hidden --submission {afile}", 2, ["afile", "not a readable zip"]),
    cli("grade --hidden --class {afile}", 2, ["--class", "not a folder"]),
    cli("grade --hidden --class {tmp}", 2, ["--class", "no *.zip or folder"]),
    cli("grade --hidden --class {toy} --jobs 0", 2, ["--jobs"]),
    cli("grade --hidden --class {toy} --jobs 1000", 2, ["--jobs"]),
    cli("grade --hidden --submission {toy} --csv {tmp}/out.txt", 2, ["--csv", ".csv"]),
    cli("grade --hidden --submission {toy} --csv {tmp}/no/out.csv", 2, ["--csv"]),
    cli("grade --hidden --submission {toy} --marks {tmp}/none.csv", 2, ["--marks", "no such file"]),
    cli("grade --hidden --submission {toy} --marks {marks_bad}", 2, ["marks.csv line 2", "id, part, points"]),
    cli("grade --hidden --submission {toy} --feedback {afile}", 2, ["--feedback", "a file is in the way"]),
    # hostile or broken submissions are graded, never crash or hang the grader
    cli("grade P2 --hidden --submission {sub_latin1} --json", 1, stdout="not UTF-8 text; skipped", json=True),
    cli("grade P2 --hidden --submission {sub_badnb} --json", 1, stdout='"missing"', json=True),
    cli("grade --tree {toy_import_loop} --json", 1, stdout="its checks did not load", sub=True,
        env={"HW2_MODULE_IMPORT_SECONDS": "3"}, max_seconds=120),
    call(_no_gain("    import os, signal\n    os.kill(os.getppid(), signal.SIGKILL)\n    os.kill(1, signal.SIGKILL)"),
         ("{tmp}",), ok=bool),
    call(_no_gain("    import threading\n    threading.Thread(target=lambda: [0 for _ in iter(int, 1)]).start()\n"
                  "    return 0.0, 0.0"), ("{tmp}",), ok=bool),
    call(_interrupted_grade_leaves_no_process, ("{tmp}",), ok=bool),
    # hw2 submit: in a student tree, the output checked first
    call(_submit_in(lambda tmp: _in(tmp)), ("{tmp}",), ok=lambda r: r[0] == 2 and "not a workbook tree" in r[1]),
    call(_submit_in(_toy_handout, "--out", "{tmp}/x.txt"), ("{tmp}",),
         ok=lambda r: r[0] == 2 and "expected a .zip" in r[1]),
    call(_submit_in(_toy_handout, "--out", "{tmp}/no/such/x.zip"), ("{tmp}",),
         ok=lambda r: r[0] == 2 and "--out" in r[1]),
    call(_submit_in(_toy_handout, "--timeout", "nan"), ("{tmp}",), ok=lambda r: r[0] == 2 and "--timeout" in r[1]),
    # hw2 autograder: OUT.zip checked first
    cli("autograder {tmp}/bundle.txt", 2, ["expected a .zip"]),
    cli("autograder {tmp}/no/bundle.zip", 2, ["OUT.zip"]),
    cli("autograder {afile}/bundle.zip", 2, ["OUT.zip"]),
]

ROWS += GRADER_ROWS


# ----------------------------------------------------------------------------------------------
# Running a row
# ----------------------------------------------------------------------------------------------

def _snapshot(root: Path) -> dict:
    """SHA-256 of every file under root, data/generated left out (a cache other tests may fill)."""
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and GENERATED_DIR not in p.parents:
            out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _partials(*roots) -> list[str]:
    return [str(p) for root in roots if root.exists() for p in root.rglob("*")
            if ".partial-" in p.name or ".old-" in p.name]


def _expand(text: str, tmp: Path) -> str:
    for name, make in FIXTURES.items():
        key = "{" + name + "}"
        if key in text:
            text = text.replace(key, shlex.quote(str(make(tmp))))
    return text.replace("{tmp}", str(tmp))


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def _run_cli(row: Row, tmp: Path, capsys):
    command = _expand(row.what, tmp)
    start = time.perf_counter()
    if row.sub or row.env or row.kill:
        hw2 = str(Path(sys.executable).parent / "hw2")
        env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), **row.env}
        if row.kill is None:
            proc = subprocess.run(f"{shlex.quote(hw2)} {command}", shell=True, capture_output=True, text=True,
                                  env=env, cwd=tmp, timeout=300)
            status, out, err = proc.returncode, proc.stdout, proc.stderr
        else:
            proc = subprocess.Popen([hw2, *shlex.split(command)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=env, cwd=tmp)
            time.sleep(row.kill[1])
            proc.send_signal(row.kill[0])
            out, err = proc.communicate(timeout=120)
            status = proc.returncode
    else:
        try:
            status = main(shlex.split(command))
        except SystemExit as done:  # argparse: --help or a bad flag
            status = done.code
        captured = capsys.readouterr()
        out, err = captured.out, captured.err
    return status, out, err, time.perf_counter() - start


def _run_call(row: Row, tmp: Path):
    args = row.args() if callable(row.args) else row.args
    args = [_expand(a, tmp) if isinstance(a, str) else a for a in args]
    start = time.perf_counter()
    if row.status is None:
        result = row.func(*args, **row.kwargs)
        if row.ok is not None:
            assert row.ok(result), f"{row.what}: the result failed its check: {result!r}"[:500]
        return "", time.perf_counter() - start
    with pytest.raises(row.status) as info:
        row.func(*args, **row.kwargs)
    return str(info.value), time.perf_counter() - start


@pytest.fixture(scope="module")
def data_before():
    """The data folder and the committed inputs shipped in the package, before any row runs."""
    return _snapshot(DATA_DIR), _snapshot(PACKAGE_DATA)


@pytest.mark.parametrize("row", [pytest.param(r, id=r.id, marks=[pytest.mark.xfail(reason=r.xfail, strict=True)]
                                              if r.xfail else []) for r in ROWS])
def test_row(row, tmp_path, capsys, data_before):
    tmp = tmp_path / "work"
    tmp.mkdir()
    reason = row.skip_if(tmp) if row.skip_if else None
    if reason:
        pytest.skip(reason)
    if row.func is None:
        status, out, err, seconds = _run_cli(row, tmp, capsys)
        assert status == row.status, f"hw2 {row.what}: exit status {status}, expected {row.status}\n{err[-1500:]}"
        assert "Traceback" not in err, err[-2000:]
        if status == 2:  # one line of error (argparse adds its usage lines before it)
            error_lines = [ln for ln in err.strip().splitlines() if "error:" in ln]
            assert len(error_lines) == 1, err
        if row.json:
            _strict_json(out)
        for word in row.stdout:
            assert _expand(word, tmp) in out, out[-1500:]
        message = err
    else:
        message, seconds = _run_call(row, tmp)
        assert "\n" not in message.strip(), message
    for word in row.words:
        assert word.lower() in message.lower(), f"{word!r} not in: {message[-1500:]}"
    for name in row.creates:
        assert (tmp / name).is_file() and (tmp / name).stat().st_size > 0, f"{name} was not written"
    if row.status not in (0, 1, None) and not row.creates:  # a failed command writes nothing new
        left = [p for p in tmp.rglob("*") if p.is_file() and not _is_fixture_file(p, tmp)]
        assert not left, f"a failed command left {left}"
    assert not _partials(tmp, DATA_DIR, PACKAGE_DATA), _partials(tmp, DATA_DIR, PACKAGE_DATA)
    assert _snapshot(DATA_DIR) == data_before[0], "something under data/ changed"
    assert _snapshot(PACKAGE_DATA) == data_before[1], "a committed input under hw2lib/data/ changed"
    if row.max_seconds is not None:
        assert seconds < row.max_seconds, f"{row.what}: {seconds:.1f} s (limit {row.max_seconds} s)"


def _is_fixture_file(p: Path, tmp: Path) -> bool:
    """Files the row's fixtures made (inputs), as opposed to outputs of the command."""
    top = p.relative_to(tmp).parts[0]
    return top in {"boards", "generated", "big", "readonly", "cam.mp4", "nan3.csv", "nan8.csv", "dense.csv", "in"}


# ----------------------------------------------------------------------------------------------
# Interrupts, races and memory (real processes)
# ----------------------------------------------------------------------------------------------

def _hw2(*args, **kw):
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    return subprocess.Popen([str(Path(sys.executable).parent / "hw2"), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kw)


def test_sigterm_leaves_a_bag_and_a_video_that_open(tmp_path):
    """The kill test: SIGTERM a recording `hw2 sim --bag --video` after a few seconds."""
    import imageio.v3 as iio
    from rosbags.rosbag2 import Reader

    bag, video = tmp_path / "run", tmp_path / "cam.mp4"
    proc = _hw2("sim", "--goal", "50,0,0", "--seconds", "600", "--bag", str(bag), "--video", str(video))
    deadline = time.time() + 60
    while not bag.exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(3)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "Traceback" not in err and "interrupted by SIGTERM" in err.strip().splitlines()[-1], err
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        n_read = sum(1 for _ in reader.messages())
    assert counts.get("/camera/image_raw", 0) > 3 and n_read == sum(counts.values())
    frames = iio.imread(video)
    assert frames.ndim == 4 and frames.shape[0] > 3 and frames.shape[1:] == (300, 300, 3)
    assert not _partials(tmp_path)


def test_two_runs_on_one_bag_one_wins_the_other_says_so(tmp_path):
    bag = tmp_path / "run"
    procs = [_hw2("sim", "--seconds", "2", "--camera-hz", "2", "--bag", str(bag)) for _ in range(2)]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    statuses = sorted(status for status, _ in results)
    assert statuses == [0, 2], results
    loser = next(err for status, err in results if status == 2)
    assert "Traceback" not in loser and "--bag" in loser or str(bag) in loser, loser
    assert (bag / "metadata.yaml").exists()


def test_interrupted_generator_leaves_the_old_set(tmp_path):
    """SIGTERM `hw2 data chessboards` while it renders: the folder holds the old, whole set."""
    from hw2lib import safe_io

    out = tmp_path / "chessboards"
    shutil.copytree(CHESSBOARDS_DIR, out)
    before = _snapshot(out)
    proc = _hw2("data", "chessboards", "--seed", "5", "--data-dir", str(tmp_path))
    deadline = time.time() + 60  # kill it once it writes (a fixed sleep misses that on a busy machine)
    while not _partials(tmp_path) and proc.poll() is None and time.time() < deadline:
        time.sleep(0.1)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert _snapshot(out) == before and not _partials(tmp_path)
    assert not safe_io.manifest_problems(out)


def test_memory_stays_flat_on_a_longer_video(tmp_path):
    """Short version of benchmarks/bench_memory.py: 50 s of video costs no more memory than 10 s."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_memory", REPO_ROOT / "benchmarks" / "bench_memory.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    short, long = bench.peak_rss(10.0), bench.peak_rss(50.0)
    # Frames kept in memory would add 2.7 MB per simulated second (~110 MB here).
    assert long["peak_rss_mb"] - short["peak_rss_mb"] < 60, (short, long)
    assert long["peak_rss_mb"] < bench.TARGET_MB


def test_a_real_bug_keeps_its_traceback(monkeypatch):
    """The top-level handler turns expected errors into one line, never a bug: those still raise."""
    from hw2lib.cli import lines as lines_cli

    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(lines_cli, "run", broken)
    with pytest.raises(ZeroDivisionError):
        main(["lines"])
