"""Figures of Problem 5: the FSM's state diagram (drawn from its transition table), the mode timeline,
stops shaded on time axes, camera frames with the detection box. Only notebooks import this module."""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patches

from hw2lib.robot.supervisor import Mode

MODE_COLOURS = {Mode.IDLE: "tab:gray", Mode.POSE: "tab:purple", Mode.STOP: "tab:red", Mode.CROSS: "tab:orange",
                Mode.NAV: "tab:blue", Mode.MANUAL: "tab:green"}
# Positions of the modes on the diagram: the course's loop NAV -> STOP -> CROSS -> NAV in the middle.
MODE_XY = {Mode.IDLE: (0.0, 0.0), Mode.NAV: (3.0, 0.0), Mode.STOP: (5.6, 1.6), Mode.CROSS: (5.6, -1.6),
           Mode.POSE: (1.5, 2.6), Mode.MANUAL: (2.2, -3.2)}


def draw_state_diagram(ax, table, radius: float = 0.42) -> int:
    """Draw every transition of `table` (rows source, event, target) as an arrow labelled by its event.

    Self-transitions (a new goal while in NAV, say) are listed under their mode. Returns the number of
    rows drawn, arrows and self-transitions together, so a caller can check that nothing was left out.
    """
    for mode, (x, y) in MODE_XY.items():
        ax.add_patch(patches.Circle((x, y), radius, fc=MODE_COLOURS[mode], ec="k", alpha=0.85, zorder=2))
        ax.text(x, y, mode.name, ha="center", va="center", color="white", weight="bold", zorder=3,
                fontsize=10 if len(mode.name) <= 5 else 8)  # MANUAL fits inside its circle
    pairs: dict = {}
    for source, event, target in table:
        pairs.setdefault((source, target), []).append(event)
    drawn = 0
    for (source, target), events in pairs.items():
        label = "\n".join(e.value for e in events)
        if source is target:
            x, y = MODE_XY[source]
            ax.text(x, y - radius - 0.08, "self: " + label, ha="center", va="top", fontsize=7.5, color="0.2",
                    zorder=4, bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.85})
        else:
            _arrow(ax, MODE_XY[source], MODE_XY[target], label, radius, bend=0.3 if (target, source) in pairs else 0.0)
        drawn += len(events)
    ax.set_xlim(-0.8, 6.4)
    ax.set_ylim(-3.9, 3.3)
    ax.set_aspect("equal")
    ax.axis("off")
    return drawn


def _arrow(ax, a, b, label, radius, bend):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = (b - a) / np.linalg.norm(b - a)
    start, end = a + d * radius, b - d * radius
    ax.add_patch(patches.FancyArrowPatch(start, end, connectionstyle=f"arc3,rad={bend}", arrowstyle="-|>",
                                         mutation_scale=14, lw=1.3, color="k", zorder=1))
    normal = np.array([d[1], -d[0]])  # the side arc3 bends towards
    mid = start + 0.42 * (end - start) + normal * bend * np.linalg.norm(end - start) * 0.5
    ax.text(*mid, label, ha="center", va="center", fontsize=7, zorder=4,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85})


def plot_mode_timeline(ax, log, t_end: float):
    """The supervisor's modes against time: one coloured bar per stretch in a mode."""
    rows = {m: i for i, m in enumerate(Mode)}
    for k, (t, mode) in enumerate(log):
        t_next = log[k + 1][0] if k + 1 < len(log) else t_end
        if t_next > t:
            ax.barh(rows[mode], t_next - t, left=t, color=MODE_COLOURS[mode], height=0.6)
    ax.set_yticks(list(rows.values()), [m.name for m in rows])
    ax.set_xlim(0, t_end)
    ax.set_xlabel("sim time (s)")
    ax.grid(axis="x", alpha=0.3)


def shade_stops(axes, stops, label: str = "STOP"):
    """Shade each stop (dicts with t_start, t_end) on every axis in `axes`."""
    for ax in np.atleast_1d(axes):
        for k, stop in enumerate(stops):
            if stop["t_end"] is not None:
                ax.axvspan(stop["t_start"], stop["t_end"], color="tab:red", alpha=0.15,
                           label=label if k == 0 else None)


def draw_detection(ax, frame, corners, title: str = ""):
    """A camera frame with a DetectedObject's box (corners [ymin, xmin, ymax, xmax], pixel centres)."""
    ax.imshow(frame)
    if corners is not None:
        ymin, xmin, ymax, xmax = corners
        ax.add_patch(patches.Rectangle((xmin - 0.5, ymin - 0.5), xmax - xmin + 1, ymax - ymin + 1, fill=False,
                                       ec="yellow", lw=2))
    ax.set_title(title, fontsize=9)
    ax.axis("off")


def boxed_frames(frames, frame_times, detections, width: int = 2) -> list[np.ndarray]:
    """Copies of the frames with the detection box of each frame's time burnt in (yellow), for a video."""
    boxes = {round(t, 6): d.corners for t, d, _ in detections}
    out = []
    for frame, t in zip(frames, frame_times, strict=True):
        frame = frame.copy()
        corners = boxes.get(round(t, 6))
        if corners is not None:
            h, w = frame.shape[:2]
            ymin, xmin, ymax, xmax = (int(round(c)) for c in corners)
            ys, xs = slice(max(ymin, 0), min(ymax + 1, h)), slice(max(xmin, 0), min(xmax + 1, w))
            frame[ys, max(xmin, 0):max(xmin, 0) + width] = frame[ys, max(xmax + 1 - width, 0):xmax + 1] = (255, 230, 0)
            frame[max(ymin, 0):max(ymin, 0) + width, xs] = frame[max(ymax + 1 - width, 0):ymax + 1, xs] = (255, 230, 0)
        out.append(frame)
    return out


def show_moments(frames, frame_times, detections, moments: dict):
    """One panel per named moment (name -> time): the frame at that time and the detection box, if any."""
    times = np.asarray(frame_times)
    found = {round(t, 6): (d, dist) for t, d, dist in detections}
    fig, axes = plt.subplots(1, len(moments), figsize=(3.3 * len(moments), 3.5))
    for ax, (name, t) in zip(np.atleast_1d(axes), moments.items(), strict=True):
        i = int(np.argmin(np.abs(times - t)))
        det = found.get(round(times[i], 6))
        caption = f"{name}\nt = {times[i]:.1f} s"
        if det is not None:
            caption += f", distance {det[1]:.2f} m"
        draw_detection(ax, frames[i], det[0].corners if det else None, caption)
    fig.tight_layout()
    return fig
