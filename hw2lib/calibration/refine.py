"""Beyond the handout: radial distortion by linear least squares (Zhang Sec. 3.3) and maximum
likelihood over A, k and every pose (Sec. 3.4, eq. 14) by Levenberg-Marquardt with the Schur
complement of the pose blocks.

    minimise  F(c, p_1..p_n) = 1/2 sum_i sum_j || m_br(c, p_i, M_j) - m_ij ||^2

c holds the camera parameters every board shares (fx, fy, cx, cy, [gamma], [k1, k2]); p_i the
6 pose parameters of board i. Each residual depends on c and on one p_i only, so the normal
matrix J^T J + mu D is an arrow:

    [ U     W_1 ... W_n ] [dc ]     [g_c ]        U  = sum_i Jc_i^T Jc_i       (n_c x n_c)
    [ W_1^T V_1         ] [dp_1] = -[g_1 ]        V_i = Jp_i^T Jp_i           (6 x 6)
    [  ...       ...    ] [ ...]     [ ...]        W_i = Jc_i^T Jp_i           (n_c x 6)
    [ W_n^T         V_n ] [dp_n]     [g_n ]

and eliminating the poses leaves the reduced camera system (Triggs et al. 2000, "Bundle adjustment
- a modern synthesis", Sec. 6.1; Hartley & Zisserman, App. 6.3)

    (U - sum_i W_i V_i^-1 W_i^T) dc = -g_c + sum_i W_i V_i^-1 g_i,   dp_i = -V_i^-1 (g_i + W_i^T dc),

one n_c x n_c solve and n independent 6 x 6 solves, batched over boards. The damping D is
Marquardt's, the running maximum of diag(J^T J) (as MINPACK's scaled LM); mu follows Nielsen's
gain-ratio rule (Madsen, Nielsen & Tingleff 2004, "Methods for non-linear least squares problems",
Alg. 3.16). A board's rotation is updated on the manifold, R <- R exp([dw]x), so the Jacobian of a
point is -R [P]x at dw = 0: no Rodrigues-derivative singularities. This runs within about 1-2x of
OpenCV's calibrateCamera (benchmarks/bench_calibration.py), where scipy's dense least_squares over
the 6 n + 6 parameters took ~10x.

The residuals come from the model of eq. 11-12 (OpenCV's, `hw2lib.camera`), written here for batches of boards with its
Jacobian; the reprojection errors
reported to the user are the student's own `transformWorld2PixImageDist`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def _skew(w: np.ndarray) -> np.ndarray:
    w = np.atleast_2d(w)
    S = np.zeros((len(w), 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return S


@dataclass
class LMResult:
    """What `lm_schur` found: the camera vector c, the rotations R (n, 3, 3), translations t (n, 3)."""
    c: np.ndarray
    R: np.ndarray
    t: np.ndarray
    cost: float  # 1/2 sum of squared residuals
    n_iterations: int
    n_evaluations: int  # residual evaluations (the Jacobian is evaluated on accepted steps only)
    converged: bool
    reason: str


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rotations exp([w]x) (n, 3, 3) of rotation vectors w (n, 3) (Rodrigues' formula)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < 1e-12
    safe = np.where(small, 1.0, theta)
    K = _skew(np.reshape(w, (-1, 3))).reshape(w.shape[:-1] + (3, 3))
    a = np.where(small, 1.0, np.sin(safe) / safe)
    b = np.where(small, 0.5, (1 - np.cos(safe)) / (safe * safe))
    return np.eye(3) + a * K + b * (K @ K)


@dataclass(frozen=True)
class CameraModel:
    """The shared parameter vector c = [fx, fy, cx, cy, (gamma), (k1, k2)] and the forward model
    of eq. (11)-(12): pixels (u, v) of board points P_b = (X, Y, 0) seen at R, t."""
    zero_skew: bool = True
    fix_k: bool = False
    dist_k_fixed: tuple = (0.0, 0.0)

    @property
    def n_c(self) -> int:
        return 4 + (not self.zero_skew) + 2 * (not self.fix_k)

    def pack(self, A, dist_k) -> np.ndarray:
        c = [A[0, 0], A[1, 1], A[0, 2], A[1, 2]]
        if not self.zero_skew:
            c.append(A[0, 1])
        if not self.fix_k:
            c.extend(np.ravel(dist_k)[:2])
        return np.array(c, float)

    def unpack(self, c):
        """(A, dist_k) from c."""
        gamma = 0.0 if self.zero_skew else c[4]
        A = np.array([[c[0], gamma, c[2]], [0, c[1], c[3]], [0, 0, 1.0]])
        k = np.asarray(self.dist_k_fixed, float) if self.fix_k else c[-2:]
        return A, np.asarray(k, float)

    def project(self, c, R, t, XY, jacobian: bool = False):
        """Distorted pixels (n_b, n, 2) of the board points XY (n, 2) at every pose (eq. 11-12);
        with `jacobian`, also d(u, v)/dc (n_b, n, 2, n_c) and d(u, v)/d(dw, dt) (n_b, n, 2, 6)."""
        A, (k1, k2) = self.unpack(c)
        fx, gamma, fy = A[0, 0], A[0, 1], A[1, 1]
        # P_c = R [X Y 0]^T + t: only R's first two columns act on a board point
        Pc = XY[None, :, 0, None] * R[:, None, :, 0] + XY[None, :, 1, None] * R[:, None, :, 1] + t[:, None, :]
        iz = 1.0 / Pc[..., 2]
        x, y = Pc[..., 0] * iz, Pc[..., 1] * iz
        r2 = x * x + y * y
        D = 1 + k1 * r2 + k2 * r2 * r2  # eq. (11)
        xd, yd = x * D, y * D
        uv = np.stack(camera.normalised_to_pixel(xd, yd, A), axis=-1)  # eq. (12)
        if not jacobian:
            return uv
        # d(x_br, y_br)/d(x, y) = D I + 2 (k1 + 2 k2 r^2) [x y]^T [x y]       (eq. 11)
        cc = 2 * (k1 + 2 * k2 * r2)
        dxx, dxy, dyy = D + cc * x * x, cc * x * y, D + cc * y * y
        # d(u, v)/d(x, y) = [[fx, gamma], [0, fy]] d(x_br, y_br)/d(x, y)
        j00, j01 = fx * dxx + gamma * dxy, fx * dxy + gamma * dyy
        j10, j11 = fy * dxy, fy * dyy
        # d(x, y)/dPc = iz [[1, 0, -x], [0, 1, -y]]  ->  d(u, v)/dPc (n_b, n, 2, 3)
        G = np.empty(x.shape + (2, 3))
        G[..., 0, 0], G[..., 0, 1], G[..., 0, 2] = j00 * iz, j01 * iz, -(j00 * x + j01 * y) * iz
        G[..., 1, 0], G[..., 1, 1], G[..., 1, 2] = j10 * iz, j11 * iz, -(j10 * x + j11 * y) * iz
        # dPc/dt = I; dPc/d(dw) at dw = 0 is d(R (I + [dw]x) P)/d(dw) = -R [P]x, whose columns for
        # P = (X, Y, 0) are (Y r3, -X r3, X r2 - Y r1) with r_i the columns of R
        Jp = np.empty(x.shape + (2, 6))
        Jp[..., 3:] = G
        Gr = np.matmul(G, R[:, None, :, :])  # (n_b, n, 2, 3): G r1, G r2, G r3
        X_, Y_ = XY[None, :, 0, None], XY[None, :, 1, None]
        Jp[..., 0] = Y_ * Gr[..., 2]
        Jp[..., 1] = -X_ * Gr[..., 2]
        Jp[..., 2] = X_ * Gr[..., 1] - Y_ * Gr[..., 0]
        zero, one = np.zeros_like(x), np.ones_like(x)
        cols = [np.stack([xd, zero], -1), np.stack([zero, yd], -1),
                np.stack([one, zero], -1), np.stack([zero, one], -1)]
        if not self.zero_skew:
            cols.append(np.stack([yd, zero], -1))
        if not self.fix_k:
            du1, dv1 = fx * x * r2 + gamma * y * r2, fy * y * r2  # d(u, v)/dk1 = A2x2 (x, y) r^2
            cols.append(np.stack([du1, dv1], -1))
            cols.append(np.stack([du1 * r2, dv1 * r2], -1))
        Jc = np.stack(cols, axis=-1)
        return uv, Jc, Jp


def _normal_blocks(r, Jc, Jp):
    """U (n_c, n_c), W (n_b, n_c, 6), V (n_b, 6, 6), g_c (n_c,), g_p (n_b, 6) of J^T J and J^T r."""
    nb = r.shape[0]
    r = r.reshape(nb, -1)
    Jc = Jc.reshape(nb, r.shape[1], -1)
    Jp = Jp.reshape(nb, r.shape[1], 6)
    Jc_t = np.transpose(Jc, (0, 2, 1))
    U = Jc.reshape(-1, Jc.shape[-1]).T @ Jc.reshape(-1, Jc.shape[-1])
    W = Jc_t @ Jp
    V = np.transpose(Jp, (0, 2, 1)) @ Jp
    g_c = Jc.reshape(-1, Jc.shape[-1]).T @ r.ravel()
    g_p = (np.transpose(Jp, (0, 2, 1)) @ r[:, :, None])[..., 0]
    return U, W, V, g_c, g_p


def _schur_step(U, W, V, g_c, g_p, mu, D_c, D_p):
    """The damped Gauss-Newton step (dc, dp) from the reduced camera system (module docstring)."""
    V_aug = V + mu * D_p[:, :, None] * np.eye(6)
    rhs = np.concatenate([np.transpose(W, (0, 2, 1)), g_p[:, :, None]], axis=2)
    Vinv_rhs = np.linalg.solve(V_aug, rhs)  # V^-1 [W^T | g_p], batched over boards
    Vinv_Wt, Vinv_g = Vinv_rhs[..., :-1], Vinv_rhs[..., -1]
    S = U + mu * np.diag(D_c) - (W @ Vinv_Wt).sum(axis=0)
    b = -g_c + (W @ Vinv_g[:, :, None]).sum(axis=0)[:, 0]
    dc = np.linalg.solve(S, b)
    dp = -(Vinv_g + Vinv_Wt @ dc)
    return dc, dp


def lm_schur(model: CameraModel, c0, R0, t0, XY, m, max_iterations: int = 100, ftol: float = 1e-12,
             xtol: float = 1e-12, gtol: float = 1e-12) -> LMResult:
    """Minimise eq. (14) over c and every board pose from (c0, R0, t0); m (n_b, n, 2) are the
    measured corners, XY (n, 2) the board points. Stops when the relative cost reduction of an
    accepted step is below `ftol`, the relative step below `xtol`, or the scaled gradient below
    `gtol`."""
    c, R, t = np.array(c0, float), np.array(R0, float), np.array(t0, float)
    m = np.asarray(m, float)
    uv, Jc, Jp = model.project(c, R, t, XY, jacobian=True)
    r = uv - m
    cost = 0.5 * float(np.sum(r * r))
    n_eval, mu, nu = 1, None, 2.0
    D_c = D_p = None
    reason, converged, it = "maximum iterations reached", False, 0
    for it in range(1, max_iterations + 1):
        U, W, V, g_c, g_p = _normal_blocks(r, Jc, Jp)
        dU, dV = np.diag(U), np.diagonal(V, axis1=1, axis2=2)
        D_c = dU if D_c is None else np.maximum(D_c, dU)
        D_p = dV if D_p is None else np.maximum(D_p, dV)
        if mu is None:  # Madsen et al. eq. 3.14: mu0 = tau max(diag(J^T J)), relative to D here
            mu = 1e-3
        scaled_g = max(np.max(np.abs(g_c) / np.sqrt(D_c)), np.max(np.abs(g_p) / np.sqrt(D_p)))
        if scaled_g <= gtol * np.sqrt(2 * cost + 1e-300):
            reason, converged = "gradient below gtol", True
            break
        while True:
            dc, dp = _schur_step(U, W, V, g_c, g_p, mu, D_c, D_p)
            c_new = c + dc
            R_new = R @ exp_so3(dp[:, :3])
            t_new = t + dp[:, 3:]
            uv_new = model.project(c_new, R_new, t_new, XY)
            n_eval += 1
            r_new = uv_new - m
            cost_new = 0.5 * float(np.sum(r_new * r_new))
            # predicted reduction of the damped model: 1/2 d^T (mu D d - g)
            pred = 0.5 * (dc @ (mu * D_c * dc - g_c) + np.sum(dp * (mu * D_p * dp - g_p)))
            rho = (cost - cost_new) / pred if pred > 0 else -1.0
            step = np.sqrt(np.sum(D_c * dc * dc) + np.sum(D_p * dp * dp))
            size = np.sqrt(np.sum(D_c * c * c) + np.sum(D_p[:, 3:] * t * t) + np.sum(D_p[:, :3]))  # |w| ~ 1
            if rho > 0:
                break
            mu, nu = mu * nu, nu * 2
            if step <= xtol * (size + xtol) or mu > 1e30:
                return LMResult(c, R, t, cost, it, n_eval, True, "step below xtol")
        reduction = (cost - cost_new) / max(cost, 1e-300)
        c, R, t, r, cost = c_new, R_new, t_new, r_new, cost_new
        mu *= max(1 / 3, 1 - (2 * rho - 1) ** 3)
        nu = 2.0
        if reduction < ftol:
            reason, converged = "relative cost reduction below ftol", True
            break
        if step <= xtol * (size + xtol):
            reason, converged = "step below xtol", True
            break
        _, Jc, Jp = model.project(c, R, t, XY, jacobian=True)
    return LMResult(c, R, t, cost, it, n_eval, converged, reason)


@dataclass
class Refinement:
    A: np.ndarray
    dist_k: np.ndarray
    R_list: list
    t_list: list
    nfev: int
    cost: float
    success: bool


def refine_calibration(u_meas, v_meas, X, Y, A, dist_k, R_list, t_list, fix_k=False, zero_skew=True) -> Refinement:
    """Maximum-likelihood estimate of A, k and every board's R, t (Zhang Sec. 3.3-3.4, eq. 14):

        minimise sum_i sum_j || m_ij - m_br(A, k1, k2, R_i, t_i, M_j) ||^2

    by Levenberg-Marquardt with the Schur complement of the pose blocks (`lm_schur`, at most its 100
    iterations), with an analytic Jacobian, batched over boards. `zero_skew` holds gamma at 0 (as OpenCV and ROS do);
    `fix_k` holds k at the given value (the handout's [0.15, 0.01]).
    """
    model = CameraModel(zero_skew=zero_skew, fix_k=fix_k, dist_k_fixed=tuple(np.ravel(dist_k)[:2]))
    m = np.stack([np.asarray(u_meas, float), np.asarray(v_meas, float)], axis=-1)  # (nb, n, 2)
    XY = np.column_stack([np.ravel(X), np.ravel(Y)]).astype(float)
    sol = lm_schur(model, model.pack(np.asarray(A, float), dist_k), np.array(R_list, float),
                   np.array(t_list, float).reshape(-1, 3), XY, m)
    A_, k_ = model.unpack(sol.c)
    return Refinement(A_, np.array(k_, float), list(sol.R), list(sol.t), sol.n_evaluations, sol.cost,
                      sol.converged)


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
