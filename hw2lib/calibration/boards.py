"""Synthetic chessboards for Problem 1: images rendered through a known camera, with ground truth.

The synthetic set replaces (and mimics) the course's 23 Astra images: a 7 x 9 inner-corner board
with 20.5 mm squares, seen in 640 x 480 grey images through a pinhole camera with Zhang's radial
distortion (eq. 11-12 of Zhang 2000, `hw2lib.camera`, the same model as OpenCV's k1, k2),

    x_d = x (1 + k1 r^2 + k2 r^4),   u = fx x_d + cx,   v = fy y_d + cy,

with what makes a real camera's corners noisy: uneven lighting and vignetting, defocus blur, a little
motion blur, shot and read noise, and JPEG-like 8 x 8 DCT quantisation. Each image is rendered by
inverse mapping: every pixel is supersampled, its sub-samples are undistorted to normalised rays and
intersected with the board plane (the inverse of H = [r1 r2 t]), and the board's albedo is looked up
there. The detected corners end up about 0.2 px RMS from the true ones (the real Astra set: about
0.9 px reprojection RMS).

The board carries one small white disc in the black square between corners 0, 1, n_cols and
n_cols + 1. A 7 x 9 board (8 x 10 squares) looks the same turned by 180 degrees, so OpenCV alone
cannot tell which end is corner 0; the disc can (`hw2lib.calibration.corners.order_corners`).

Pixel coordinates follow OpenCV: u right, v down, integer values at pixel centres.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm.auto import tqdm

from hw2lib import camera, safe_io, validate
from hw2lib.paths import CHESSBOARDS_DIR, regenerated_dir
from hw2lib.photo import jpeg_like, motion_blur_kernel

N_COLS, N_ROWS = 7, 9  # inner corners as OpenCV counts them: n_cols per row, n_rows rows
SQUARE = 0.0205  # metres
IMAGE_SIZE = (640, 480)  # (width, height)

# The synthetic camera (Astra-like): fx != fy, principal point off centre, pincushion distortion.
K_TRUE = np.array([[512.0, 0.0, 328.5],
                   [0.0, 478.0, 236.0],
                   [0.0, 0.0, 1.0]])
DIST_K_TRUE = np.array([0.12, -0.03])
N_VIEWS = 20
SUPERSAMPLE = 3  # sub-samples per pixel side

# Imaging defects, tuned so that the detected corners are ~0.2 px RMS from the truth.
LIGHT_SCALE = 0.6  # exposure: white paper at about 100-160 grey levels, black at 10-20
VIGNETTING = (0.2, 0.4)  # fraction of light lost in the image corners, per view uniform in this range
MOTION_BLUR_PX = (1.0, 2.5)  # length of a straight motion-blur streak, any direction
READ_NOISE = 6.0  # grey levels, Gaussian
SHOT_NOISE_GAIN = 0.25  # shot noise variance per grey level of signal
JPEG_QUALITY = 60  # JPEG-like quantisation of 8 x 8 DCT blocks (IJG luminance table)

# The printed sheet.
ALBEDO_BLACK, ALBEDO_WHITE = 0.10, 0.82
MARKER_RADIUS = 0.16  # in squares
PAPER_MARGIN = 0.7  # white paper beyond the outer squares, in squares


class ChessboardError(validate.InputError):
    """Bad chessboard input: the message names the file and the problem."""


def _rot(axis, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis (Rodrigues)."""
    R, _ = cv2.Rodrigues(np.asarray(axis, float).reshape(3, 1) * angle)
    return R


def sample_board_poses(rng: np.random.Generator, n_views: int = N_VIEWS, K=K_TRUE, dist_k=DIST_K_TRUE,
                       image_size=IMAGE_SIZE, n_cols=N_COLS, n_rows=N_ROWS, square=SQUARE):
    """Random board poses (R, t), world -> camera, with the whole sheet inside the image.

    Tilt 10-50 degrees about a random in-plane axis, any in-plane rotation (so about half the boards
    are upside down), distance 0.22-0.42 m, centre anywhere in the middle of the image. The printed
    face looks at the camera: world Z (= X x Y) points away from it.
    """
    w, h = image_size
    c_world = np.array([(n_cols - 1) * square / 2, (n_rows - 1) * square / 2, 0.0])
    m = (1 + PAPER_MARGIN) * square
    sheet = np.array([[-m, -m, 0], [(n_cols - 1) * square + m, -m, 0],
                      [(n_cols - 1) * square + m, (n_rows - 1) * square + m, 0],
                      [-m, (n_rows - 1) * square + m, 0]])
    poses = []
    while len(poses) < n_views:
        tilt = np.deg2rad(rng.uniform(10, 50))
        phi = rng.uniform(0, 2 * np.pi)
        psi = rng.uniform(-np.pi, np.pi)
        z = rng.uniform(0.22, 0.42)
        u0, v0 = rng.uniform(0.25 * w, 0.75 * w), rng.uniform(0.25 * h, 0.75 * h)
        R = _rot([np.cos(phi), np.sin(phi), 0], tilt) @ _rot([0, 0, 1], psi)
        ray = np.array([*camera.pixel_to_normalised(u0, v0, K), 1.0])  # K^-1 [u0 v0 1]
        t = z * ray - R @ c_world
        uv = camera.project(sheet, R, t, K, dist_k)
        inside = (uv[:, 0] > 6) & (uv[:, 0] < w - 7) & (uv[:, 1] > 6) & (uv[:, 1] < h - 7)
        if inside.all():
            poses.append((R, t))
    return poses


def board_corners_world(n_cols=N_COLS, n_rows=N_ROWS, square=SQUARE) -> np.ndarray:
    """(n_rows * n_cols, 3) inner corners in OpenCV's order: row by row, X along a row, Z = 0."""
    row, col = np.indices((n_rows, n_cols)).reshape(2, -1)
    return np.column_stack([col * square, row * square, np.zeros(row.size)])


def _subsample_rays(K, dist_k, image_size, ss: int):
    """Undistorted normalised coordinates of ss x ss sub-samples per pixel, shape (ss*ss, h, w)."""
    w, h = image_size
    offsets = (np.arange(ss) + 0.5) / ss - 0.5
    du, dv = np.meshgrid(offsets, offsets)
    u = np.arange(w)[None, None, :] + du.reshape(-1, 1, 1)
    v = np.arange(h)[None, :, None] + dv.reshape(-1, 1, 1)
    u, v = np.broadcast_arrays(u, v)
    x_d, y_d = camera.pixel_to_normalised(u, v, np.asarray(K, float))
    return camera.undistort(x_d, y_d, dist_k, iterations=30)


def board_albedo(X: np.ndarray, Y: np.ndarray, n_cols=N_COLS, n_rows=N_ROWS, square=SQUARE,
                 marker: bool = True) -> np.ndarray:
    """Albedo of the printed sheet at world points; NaN off the sheet.

    Square (a, b) spans [a, a+1] x [b, b+1] squares; (0, 0) is black and holds the marker disc.
    """
    a, b = np.floor(X / square), np.floor(Y / square)
    checker = (a >= -1) & (a <= n_cols - 1) & (b >= -1) & (b <= n_rows - 1)
    black = checker & ((a + b) % 2 == 0)
    if marker:
        disc = np.hypot(X / square - 0.5, Y / square - 0.5) < MARKER_RADIUS
        black &= ~disc
    m = 1 + PAPER_MARGIN
    on_sheet = ((X / square > -m) & (X / square < n_cols - 1 + m)
                & (Y / square > -m) & (Y / square < n_rows - 1 + m))
    albedo = np.where(black, ALBEDO_BLACK, ALBEDO_WHITE)
    return np.where(on_sheet, albedo, np.nan)


def _smooth_field(rng, image_size, cells=(4, 3), lo=0.0, hi=1.0):
    w, h = image_size
    coarse = rng.uniform(lo, hi, size=(cells[1], cells[0])).astype(np.float32)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC).astype(float)


@dataclass(frozen=True)
class Imaging:
    """How one view is photographed: defocus, sensor noise and JPEG-like quantisation."""

    blur_sigma: float = 0.8  # px, Gaussian defocus
    read_noise: float = READ_NOISE
    shot_noise_gain: float = SHOT_NOISE_GAIN
    jpeg_quality: int | None = JPEG_QUALITY  # None: no quantisation


def render_view(R, t, rays, rng: np.random.Generator, image_size=IMAGE_SIZE, n_cols=N_COLS,
                n_rows=N_ROWS, square=SQUARE, imaging: Imaging = Imaging()):
    """One grey uint8 image of the board at pose (R, t), given the sub-sample rays of the camera.

    Albedo x light (a bright spot, a smooth field, vignetting), defocus (Gaussian, `imaging.blur_sigma`),
    motion blur (random streak of MOTION_BLUR_PX), noise of variance read_noise^2 + gain x signal,
    then JPEG-like quantisation (`imaging.jpeg_quality`, None to skip).
    """
    x, y = rays
    Hn = np.column_stack([R[:, 0], R[:, 1], t])  # normalised image <- world plane (Zhang eq. 2)
    Hinv = np.linalg.inv(Hn)
    s = Hinv[2, 0] * x + Hinv[2, 1] * y + Hinv[2, 2]
    X = (Hinv[0, 0] * x + Hinv[0, 1] * y + Hinv[0, 2]) / s
    Y = (Hinv[1, 0] * x + Hinv[1, 1] * y + Hinv[1, 2]) / s
    albedo = board_albedo(X, Y, n_cols, n_rows, square)
    background = 0.25 + 0.45 * _smooth_field(rng, image_size, (6, 5))
    albedo = np.where(np.isnan(albedo) | (s <= 0), background[None], albedo).mean(axis=0)
    w, h = image_size
    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
    vv, uu = np.mgrid[0:h, 0:w]
    spot = np.exp(-((uu - cx) ** 2 + (vv - cy) ** 2) / (2 * (0.6 * w) ** 2))
    light = 175 + 90 * spot + 30 * (_smooth_field(rng, image_size) - 0.5)
    r2 = ((uu - (w - 1) / 2) ** 2 + (vv - (h - 1) / 2) ** 2) / (((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2)
    light = LIGHT_SCALE * light * (1 - rng.uniform(*VIGNETTING) * r2)
    image = cv2.GaussianBlur(albedo * light, (0, 0), imaging.blur_sigma)
    streak = motion_blur_kernel(rng.uniform(*MOTION_BLUR_PX), rng.uniform(0, np.pi))
    image = cv2.filter2D(image, -1, streak, borderType=cv2.BORDER_REFLECT)
    sigma = np.sqrt(imaging.read_noise ** 2 + imaging.shot_noise_gain * np.clip(image, 0, None))
    image = image + sigma * rng.normal(size=image.shape)
    if imaging.jpeg_quality:
        image = jpeg_like(np.clip(image, 0, 255), imaging.jpeg_quality)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


GENERATOR_VERSION = 1  # bump when the rendering changes: sets made by another version are stale
OWNED = ("board_*.png", "ground_truth.json")  # what write_dataset makes in its folder


def _check_dataset_args(seed, n_views, n_cols, n_rows, square) -> None:
    """Every argument of write_dataset, checked before anything is touched."""
    validate.seed("write_dataset", seed)
    for name, value, low in (("n_views", n_views, 1), ("n_cols", n_cols, 3), ("n_rows", n_rows, 3)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= 999:
            raise validate.InputError(f"write_dataset: {name} must be an integer from {low} to 999, got {value!r}")
    validate.positive("write_dataset", "square", square, upper=1.0)


def write_dataset(seed: int = 0, out_dir: str | Path | None = None, n_views: int = N_VIEWS,
                  n_cols: int = N_COLS, n_rows: int = N_ROWS, square: float = SQUARE) -> dict:
    """Render the synthetic chessboard set and its ground truth (`ground_truth.json`) into out_dir
    (default: hw2lib/data/chessboards in a checkout, the user data folder in an installed copy).
    Any board size works; the committed set is 7 x 9, 20.5 mm.

    Same seed, same bytes. Arguments are checked first; the set is rendered into a temporary folder
    and swapped in whole with its `manifest.json` (hw2lib.safe_io), so an interrupted run leaves the
    old set as it was. Returns {"files": images written, "dir": where, "megabytes": size}.
    """
    _check_dataset_args(seed, n_views, n_cols, n_rows, square)
    out = Path(out_dir) if out_dir is not None else regenerated_dir("chessboards")
    params = {"n_views": int(n_views), "n_cols": int(n_cols), "n_rows": int(n_rows), "square": float(square)}
    with safe_io.atomic_dir(out, owned=OWNED) as tmp:
        n = _render_dataset(tmp, seed, n_views, n_cols, n_rows, square)
        safe_io.write_manifest(tmp, "chessboards", GENERATOR_VERSION, seed, params)
    size = sum(p.stat().st_size for p in out.glob("board_*.png"))
    return {"files": n, "dir": str(out), "megabytes": round(size / 2**20, 2)}


def _render_dataset(out: Path, seed, n_views, n_cols, n_rows, square) -> int:
    """Render the boards and ground_truth.json into the (new, empty) folder `out`; returns the count."""
    rng = np.random.default_rng(seed)
    poses = sample_board_poses(rng, n_views, n_cols=n_cols, n_rows=n_rows, square=square)
    rays = _subsample_rays(K_TRUE, DIST_K_TRUE, IMAGE_SIZE, SUPERSAMPLE)
    corners_world = board_corners_world(n_cols, n_rows, square)
    views = []
    for i, (R, t) in enumerate(tqdm(poses, desc="rendering chessboards", unit="board", leave=False)):
        name = f"board_{i + 1:02d}.png"
        blur = float(rng.uniform(0.6, 1.1))
        image = render_view(R, t, rays, rng, n_cols=n_cols, n_rows=n_rows, square=square,
                            imaging=Imaging(blur_sigma=blur))
        if not cv2.imwrite(str(out / name), image, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            raise OSError(f"{out / name}: OpenCV could not write the image")
        uv = camera.project(corners_world, R, t, K_TRUE, DIST_K_TRUE)
        views.append({"file": name, "R": R.tolist(), "t": t.tolist(), "blur_sigma": blur,
                      "corners_px": uv.tolist()})
    truth = {"seed": seed, "image_size": list(IMAGE_SIZE), "corners": [n_cols, n_rows], "square": square,
             "K": K_TRUE.tolist(), "dist_k": DIST_K_TRUE.tolist(),
             "imaging": {"light_scale": LIGHT_SCALE, "vignetting": list(VIGNETTING),
                         "motion_blur_px": list(MOTION_BLUR_PX), "read_noise_grey": READ_NOISE,
                         "shot_noise_gain": SHOT_NOISE_GAIN, "jpeg_quality": JPEG_QUALITY},
             "marker": "white disc in the black square between corners 0, 1, n_cols, n_cols+1",
             "views": views}
    (out / "ground_truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    return len(views)


def load_ground_truth(directory: str | Path = CHESSBOARDS_DIR) -> dict:
    """The generator's ground truth with arrays: K, dist_k, and per view R, t, corners_px.

    A folder with a manifest must match it (a mixed or stale set is a SafeIOError naming it)."""
    path = Path(directory) / "ground_truth.json"
    if not path.exists():
        raise ChessboardError(f"{path}: no ground truth here (run `hw2 data chessboards`)")
    safe_io.check_manifest(directory, "chessboards", GENERATOR_VERSION)
    truth = json.loads(path.read_text())
    truth["K"] = np.array(truth["K"])
    truth["dist_k"] = np.array(truth["dist_k"])
    for view in truth["views"]:
        for key in ("R", "t", "corners_px"):
            view[key] = np.array(view[key])
    return truth
