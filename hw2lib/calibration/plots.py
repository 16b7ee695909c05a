"""Figures 1-4 of Problem 1 (camera calibration). Plotting only: the numbers come from the rest
of hw2lib.calibration, which never imports this module.

Images are drawn with the origin at the top-left and v growing downwards (OpenCV's pixel frame,
`imshow`'s default). The original course code flipped v (plotting with the origin at the bottom);
here nothing is flipped, so the plots look like the images.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from hw2lib.calibration.undistort import line_fit, undistort_points
from hw2lib.calibration.zhang import (
    genCornerCoordinates,
    transformWorld2PixImageDist,
    transformWorld2PixImageUndist,
)


def plot_corner_extraction(images, corners, n_cols: int, n_rows: int, titles=None, ncols: int = 3):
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
                       ncols: int = 3, arrow_scale: float = 40.0):
    """Figure 2: measured corners vs the model's projection without k (pinhole, eq. 1) and with k
    (eq. 11-12), one panel per board. The misfits are a pixel or less, invisible at image scale, so
    they are also drawn as arrows from measured to projected, `arrow_scale` times longer."""
    n = len(u_meas)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for i in range(n):
        ax = axes.ravel()[i]
        if images is not None:
            ax.imshow(images[i], cmap="gray", vmin=0, vmax=255, alpha=0.4)
        u0, v0 = transformWorld2PixImageUndist(X, Y, 0.0, R_list[i], t_list[i], A)
        ud, vd = transformWorld2PixImageDist(X, Y, 0.0, R_list[i], t_list[i], A, dist_k)
        um, vm = np.asarray(u_meas[i]), np.asarray(v_meas[i])
        ax.plot(um, vm, "o", mfc="none", mec="k", ms=4, label="measured")
        ax.plot(u0, v0, "x", color="tab:blue", ms=3, label="projected, no k")
        ax.plot(ud, vd, "+", color="tab:red", ms=5, label="projected, with k")
        for (pu, pv, colour) in ((u0, v0, "tab:blue"), (ud, vd, "tab:red")):
            ax.quiver(um, vm, arrow_scale * (pu - um), arrow_scale * (pv - vm), color=colour, angles="xy",
                      scale_units="xy", scale=1, width=0.004)
        err = np.sqrt(np.mean((ud - um) ** 2 + (vd - vm) ** 2))
        err0 = np.sqrt(np.mean((u0 - um) ** 2 + (v0 - vm) ** 2))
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
    fig.suptitle(f"Figure 2: measured vs projected corners (arrows: misfit x {arrow_scale:g})")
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

    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for i, (R, t) in enumerate(zip(R_list, t_list, strict=True)):
        P = outline @ np.asarray(R).T + np.ravel(t)
        ax.add_collection3d(Poly3DCollection([np.column_stack(to_plot(P[:4]))], facecolor=colours[i],
                                             edgecolor=colours[i], alpha=0.25))
        ax.plot(*to_plot(P), color=colours[i], lw=1.2)
        ax.plot(*to_plot(P[:1]), "o", color=colours[i], ms=3)
        if labels is not None:
            ax.text(*[c[0] for c in to_plot(P[2:3])], str(labels[i]), fontsize=7)
        if true_poses is not None:
            Rt, tt = true_poses[i]
            Pt = outline @ np.asarray(Rt).T + np.ravel(tt)
            ax.plot(*to_plot(Pt), "--", color="k", lw=0.7)
    # the camera: a small frustum
    s = 0.05
    tips = np.array([[-s, -0.75 * s, s], [s, -0.75 * s, s], [s, 0.75 * s, s], [-s, 0.75 * s, s]])
    for tip in tips:
        ax.plot(*to_plot(np.array([[0, 0, 0], tip])), color="tab:red", lw=1)
    ax.plot(*to_plot(np.vstack([tips, tips[:1]])), color="tab:red", lw=1)
    ax.set_xlabel("x [m] (right)")
    ax.set_ylabel("z [m] (forward)")
    ax.set_zlabel("-y [m] (up)")
    ax.set_title("Figure 3: board locations relative to the camera" +
                 (" (dashed: ground truth)" if true_poses is not None else ""))
    ax.set_box_aspect((1, 1.3, 0.8))
    ax.view_init(elev=18, azim=-62)
    return ax.figure


def outer_corner_lines(corners, n_cols: int, n_rows: int):
    """The corner rows and columns on the border of the grid (first / last row, first / last column),
    each an (n, 2) array of pixels: the lines Figure 4 fits."""
    g = np.asarray(corners, float).reshape(n_rows, n_cols, 2)
    return [g[0], g[-1], g[:, 0], g[:, -1]]


def plot_undistortion_triples(triples, titles=None, corners=None, A=None, dist_k=None, n_cols: int = 7,
                            n_rows: int = 9, A_new=None, exaggerate: float = 20.0):
    """Figure 4: per image, original / undistorted with A only (k = 0) / undistorted with A and k.

    With `corners` (per image, the corners detected in the original, (n_rows * n_cols, 2)) and the
    calibration A, dist_k: in each panel the outer corner rows and columns are moved to where that
    panel puts them (`undistort_points`, k = 0 for the middle panel), a straight line is fitted through
    each (orange), and the corners are drawn off their line `exaggerate` times further than they are
    (cyan). In the original the rows bow (lens distortion); undistorted with A and k they lie on their
    lines up to the corner noise. Each title gives the largest distance of a corner from its line.
    """
    n = len(triples)
    fig, axes = plt.subplots(n, 3, figsize=(12, 3.9 * n), squeeze=False)
    heads = ["original", "undistorted, A only (k = 0)", "undistorted, A and k"]
    for i, triple in enumerate(triples):
        panel_corners = [None] * 3
        if corners is not None:
            c = np.asarray(corners[i], float)
            panel_corners = [c, undistort_points(c, A, [0.0, 0.0], A_new), undistort_points(c, A, dist_k, A_new)]
        for j, image in enumerate(triple):
            ax = axes[i, j]
            ax.imshow(image, cmap="gray", vmin=0, vmax=255)
            h, w = np.asarray(image).shape[:2]
            head = heads[j]
            if panel_corners[j] is not None:
                worst = 0.0
                for line in outer_corner_lines(panel_corners[j], n_cols, n_rows):
                    centre, d, off = line_fit(line)
                    s = (line - centre) @ d
                    ends = centre + np.outer([s.min() - 10, s.max() + 10], d)
                    ax.plot(ends[:, 0], ends[:, 1], "-", color="tab:orange", lw=0.9)
                    normal = np.array([-d[1], d[0]])
                    bent = centre + np.outer(s, d) + exaggerate * np.outer(off, normal)
                    ax.plot(bent[:, 0], bent[:, 1], ".-", color="tab:cyan", lw=0.7, ms=2.5)
                    worst = max(worst, float(np.abs(off).max()))
                head += f"\ncorners off the fitted lines: max {worst:.2f} px"
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)
            name = f"{titles[i]}: " if titles else ""
            ax.set_title(name + head, fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    title = "Figure 4: undistortion"
    if corners is not None:
        title += (f" (orange: straight lines fitted to the outer corner rows and columns; cyan: the corners, "
                  f"their distance from the line x {exaggerate:g})")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_per_image_rms(per_image_rms, names, outliers=(), ax=None):
    """Bar chart of the refined reprojection RMS per view; flagged outliers in red."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 2.6))
    bad = {o["index"] for o in outliers}
    colours = ["tab:red" if i in bad else "tab:blue" for i in range(len(per_image_rms))]
    ax.bar(range(len(per_image_rms)), per_image_rms, color=colours)
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=60, fontsize=7)
    ax.set_ylabel("RMS [px]")
    ax.set_title("reprojection RMS per view (red: flagged outlier, left out)")
    ax.figure.tight_layout()
    return ax.figure
