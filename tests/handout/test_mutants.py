"""The mutation suite: plausible student mistakes, planted one by one into the solution, graded by
`hw2 grade --hidden` (the sandboxed grader, hidden tests included). Every mutant must come back
"wrong" with a hint; the mutation score per problem is printed.

A mutant is a textual replacement inside one part's solution region (it must apply exactly once
there). Mutants of parts whose code does not run one another's (``USES``) share one submission, so
a problem needs a few judges, not one per mutant; every part not planted in a submission, and not
running a planted one, must still come back solved (a mutant that leaks into another part's verdict
fails the suite).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from hw2lib.handout import build, grade, sandbox
from hw2lib.paths import REPO_ROOT

pytestmark = pytest.mark.skipif(sandbox.unavailable() is not None and not os.environ.get("CI"),
                                reason=f"no sandbox here: {sandbox.unavailable()}")

PART_SECONDS = 60.0   # each part's limit: well above a solution's time even on a loaded machine


@dataclass(frozen=True)
class Mutant:
    part: str
    what: str
    old: str
    new: str


ZHANG, LINES, SVM, HOG = ("hw2lib/calibration/zhang.py", "hw2lib/lines/split_merge.py", "hw2lib/pedestrians/svm.py",
                          "hw2lib/pedestrians/hog.py")
RETRAIN, DETECT = "hw2lib/transfer/retrain.py", "hw2lib/transfer/detect.py"
POSE, DETECTOR, SUPERVISOR = "hw2lib/robot/pose_controller.py", "hw2lib/robot/detector.py", "hw2lib/robot/supervisor.py"
P2_NOTEBOOK = "notebooks/P2_line_extraction.ipynb"

# The student file holding a part's region: the first prefix the part's name starts with.
FILE_OF_PREFIX = [("P0 (v)", POSE), ("P1", ZHANG), ("P2 (i)", LINES), ("P2 (ii)", P2_NOTEBOOK), ("P3 (v)", HOG),
                  ("P3", SVM), ("P4 (ii)", RETRAIN), ("P4", DETECT), ("P5 (ii)", POSE), ("P5 (iii)", DETECTOR),
                  ("P5 (iv)", DETECTOR), ("P5 (vi)", SUPERVISOR)]

# Parts whose solution calls another part's code: a mutant of the latter changes the former's verdict.
USES = {
    "P1 (v) transformWorld2PixImageUndist": {"P1 (v) transformWorld2NormImageUndist"},
    "P1 (vi) transformWorld2NormImageDist": {"P1 (v) transformWorld2NormImageUndist"},
    "P1 (vi) transformWorld2PixImageDist": {"P1 (vi) transformWorld2NormImageDist",
                                            "P1 (v) transformWorld2NormImageUndist"},
    "P2 (i) SplitLinesRecursive": {"P2 (i) FitLine", "P2 (i) FindSplit"},
    "P2 (i) MergeColinearNeighbors": {"P2 (i) FitLine", "P2 (i) FindSplit"},
    "P2 (ii) parameters": {"P2 (i) FitLine", "P2 (i) FindSplit", "P2 (i) SplitLinesRecursive",
                           "P2 (i) MergeColinearNeighbors"},
    "P3 (iv) features": {"P3 (iii) score", "P3 (iii) loss", "P3 (iii) labels"},
    "P3 (vi) get_hog_data": {"P3 (v) hog"},
    "P4 (ii) train step": {"P4 (ii) final layer"},
    "P4 (iv) brute force": {"P4 (iv) windows"},
    "P5 (ii) controller subscription": {"P0 (v) get_ctrl_output"},
    "P5 (vi) transition table": {"P5 (vi) stop sign close"},
}

M = Mutant
MUTANTS = [
    # -- P0 ---------------------------------------------------------------------------------------
    M("P0 (v) get_ctrl_output", "alpha with the wrong sign", "np.arctan2(yg - y, xg - x) - th",
      "th - np.arctan2(yg - y, xg - x)"),
    M("P0 (v) get_ctrl_output", "atan2 arguments swapped", "np.arctan2(yg - y, xg - x)", "np.arctan2(xg - x, yg - y)"),
    M("P0 (v) get_ctrl_output", "alpha not wrapped", "alpha = float(wrap_angle(np.arctan2(yg - y, xg - x) - th))",
      "alpha = float(np.arctan2(yg - y, xg - x) - th)"),
    M("P0 (v) get_ctrl_output", "no saturation",
      "float(np.clip(V, -v_max, v_max)), float(np.clip(om, -om_max, om_max))",
      "float(V), float(om)"),
    M("P0 (v) get_ctrl_output", "delta without the heading", "delta = float(wrap_angle(alpha + th - thg))",
      "delta = float(wrap_angle(alpha - thg))"),
    M("P0 (v) get_ctrl_output", "goal heading in degrees", "alpha + th - thg", "alpha + th - np.degrees(thg)"),
    M("P0 (v) get_ctrl_output", "never stops", "if rho < rho_stop:", "if rho < 0:"),
    # -- P1 ---------------------------------------------------------------------------------------
    M("P1 (i) genCornerCoordinates", "rows and columns swapped",
      "np.meshgrid(np.arange(n_cols) * square, np.arange(n_rows) * square)",
      "np.meshgrid(np.arange(n_rows) * square, np.arange(n_cols) * square)"),
    M("P1 (i) genCornerCoordinates", "in squares, not metres", "np.arange(n_cols) * square, np.arange(n_rows) * square",
      "np.arange(n_cols), np.arange(n_rows)"),
    M("P1 (i) genCornerCoordinates", "counted from one", "np.arange(n_cols) * square",
      "np.arange(1, n_cols + 1) * square"),
    M("P1 (i) genCornerCoordinates", "column-major order", "X.ravel().astype(float), Y.ravel().astype(float)",
      "X.T.ravel().astype(float), Y.T.ravel().astype(float)"),
    M("P1 (ii) estimateHomography", "not scaled to H[2, 2] = 1", "return H / H[2, 2]", "return H"),
    M("P1 (ii) estimateHomography", "no normalisation", "T_m, T_M = normalising_transform(m), normalising_transform(M)",
      "T_m, T_M = np.eye(3), np.eye(3)"),
    M("P1 (ii) estimateHomography", "u and v swapped", "np.column_stack([u_meas, v_meas])",
      "np.column_stack([v_meas, u_meas])"),
    M("P1 (ii) estimateHomography", "largest singular vector", "H_n = Vt[-1].reshape(3, 3)",
      "H_n = Vt[0].reshape(3, 3)"),
    M("P1 (ii) estimateHomography", "transposed", "H_n = Vt[-1].reshape(3, 3)", "H_n = Vt[-1].reshape(3, 3).T"),
    M("P1 (iii) getCameraIntrinsics", "largest singular vector", "b = Vt[-1] if Vt[-1][0] >= 0 else -Vt[-1]",
      "b = Vt[0] if Vt[0][0] >= 0 else -Vt[0]"),
    M("P1 (iii) getCameraIntrinsics", "gamma's sign", "gamma = -B12 * alpha ** 2 * beta / lam",
      "gamma = B12 * alpha ** 2 * beta / lam"),
    M("P1 (iii) getCameraIntrinsics", "v11 + v22", "v_ij(Hn, 0, 0) - v_ij(Hn, 1, 1)",
      "v_ij(Hn, 0, 0) + v_ij(Hn, 1, 1)"),
    M("P1 (iii) getCameraIntrinsics", "A transposed", "return np.linalg.solve(N, A_n)",
      "return np.linalg.solve(N, A_n).T"),
    M("P1 (iv) getExtrinsics", "lambda's sign not chosen", "        lam = -lam\n", "        pass\n"),
    M("P1 (iv) getExtrinsics", "R not projected onto SO(3)", "R = U @ Vt\n",
      "R = np.column_stack([r1, r2, np.cross(r1, r2)])\n"),
    M("P1 (iv) getExtrinsics", "t not scaled by lambda", "lam * Ainv_H[:, 2]", "Ainv_H[:, 2]"),
    M("P1 (iv) getExtrinsics", "R transposed", "return R, t", "return R.T, t"),
    M("P1 (v) transformWorld2NormImageUndist", "R not transposed", "P @ np.asarray(R).T", "P @ np.asarray(R)"),
    M("P1 (v) transformWorld2NormImageUndist", "t ignored", "+ np.asarray(t).ravel()", "+ 0"),
    M("P1 (v) transformWorld2NormImageUndist", "x and y swapped", "return Pc[:, 0] / Pc[:, 2], Pc[:, 1] / Pc[:, 2]",
      "return Pc[:, 1] / Pc[:, 2], Pc[:, 0] / Pc[:, 2]"),
    M("P1 (v) transformWorld2PixImageUndist", "x and y swapped", "A[0, 0] * x + A[0, 1] * y + A[0, 2], A[1, 1] * y",
      "A[0, 0] * y + A[0, 1] * x + A[0, 2], A[1, 1] * x"),
    M("P1 (v) transformWorld2PixImageUndist", "cy for cx", "A[0, 1] * y + A[0, 2]", "A[0, 1] * y + A[1, 2]"),
    M("P1 (v) transformWorld2PixImageUndist", "fx for fy", "A[1, 1] * y + A[1, 2]", "A[0, 0] * y + A[1, 2]"),
    M("P1 (vi) transformWorld2NormImageDist", "r for r squared", "r2 = x * x + y * y", "r2 = np.sqrt(x * x + y * y)"),
    M("P1 (vi) transformWorld2NormImageDist", "k2 times r^2", "dist_k[1] * r2 * r2", "dist_k[1] * r2"),
    M("P1 (vi) transformWorld2NormImageDist", "without the 1", "D = 1 + dist_k[0]", "D = dist_k[0]"),
    M("P1 (vi) transformWorld2NormImageDist", "distortion's sign", "D = 1 + dist_k[0]", "D = 1 - dist_k[0]"),
    M("P1 (vi) transformWorld2PixImageDist", "the undistorted points",
      "transformWorld2NormImageDist(X, Y, Z, R, t, dist_k)", "transformWorld2NormImageUndist(X, Y, Z, R, t)"),
    M("P1 (vi) transformWorld2PixImageDist", "x and y swapped", "A[0, 0] * x_br + A[0, 1] * y_br",
      "A[0, 0] * y_br + A[0, 1] * x_br"),
    M("P1 (vi) transformWorld2PixImageDist", "cx for cy", "A[1, 1] * y_br + A[1, 2]", "A[1, 1] * y_br + A[0, 2]"),
    M("P1 (vi) undistortImages", "panels swapped", "undistort_image(image, A, [0.0, 0.0], A_new), "
      "undistort_image(image, A, dist_k, A_new)", "undistort_image(image, A, dist_k, A_new), "
      "undistort_image(image, A, [0.0, 0.0], A_new)"),
    M("P1 (vi) undistortImages", "k's sign", "undistort_image(image, A, dist_k, A_new)",
      "undistort_image(image, A, [-k for k in dist_k], A_new)"),
    M("P1 (vi) undistortImages", "k1 and k2 swapped", "undistort_image(image, A, dist_k, A_new)",
      "undistort_image(image, A, dist_k[::-1], A_new)"),
    M("P1 (vii) writeCalibrationYaml", "projection [0 | A]", "np.hstack([A, np.zeros((3, 1))])",
      "np.hstack([np.zeros((3, 1)), A])"),
    M("P1 (vii) writeCalibrationYaml", "two distortion coefficients", "matrix([dist_k[0], dist_k[1], 0.0, 0.0, 0.0])",
      "matrix([dist_k[0], dist_k[1]])"),
    M("P1 (vii) writeCalibrationYaml", "width and height swapped", '"image_width": int(w), "image_height": int(h)',
      '"image_width": int(h), "image_height": int(w)'),
    M("P1 (vii) writeCalibrationYaml", "A transposed", '"camera_matrix": matrix(A)', '"camera_matrix": matrix(A.T)'),
    # -- P2 ---------------------------------------------------------------------------------------
    M("P2 (i) FitLine", "the direction, not the normal", "alpha = 0.5 * np.arctan2(num, den) + np.pi / 2",
      "alpha = 0.5 * np.arctan2(num, den)"),
    M("P2 (i) FitLine", "atan2 arguments swapped", "np.arctan2(num, den)", "np.arctan2(den, num)"),
    M("P2 (i) FitLine", "r not made positive", "    if r < 0:\n", "    if False:\n"),
    M("P2 (i) FitLine", "a sum not divided by n", "- 2.0 * X * Y / n", "- 2.0 * X * Y"),
    M("P2 (i) FitLine", "alpha not wrapped", "    if alpha > np.pi:\n", "    if False:\n"),
    M("P2 (i) FindSplit", "signed distance", "dist = np.abs(rho * np.cos(theta - alpha) - r)",
      "dist = rho * np.cos(theta - alpha) - r"),
    M("P2 (i) FindSplit", "off by one", "k = int(dist[m:n - m + 1].argmax()) + m",
      "k = int(dist[m:n - m + 1].argmax()) + m - 1"),
    M("P2 (i) FindSplit", "threshold ignored", "if dist[k] > threshold:", "if dist[k] > 0:"),
    M("P2 (i) FindSplit", "sin for cos", "np.cos(theta - alpha)", "np.sin(theta - alpha)"),
    M("P2 (i) SplitLinesRecursive", "indices of the piece, not of the scan", "np.array([[startIdx, endIdx]])",
      "np.array([[0, endIdx - startIdx]])"),
    M("P2 (i) SplitLinesRecursive", "no recursion on the second piece",
      "alpha2, r2, idx2 = SplitLinesRecursive(theta, rho, startIdx + k, endIdx, params)",
      "alpha2, r2, idx2 = np.array([alpha]), np.array([r]), np.array([[startIdx + k, endIdx]])"),
    M("P2 (i) SplitLinesRecursive", "fitted to the whole scan", "FitLine(theta[startIdx:endIdx], rho[startIdx:endIdx])",
      "FitLine(theta, rho)"),
    M("P2 (i) MergeColinearNeighbors", "never merges",
      "if FindSplit(theta[i:end], rho[i:end], a_union, r_union, params) < 0:",
      "if FindSplit(theta[i:end], rho[i:end], a_union, r_union, params) < -1:"),
    M("P2 (i) MergeColinearNeighbors", "always merges",
      "if FindSplit(theta[i:end], rho[i:end], a_union, r_union, params) < 0:", "if True:"),
    M("P2 (i) MergeColinearNeighbors", "keeps the first piece's line", "lines[-1] = [i, end, a_union, r_union]",
      "lines[-1] = [i, end, lines[-1][2], lines[-1][3]]"),
    M("P2 (ii) parameters", "the handout's parameters on every scan",
      'line_params({**HANDOUT_PARAMS, "MIN_POINTS_PER_SEGMENT": 3, "MAX_P2P_DIST": 0.4})',
      "line_params(HANDOUT_PARAMS)"),
    M("P2 (ii) parameters", "one dict short", ',\n         line_params({**HANDOUT_PARAMS, "MIN_POINTS_PER_SEGMENT": 3, '
      '"MAX_P2P_DIST": 0.4})]', "]"),
    M("P2 (ii) parameters", "a knob outside the handout's", '"MIN_POINTS_PER_SEGMENT": 3, "MAX_P2P_DIST": 0.4',
      '"MIN_POINTS_PER_SEGMENT": 3, "MAX_P2P_DIST": 0.4, "ADAPTIVE_LAMBDA": 0.5236'),
    # -- P3 ---------------------------------------------------------------------------------------
    M("P3 (iii) score", "x W + b", "return x @ self.W - self.b", "return x @ self.W + self.b"),
    M("P3 (iii) score", "flattened to (N,)", "return x @ self.W - self.b", "return (x @ self.W - self.b).reshape(-1)"),
    M("P3 (iii) score", "b - x W", "return x @ self.W - self.b", "return self.b - x @ self.W"),
    M("P3 (iii) loss", "a sum, not a mean", "min=0.0).mean()", "min=0.0).sum()"),
    M("P3 (iii) loss", "the norm, not its square", "lam * W.square().sum()", "lam * W.norm()"),
    M("P3 (iii) loss", "margin's sign", "1.0 - y * y_est", "1.0 + y * y_est"),
    M("P3 (iii) loss", "no clamp at zero", "torch.clamp(1.0 - y * y_est, min=0.0).mean()", "(1.0 - y * y_est).mean()"),
    M("P3 (iii) labels", "-1 at a score of exactly 0", "y_est >= 0", "y_est > 0"),
    M("P3 (iii) labels", "labels swapped", "1.0, -1.0)", "-1.0, 1.0)"),
    M("P3 (iii) labels", "sign (0 at 0)", "return torch.where(y_est >= 0, 1.0, -1.0)", "return torch.sign(y_est)"),
    M("P3 (iv) features", "the identity", "np.hstack([x1, x2, x1**2, x2**2, x1 * x2])", "np.hstack([x1, x2])"),
    M("P3 (iv) features", "no cross term", "x1**2, x2**2, x1 * x2]", "x1**2, x2**2]"),
    M("P3 (iv) features", "a sum for the product", "x1 * x2]", "x1 + x2]"),
    M("P3 (v) hog", "atan2 arguments swapped", "torch.atan2(g_row, g_col)", "torch.atan2(g_col, g_row)"),
    M("P3 (v) hog", "no interpolation", "f = position - k if interpolate", "f = 0 * position if interpolate"),
    M("P3 (v) hog", "channels averaged", "g_row, g_col = g_row.gather(-1, channel)[..., 0], g_col.gather(-1, channel)"
      "[..., 0]\n    magnitude = magnitude.gather(-1, channel)[..., 0]",
      "g_row, g_col = g_row.mean(-1), g_col.mean(-1)\n    magnitude = torch.sqrt(g_row**2 + g_col**2)"),
    M("P3 (v) hog", "cells cut by a wrong reshape", "votes.reshape(n, H // p, p, W // p, p, B).sum(dim=(2, 4))",
      "votes.reshape(n, H // p, W // p, p, p, B).sum(dim=(3, 4))"),
    M("P3 (v) hog", "squared magnitude", "magnitude = torch.sqrt(g_row**2 + g_col**2)  # (N, H, W, 3)",
      "magnitude = g_row**2 + g_col**2"),
    M("P3 (v) hog", "bins in degrees", "position = theta * B / math.pi",
      "position = torch.rad2deg(theta) * B / math.pi"),
    M("P3 (vi) get_hog_data", "negatives first", "np.concatenate([pos, neg]), variant",
      "np.concatenate([neg, pos]), variant"),
    M("P3 (vi) get_hog_data", "labels (N,)", ".astype(np.float32)[:, None]", ".astype(np.float32)"),
    M("P3 (vi) get_hog_data", "labels 1 / 0", "-np.ones(len(neg))", "np.zeros(len(neg))"),
    # -- P4 ---------------------------------------------------------------------------------------
    M("P4 (ii) final layer", "x W - b", "return x @ self.W + self.b", "return x @ self.W - self.b"),
    M("P4 (ii) final layer", "no bias", "return x @ self.W + self.b", "return x @ self.W"),
    M("P4 (ii) final layer", "probabilities, not logits", "return x @ self.W + self.b",
      "return torch.softmax(x @ self.W + self.b, dim=1)"),
    M("P4 (ii) train step", "gradient ascent", "p -= learning_rate * p.grad", "p += learning_rate * p.grad"),
    M("P4 (ii) train step", "accuracy after the step", "accuracy = (logits.argmax(dim=1) == y)",
      "accuracy = (layer(x).argmax(dim=1) == y)"),
    M("P4 (ii) train step", "gradients not zeroed", "    layer.zero_grad()\n", ""),
    M("P4 (ii) train step", "softmax before the cross-entropy", "cross_entropy(logits, y)",
      "cross_entropy(torch.softmax(logits, dim=1), y)"),
    M("P4 (iv) windows", "no half-cell padding", "pad_y, pad_x = int(np.ceil(ch / 2)), int(np.ceil(cw / 2))",
      "pad_y, pad_x = 0, 0"),
    M("P4 (iv) windows", "zero padding", "cv2.BORDER_REPLICATE", "cv2.BORDER_CONSTANT"),
    M("P4 (iv) windows", "column-major order", "for i in range(nH):\n        for j in range(nW):",
      "for j in range(nW):\n        for i in range(nH):"),
    M("P4 (iv) windows", "padding a whole cell", "pad_y, pad_x = int(np.ceil(ch / 2)), int(np.ceil(cw / 2))",
      "pad_y, pad_x = int(np.ceil(ch)), int(np.ceil(cw))"),
    M("P4 (iv) brute force", "arranged column-major", "return probs.reshape(nH, nW, -1)",
      "return probs.reshape(nW, nH, -1).transpose(1, 0, 2)"),
    M("P4 (iv) brute force", "one call per window",
      "list(windows[k:k + BATCH])) for k in range(0, len(windows), BATCH)",
      "list(windows[k:k + 1])) for k in range(len(windows))"),
    M("P4 (iv) brute force", "labels, not probabilities", "return probs.reshape(nH, nW, -1)",
      "return probs.reshape(nH, nW, -1).argmax(-1)"),
    M("P4 (vi) saliency", "no absolute value", "x.grad[0].abs().amax(dim=0)", "x.grad[0].amax(dim=0)"),
    M("P4 (vi) saliency", "channels averaged", "x.grad[0].abs().amax(dim=0)", "x.grad[0].abs().mean(dim=0)"),
    M("P4 (vi) saliency", "the softmax, not the score", "scores[c].backward()",
      "torch.softmax(scores, 0)[c].backward()"),
    M("P4 (vi) saliency", "the lowest class", "c = int(scores.argmax())", "c = int(scores.argmin())"),
    # -- P5 ---------------------------------------------------------------------------------------
    M("P5 (ii) controller subscription", "the navigation goal's topic", '"/cmd_pose", self.on_goal',
      '"/nav_pose", self.on_goal'),
    M("P5 (ii) controller subscription", "ROS 1 type name", '"geometry_msgs/msg/Pose2D"', '"geometry_msgs/Pose2D"'),
    M("P5 (ii) controller subscription", "a Pose, not a Pose2D", '"geometry_msgs/msg/Pose2D"',
      '"geometry_msgs/msg/Pose"'),
    M("P5 (iii) camera_info_callback", "ROS 1 field names", "np.asarray(msg.k, float)", "np.asarray(msg.K, float)"),
    M("P5 (iii) camera_info_callback", "K transposed", "float(K[0, 2]), float(K[1, 2])",
      "float(K[2, 0]), float(K[2, 1])"),
    M("P5 (iii) camera_info_callback", "fx and fy swapped", "float(K[0, 0]), float(K[1, 1])",
      "float(K[1, 1]), float(K[0, 0])"),
    M("P5 (iii) camera_info_callback", "P read as K", "np.asarray(msg.k, float).reshape(3, 3)",
      "np.asarray(msg.p, float)[:9].reshape(3, 3)"),
    M("P5 (iv) project_pixel_to_ray", "not normalised", "return ray / np.linalg.norm(ray)", "return ray"),
    M("P5 (iv) project_pixel_to_ray", "fx and fy swapped", "(u - self.cx) / self.fx, (v - self.cy) / self.fy",
      "(u - self.cx) / self.fy, (v - self.cy) / self.fx"),
    M("P5 (iv) project_pixel_to_ray", "u's sign", "(u - self.cx)", "(self.cx - u)"),
    M("P5 (iv) project_pixel_to_ray", "u and v swapped", "(u - self.cx) / self.fx, (v - self.cy) / self.fy",
      "(v - self.cy) / self.fy, (u - self.cx) / self.fx"),
    M("P5 (vi) stop sign close", "negative distances obeyed", "0.0 < distance < stop_min_dist",
      "distance < stop_min_dist"),
    M("P5 (vi) stop sign close", "at STOP_MIN_DIST too", "0.0 < distance < stop_min_dist",
      "0.0 < distance <= stop_min_dist"),
    M("P5 (vi) stop sign close", "absolute distance", "0.0 < distance < stop_min_dist",
      "0.0 < abs(distance) < stop_min_dist"),
    M("P5 (vi) stop sign close", "farther than, not closer", "0.0 < distance < stop_min_dist",
      "distance > stop_min_dist"),
    M("P5 (vi) transition table", "MANUAL never left", "        Transition(MAN, E.MANUAL_OFF, I),\n", ""),
    M("P5 (vi) transition table", "an extra row: a sign in STOP restarts it", "Transition(S, E.STOPPED, C),",
      "Transition(S, E.STOPPED, C), Transition(S, E.STOP_SIGN, S),"),
    M("P5 (vi) transition table", "MANUAL only from IDLE, POSE and NAV", "for m in (I, P, S, C, N)",
      "for m in (I, P, N)"),
    M("P5 (vi) transition table", "CROSS back to IDLE", "Transition(C, E.CROSSED, N)", "Transition(C, E.CROSSED, I)"),
    M("P5 (vi) transition table", "STOP straight back to NAV", "Transition(S, E.STOPPED, C)",
      "Transition(S, E.STOPPED, N)"),
    M("P5 (vi) transition table", "no new goal during POSE", " Transition(P, E.POSE_GOAL, P),\n", "\n"),
    M("P5 (vi) transition table", "MANUAL left to NAV", "Transition(MAN, E.MANUAL_OFF, I)",
      "Transition(MAN, E.MANUAL_OFF, N)"),
]


def file_of(part: str) -> str:
    return next(path for prefix, path in FILE_OF_PREFIX if part.startswith(prefix + " "))


def problem_of(part: str) -> str:
    return part.split(" ")[0]


def plant(text: str, part: str, old: str, new: str) -> str:
    """``text`` with ``old`` replaced by ``new`` in the solution region of ``part`` (exactly once)."""
    begin = text.index(f"### BEGIN SOLUTION [{part}]")
    end = text.index("### END SOLUTION", begin)
    region = text[begin:end]
    assert region.count(old) == 1, f"{part}: {old!r} occurs {region.count(old)} times in the region"
    return text[:begin] + region.replace(old, new) + text[end:]


def plant_notebook(text: str, part: str, old: str, new: str) -> str:
    nb = json.loads(text)
    cells = [c for c in nb["cells"] if c["cell_type"] == "code" and f"[{part}]" in "".join(c["source"])]
    assert len(cells) == 1, f"{part}: {len(cells)} code cells hold the region"
    cells[0]["source"] = plant("".join(cells[0]["source"]), part, old, new).splitlines(keepends=True)
    return json.dumps(nb, indent=1, ensure_ascii=False) + "\n"


def uses(part: str) -> set[str]:
    return USES.get(part, set())


def rounds(mutants: list[Mutant]) -> list[list[Mutant]]:
    """Mutants in submissions: one per part in each, no part with one that it uses or is used by."""
    out: list[list[Mutant]] = []
    for m in mutants:
        for group in out:
            parts = {g.part for g in group}
            if m.part not in parts and not uses(m.part) & parts and not any(m.part in uses(p) for p in parts):
                group.append(m)
                break
        else:
            out.append([m])
    return out


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    root = tmp_path_factory.mktemp("mutants")
    return root, build.build(REPO_ROOT, root / "hw2")


@pytest.fixture(scope="module")
def solved(handout):
    """The student files with every region put back (the solution as a student hands it in)."""
    root, built = handout
    build.reinsert_tree(built.out, built.regions, root / "solved")
    names = sorted({r.path for r in built.regions if r.kind != "hidden"})
    return root, {n: (root / "solved" / n).read_text(encoding="utf-8") for n in names}


def submission(root: Path, texts: dict[str, str], name: str, group: list[Mutant]) -> Path:
    folder = root / name
    files = dict(texts)
    for m in group:
        path = file_of(m.part)
        files[path] = (plant_notebook if path.endswith(".ipynb") else plant)(files[path], m.part, m.old, m.new)
    for rel, text in files.items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_text(text, encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def graded(solved, request):
    """[(group, {part: Result})]: every submission graded with --hidden on every problem, two at a time."""
    root, texts = solved
    groups = rounds(MUTANTS)
    paths = [submission(root, texts, f"round-{k:02d}", group) for k, group in enumerate(groups)]
    started = time.monotonic()
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda path: grade.grade_submission(path, timeout=PART_SECONDS), paths))
    seconds = time.monotonic() - started
    out = [(group, {r.part: r for r in result.parts}) for group, result in zip(groups, results, strict=True)]
    for path in paths:
        shutil.rmtree(path, ignore_errors=True)
    lines = [f"mutation score ({len(MUTANTS)} mutants in {len(paths)} submissions, graded in {seconds:.0f} s):"]
    for problem in grade.PROBLEMS:
        planted = [(m, parts) for group, parts in out for m in group if problem_of(m.part) == problem]
        lines.append(f"  {problem}: {sum(caught_by(m, parts) for m, parts in planted)} / {len(planted)} caught")
    capture = request.config.pluginmanager.getplugin("capturemanager")
    with capture.global_and_fixture_disabled():
        print("\n" + "\n".join(lines))
    return out


def caught_by(m: Mutant, parts: dict) -> bool:
    r = parts.get(m.part)
    return r is not None and r.status == "wrong" and bool(r.hint.strip())


def test_every_part_has_three_mutants(solved):
    _, texts = solved
    parts = {p for p in grade.code_parts(REPO_ROOT) if " (" in p}
    counts = {p: sum(m.part == p for m in MUTANTS) for p in parts}
    assert {p: n for p, n in counts.items() if n < 3} == {}
    for m in MUTANTS:   # each applies exactly once in its region
        path = file_of(m.part)
        (plant_notebook if path.endswith(".ipynb") else plant)(texts[path], m.part, m.old, m.new)


@pytest.mark.parametrize("problem", grade.PROBLEMS)
def test_every_mutant_is_wrong_with_a_hint(problem, graded):
    survivors, leaks = [], []
    for group, parts in graded:
        planted = {m.part for m in group}
        for m in group:
            if problem_of(m.part) == problem and not caught_by(m, parts):
                r = parts.get(m.part)
                survivors.append(f"{m.part} [{m.what}]: {r.status if r else 'absent'} {r.hint if r else ''}")
        for part, r in parts.items():
            if (problem_of(part) == problem and part not in planted and not uses(part) & planted
                    and r.status not in ("solved", "to mark")):
                leaks.append(f"{part} ({r.status}: {r.hint}) with {sorted(planted)} planted")
    assert not leaks, leaks
    assert not survivors, survivors


def region(text: str, part: str) -> str:
    begin = text.index(f"### BEGIN SOLUTION [{part}]")
    return text[begin:text.index("### END SOLUTION", begin)]


def test_a_written_part_over_a_stub_is_blocked(handout, solved, tmp_path):
    """P3 (vi) and P5 (ii) written, the parts their checks run (P3 (v), P0 (v)) still stubs: blocked by
    them, in the JSON and the table; the transition table written over the stub of its label-mate
    stop_sign_close is blocked by that part by name; the stubs themselves are "not yet"."""
    root, built = handout
    _, texts = solved
    written = ["P3 (vi) get_hog_data", "P5 (ii) controller subscription", "P5 (vi) transition table"]
    files = {name: (built.out / name).read_text(encoding="utf-8") for name in texts}   # the student's files
    for part in written:
        path = file_of(part)
        files[path] = files[path].replace(region(files[path], part), region(texts[path], part))
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8")
    result = grade.grade_submission(tmp_path, ["P3", "P5"], timeout=PART_SECONDS)
    parts = {r.part: r for r in result.parts}
    assert {p: (parts[p].status, parts[p].blocked_by) for p in written} == {
        "P3 (vi) get_hog_data": ("blocked", "P3 (v)"), "P5 (ii) controller subscription": ("blocked", "P0 (v)"),
        "P5 (vi) transition table": ("blocked", "P5 (vi) stop sign close")}
    assert parts["P3 (vi) get_hog_data"].hint == "blocked by P3 (v) (not written yet)"
    stubs = {p: r for p, r in parts.items() if p not in written and r.part in grade.code_parts(built.out)}
    assert {r.status for r in stubs.values()} == {"not yet"}
    assert parts["P3 (v) hog"].hint.startswith("P3 (v): ")
    rows = grade.table(result.parts).splitlines()
    assert any(row.split()[:6] == ["P3", "(vi)", "get_hog_data", "blocked", "blocked", "by"] for row in rows), rows
    assert result.as_json()["parts"][[r.part for r in result.parts].index("P3 (vi) get_hog_data")]["blocked_by"] == \
        "P3 (v)"
