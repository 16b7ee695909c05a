"""`hw2 calibrate`: Zhang calibration of a folder of chessboard images (Problem 1).

    hw2 calibrate [--images DIR] [--corners 7x9] [--square 0.0205] [--k 0.15,0.01 | --estimate-k]
                  [--yaml OUT] [--json]
"""

import math
import sys
import time
from pathlib import Path

from hw2lib import safe_io
from hw2lib.cli import CommandError

MAX_ABS_K = 10.0  # |k1|, |k2| larger than this are no lens: rejected, not calibrated with
SQUARE_RANGE = (1e-4, 10.0)  # m: the square sides a printed or painted board can have
# A calibration whose RMS reprojection error is above this is suspect: sub-pixel corners are good to
# about 0.1-0.5 px (the synthetic set 0.19 px, the course's Astra images 0.93 px with k1, k2 only).
SUSPECT_RMS_PX = 2.0
HELP = "calibrate a camera from chessboard images (Zhang 2000): intrinsics, distortion, ROS YAML"


def _corners(text: str):
    try:
        cols, rows = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise CommandError(f"--corners {text!r}: expected COLSxROWS of inner corners, e.g. 7x9") from None
    if cols < 3 or rows < 3:
        raise CommandError(f"--corners {text!r}: OpenCV's chessboard detector needs at least 3 inner corners "
                           "on each side (the course's board is 7x9)")
    return cols, rows


def _dist_k(text: str):
    try:
        k = [float(x) for x in text.split(",")]
    except ValueError:
        k = []
    if len(k) != 2:
        raise CommandError(f"--k {text!r}: expected two numbers k1,k2, e.g. 0.15,0.01")
    if not all(math.isfinite(x) for x in k):
        raise CommandError(f"--k {text!r}: k1 and k2 must be finite numbers, e.g. 0.15,0.01")
    if not all(abs(x) <= MAX_ABS_K for x in k):
        raise CommandError(f"--k {text!r}: |k1|, |k2| above {MAX_ABS_K:g} describe no lens (the handout's are "
                           "0.15,0.01)")
    return k


def add_arguments(parser):
    from hw2lib.paths import CHESSBOARDS_DIR

    parser.add_argument("--images", default=str(CHESSBOARDS_DIR), help="folder of chessboard images")
    parser.add_argument("--corners", default="7x9",
                        help="inner corners COLSxROWS as OpenCV counts them (corners per row x rows)")
    parser.add_argument("--square", type=float, default=0.0205, help="square side in metres")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--k", default=None, metavar="K1,K2",
                       help="hold the radial distortion at k1,k2 (the handout's is 0.15,0.01) instead of "
                            "estimating it")
    group.add_argument("--estimate-k", action="store_true",
                       help="estimate k1, k2 (Zhang Sec. 3.3, then maximum likelihood); the default when "
                            "--k is not given")
    parser.add_argument("--yaml", default=None, metavar="OUT",
                        help="write the calibration as ROS camera_calibration YAML to this file")
    parser.add_argument("--camera-name", default="camera", help="camera_name written into the YAML")
    parser.add_argument("--force", action="store_true",
                        help="write the YAML even when the calibration is flagged as suspect")


def _check_manifest(images: Path) -> None:
    """A generated image folder must match its manifest (no mixed or stale set is calibrated)."""
    from hw2lib.calibration.boards import GENERATOR_VERSION

    if images.is_dir():
        safe_io.check_manifest(images, "chessboards", GENERATOR_VERSION)


def suspect_reasons(result: dict, n_cols: int, n_rows: int) -> list[str]:
    """Why a calibration result should not be trusted (empty when nothing is suspect)."""
    reasons = []
    if not result["rms_px"] <= SUSPECT_RMS_PX:
        reasons.append(f"RMS reprojection error {result['rms_px']:.2f} px is far above the corner noise "
                       f"(good calibrations: 0.1-1 px; limit {SUSPECT_RMS_PX:g} px): wrong --corners or bad views?")
    values = [v for row in result["K"] for v in row] + result["k"]
    if not all(math.isfinite(v) for v in values):
        reasons.append("the camera matrix or distortion is not finite")
    larger = result.get("larger_grid")
    if larger:
        reasons.append(f"the boards hold a larger grid than --corners {n_cols}x{n_rows} (at least "
                       f"{larger[0]}x{larger[1]} corners in {result['larger_grid_file']}): give the board's full "
                       "inner-corner count")
    return reasons


def _check_args(args):
    """(n_cols, n_rows, dist_k) from the flags, every one checked before any image is read."""
    n_cols, n_rows = _corners(args.corners)
    lo, hi = SQUARE_RANGE
    if not (math.isfinite(args.square) and lo <= args.square <= hi):
        raise CommandError(f"--square {args.square}: the square side must be a finite positive length in metres "
                           f"between {lo:g} and {hi:g} (the course's board: 0.0205)")
    dist_k = _dist_k(args.k) if args.k is not None else None
    if args.yaml is not None:
        safe_io.check_output_path(args.yaml, "--yaml", (".yaml", ".yml"))
    _check_manifest(Path(args.images))
    return n_cols, n_rows, dist_k


def _detect(args, n_cols, n_rows):
    """Corners of every view, and a larger grid that the boards also hold (None: no such grid)."""
    from hw2lib.calibration.corners import detect_folder, larger_grid, read_grey

    det = detect_folder(args.images, n_cols, n_rows)
    larger, where = None, None
    for path, corners in list(zip(det.files, det.corners, strict=True))[:3]:  # a few views suffice
        larger, where = larger_grid(read_grey(path), corners, n_cols, n_rows), path.name
        if larger:
            break
    hint = (f"; the boards hold a larger grid than {n_cols}x{n_rows} (at least {larger[0]}x{larger[1]} "
            f"corners in {where}): give the board's full inner-corner count with --corners") if larger else ""
    det.larger_grid, det.larger_grid_file = larger, where
    if len(det.corners) < 3:
        found = ", ".join(f"{s['file']} ({s['reason']})" for s in det.skipped[:5])
        raise CommandError(f"{args.images}: only {len(det.corners)} of {det.n_images} images have a usable "
                           f"{n_cols}x{n_rows} board; at least 3 are needed{hint}. Skipped: {found}")
    return det, larger, hint


def run(args) -> dict:
    from hw2lib.calibration import CalibrationError, calibrate, writeCalibrationYaml

    start = time.perf_counter()
    n_cols, n_rows, dist_k = _check_args(args)
    det, larger, hint = _detect(args, n_cols, n_rows)
    try:
        solve_start = time.perf_counter()
        cal = calibrate(det.corners, n_cols, n_rows, args.square, det.image_size, dist_k=dist_k,
                        view_names=[f.name for f in det.files])
        seconds_solve = time.perf_counter() - solve_start  # closed form + refinement, corners given
    except CalibrationError as err:
        raise CommandError(f"{args.images}: {err}{hint}") from None
    result = _result(det, cal, dist_k)
    result["seconds_solve"] = round(seconds_solve, 4)
    if larger:
        result["larger_grid"], result["larger_grid_file"] = list(larger), det.larger_grid_file
    result["suspect"] = suspect_reasons(result, n_cols, n_rows)
    for reason in result["suspect"]:
        print(f"hw2 calibrate: warning: suspect calibration: {reason}", file=sys.stderr)
    if args.yaml and result["suspect"] and not args.force:
        raise CommandError(f"--yaml {args.yaml}: not written, the calibration is suspect "
                           f"({result['suspect'][-1]}); --force writes it anyway")
    if args.yaml:
        path = Path(args.yaml).expanduser()
        try:
            with safe_io.atomic_path(path) as tmp:  # the handout's function writes into a temporary file
                writeCalibrationYaml(cal.A, cal.dist_k, det.image_size, tmp, args.camera_name)
        except OSError as err:
            raise CommandError(f"{path}: cannot write the YAML ({err.strerror})") from None
        result["yaml"] = str(path)
    if result["suspect"]:
        result["exit_status"] = 1
    result["seconds"] = round(time.perf_counter() - start, 3)
    return result


def _result(det, cal, dist_k) -> dict:
    skipped = list(det.skipped)
    for o in cal.outliers:
        skipped.append({"file": det.files[o["index"]].name, "reason": o["reason"]})
    return {
        "n_images": det.n_images,
        "n_used": len(cal.used),
        "skipped": skipped,
        "image_size": list(det.image_size),
        "K": [[float(x) for x in row] for row in cal.A],
        "k": [float(x) for x in cal.dist_k],
        "k_estimated": dist_k is None,
        "rms_px": cal.rms_px,
        "rms_px_closed_form": cal.rms_px_closed_form,
        "files": [f.name for f in det.files],  # views with a board; per_image_rms is in this order
        "per_image_rms": [float(r) for r in cal.per_image_rms],
        "gamma_closed_form": float(cal.A_closed[0, 1]),
    }


def describe(result) -> str:
    K = result["K"]
    lines = [f"hw2 calibrate: {result['n_used']} of {result['n_images']} views used, "
             f"image {result['image_size'][0]}x{result['image_size'][1]}",
             f"  fx {K[0][0]:.2f}  fy {K[1][1]:.2f}  cx {K[0][2]:.2f}  cy {K[1][2]:.2f}",
             f"  k1 {result['k'][0]:+.4f}  k2 {result['k'][1]:+.4f}"
             f"  ({'estimated' if result['k_estimated'] else 'held fixed'})",
             f"  RMS reprojection error {result['rms_px']:.3f} px (closed form {result['rms_px_closed_form']:.3f} px)"]
    for s in result["skipped"]:
        lines.append(f"  skipped {s['file']}: {s['reason']}")
    worst = sorted(zip(result["per_image_rms"], result["files"], strict=True), reverse=True)[:3]
    lines.append("  worst views: " + ", ".join(f"{name} {r:.2f} px" for r, name in worst))
    for reason in result.get("suspect", []):
        lines.append(f"  SUSPECT: {reason}")
    if "yaml" in result:
        lines.append(f"  wrote {result['yaml']}")
    lines.append(f"  ({result['seconds']:.1f} s, of which {1e3 * result['seconds_solve']:.0f} ms closed form + "
                 "refinement)")
    return "\n".join(lines)
