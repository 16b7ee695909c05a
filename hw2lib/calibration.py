"""Camera calibration from planar chessboards (Zhang 2000, "A flexible new technique for camera
calibration", IEEE TPAMI 22(11)), as in AA274 Problem Set 2, Problem 1.

Notation follows the paper. A world point M = [X, Y, 0] on board i maps to pixel m = [u, v] by

    s m~ = A [r1 r2 t] M~ = H M~,      A = [[alpha, gamma, u0], [0, beta, v0], [0, 0, 1]]   (eq. 2)

and radial distortion acts on the normalised image coordinates (x, y) = (Xc / Zc, Yc / Zc):

    x_br = x (1 + k1 r^2 + k2 r^4),  y_br = y (1 + k1 r^2 + k2 r^4),  r^2 = x^2 + y^2     (eq. 11)
    [u_br, v_br, 1] = A [x_br, y_br, 1]                                                  (eq. 12)

(the same model as OpenCV with k1, k2 only). Pixels follow OpenCV: u right, v down. The original
course code flipped v for its plots; nothing here does.

Steps, one function each (the handout's names are kept):
    genCornerCoordinates           world corner grid, in the detector's order
    estimateHomography             H per board, normalised DLT by SVD (App. A; Hartley 1997)
    getCameraIntrinsics            A from the homographies (Sec. 3.1, App. B)
    getExtrinsics                  R, t per board, with R projected onto SO(3) by SVD (App. C)
    transformWorld2{Norm,Pix}Image{Undist,Dist}   the forward model (eq. 1, 11, 12)
    estimateRadialDistortion       k = [k1, k2] by linear least squares (Sec. 3.3, eq. 13)
    refineCalibration              maximum likelihood over A, k, every R, t (Sec. 3.3-3.4, eq. 14)
    undistortImage(s)              resample an image to remove distortion (Figure 4: into the same A)
    undistortPoints, line_fit      where corners land after undistortion; how straight their rows are
    writeCalibrationYaml           ROS camera_calibration YAML

`calibrate` runs them in order, with per-view reprojection RMS and outlier views flagged and left
out. Nothing here imports plotting, notebooks or the CLI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

# The distortion the original handout gives for the Astra camera.
HANDOUT_DIST_K = np.array([0.15, 0.01])


class CalibrationError(ValueError):
    """The views cannot determine the camera (too few, degenerate); the message says why."""


# ----------------------------------------------------------------------------------------------
# World grid and homographies
# ----------------------------------------------------------------------------------------------

def genCornerCoordinates(n_cols: int, n_rows: int, square: float):
    """World coordinates (X, Y) of the inner corners, each (n_rows * n_cols,), in metres, Z = 0.

    The order is OpenCV's: row by row, X along a row (n_cols corners), Y down the rows, so that
    X[j], Y[j] is the world point of detected corner j.
    """
    X, Y = np.meshgrid(np.arange(n_cols) * square, np.arange(n_rows) * square)
    return X.ravel().astype(float), Y.ravel().astype(float)


def _normalising_transform(p: np.ndarray) -> np.ndarray:
    """Hartley's similarity T: points (N, 2) -> centroid at 0, mean distance sqrt(2)."""
    c = p.mean(axis=0)
    d = np.linalg.norm(p - c, axis=1).mean()
    s = np.sqrt(2) / d if d > 0 else 1.0
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])


def estimateHomography(u_meas, v_meas, X, Y) -> np.ndarray:
    """Homography H (3x3, H[2,2] = 1) with [u v 1]^T ~ H [X Y 1]^T (Zhang App. A).

    Each correspondence gives two rows of L x = 0 (x = H stacked row-wise),
        [M~^T, 0^T, -u M~^T]
        [0^T, M~^T, -v M~^T],
    and x is the right singular vector of L of the smallest singular value. Both point sets are
    first normalised (Hartley), which makes L well conditioned; H = T_m^-1 H_n T_M.
    """
    m = np.column_stack([u_meas, v_meas]).astype(float)
    M = np.column_stack([X, Y]).astype(float)
    T_m, T_M = _normalising_transform(m), _normalising_transform(M)
    mn = m @ T_m[:2, :2].T + T_m[:2, 2]
    Mn = np.column_stack([M @ T_M[:2, :2].T + T_M[:2, 2], np.ones(len(M))])
    zeros = np.zeros_like(Mn)
    L = np.vstack([np.hstack([Mn, zeros, -mn[:, :1] * Mn]),
                   np.hstack([zeros, Mn, -mn[:, 1:] * Mn])])
    _, _, Vt = np.linalg.svd(L, full_matrices=False)
    H_n = Vt[-1].reshape(3, 3)
    H = np.linalg.solve(T_m, H_n @ T_M)
    return H / H[2, 2]


def board_depth_variation(H: np.ndarray, X, Y) -> float:
    """How far a board is from parallel to the image plane: max |dZc| / Zc over its corners.

    With A's last row [0 0 1], the last row of H = A [r1 r2 t] is proportional to [r31 r32 t3], so
    Zc(X, Y) is proportional to H[2] . [X Y 1], whatever A is. A board parallel to the image plane
    gives 0; such views add nothing to the intrinsics (Zhang Sec. 3.1, degenerate configurations).
    """
    z = H[2, 0] * np.asarray(X) + H[2, 1] * np.asarray(Y) + H[2, 2]
    return float((z.max() - z.min()) / np.abs(z).mean())


# ----------------------------------------------------------------------------------------------
# Closed form: intrinsics and extrinsics
# ----------------------------------------------------------------------------------------------

def _v_ij(H: np.ndarray, i: int, j: int) -> np.ndarray:
    """Zhang's v_ij for a stack of homographies H (n, 3, 3): h_i^T B h_j = v_ij^T b (eq. 3.1)."""
    hi, hj = H[:, :, i], H[:, :, j]
    return np.column_stack([hi[:, 0] * hj[:, 0],
                            hi[:, 0] * hj[:, 1] + hi[:, 1] * hj[:, 0],
                            hi[:, 1] * hj[:, 1],
                            hi[:, 2] * hj[:, 0] + hi[:, 0] * hj[:, 2],
                            hi[:, 2] * hj[:, 1] + hi[:, 1] * hj[:, 2],
                            hi[:, 2] * hj[:, 2]])


def getCameraIntrinsics(H_list, image_size=None) -> np.ndarray:
    """Intrinsic matrix A from n >= 3 homographies (Zhang Sec. 3.1 and App. B).

    B = A^-T A^-1 is symmetric, b = [B11, B12, B22, B13, B23, B33]. Each board gives
        [v12^T; (v11 - v22)^T] b = 0        (eq. 8, from r1 . r2 = 0 and |r1| = |r2|),
    so V b = 0 with V (2n x 6), solved by SVD. Then (App. B)
        v0 = (B12 B13 - B11 B23) / (B11 B22 - B12^2)
        lambda = B33 - [B13^2 + v0 (B12 B13 - B11 B23)] / B11
        alpha = sqrt(lambda / B11),  beta = sqrt(lambda B11 / (B11 B22 - B12^2))
        gamma = -B12 alpha^2 beta / lambda,  u0 = gamma v0 / beta - B13 alpha^2 / lambda.

    `image_size` (w, h), when given, conditions V: pixels are first scaled to about [-1, 1] by an
    upper-triangular N, A' is found for N H, and A = N^-1 A'.
    """
    H = np.asarray(H_list, float).reshape(-1, 3, 3)
    if len(H) < 3:
        raise CalibrationError(f"{len(H)} views: Zhang's closed form needs at least 3 boards "
                               "in general position")
    N = np.eye(3)
    if image_size is not None:
        w, h = image_size
        s = 2.0 / max(w, h)
        N = np.array([[s, 0, -s * w / 2], [0, s, -s * h / 2], [0, 0, 1.0]])
    Hn = N @ H
    Hn = Hn / np.linalg.norm(Hn, axis=(1, 2), keepdims=True)
    V = np.vstack([_v_ij(Hn, 0, 1), _v_ij(Hn, 0, 0) - _v_ij(Hn, 1, 1)])
    _, sv, Vt = np.linalg.svd(V, full_matrices=False)
    b = Vt[-1]
    if b[0] < 0:
        b = -b
    B11, B12, B22, B13, B23, B33 = b
    den = B11 * B22 - B12 ** 2
    if B11 <= 0 or den <= 0 or sv[-2] < 1e3 * np.finfo(float).eps * sv[0]:
        raise CalibrationError("the views do not determine the intrinsics (B = A^-T A^-1 is not "
                               "positive definite): the boards are in a degenerate configuration; "
                               "tilt them differently")
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13 ** 2 + v0 * (B12 * B13 - B11 * B23)) / B11
    if lam / B11 <= 0:
        raise CalibrationError("the views do not determine the intrinsics (lambda / B11 <= 0): "
                               "degenerate boards")
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / den)
    gamma = -B12 * alpha ** 2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha ** 2 / lam
    A_n = np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]])
    return np.linalg.solve(N, A_n)


def closest_rotation(Q: np.ndarray) -> np.ndarray:
    """The rotation R minimising ||R - Q||_F: R = U V^T from Q = U S V^T (Zhang App. C)."""
    U, _, Vt = np.linalg.svd(Q)
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    return R


def getExtrinsics(H: np.ndarray, A: np.ndarray):
    """Board pose (R, t), world -> camera, from its homography and A (Zhang Sec. 3.1, App. C).

    r1 = lambda A^-1 h1, r2 = lambda A^-1 h2, r3 = r1 x r2, t = lambda A^-1 h3 with
    lambda = 1 / ||A^-1 h1||, its sign chosen so that the board is in front of the camera (t3 > 0).
    Noise makes Q = [r1 r2 r3] only nearly a rotation; R is its SVD projection onto SO(3).
    """
    Ainv_H = np.linalg.solve(A, H)
    lam = 1.0 / np.linalg.norm(Ainv_H[:, 0])
    if Ainv_H[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * Ainv_H[:, 0], lam * Ainv_H[:, 1], lam * Ainv_H[:, 2]
    R = closest_rotation(np.column_stack([r1, r2, np.cross(r1, r2)]))
    return R, t


# ----------------------------------------------------------------------------------------------
# Forward model
# ----------------------------------------------------------------------------------------------

def transformWorld2NormImageUndist(X, Y, Z, R, t):
    """Normalised image coordinates (x, y) of world points, pinhole only: [x y 1] ~ [R t] M~ (eq. 1)."""
    P = np.column_stack([np.ravel(X), np.ravel(Y), np.broadcast_to(Z, np.shape(np.ravel(X)))])
    Pc = P @ np.asarray(R).T + np.asarray(t).ravel()
    return Pc[:, 0] / Pc[:, 2], Pc[:, 1] / Pc[:, 2]


def transformWorld2PixImageUndist(X, Y, Z, R, t, A):
    """Ideal (distortion-free) pixel coordinates (u, v): [u v 1] ~ A [R t] M~ (eq. 1)."""
    x, y = transformWorld2NormImageUndist(X, Y, Z, R, t)
    return A[0, 0] * x + A[0, 1] * y + A[0, 2], A[1, 1] * y + A[1, 2]


def distort_normalised(x, y, dist_k):
    """Radial distortion of normalised coordinates: x_br = x (1 + k1 r^2 + k2 r^4) (eq. 11)."""
    r2 = x * x + y * y
    D = 1 + dist_k[0] * r2 + dist_k[1] * r2 * r2
    return x * D, y * D


def transformWorld2NormImageDist(X, Y, Z, R, t, dist_k):
    """Distorted normalised coordinates (x_br, y_br) of world points (eq. 11)."""
    return distort_normalised(*transformWorld2NormImageUndist(X, Y, Z, R, t), dist_k)


def transformWorld2PixImageDist(X, Y, Z, R, t, A, dist_k):
    """Distorted (observed) pixel coordinates (u_br, v_br) = A [x_br y_br 1] (eq. 12)."""
    x_br, y_br = transformWorld2NormImageDist(X, Y, Z, R, t, dist_k)
    return A[0, 0] * x_br + A[0, 1] * y_br + A[0, 2], A[1, 1] * y_br + A[1, 2]


# ----------------------------------------------------------------------------------------------
# Distortion, maximum likelihood
# ----------------------------------------------------------------------------------------------

def estimateRadialDistortion(u_meas, v_meas, X, Y, A, R_list, t_list) -> np.ndarray:
    """k = [k1, k2] by linear least squares given A and the poses (Zhang Sec. 3.3, eq. 13).

    For ideal pixel (u, v) and normalised (x, y) of each corner, with r^2 = x^2 + y^2,
        [(u - u0) r^2, (u - u0) r^4] [k1]   [u_br - u]
        [(v - v0) r^2, (v - v0) r^4] [k2] = [v_br - v],
    stacked over all corners of all boards: D k = d, k = (D^T D)^-1 D^T d. (u - u0 = alpha x + gamma y
    and v - v0 = beta y, so the equation is exact with a skew too.)
    """
    rows, rhs = [], []
    for u_b, v_b, R, t in zip(u_meas, v_meas, R_list, t_list, strict=True):
        x, y = transformWorld2NormImageUndist(X, Y, 0.0, R, t)
        du = A[0, 0] * x + A[0, 1] * y
        dv = A[1, 1] * y
        r2 = x * x + y * y
        rows.append(np.vstack([np.column_stack([du * r2, du * r2 ** 2]),
                               np.column_stack([dv * r2, dv * r2 ** 2])]))
        rhs.append(np.concatenate([np.asarray(u_b) - (du + A[0, 2]), np.asarray(v_b) - (dv + A[1, 2])]))
    k, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return k


def rodrigues(w: np.ndarray) -> np.ndarray:
    """Rotation matrices R (n, 3, 3) from rotation vectors w (n, 3): R = exp([w]x)."""
    w = np.atleast_2d(w)
    theta = np.linalg.norm(w, axis=1)[:, None, None]
    safe = np.where(theta > 1e-12, theta, 1.0)
    K = _skew(w) / safe
    R = np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K
    small = theta[:, 0, 0] <= 1e-12
    R[small] = np.eye(3) + _skew(w[small])
    return R


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Inverse of `rodrigues` for one rotation matrix (angle in [0, pi])."""
    vee = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # 2 sin(theta) axis
    theta = np.arctan2(np.linalg.norm(vee) / 2, (np.trace(R) - 1) / 2)
    if theta < 1e-9:
        return vee / 2
    if np.pi - theta < 1e-3:  # near pi sin(theta) vanishes: axis from the symmetric part, sign from vee
        S = ((R + R.T) / 2 - np.cos(theta) * np.eye(3)) / (1 - np.cos(theta))  # = a a^T
        axis = S[:, np.argmax(np.diag(S))]
        axis = axis / np.linalg.norm(axis)
        if axis @ vee < 0:
            axis = -axis
        return theta * axis
    return theta * vee / (2 * np.sin(theta))


def _skew(w: np.ndarray) -> np.ndarray:
    w = np.atleast_2d(w)
    S = np.zeros((len(w), 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return S


@dataclass
class _Layout:
    """Which camera parameters the refinement varies: fx, fy, cx, cy, [gamma], [k1, k2]."""
    zero_skew: bool
    fix_k: bool

    @property
    def n_intrinsic(self) -> int:
        return 4 + (not self.zero_skew) + 2 * (not self.fix_k)

    def pack(self, A, dist_k, R_list, t_list) -> np.ndarray:
        intr = [A[0, 0], A[1, 1], A[0, 2], A[1, 2]]
        if not self.zero_skew:
            intr.append(A[0, 1])
        if not self.fix_k:
            intr.extend(dist_k)
        poses = [np.concatenate([rotation_vector(R), np.ravel(t)])
                 for R, t in zip(R_list, t_list, strict=True)]
        return np.concatenate([intr, *poses])

    def unpack(self, p, dist_k_fixed):
        fx, fy, cx, cy = p[:4]
        i = 4
        gamma = 0.0
        if not self.zero_skew:
            gamma, i = p[4], 5
        dist_k = dist_k_fixed if self.fix_k else p[i:i + 2]
        poses = p[self.n_intrinsic:].reshape(-1, 6)
        A = np.array([[fx, gamma, cx], [0, fy, cy], [0, 0, 1.0]])
        return A, np.asarray(dist_k, float), poses[:, :3], poses[:, 3:]


def _project_all(A, dist_k, w, t, P):
    """Distorted pixels of world points P (n, 3) on every board: (n_boards, n, 2), plus the pieces
    the Jacobian needs."""
    R = rodrigues(w)
    Pc = np.einsum("bij,nj->bni", R, P) + t[:, None, :]
    x, y = Pc[..., 0] / Pc[..., 2], Pc[..., 1] / Pc[..., 2]
    r2 = x * x + y * y
    D = 1 + dist_k[0] * r2 + dist_k[1] * r2 * r2
    xd, yd = x * D, y * D
    uv = np.stack([A[0, 0] * xd + A[0, 1] * yd + A[0, 2], A[1, 1] * yd + A[1, 2]], axis=-1)
    return uv, (R, Pc, x, y, r2, D, xd, yd)


def _jacobian(A, dist_k, w, layout: _Layout, P, parts) -> np.ndarray:
    """Analytic Jacobian of the stacked residuals (n_boards * n * 2) w.r.t. the packed parameters.

    Chain: (u, v) <- (x_br, y_br) <- (x, y) <- P_c = R(w) P + t. For the rotation vector,
    d(R p)/dw = -R [p]x (w w^T + (R^T - I) [w]x) / |w|^2 (Gallego and Yezzi 2015).
    """
    R, Pc, x, y, r2, D, xd, yd = parts
    nb, n = x.shape
    fx, gamma, fy = A[0, 0], A[0, 1], A[1, 1]
    k1, k2 = dist_k
    # d(u, v)/d(x_br, y_br) is A's top-left 2x2.
    Auv = np.array([[fx, gamma], [0.0, fy]])
    # d(x_br, y_br)/d(x, y) = D I + 2 (k1 + 2 k2 r^2) [x y]^T [x y]
    c = 2 * (k1 + 2 * k2 * r2)
    Jd = np.empty((nb, n, 2, 2))
    Jd[..., 0, 0] = D + c * x * x
    Jd[..., 0, 1] = Jd[..., 1, 0] = c * x * y
    Jd[..., 1, 1] = D + c * y * y
    # d(x, y)/dPc
    iz = 1 / Pc[..., 2]
    Jp = np.zeros((nb, n, 2, 3))
    Jp[..., 0, 0] = Jp[..., 1, 1] = iz
    Jp[..., 0, 2] = -x * iz
    Jp[..., 1, 2] = -y * iz
    J_uv_Pc = np.einsum("ij,bnjk,bnkl->bnil", Auv, Jd, Jp)  # (nb, n, 2, 3)
    # dPc/dw
    theta2 = np.sum(w * w, axis=1)
    Wx = _skew(w)
    Mw = (np.einsum("bi,bj->bij", w, w) + (np.transpose(R, (0, 2, 1)) - np.eye(3)) @ Wx)
    Mw = np.where(theta2[:, None, None] > 1e-20, Mw / np.maximum(theta2, 1e-20)[:, None, None], np.eye(3))
    RPx = np.einsum("bij,njk->bnik", R, _skew(P))  # R [p]x
    dPc_dw = -np.einsum("bnik,bkl->bnil", RPx, Mw)
    J_w = np.einsum("bnij,bnjk->bnik", J_uv_Pc, dPc_dw)
    J_t = J_uv_Pc
    # intrinsics
    zero, one = np.zeros_like(xd), np.ones_like(xd)
    cols = [np.stack([xd, zero], -1), np.stack([zero, yd], -1),
            np.stack([one, zero], -1), np.stack([zero, one], -1)]
    if not layout.zero_skew:
        cols.append(np.stack([yd, zero], -1))
    if not layout.fix_k:
        dxy_dk1 = np.stack([x * r2, y * r2], -1)
        dxy_dk2 = dxy_dk1 * r2[..., None]
        cols.append(dxy_dk1 @ Auv.T)
        cols.append(dxy_dk2 @ Auv.T)
    J_intr = np.stack(cols, axis=-1)  # (nb, n, 2, n_intr)
    ni = layout.n_intrinsic
    J = np.zeros((nb, n, 2, ni + 6 * nb))
    J[..., :ni] = J_intr
    for b in range(nb):  # one block of 6 columns per board
        J[b, :, :, ni + 6 * b: ni + 6 * b + 3] = J_w[b]
        J[b, :, :, ni + 6 * b + 3: ni + 6 * b + 6] = J_t[b]
    return J.reshape(nb * n * 2, -1)


@dataclass
class Refinement:
    A: np.ndarray
    dist_k: np.ndarray
    R_list: list
    t_list: list
    nfev: int
    cost: float
    success: bool


def refineCalibration(u_meas, v_meas, X, Y, A, dist_k, R_list, t_list, fix_k=False, zero_skew=True,
                      max_nfev: int = 200) -> Refinement:
    """Maximum-likelihood estimate of A, k and every board's R, t (Zhang Sec. 3.3-3.4, eq. 14):

        minimise sum_i sum_j || m_ij - m_br(A, k1, k2, R_i, t_i, M_j) ||^2

    by Levenberg-Marquardt (scipy.optimize.least_squares, method "lm") with the analytic Jacobian of
    `_jacobian`; R_i as Rodrigues vectors. `zero_skew` holds gamma at 0 (as OpenCV and ROS do);
    `fix_k` holds k at the given value (the handout's [0.15, 0.01]).
    """
    layout = _Layout(zero_skew=zero_skew, fix_k=fix_k)
    P = np.column_stack([X, Y, np.zeros_like(X)])
    m = np.stack([np.asarray(u_meas, float), np.asarray(v_meas, float)], axis=-1)  # (nb, n, 2)
    A0 = np.array(A, float)
    if zero_skew:
        A0[0, 1] = 0.0
    p0 = layout.pack(A0, dist_k, R_list, t_list)

    def residuals(p):
        A_, k_, w_, t_ = layout.unpack(p, dist_k)
        uv, _ = _project_all(A_, k_, w_, t_, P)
        return (uv - m).ravel()

    def jac(p):
        A_, k_, w_, t_ = layout.unpack(p, dist_k)
        _, parts = _project_all(A_, k_, w_, t_, P)
        return _jacobian(A_, k_, w_, layout, P, parts)

    sol = least_squares(residuals, p0, jac=jac, method="lm", x_scale="jac", max_nfev=max_nfev,
                        ftol=1e-12, xtol=1e-12, gtol=1e-12)
    A_, k_, w_, t_ = layout.unpack(sol.x, dist_k)
    Rs = list(rodrigues(w_))
    return Refinement(A_, np.array(k_, float), Rs, list(t_), int(sol.nfev), float(sol.cost),
                      bool(sol.success))


def reprojection_errors(u_meas, v_meas, X, Y, A, dist_k, R_list, t_list) -> np.ndarray:
    """Pixel residuals (n_boards, n, 2) of the distorted projection against the measured corners."""
    out = []
    for u_b, v_b, R, t in zip(u_meas, v_meas, R_list, t_list, strict=True):
        u, v = transformWorld2PixImageDist(X, Y, 0.0, R, t, A, dist_k)
        out.append(np.column_stack([u - u_b, v - v_b]))
    return np.array(out)


def rms(errors: np.ndarray) -> float:
    """RMS reprojection error in pixels, sqrt(mean(du^2 + dv^2)) over corners (OpenCV's measure)."""
    e = np.asarray(errors).reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))


# ----------------------------------------------------------------------------------------------
# The whole pipeline
# ----------------------------------------------------------------------------------------------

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
        k = estimateRadialDistortion(u_meas, v_meas, X, Y, A, R_list, t_list)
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


def calibrate(corners, n_cols: int, n_rows: int, square: float, image_size, dist_k=None,
              zero_skew: bool = True, reject_outliers: bool = True, outlier_factor: float = 5.0,
              outlier_floor_px: float = 1.0, max_outlier_fraction: float = 0.25) -> Calibration:
    """Calibrate from detected corners: a list of (n_rows * n_cols, 2) arrays, one per view.

    Closed form (App. A-C, k by Sec. 3.3 unless `dist_k` is given), then maximum likelihood (Sec. 3.4).
    A view whose refined RMS exceeds max(outlier_factor x median, median + outlier_floor_px) is an
    outlier (a misdetected board): the worst one is dropped and the calibration redone, until none is
    left (at most `max_outlier_fraction` of the views). Outliers are reported, never silently used.
    """
    X, Y = genCornerCoordinates(n_cols, n_rows, square)
    corners = [np.asarray(c, float).reshape(-1, 2) for c in corners]
    for i, c in enumerate(corners):
        if len(c) != len(X):
            raise CalibrationError(f"view {i}: {len(c)} corners, expected {n_cols}x{n_rows} = {len(X)}")
    u_all = np.array([c[:, 0] for c in corners])
    v_all = np.array([c[:, 1] for c in corners])
    used = list(range(len(corners)))
    outliers = []
    while True:
        u, v = u_all[used], v_all[used]
        check_views(u, X, Y)
        H_list = [estimateHomography(ub, vb, X, Y) for ub, vb in zip(u, v, strict=True)]
        check_views(u, X, Y, H_list)
        A0, k0, R0, t0 = _closed_form(u, v, X, Y, H_list, image_size, dist_k)
        rms_closed = rms(reprojection_errors(u, v, X, Y, A0, k0, R0, t0))
        ref = refineCalibration(u, v, X, Y, A0, k0, R0, t0, fix_k=dist_k is not None, zero_skew=zero_skew)
        errors = reprojection_errors(u, v, X, Y, ref.A, ref.dist_k, ref.R_list, ref.t_list)
        per_view = np.sqrt(np.mean(np.sum(errors ** 2, axis=2), axis=1))
        median = float(np.median(per_view))
        limit = max(outlier_factor * median, median + outlier_floor_px)
        worst = int(np.argmax(per_view))
        can_drop = len(outliers) + 1 <= max_outlier_fraction * len(corners) and len(used) > 3
        if not reject_outliers or per_view[worst] <= limit or not can_drop:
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


# ----------------------------------------------------------------------------------------------
# Undistortion and the ROS YAML
# ----------------------------------------------------------------------------------------------

def ideal_camera(A: np.ndarray, image_size) -> np.ndarray:
    """A square-pixel, zero-skew camera with the principal point at the image centre, f = mean(fx, fy).

    Not Figure 4's target camera (that is A itself); an example of another A_new for `undistortImage`."""
    w, h = image_size
    f = (A[0, 0] + A[1, 1]) / 2
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


def undistortion_map(A, dist_k, image_size, A_new=None):
    """Source pixel (map_u, map_v), each (h, w), for every pixel of the undistorted image.

    Output pixel [u v 1] -> normalised [x y 1] = A_new^-1 [u v 1] -> distorted (eq. 11) -> A (eq. 12).
    A_new defaults to A (as cv2.undistort). Values within 1e-9 of a whole pixel are snapped to it, so
    that k = 0 with A_new = A maps every pixel exactly onto itself.
    """
    w, h = image_size
    A_new = np.asarray(A if A_new is None else A_new, float)
    v, u = np.mgrid[0:h, 0:w].astype(float)
    y = (v - A_new[1, 2]) / A_new[1, 1]
    x = (u - A_new[0, 2] - A_new[0, 1] * y) / A_new[0, 0]
    x_br, y_br = distort_normalised(x, y, dist_k)
    maps = []
    for m in (A[0, 0] * x_br + A[0, 1] * y_br + A[0, 2], A[1, 1] * y_br + A[1, 2]):
        whole = np.rint(m)
        maps.append(np.where(np.abs(m - whole) < 1e-9, whole, m))
    return maps[0], maps[1]


def undistortImage(image: np.ndarray, A, dist_k, A_new=None) -> np.ndarray:
    """The image as an ideal pinhole camera A_new (default A) would see it: bilinear resampling of
    `undistortion_map`; pixels whose source lies outside the image (0 <= u <= w-1, 0 <= v <= h-1) are
    set to 0 (as cv2.undistort). With k = 0 and A_new = A the output is the input, exactly."""
    img = np.asarray(image, float)
    h, w = img.shape[:2]
    map_u, map_v = undistortion_map(A, dist_k, (w, h), A_new)
    inside = (map_u >= 0) & (map_v >= 0) & (map_u <= w - 1) & (map_v <= h - 1)
    # the cell's top-left pixel; on the last row / column use the cell before it, with fraction 1
    u0 = np.clip(np.floor(map_u), 0, w - 2).astype(int)
    v0 = np.clip(np.floor(map_v), 0, h - 2).astype(int)
    a, b = map_u - u0, map_v - v0
    if img.ndim == 3:
        a, b, inside = a[..., None], b[..., None], inside[..., None]
    out = ((1 - a) * (1 - b) * img[v0, u0] + a * (1 - b) * img[v0, u0 + 1]
           + (1 - a) * b * img[v0 + 1, u0] + a * b * img[v0 + 1, u0 + 1])
    out = np.where(inside, out, 0.0)
    if np.issubdtype(np.asarray(image).dtype, np.integer):
        return np.clip(np.rint(out), 0, 255).astype(np.asarray(image).dtype)
    return out


def undistortImages(images, A, dist_k, A_new=None):
    """For each image the triple of the handout's Figure 4: (original, undistorted with A only (k = 0),
    undistorted with A and k), both resampled into the camera A_new, which defaults to A itself (as the
    course's cv2.getOptimalNewCameraMatrix / cv2.undistort use). With A_new = A the A-only panel is the
    original exactly: A alone is a linear change of pixel coordinates that the same A undoes, so only
    the distortion k changes the image."""
    return [(image, undistortImage(image, A, [0.0, 0.0], A_new), undistortImage(image, A, dist_k, A_new))
            for image in images]


def undistortPoints(points, A, dist_k, A_new=None, iterations: int = 50) -> np.ndarray:
    """Where pixels (N, 2) of the distorted image land in the undistorted one (camera A_new, default
    A): the inverse of `undistortion_map`, as cv2.undistortPoints with P = A_new. Eq. (11) is inverted
    by fixed-point iteration x = x_br / (1 + k1 r^2 + k2 r^4)."""
    p = np.asarray(points, float).reshape(-1, 2)
    A_new = np.asarray(A if A_new is None else A_new, float)
    y_br = (p[:, 1] - A[1, 2]) / A[1, 1]
    x_br = (p[:, 0] - A[0, 2] - A[0, 1] * y_br) / A[0, 0]
    x, y = x_br.copy(), y_br.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        D = 1 + dist_k[0] * r2 + dist_k[1] * r2 * r2
        x, y = x_br / D, y_br / D
    return np.column_stack([A_new[0, 0] * x + A_new[0, 1] * y + A_new[0, 2], A_new[1, 1] * y + A_new[1, 2]])


def line_fit(points):
    """Total-least-squares straight line through points (N, 2): (centroid, unit direction, signed
    perpendicular distances (N,) of the points from the line). A row of corners of a board seen by a
    pinhole camera lies on a line; lens distortion bends it."""
    p = np.asarray(points, float).reshape(-1, 2)
    c = p.mean(axis=0)
    _, _, Vt = np.linalg.svd(p - c)
    d = Vt[0]
    normal = np.array([-d[1], d[0]])
    return c, d, (p - c) @ normal


def calibration_yaml_dict(A, dist_k, image_size, camera_name: str = "camera") -> dict:
    """The ROS camera_calibration (camera_info_manager) fields for a plumb_bob camera."""
    w, h = image_size
    A = np.asarray(A, float)
    P = np.hstack([A, np.zeros((3, 1))])
    return {
        "image_width": int(w),
        "image_height": int(h),
        "camera_name": camera_name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in A.ravel()]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5,
                                    "data": [float(dist_k[0]), float(dist_k[1]), 0.0, 0.0, 0.0]},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in np.eye(3).ravel()]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(x) for x in P.ravel()]},
    }


def writeCalibrationYaml(A, dist_k, image_size, path, camera_name: str = "camera") -> str:
    """Write the calibration in ROS camera_calibration YAML format; returns the text written.

    distortion_coefficients are plumb_bob [k1 k2 p1 p2 k3] = [k1 k2 0 0 0]; the projection matrix
    of a monocular camera is [A | 0].
    """
    import yaml

    text = yaml.safe_dump(calibration_yaml_dict(A, dist_k, image_size, camera_name), sort_keys=False,
                          default_flow_style=None)
    Path(path).write_text(text)
    return text


def readCalibrationYaml(path):
    """(A, dist_k, (w, h), camera_name) from a ROS camera_calibration YAML."""
    import yaml

    d = yaml.safe_load(Path(path).read_text())
    A = np.array(d["camera_matrix"]["data"], float).reshape(3, 3)
    k = np.array(d["distortion_coefficients"]["data"], float)[:2]
    return A, k, (d["image_width"], d["image_height"]), d.get("camera_name", "")
