"""Figures 1-4 of Problem 1 (camera calibration). Plotting only: the numbers come from
hw2lib.calibration, which never imports this module.

Images are drawn with the origin at the top-left and v growing downwards (OpenCV's pixel frame,
`imshow`'s default). The original course code flipped v (plotting with the origin at the bottom);
here nothing is flipped, so the plots look like the images.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from hw2lib.calibration import (
    genCornerCoordinates,
    transformWorld2PixImageDist,
    transformWorld2PixImageUndist,
)


def plotCornerExtraction(images, corners, n_cols: int, n_rows: int, titles=None, ncols: int = 3):
    """Figure 1: detected corners on the images; corner 0 ringed, the first row (X) in red."""
    n = len(images)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.3 * nrows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for i, (ax, image, c) in enumerate(zip(axes.ravel(), images, corners, strict=False)):
        ax.imshow(image, cmap="gray", vmin=0, vmax=255)
        grid = c.reshape(n_rows, n_cols, 2)
        ax.plot(grid[..., 0].T, grid[..., 1].T, "-", color="tab:cyan", lw=0.6)
        ax.plot(c[:, 0], c[:, 1], ".", color="tab:cyan", ms=3)
        ax.plot(grid[0, :, 0], grid[0, :, 1], "-", color="tab:red", lw=1.5, label="first row (+X)")
        ax.plot(grid[:, 0, 0], grid[:, 0, 1], "-", color="tab:green", lw=1.5, label="first column (+Y)")
        ax.plot(*c[0], "o", mfc="none", mec="yellow", ms=9, mew=1.5, label="corner 0 (world origin)")
        ax.set_title(titles[i] if titles else f"view {i}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    axes.ravel()[0].legend(loc="lower left", fontsize=7, framealpha=0.8)
    fig.suptitle("Figure 1: extracted corners (u right, v down)")
    fig.tight_layout()
    return fig


def plotBoardPixImages(u_meas, v_meas, X, Y, R_list, t_list, A, dist_k, images=None, titles=None,
                       ncols: int = 3):
    """Figure 2: measured corners vs the model's projection without k (pinhole, eq. 1) and with k
    (eq. 11-12), one panel per board."""
    n = len(u_meas)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.3 * nrows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for i in range(n):
        ax = axes.ravel()[i]
        if images is not None:
            ax.imshow(images[i], cmap="gray", vmin=0, vmax=255, alpha=0.5)
        u0, v0 = transformWorld2PixImageUndist(X, Y, 0.0, R_list[i], t_list[i], A)
        ud, vd = transformWorld2PixImageDist(X, Y, 0.0, R_list[i], t_list[i], A, dist_k)
        ax.plot(u_meas[i], v_meas[i], "o", mfc="none", mec="k", ms=5, label="measured")
        ax.plot(u0, v0, "x", color="tab:blue", ms=4, label="projected, no k")
        ax.plot(ud, vd, "+", color="tab:red", ms=6, label="projected, with k")
        err = np.sqrt(np.mean((ud - u_meas[i]) ** 2 + (vd - v_meas[i]) ** 2))
        err0 = np.sqrt(np.mean((u0 - u_meas[i]) ** 2 + (v0 - v_meas[i]) ** 2))
        name = titles[i] if titles else f"view {i}"
        ax.set_title(f"{name}: RMS {err0:.2f} px no k, {err:.2f} px with k", fontsize=8)
        if images is not None:
            h, w = np.asarray(images[i]).shape[:2]
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)
        else:
            ax.invert_yaxis()
        ax.set_aspect("equal")
    axes.ravel()[0].legend(loc="lower left", fontsize=7, framealpha=0.8)
    fig.suptitle("Figure 2: measured vs projected corners")
    fig.tight_layout()
    return fig


def plotBoardLocations(R_list, t_list, n_cols: int, n_rows: int, square: float, labels=None,
                       true_poses=None, ax=None):
    """Figure 3: every board in the camera frame (x right, y down, z forward), camera at the origin.

    `true_poses`, a list of (R, t), draws the ground-truth boards as dashed outlines.
    """
    X, Y = genCornerCoordinates(n_cols, n_rows, square)
    outline = np.array([[X.min(), Y.min(), 0], [X.max(), Y.min(), 0], [X.max(), Y.max(), 0],
                        [X.min(), Y.max(), 0], [X.min(), Y.min(), 0]])
    if ax is None:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
    colours = plt.cm.viridis(np.linspace(0, 1, len(R_list)))

    def to_plot(P):  # camera (x, y, z) -> plot axes (x, z, -y) so that "up" is up
        return P[:, 0], P[:, 2], -P[:, 1]

    for i, (R, t) in enumerate(zip(R_list, t_list, strict=True)):
        P = outline @ np.asarray(R).T + np.ravel(t)
        ax.plot(*to_plot(P), color=colours[i], lw=1.5)
        ax.plot(*to_plot(P[:1]), "o", color=colours[i], ms=3)
        if labels is not None:
            ax.text(*[c[0] for c in to_plot(P[2:3])], str(labels[i]), fontsize=7)
        if true_poses is not None:
            Rt, tt = true_poses[i]
            Pt = outline @ np.asarray(Rt).T + np.ravel(tt)
            ax.plot(*to_plot(Pt), "--", color="k", lw=0.7)
    # the camera: a small frustum
    s = 0.04
    tips = np.array([[-s, -0.75 * s, s], [s, -0.75 * s, s], [s, 0.75 * s, s], [-s, 0.75 * s, s]])
    for tip in tips:
        ax.plot(*to_plot(np.array([[0, 0, 0], tip])), color="tab:red", lw=1)
    ax.plot(*to_plot(np.vstack([tips, tips[:1]])), color="tab:red", lw=1)
    ax.set_xlabel("x [m] (right)")
    ax.set_ylabel("z [m] (forward)")
    ax.set_zlabel("-y [m] (up)")
    ax.set_title("Figure 3: board locations relative to the camera" +
                 (" (dashed: ground truth)" if true_poses is not None else ""))
    try:
        ax.set_box_aspect((1, 1, 0.8))
    except AttributeError:  # pragma: no cover - older matplotlib
        pass
    return ax.figure


def plotUndistortionTriples(triples, titles=None):
    """Figure 4: per image, original / undistorted with A only / undistorted with A and k."""
    n = len(triples)
    fig, axes = plt.subplots(n, 3, figsize=(12, 3.2 * n), squeeze=False)
    heads = ["original", "undistorted, A only (k = 0)", "undistorted, A and k"]
    for i, triple in enumerate(triples):
        for j, image in enumerate(triple):
            ax = axes[i, j]
            ax.imshow(image, cmap="gray", vmin=0, vmax=255)
            h, w = np.asarray(image).shape[:2]
            for frac in (0.1, 0.5, 0.9):  # straight guide lines: straight edges should follow them
                ax.axhline(frac * (h - 1), color="tab:orange", lw=0.5)
                ax.axvline(frac * (w - 1), color="tab:orange", lw=0.5)
            name = f"{titles[i]}: " if titles else ""
            ax.set_title(name + heads[j], fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle("Figure 4: undistortion")
    fig.tight_layout()
    return fig
