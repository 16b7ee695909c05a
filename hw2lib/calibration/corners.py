"""Chessboard corner detection and ordering for Problem 1 (OpenCV, then the marker disc).

Boards with the disc (the synthetic set, `boards`) get corner 0 at the disc; boards without it (the
Astra set) keep OpenCV's order, made right-handed. Pixel coordinates follow OpenCV: u right, v down.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from tqdm.auto import tqdm

from hw2lib import camera
from hw2lib.calibration.boards import N_COLS, N_ROWS, ChessboardError

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"}


def list_images(directory: str | Path) -> list[Path]:
    """Image files in a folder, sorted by name; a clear error when there are none."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ChessboardError(f"{directory}: not a folder of images")
    files = sorted(p for p in directory.iterdir() if p.is_file() and not p.name.startswith("."))
    images = [p for p in files if p.suffix.lower() in IMAGE_SUFFIXES]
    if not images:
        raise ChessboardError(f"{directory}: no images found "
                              f"(looked for {', '.join(sorted(IMAGE_SUFFIXES))})")
    return images


def read_grey(path: str | Path) -> np.ndarray:
    """Read an image as grey uint8; ChessboardError naming the file when it cannot be decoded."""
    path = Path(path)
    data = np.fromfile(path, dtype=np.uint8) if path.exists() else None
    image = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data is not None and data.size else None
    if image is None:
        raise ChessboardError(f"{path}: not a readable image")
    return image


def _sample(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples of a grey image at float pixels uv (N, 2), clipped into the image."""
    u = np.clip(uv[:, 0], 0, image.shape[1] - 1.001)
    v = np.clip(uv[:, 1], 0, image.shape[0] - 1.001)
    return camera.bilinear(image, u, v)


def _square_point(quad: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Points at square coordinates (a, b) in [0, 1]^2 of a quad given by its 2 x 2 corner grid."""
    a, b = a[:, None], b[:, None]
    return (1 - a) * (1 - b) * quad[0, 0] + a * (1 - b) * quad[0, 1] + (1 - a) * b * quad[1, 0] + a * b * quad[1, 1]


def marker_score(image: np.ndarray, quad: np.ndarray) -> float:
    """Grey level in the middle of a square minus that on a ring around it (radius 0.33 square).

    About the black-white contrast for the square with the white disc, about 0 for a plain square.
    """
    s = np.linspace(-0.07, 0.07, 3)
    ca, cb = (g.ravel() + 0.5 for g in np.meshgrid(s, s))
    phi = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ra, rb = 0.5 + 0.33 * np.cos(phi), 0.5 + 0.33 * np.sin(phi)
    centre = _sample(image, _square_point(quad, ca, cb)).mean()
    ring = _sample(image, _square_point(quad, ra, rb)).mean()
    return float(centre - ring)


def order_corners(corners: np.ndarray, n_cols: int, n_rows: int, image: np.ndarray | None = None):
    """Order detected corners to match `board_corners_world`: row-major, right-handed, marker first.

    1. Right-handed: in the image (u right, v down) the row direction X turned clockwise must give the
       column direction Y, i.e. det[dX dY] > 0, as for a printed face seen from the front. Otherwise
       the rows are reversed along X.
    2. The turn ambiguity: a 7 x 9 board (8 x 10 squares) looks the same turned by 180 degrees, a square
       board (n_cols == n_rows) by 90 degrees too, and OpenCV may start at any of its ends. Of the grid's
       rotations (two, or four for a square board, all right-handed) the one with the marker disc in
       the square at corner 0 is kept. `marker_score` compares a square's centre with a ring around
       it, so this works whatever the colours of the end squares (odd or even numbers of squares).

    Returns (corners (n_rows * n_cols, 2), how) with how "marker" or "unmarked".
    """
    grid = np.asarray(corners, float).reshape(n_rows, n_cols, 2)
    dX = (grid[:, -1] - grid[:, 0]).mean(axis=0)
    dY = (grid[-1, :] - grid[0, :]).mean(axis=0)
    if dX[0] * dY[1] - dX[1] * dY[0] < 0:
        grid = grid[:, ::-1]
    how = "unmarked"
    if image is not None:
        if n_cols == n_rows:  # rot90 of the index grid keeps it right-handed
            candidates = [np.rot90(grid, q, axes=(0, 1)) for q in range(4)]
        else:
            candidates = [grid, grid[::-1, ::-1]]
        scores = np.array([marker_score(image, g[0:2, 0:2]) for g in candidates])
        order = np.argsort(scores)[::-1]
        best, second = scores[order[0]], scores[order[1]]
        if best > 12 and best - second > 0.5 * best:
            how = "marker"
            grid = candidates[order[0]]
    return np.ascontiguousarray(grid).reshape(-1, 2), how


def grid_misfit(corners: np.ndarray, n_cols: int, n_rows: int) -> float:
    """How far detected corners are from a plane's grid: the largest distance of a corner from the
    best homography of the ideal grid, in units of the median corner spacing.

    Lens distortion and noise leave a few hundredths to a tenth (the Astra set: at most 0.10); a grid
    that OpenCV put together wrongly (a corner taken from the next square) is off by half a spacing
    or more.
    """
    c = np.asarray(corners, float).reshape(-1, 2)
    row, col = np.indices((n_rows, n_cols)).reshape(2, -1)
    grid = np.column_stack([col, row]).astype(float)  # the ideal grid, in units of a square
    H, _ = cv2.findHomography(grid, c, 0)
    if H is None:
        return float("inf")
    p = cv2.perspectiveTransform(grid.reshape(-1, 1, 2), H).reshape(-1, 2)
    g = c.reshape(n_rows, n_cols, 2)
    steps = np.r_[np.linalg.norm(np.diff(g, axis=0), axis=2).ravel(),
                  np.linalg.norm(np.diff(g, axis=1), axis=2).ravel()]
    return float(np.linalg.norm(p - c, axis=1).max() / max(np.median(steps), 1e-9))


MAX_GRID_MISFIT = 0.25  # `grid_misfit` above this: a misassembled grid


def _refine(image: np.ndarray, corners: np.ndarray, n_cols: int, n_rows: int, max_half: int = 11) -> np.ndarray:
    """cornerSubPix with a window scaled to the corner spacing (a third of it, 3-`max_half` px half-width)."""
    corners = np.asarray(corners, np.float32).reshape(-1, 2)
    grid = corners.reshape(n_rows, n_cols, 2)
    spacing = min(np.linalg.norm(np.diff(grid, axis=0), axis=2).min(),
                  np.linalg.norm(np.diff(grid, axis=1), axis=2).min())
    half = int(np.clip(round(0.33 * spacing), 3, max_half))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
    corners = cv2.cornerSubPix(image, corners.reshape(-1, 1, 2), (half, half), (-1, -1), criteria)
    return corners.reshape(-1, 2).astype(float)


# Images larger than this (longest side, px) are searched for the board in a copy downscaled to it,
# and the corners found are refined at full resolution: OpenCV's search on a 12 MP image without a
# board takes minutes (56 s for the quick check alone), on the downscaled copy well under a second.
SEARCH_MAX_SIDE = 1280
_FLAGS = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE


def _search(image: np.ndarray, n_cols: int, n_rows: int):
    """OpenCV's board search (classic, then the SB detector): corners in full-resolution pixels, or None.

    Images larger than SEARCH_MAX_SIDE are searched downscaled, with OpenCV's quick check first."""
    h, w = image.shape[:2]
    small, flags = image, _FLAGS
    if max(h, w) > SEARCH_MAX_SIDE:
        f = SEARCH_MAX_SIDE / max(h, w)
        small = cv2.resize(image, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
        flags |= cv2.CALIB_CB_FAST_CHECK
    scale = np.array([w / small.shape[1], h / small.shape[0]])
    found, corners = cv2.findChessboardCorners(small, (n_cols, n_rows), flags=flags)
    if not found:
        found, corners = cv2.findChessboardCornersSB(small, (n_cols, n_rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    return (np.asarray(corners, float).reshape(-1, 2) + 0.5) * scale - 0.5 if found else None


def find_corners(image: np.ndarray, n_cols: int = N_COLS, n_rows: int = N_ROWS):
    """Inner corners of a chessboard to sub-pixel accuracy, ordered (`order_corners`); None if absent.

    findChessboardCorners (adaptive threshold, normalised image), then cornerSubPix with a window
    scaled to the corner spacing. findChessboardCornersSB is the fallback when the first finds nothing
    or a grid that is not a plane's (`grid_misfit`; it happens on small, steeply tilted, noisy boards).
    Images larger than SEARCH_MAX_SIDE are searched downscaled and refined at full resolution.
    """
    if max(image.shape[:2]) > SEARCH_MAX_SIDE:
        corners = _search(image, n_cols, n_rows)
        if corners is None:
            return None, "chessboard not found"
        # the window cap grows with the image (blur and squares are larger in pixels there)
        corners = _refine(image, corners, n_cols, n_rows, max_half=round(11 * max(image.shape[:2]) / 640))
        if grid_misfit(corners, n_cols, n_rows) > MAX_GRID_MISFIT:
            return None, "chessboard found but its corners do not form a plane's grid (misdetection)"
        return order_corners(corners, n_cols, n_rows, image)
    found, corners = cv2.findChessboardCorners(image, (n_cols, n_rows), flags=_FLAGS)
    if found:
        corners = _refine(image, corners, n_cols, n_rows)
        if grid_misfit(corners, n_cols, n_rows) <= MAX_GRID_MISFIT:
            return order_corners(corners, n_cols, n_rows, image)
    found, corners = cv2.findChessboardCornersSB(image, (n_cols, n_rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return None, "chessboard not found"
    corners = _refine(image, corners, n_cols, n_rows)
    if grid_misfit(corners, n_cols, n_rows) > MAX_GRID_MISFIT:
        return None, "chessboard found but its corners do not form a plane's grid (misdetection)"
    return order_corners(corners, n_cols, n_rows, image)


def x_corner_scores(image: np.ndarray, uv: np.ndarray, radius: np.ndarray, n_angles: int = 48) -> np.ndarray:
    """(a1, a2) per point: the first and second angular harmonics of the grey levels on a ring of
    `radius` px around each point uv (N, 2). A chessboard X-corner (two opposite dark quadrants)
    gives a strong a2 and no a1; a board edge a1 only; the corner of a board's outer square (one dark
    quadrant) a1 > a2 / 2; plain paper neither."""
    phi = np.linspace(0, 2 * np.pi, n_angles, endpoint=False)
    ring = uv[:, None, :] + radius[:, None, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)[None]
    g = _sample(image.astype(float), ring.reshape(-1, 2)).reshape(len(uv), n_angles)
    spectrum = np.abs(np.fft.rfft(g - g.mean(axis=1, keepdims=True), axis=1)) * 2 / n_angles
    return spectrum[:, 1:3]


def larger_grid(image: np.ndarray, corners: np.ndarray, n_cols: int, n_rows: int) -> tuple[int, int] | None:
    """A larger grid the board holds beyond the n_cols x n_rows corners found in `image`, or None.

    The grid is extended by one step on each side through the homography of the corners found; a
    side continues when most of its new points are X-corners as strong as the found ones
    (`x_corner_scores`). A board given with too few inner corners (3x3 on a 7x9 board) is often
    still detected, as a part of the real grid, and calibrates to nonsense (fy 216 instead of 478):
    this names it. Half steps inside the grid are tested too (a grid found with every other row of
    corners skipped). Returns the larger (n_cols', n_rows') the board holds at least."""
    corners = np.asarray(corners, float).reshape(-1, 2)
    gc, gr = np.meshgrid(np.arange(n_cols, dtype=float), np.arange(n_rows, dtype=float))
    H, _ = cv2.findHomography(np.stack([gc.ravel(), gr.ravel()], axis=1), corners)
    if H is None:
        return None

    def to_px(grid):
        p = np.column_stack([grid, np.ones(len(grid))]) @ H.T
        return p[:, :2] / p[:, 2:]

    def scores(grid):
        uv = to_px(grid)
        step = np.linalg.norm(to_px(grid + [1.0, 0.0]) - uv, axis=1)
        inside = np.all((uv > 3) & (uv < np.array(image.shape[1::-1]) - 4), axis=1)
        return x_corner_scores(image, uv, np.maximum(0.3 * step, 2.0))[inside]

    found = scores(np.stack([gc.ravel(), gr.ravel()], axis=1))
    strength = float(np.median(found[:, 1]))
    cols, rows = np.arange(n_cols, dtype=float), np.arange(n_rows, dtype=float)
    sides = {(n_cols + 1, n_rows): [np.column_stack([np.full(n_rows, c), rows]) for c in (-1.0, n_cols)],
             (n_cols, n_rows + 1): [np.column_stack([cols, np.full(n_cols, r)]) for r in (-1.0, n_rows)]}
    # Half steps inside the grid: a grid found with every other corner skipped (OpenCV does that)
    mid_c = np.stack([(gc[:, :-1] + 0.5).ravel(), gr[:, :-1].ravel()], axis=1)
    mid_r = np.stack([gc[:-1].ravel(), (gr[:-1] + 0.5).ravel()], axis=1)
    sides[(2 * n_cols - 1, n_rows)] = [mid_c]
    sides[(n_cols, 2 * n_rows - 1)] = [mid_r]
    for pattern, candidates in sides.items():
        for grid in candidates:
            s = scores(grid)
            x_corner = (s[:, 1] >= 0.6 * strength) & (s[:, 0] < 0.5 * s[:, 1])
            if len(s) >= 2 and x_corner.mean() >= 0.7:
                return pattern
    return None


@dataclass
class Detections:
    """Corners found in a folder of chessboard images."""
    directory: Path
    image_size: tuple[int, int]  # (width, height)
    files: list[Path]  # images with a board, in the order of `corners`
    corners: list[np.ndarray]  # each (n_rows * n_cols, 2), ordered as board_corners_world
    orientation: list[str]  # "marker" or "unmarked" per used image
    skipped: list[dict] = field(default_factory=list)  # {"file", "reason"}
    n_images: int = 0


def detect_folder(directory: str | Path, n_cols: int = N_COLS, n_rows: int = N_ROWS) -> Detections:
    """Find the board in every image of a folder. Boards not found are skipped and named, not fatal.

    A file that cannot be decoded is skipped too ("not a readable image"). ChessboardError for: no
    images, no readable image at all, images of different sizes. (Whether enough views are left is
    the caller's question: `calibrate` and `hw2 calibrate` need at least 3.)
    """
    paths = list_images(directory)
    size, size_from = None, None
    det = Detections(Path(directory), (0, 0), [], [], [], [], len(paths))
    for path in tqdm(paths, desc=f"corner search ({n_cols}x{n_rows})", unit="image", leave=False, disable=None):
        try:
            image = read_grey(path)
        except ChessboardError:
            det.skipped.append({"file": path.name, "reason": "not a readable image"})
            continue
        hw = (image.shape[1], image.shape[0])
        if size is None:
            size, size_from = hw, path.name
        elif hw != size:
            raise ChessboardError(f"{path}: image is {hw[0]}x{hw[1]} but {size_from} is "
                                  f"{size[0]}x{size[1]}; all views must come from one camera mode")
        corners, how = find_corners(image, n_cols, n_rows)
        if corners is None:
            det.skipped.append({"file": path.name, "reason": f"{how} ({n_cols}x{n_rows} inner corners)"})
            continue
        det.files.append(path)
        det.corners.append(corners)
        det.orientation.append(how)
    if size is None:
        raise ChessboardError(f"{directory}: none of the {len(paths)} image files is a readable image "
                              f"({', '.join(p.name for p in paths[:5])}{', ...' if len(paths) > 5 else ''})")
    det.image_size = size
    return det
