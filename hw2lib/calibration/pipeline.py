"""Problem 1 end to end: `calibrate` runs the handout's functions of `zhang` in order (closed form,
App. A-C), k by Sec. 3.3 unless given, maximum likelihood (Sec. 3.4, `refine`), with per-view
reprojection RMS and outlier views flagged and left out; `calibrate_opencv` is the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hw2lib import validate
from hw2lib.calibration.refine import estimate_radial_distortion, refine_calibration, reprojection_errors, rms
from hw2lib.calibration.zhang import (
    CalibrationError,
    estimateHomography,
    genCornerCoordinates,
    getCameraIntrinsics,
    getExtrinsics,
)


def board_depth_variation(H: np.ndarray, X, Y) -> float:
    """How far a board is from parallel to the image plane: max |dZc| / Zc over its corners.

    With A's last row [0 0 1], the last row of H = A [r1 r2 t] is proportional to [r31 r32 t3], so
    Zc(X, Y) is proportional to H[2] . [X Y 1], whatever A is. A board parallel to the image plane
    gives 0; such views add nothing to the intrinsics (Zhang Sec. 3.1, degenerate configurations).
    """
    z = H[2, 0] * np.asarray(X) + H[2, 1] * np.asarray(Y) + H[2, 2]
    return float((z.max() - z.min()) / np.abs(z).mean())


@dataclass
class Calibration:
    """Everything `calibrate` finds. Index lists refer to the views passed in."""
    A: np.ndarray  # refined intrinsics
    dist_k: np.ndarray  # refined [k1, k2]
    R_list: list  # per used view, world -> camera
    t_list: list
    used: list  # indices of the views used
    A_closed: np.ndarray  # closed form (App. B), skew included
    dist_k_closed: np.ndarray  # Sec. 3.3 linear least squares (or the given k)
    R_closed: list
    t_closed: list
    H_list: list  # world -> pixel homographies of the used views
    rms_px: float
    rms_px_closed_form: float
    per_image_rms: list  # refined RMS per view passed in (an outlier: its RMS when it was flagged)
    outliers: list = field(default_factory=list)  # {"index", "rms_px", "reason"}
    nfev: int = 0
    estimated_k: bool = True


def _closed_form(u_meas, v_meas, X, Y, H_list, image_size, dist_k):
    """A (App. B), every R, t (App. C) and k (Sec. 3.3, unless given) from the homographies."""
    A = getCameraIntrinsics(H_list, image_size)
    poses = [getExtrinsics(H, A) for H in H_list]
    R_list, t_list = [p[0] for p in poses], [p[1] for p in poses]
    if dist_k is None:
        k = estimate_radial_distortion(u_meas, v_meas, X, Y, A, R_list, t_list)
    else:
        k = np.asarray(dist_k, float)
    return A, k, R_list, t_list


def check_views(u_meas, X, Y, H_list=None, min_views: int = 3, min_depth_variation: float = 0.08):
    """CalibrationError when the views cannot determine a camera: fewer than `min_views`, or all
    boards (nearly) parallel to the image plane (`board_depth_variation` below 8% everywhere:
    radial distortion alone makes a parallel board off-centre look a few per cent tilted)."""
    if len(u_meas) < min_views:
        raise CalibrationError(f"only {len(u_meas)} usable view(s); calibration needs at least {min_views} "
                               "boards seen at different tilts")
    if H_list is not None:
        tilt = [board_depth_variation(H, X, Y) for H in H_list]
        if max(tilt) < min_depth_variation:
            raise CalibrationError(
                f"degenerate views: all {len(H_list)} boards are parallel to the image plane (depth "
                f"varies by at most {100 * max(tilt):.2f}% across a board); Zhang's method needs boards "
                "tilted in different directions")


def _checked_corners(corners, n_corners, n_cols, n_rows, view_names=None) -> list[np.ndarray]:
    """Each view's corners as (n_corners, 2) finite floats; errors name the view."""
    out = []
    for i, c in enumerate(corners):
        name = view_names[i] if view_names is not None else f"view {i + 1}"
        c = validate.array("calibrate", f"the corners of {name}", c, finite=False)
        if c.size != 2 * n_corners:
            raise CalibrationError(f"{name}: {c.size // 2} corners, expected {n_cols}x{n_rows} = {n_corners}")
        c = c.reshape(-1, 2)
        if len(c) != n_corners:
            raise CalibrationError(f"{name}: {len(c)} corners, expected {n_cols}x{n_rows} = {n_corners}")
        bad = np.flatnonzero(~np.all(np.isfinite(c), axis=1))
        if bad.size:
            raise validate.InputError(f"calibrate: the corners of {name} must be finite numbers; corner "
                                      f"{int(bad[0])} is {c[bad[0]].tolist()}")
        out.append(c)
    return out


@dataclass(frozen=True)
class OutlierRule:
    """When a view is an outlier: its refined RMS exceeds max(factor x median, median + floor_px) of
    the views' RMS; at most `max_fraction` of the views are dropped (and at least 3 are kept)."""

    factor: float = 5.0
    floor_px: float = 1.0
    max_fraction: float = 0.25

    def limit(self, median: float) -> float:
        return max(self.factor * median, median + self.floor_px)


OUTLIERS = OutlierRule()


def calibrate(corners, n_cols: int, n_rows: int, square: float, image_size, dist_k=None,
              zero_skew: bool = True, outliers: OutlierRule | None = OUTLIERS, view_names=None) -> Calibration:
    """Calibrate from detected corners: a list of (n_rows * n_cols, 2) arrays, one per view.

    Closed form (App. A-C, k by Sec. 3.3 unless `dist_k` is given), then maximum likelihood (Sec. 3.4).
    A view that `outliers` calls an outlier (a misdetected board; `OutlierRule`) is dropped, the worst
    one first, and the calibration redone, until none is left; `outliers=None` keeps every view.
    Outliers are reported, never silently used.
    `view_names` (e.g. file names) name the views in errors; by default "view 1", "view 2", ...
    """
    validate.positive("calibrate", "square", square)
    X, Y = genCornerCoordinates(n_cols, n_rows, square)
    corners = _checked_corners(corners, len(X), n_cols, n_rows, view_names)
    u_all = np.array([c[:, 0] for c in corners])
    v_all = np.array([c[:, 1] for c in corners])
    used = list(range(len(corners)))
    rule, outliers = outliers, []
    while True:
        u, v = u_all[used], v_all[used]
        check_views(u, X, Y)
        H_list = [estimateHomography(ub, vb, X, Y) for ub, vb in zip(u, v, strict=True)]
        check_views(u, X, Y, H_list)
        A0, k0, R0, t0 = _closed_form(u, v, X, Y, H_list, image_size, dist_k)
        rms_closed = rms(reprojection_errors(u, v, X, Y, A0, k0, R0, t0))
        ref = refine_calibration(u, v, X, Y, A0, k0, R0, t0, fix_k=dist_k is not None, zero_skew=zero_skew)
        errors = reprojection_errors(u, v, X, Y, ref.A, ref.dist_k, ref.R_list, ref.t_list)
        per_view = np.sqrt(np.mean(np.sum(errors ** 2, axis=2), axis=1))
        median = float(np.median(per_view))
        worst = int(np.argmax(per_view))
        if rule is None or per_view[worst] <= (limit := rule.limit(median)):
            break
        if not (len(outliers) + 1 <= rule.max_fraction * len(corners) and len(used) > 3):
            break
        outliers.append({"index": used[worst], "rms_px": float(per_view[worst]),
                         "reason": f"outlier: reprojection RMS {per_view[worst]:.2f} px > {limit:.2f} px "
                                   f"(median {median:.2f} px); misdetected board?"})
        used = [i for i in used if i != used[worst]]
    # per-image RMS for every view passed in; an outlier keeps the RMS it had when it was flagged
    per_image = np.zeros(len(corners))
    per_image[used] = per_view
    for o in outliers:
        per_image[o["index"]] = o["rms_px"]
    return Calibration(A=ref.A, dist_k=ref.dist_k, R_list=ref.R_list, t_list=ref.t_list, used=used,
                       A_closed=A0, dist_k_closed=np.asarray(k0, float), R_closed=R0, t_closed=t0,
                       H_list=H_list,
                       rms_px=rms(errors), rms_px_closed_form=rms_closed, per_image_rms=per_image.tolist(),
                       outliers=outliers, nfev=ref.nfev, estimated_k=dist_k is None)


def calibrate_opencv(corners, n_cols: int, n_rows: int, square: float, image_size):
    """The reference: cv2.calibrateCamera with k1, k2 only (no tangential, no k3) on the same corners.

    Returns (rms_px, K, dist_k, rvecs, tvecs). Used by the notebook and the benchmark for comparison.
    """
    import cv2

    X, Y = genCornerCoordinates(n_cols, n_rows, square)
    obj = np.column_stack([X, Y, np.zeros_like(X)]).astype(np.float32)
    img = [np.asarray(c, np.float32).reshape(-1, 1, 2) for c in corners]
    flags = cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    err, K, dist, rvecs, tvecs = cv2.calibrateCamera([obj] * len(img), img, tuple(image_size), None, None,
                                                     flags=flags)
    return float(err), K, dist.ravel()[:2], rvecs, tvecs
