"""Matplotlib views of the simulated world: map, robot marker, trajectories, velocity profiles, and a
clickable "2D Nav Goal" tool. Only notebooks and the CLI import this module."""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patches

from hw2lib.sim.topview import footprints

ROBOT_RADIUS = 0.105  # m, the burger's footprint circle


def draw_world(ax, sim, title: str | None = None, goal=None):
    """The top view of `sim`'s world: every footprint, the axes in metres, equal aspect."""
    for item in footprints(sim.model, sim.data):
        colour = np.clip(item["rgba"][:3], 0, 1)
        alpha = 0.35 if item["group"] else 0.9
        labelled = "label" in item
        edge, lw = (colour, 2.5) if labelled else ("k", 0.5)  # a thin board stays visible with a thick edge
        if item["kind"] == "polygon":
            ax.add_patch(patches.Polygon(item["xy"], closed=True, fc=colour, ec=edge, lw=lw, alpha=alpha))
            centre = item["xy"].mean(axis=0)
        else:
            ax.add_patch(patches.Circle(item["centre"], item["radius"], fc=colour, ec=edge, lw=lw, alpha=alpha))
            centre = item["centre"]
        if labelled:
            ax.annotate(item["label"], centre, xytext=(6, 4), textcoords="offset points", color=colour, fontsize=8)
    xmin, xmax, ymin, ymax = sim.world.extent
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    if goal is not None:
        draw_pose(ax, goal, colour="tab:green", label="goal (arrow: its heading)")
    if title:
        ax.set_title(title)
    return ax


def draw_pose(ax, pose, colour="tab:green", label=None, size=0.3, marker="o"):
    """A pose: a dot at the position and an arrow along the heading; `label` names both in a legend."""
    x, y, th = pose
    ax.annotate("", (x + size * np.cos(th), y + size * np.sin(th)), (x, y),
                arrowprops={"arrowstyle": "->", "color": colour, "lw": 2})
    ax.plot(x, y, marker, color=colour, ms=6, label=label)


def draw_robot(ax, pose, colour="tab:blue", label="robot"):
    """A robot marker: the footprint circle and a heading wedge (what RViz's robot model shows)."""
    x, y, th = pose
    artists = [ax.add_patch(patches.Circle((x, y), ROBOT_RADIUS, fc=colour, ec="k", alpha=0.6, label=label))]
    tip = np.array([x, y]) + 1.6 * ROBOT_RADIUS * np.array([np.cos(th), np.sin(th)])
    artists += ax.plot([x, tip[0]], [y, tip[1]], "-", color="k", lw=2)
    return artists


def draw_scan(ax, pose, ranges, angles, lidar_offset=-0.032, **kw):
    """Lidar returns as points in the world frame (valid finite ranges only)."""
    x, y, th = pose
    ranges = np.asarray(ranges, float)
    ok = np.isfinite(ranges)
    ox, oy = x + lidar_offset * np.cos(th), y + lidar_offset * np.sin(th)
    a = th + np.asarray(angles)[ok]
    kw = {"s": 4, "c": "tab:cyan", "label": "/scan returns"} | kw  # not red: the stop sign is red
    return ax.scatter(ox + ranges[ok] * np.cos(a), oy + ranges[ok] * np.sin(a), **kw)


def plot_trajectory(ax, trajectory: dict, odometry: bool = True, start: bool = True):
    """The ground-truth path (and the /odom estimate), the start pose marked; the legend goes beside
    the map, off the walls."""
    pose = trajectory["pose"]
    ax.plot(pose[:, 0], pose[:, 1], "-", color="tab:blue", lw=2, label="ground truth path")
    if odometry:
        odom = trajectory["odom"]
        ax.plot(odom[:, 0], odom[:, 1], "--", color="tab:orange", lw=1.5, label="/odom estimate")
    if start and len(pose):
        draw_pose(ax, pose[0], colour="k", label="start pose (arrow: heading)", size=0.25, marker="s")
    outside_legend(ax)


def outside_legend(ax, fontsize: int = 8):
    """The axes' legend beside it, on the right, so that it covers no wall."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=fontsize, borderaxespad=0.0)


def plot_velocity_profile(axes, trajectory: dict, limits=(0.2, 1.0)):
    """Commanded (/cmd_vel) and measured v and omega against time, with the saturation limits."""
    t, cmd, vel = trajectory["t"], trajectory["cmd"], trajectory["velocity"]
    for ax, i, name, unit, limit in [(axes[0], 0, "v", "m/s", limits[0]), (axes[1], 1, "omega", "rad/s", limits[1])]:
        ax.plot(t, cmd[:, i], "-", label=f"{name} commanded")
        ax.plot(t, vel[:, i], "--", label=f"{name} measured")
        ax.axhline(limit, color="grey", ls=":", lw=1)
        ax.axhline(-limit, color="grey", ls=":", lw=1, label="saturation")
        ax.set_ylabel(f"{name} ({unit})")
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("sim time (s)")


def red_pixels(frame) -> int:
    """Pixels with R > G + B (the course's stop-sign colour test)."""
    f = np.asarray(frame).astype(int)
    return int((f[..., 0] > f[..., 1] + f[..., 2]).sum())


def show_frames(frames, times, n: int = 6, title: str = "/camera/image_raw", where: str = "even",
                min_gap: float = 1.0):
    """A row of n camera frames: evenly spread over the run (`where="even"`), or where the stop sign
    is largest (`where="sign"`: the frames with the most red pixels, at least `min_gap` seconds apart,
    in time order); each title gives the time and the sign's size in pixels."""
    if where == "sign":
        order = np.argsort([-red_pixels(f) for f in frames], kind="stable")
        chosen = []
        for i in order:
            if all(abs(times[i] - times[j]) >= min_gap for j in chosen):
                chosen.append(int(i))
            if len(chosen) == n:
                break
        idx = np.array(sorted(chosen))
    else:
        idx = np.linspace(0, len(frames) - 1, n).round().astype(int)
    n = len(idx)
    fig, axes = plt.subplots(1, n, figsize=(2.2 * n, 2.5))
    for ax, i in zip(np.atleast_1d(axes), idx, strict=True):
        ax.imshow(frames[i])
        ax.set_title(f"t = {times[i]:.1f} s, sign {red_pixels(frames[i])} px", fontsize=9)
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


class NavGoalTool:
    """RViz's "2D Nav Goal" on a matplotlib map: press at the position, drag toward the heading, release.

    Each goal is passed to `send(x, y, theta)`. Clicks arrive only with an interactive backend
    (`%matplotlib widget`); `click(x, y, theta)` does the same from a script.
    """

    def __init__(self, ax, send):
        self.ax, self.send = ax, send
        self.goals = []
        self._press = None
        canvas = ax.figure.canvas
        self._ids = [canvas.mpl_connect("button_press_event", self._on_press),
                     canvas.mpl_connect("button_release_event", self._on_release)]

    def _on_press(self, event):
        if event.inaxes is self.ax and event.xdata is not None:
            self._press = (event.xdata, event.ydata)

    def _on_release(self, event):
        if self._press is None or event.xdata is None:
            return
        x, y = self._press
        dx, dy = event.xdata - x, event.ydata - y
        theta = float(np.arctan2(dy, dx)) if np.hypot(dx, dy) > 0.05 else 0.0
        self._press = None
        self.click(x, y, theta)

    def click(self, x: float, y: float, theta: float = 0.0):
        self.goals.append((float(x), float(y), float(theta)))
        first = not self.goals[:-1]
        draw_pose(self.ax, (x, y, theta), colour="tab:purple", label="clicked goal (arrow: heading)" if first else None)
        if first:
            outside_legend(self.ax)
        self.ax.figure.canvas.draw_idle()
        self.send(float(x), float(y), float(theta))
