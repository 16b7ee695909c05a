"""Figures 1-4 of Problem 1 (camera calibration). Plotting only: the numbers come from the rest
of hw2lib.calibration, which never imports this module.

Images are drawn with the origin at the top-left and v growing downwards (OpenCV's pixel frame,
`imshow`'s default). The original course code flipped v (plotting with the origin at the bottom);
here nothing is flipped, so the plots look like the images.
"""

from __future__ import annotations

from dataclasses import dataclass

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


def _residual_panel(ax, um, vm, pu, pv, image, arrow_scale, colour, label):
    """One panel of Figure 2: measured corners (rings) and the misfit arrows measured -> projected."""
    if image is not None:
        ax.imshow(image, cmap="gray", vmin=0, vmax=255, alpha=0.35)
        h, w = np.asarray(image).shape[:2]
    pad = 25
    ax.plot(um, vm, "o", mfc="none", mec="k", ms=4, mew=0.8, label="measured corner")
    ax.quiver(um, vm, arrow_scale * (pu - um), arrow_scale * (pv - vm), color=colour, angles="xy",
              scale_units="xy", scale=1, width=0.008, headwidth=3, headlength=4, label="misfit, magnified")
    ax.set_xlim(max(um.min() - pad, -0.5), min(um.max() + pad, w - 0.5) if image is not None else um.max() + pad)
    ax.set_ylim(min(vm.max() + pad, h - 0.5) if image is not None else vm.max() + pad, max(vm.min() - pad, -0.5))
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]", fontsize=9)
    ax.set_ylabel("v [px]", fontsize=9)
    ax.tick_params(labelsize=8)
    rms = float(np.sqrt(np.mean((pu - um) ** 2 + (pv - vm) ** 2)))
    ax.text(0.02, 0.98, f"{label}\nRMS {rms:.2f} px, max {np.hypot(pu - um, pv - vm).max():.2f} px"
            f"\narrows x {arrow_scale:.0f}",
            transform=ax.transAxes, va="top", ha="left", fontsize=10, color=colour,
            bbox=dict(facecolor="white", alpha=0.85, edgecolor=colour))
    return rms


@dataclass(frozen=True)
class BoardFigureOptions:
    """What Figure 2 draws beside the handout's arguments: each row's photo and title, a second fit
    `given` = (A, k, R_list, t_list) (k held at the handout's value), and the arrows' magnification
    (None: per column, so that its longest arrow is 80% of the corner spacing)."""

    images: list | None = None
    titles: list | None = None
    given: tuple | None = None
    arrow_scale: float | None = None


def plotBoardPixImages(u_meas, v_meas, X, Y, R_list, t_list, A, dist_k, **options):
    """Figure 2: measured corners against the model's projection, one row per board: without k (the
    pinhole, eq. 1), with the estimated k (eq. 11-12) and, with `given` = (A, k, R_list, t_list) of a
    fit holding k at the handout's value, with that k (part (vi)). The misfits are a pixel or less,
    so they are drawn as arrows from measured to projected, magnified. `options` are the fields of
    `BoardFigureOptions` (images, titles, given, arrow_scale); an unknown name is a TypeError."""
    opts = BoardFigureOptions(**options)
    images, titles, given, arrow_scale = opts.images, opts.titles, opts.given, opts.arrow_scale
    n = len(u_meas)
    cases = [("no k (pinhole)", "tab:blue"), (f"estimated k = [{dist_k[0]:.3f}, {dist_k[1]:.3f}]", "tab:red")]
    if given is not None:
        cases.append((f"handout's k = [{given[1][0]:.2f}, {given[1][1]:.2f}]", "tab:purple"))
    proj = []
    for i in range(n):
        row = [transformWorld2PixImageUndist(X, Y, 0.0, R_list[i], t_list[i], A),
               transformWorld2PixImageDist(X, Y, 0.0, R_list[i], t_list[i], A, dist_k)]
        if given is not None:
            Ag, kg, Rg, tg = given
            row.append(transformWorld2PixImageDist(X, Y, 0.0, Rg[i], tg[i], Ag, kg))
        proj.append(row)
    spacing = min(np.median(np.hypot(np.diff(np.asarray(u)), np.diff(np.asarray(v))))
                  for u, v in zip(u_meas, v_meas, strict=True))
    scales = []
    for j in range(len(cases)):  # per column: the longest arrow 80% of the corner spacing
        worst = max(np.hypot(row[j][0] - np.asarray(u), row[j][1] - np.asarray(v)).max()
                    for row, u, v in zip(proj, u_meas, v_meas, strict=True))
        scales.append(arrow_scale or max(1.0, float(np.floor(0.8 * spacing / max(worst, 1e-9)))))
    fig, axes = plt.subplots(n, len(cases), figsize=(5.6 * len(cases), 4.6 * n), squeeze=False)
    for i in range(n):
        um, vm = np.asarray(u_meas[i]), np.asarray(v_meas[i])
        for j, ((label, colour), (pu, pv)) in enumerate(zip(cases, proj[i], strict=True)):
            _residual_panel(axes[i, j], um, vm, pu, pv, None if images is None else images[i], scales[j],
                            colour, label)
        axes[i, 0].set_title(titles[i] if titles else f"view {i}", fontsize=11, loc="left", fontweight="bold")
    axes[0, -1].legend(loc="lower right", fontsize=8, framealpha=0.9)
    fig.suptitle("Figure 2: measured corners and their misfit to the projection (arrows: measured -> projected,\n"
                 "magnified as each panel says, the same down a column)", fontsize=12)
    fig.tight_layout()
    return fig


def _pose_errors(R, t, R_true, t_true):
    """(translation error in mm, rotation error in degrees) of a board pose."""
    cos = np.clip((np.trace(np.asarray(R).T @ np.asarray(R_true)) - 1) / 2, -1, 1)
    return 1e3 * float(np.linalg.norm(np.ravel(t) - np.ravel(t_true))), float(np.degrees(np.arccos(cos)))


def _board_locations_legend(fig, with_truth: bool, hfov) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    camera_label = "camera" + (", field of view dotted" if hfov else "")
    handles = [Patch(facecolor="tab:blue", alpha=0.5, edgecolor="tab:blue", label="estimated board (seen from above)"),
               Line2D([], [], color="tab:orange", lw=2.5, label="its first row of corners (+X)"),
               Line2D([], [], marker="^", ls="none", color="tab:red", label=camera_label)]
    if with_truth:
        handles.insert(1, Line2D([], [], ls="--", color="k", label="ground truth"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)


def _camera_in_plan(ax, hfov, z_far) -> None:
    """The camera at the origin of a plan view, with its horizontal field of view dotted."""
    ax.plot(0, 0, "^", color="tab:red", ms=7)
    if hfov is not None:
        ax.plot([-z_far * np.tan(hfov / 2), 0, z_far * np.tan(hfov / 2)], [z_far, 0, z_far], ":", color="tab:red",
                lw=0.8)


PANEL_WIDTH = 1.55  # in: Figure 3's small multiples, 7 to a row, fit a 11 in page


def plotBoardLocations(R_list, t_list, n_cols: int, n_rows: int, square: float, labels=None,
                       true_poses=None, ncols: int = 7, hfov: float | None = None):
    """Figure 3: where the calibration puts every board relative to the camera, as small multiples:
    one panel per board, seen from above (x right, z forward, camera at the origin), the estimated
    board filled, the ground truth (`true_poses`, a list of (R, t)) dashed, the board's first row
    (+X) marked, and the pose error in each title. A first panel shows every board at once, each
    by its number at its centre. `hfov` (rad) draws the camera's field of view."""
    X, Y = genCornerCoordinates(n_cols, n_rows, square)
    outline = np.array([[X.min(), Y.min(), 0], [X.max(), Y.min(), 0], [X.max(), Y.max(), 0],
                        [X.min(), Y.max(), 0], [X.min(), Y.min(), 0]])
    n = len(R_list)
    labels = list(labels) if labels is not None else list(range(1, n + 1))
    boards = [outline @ np.asarray(R).T + np.ravel(t) for R, t in zip(R_list, t_list, strict=True)]
    truths = [outline @ np.asarray(R).T + np.ravel(t) for R, t in true_poses] if true_poses is not None else None
    allp = np.vstack(boards + (truths or []))
    xlim = (min(allp[:, 0].min(), 0) - 0.03, allp[:, 0].max() + 0.03)
    zlim = (0, allp[:, 2].max() + 0.03)
    nrows = int(np.ceil((n + 1) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(PANEL_WIDTH * ncols, 1.9 * nrows + 0.7), squeeze=False,
                             sharex=True, sharey=True)
    for ax in axes.ravel()[n + 1:]:
        ax.axis("off")

    ax0 = axes.ravel()[0]
    _camera_in_plan(ax0, hfov, zlim[1])
    for P in boards:
        ax0.fill(P[:4, 0], P[:4, 2], color="tab:blue", alpha=0.12, lw=0)
        ax0.plot(P[:, 0], P[:, 2], "-", color="tab:blue", lw=0.6)
    ax0.set_title(f"all {n} boards", fontsize=7.5)
    for i, (P, lab) in enumerate(zip(boards, labels, strict=True)):
        ax = axes.ravel()[i + 1]
        _camera_in_plan(ax, hfov, zlim[1])
        ax.fill(P[:4, 0], P[:4, 2], color="tab:blue", alpha=0.35, lw=0)
        ax.plot(P[:, 0], P[:, 2], "-", color="tab:blue", lw=1.5)
        ax.plot(P[:2, 0], P[:2, 2], "-", color="tab:orange", lw=2.5)  # the first row, +X
        title = f"board {lab}"
        if truths is not None:
            ax.plot(truths[i][:, 0], truths[i][:, 2], "--", color="k", lw=1.0)
            dt, dR = _pose_errors(R_list[i], t_list[i], *true_poses[i])
            title += f": {dt:.1f} mm, {dR:.2f}°"
        ax.set_title(title, fontsize=7.5)
    for ax in axes.ravel()[: n + 1]:
        ax.set_xlim(*xlim)
        ax.set_ylim(*zlim)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    for i, ax in enumerate(axes.ravel()[: n + 1]):
        if i + ncols > n:  # nothing below it: label its x axis
            ax.xaxis.set_tick_params(labelbottom=True)
            ax.set_xlabel("x [m] (right)", fontsize=7)
    for ax in axes[:, 0]:
        ax.set_ylabel("z [m] (forward)", fontsize=7)
    _board_locations_legend(fig, truths is not None, hfov)
    fig.suptitle("Figure 3: board locations relative to the camera, seen from above"
                 + ("\nin each title the board's position and rotation error against the ground truth"
                    if truths is not None else ""), fontsize=9)
    fig.tight_layout(rect=(0, 0.05, 1, 0.95), pad=0.4, w_pad=0.2, h_pad=0.4)
    return fig


def outer_corner_lines(corners, n_cols: int, n_rows: int):
    """The corner rows and columns on the border of the grid (first / last row, first / last column),
    each an (n, 2) array of pixels: the lines Figure 4 fits."""
    g = np.asarray(corners, float).reshape(n_rows, n_cols, 2)
    return [g[0], g[-1], g[:, 0], g[:, -1]]


def plot_undistortion_triples(triples, titles=None, corners=None, A=None, dist_k=None, n_cols: int = 7,
                              n_rows: int = 9, A_new=None, exaggerate: float = 20.0,
                              figure_title: str = "Figure 4: undistortion"):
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
    title = figure_title
    if corners is not None:
        title += (f" (orange: straight lines fitted to the outer corner rows and columns; cyan: the corners, "
                  f"their distance from the line x {exaggerate:g})")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_per_image_rms(per_image_rms, names, outliers=(), ax=None, title=None, n_worst: int = 0):
    """Bar chart of the refined reprojection RMS per view, with the median as a dashed line; flagged
    outliers (left out) in red, and the `n_worst` largest of the views used in orange with their
    names and RMS written on top."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 2.8))
    rms = np.asarray(per_image_rms, float)
    bad = {o["index"] for o in outliers}
    used = [i for i in range(len(rms)) if i not in bad]
    worst = sorted(used, key=lambda i: -rms[i])[:n_worst]
    colours = ["tab:red" if i in bad else "tab:orange" if i in worst else "tab:blue" for i in range(len(rms))]
    ax.bar(range(len(rms)), rms, color=colours)
    median = float(np.median(rms[used]))
    ax.axhline(median, ls="--", color="k", lw=1, label=f"median {median:.2f} px")
    for i in worst:
        ax.annotate(f"{names[i]}\n{rms[i]:.2f} px", (i, rms[i]), xytext=(0, 3), textcoords="offset points",
                    ha="center", va="bottom", fontsize=8, color="tab:orange")
    if worst:  # room for the names above the bars
        ax.set_ylim(0, rms.max() * 1.3)
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=60, fontsize=7)
    ax.set_ylabel("RMS [px]")
    from matplotlib.patches import Patch

    handles = [ax.get_legend_handles_labels()[0][0], Patch(color="tab:blue", label="view used")]
    if worst:
        handles.append(Patch(color="tab:orange", label=f"the {len(worst)} worst views used"))
    if bad:
        handles.append(Patch(color="tab:red", label="flagged outlier, left out"))
    ax.legend(handles=handles, fontsize=8, loc="upper left", ncol=len(handles))
    ax.set_title(title or "reprojection RMS per view")
    ax.figure.tight_layout()
    return ax.figure
