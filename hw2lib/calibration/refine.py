"""Beyond the handout: radial distortion by linear least squares (Zhang Sec. 3.3) and maximum
likelihood over A, k and every pose by Levenberg-Marquardt with an analytic Jacobian (Sec. 3.4).

The residuals come from the same model as `hw2lib.camera` (eq. 11-12); the reprojection errors
reported to the user are the student's own `transformWorld2PixImageDist`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from hw2lib import camera
from hw2lib.calibration.zhang import transformWorld2NormImageUndist, transformWorld2PixImageDist


def estimate_radial_distortion(u_meas, v_meas, X, Y, A, R_list, t_list) -> np.ndarray:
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
    D = camera.radial_factor(x, y, dist_k)
    xd, yd = x * D, y * D
    uv = np.stack(camera.normalised_to_pixel(xd, yd, A), axis=-1)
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


def refine_calibration(u_meas, v_meas, X, Y, A, dist_k, R_list, t_list, fix_k=False, zero_skew=True,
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
