"""Keyboard teleoperation as in turtlebot3_teleop_key: each key press changes the commanded twist.

    w / x : linear velocity +- 0.01 m/s        a / d : angular velocity +- 0.1 rad/s
    s or space : stop                            (limits 0.22 m/s and 2.84 rad/s, the burger's)

The `Teleop` node publishes /cmd_vel at 10 Hz. Keys come from presses (terminal, notebook buttons)
or a script: a string read one character per tick, '.' meaning no key that tick. `hold(keys, s)`
presses `keys` and then waits until `s` seconds have passed. The presses ramp the rate, so e.g.
hold("aaaaaaaaaa", 3.14) is not half a turn: it ramps to 1 rad/s over the first second (0.55 rad),
then turns at 1 rad/s for the 2.1 s left, about 2.65 rad in all by the end of the script (and keeps
turning until an 's'). `keys_for_turn(np.pi)` accounts for the ramp.
"""

from collections import deque

import numpy as np

from hw2lib.ros import messages as M
from hw2lib.ros.graph import Node

LIN_STEP, ANG_STEP = 0.01, 0.1
MAX_LIN, MAX_ANG = 0.22, 2.84
RATE = 10.0
KEYS = {"w": (LIN_STEP, 0.0), "x": (-LIN_STEP, 0.0), "a": (0.0, ANG_STEP), "d": (0.0, -ANG_STEP)}
STOP_KEYS = {"s", " "}
IDLE = "."
HELP = "w/x: faster/slower forward, a/d: turn left/right, s or space: stop, q: quit"


def apply_key(v: float, omega: float, key: str) -> tuple[float, float]:
    """The twist after pressing `key` (unknown keys change nothing)."""
    if key in STOP_KEYS:
        return 0.0, 0.0
    dv, dom = KEYS.get(key, (0.0, 0.0))
    return (float(np.clip(round(v + dv, 4), -MAX_LIN, MAX_LIN)),
            float(np.clip(round(omega + dom, 4), -MAX_ANG, MAX_ANG)))


def check_script(keys: str) -> str:
    """The script itself, or ValueError naming the first character that is not a teleop key."""
    allowed = set(KEYS) | STOP_KEYS | {IDLE}
    for i, key in enumerate(keys):
        if key not in allowed:
            raise ValueError(f"key {key!r} at position {i}: expected one of w a s d x, space or '.' (no key)")
    return keys


def hold(keys: str, seconds: float, rate: float = RATE) -> str:
    """Press `keys` (one per tick), then no key until `seconds` have passed since the first press."""
    ticks = int(round(seconds * rate))
    return keys + IDLE * max(0, ticks - len(keys))


class Teleop(Node):
    """Publishes the teleop twist on /cmd_vel at 10 Hz; `press(key)` or a `script` of keys drives it."""

    name = "teleop"
    rate = RATE

    def __init__(self, script: str = "", name=None, rate=None):
        super().__init__(name, rate)
        self.v, self.omega = 0.0, 0.0
        self.queue = deque(check_script(script))

    def setup(self):
        self.advertise("/cmd_vel", "geometry_msgs/msg/Twist")

    def press(self, key: str) -> tuple[float, float]:
        self.v, self.omega = apply_key(self.v, self.omega, key)
        return self.v, self.omega

    def add_script(self, keys: str) -> None:
        self.queue.extend(check_script(keys))

    def tick(self, t):
        if self.queue:
            self.press(self.queue.popleft())
        self.publish("/cmd_vel", M.twist(self.v, self.omega))


def notebook_teleop(robot, teleop: Teleop, step_seconds: float = 0.5, draw=None):
    """Buttons (and a box to type keys into) for the notebook: each press applies a key and runs
    `step_seconds`; typed keys run as a script, one per tick.

    `draw(robot)` is called after each step to refresh a figure; returns the widget box.
    """
    import ipywidgets as widgets

    out = widgets.Output()
    status = widgets.Label()

    def on_key(key):
        def handler(_=None):
            teleop.press(key)
            robot.run(step_seconds)
            x, y, th = robot.pose()
            status.value = f"v={teleop.v:+.2f} m/s  om={teleop.omega:+.2f} rad/s  pose=({x:+.2f}, {y:+.2f}, {th:+.2f})"
            if draw is not None:
                with out:
                    out.clear_output(wait=True)
                    draw(robot)
        return handler

    def button(key, label):
        b = widgets.Button(description=f"{label} ({key})", layout=widgets.Layout(width="120px"))
        b.on_click(on_key(key))
        return b

    grid = widgets.GridBox([widgets.Label(), button("w", "faster"), widgets.Label(),
                            button("a", "left"), button("s", "stop"), button("d", "right"),
                            widgets.Label(), button("x", "slower"), widgets.Label()],
                           layout=widgets.Layout(grid_template_columns="repeat(3, 125px)"))
    typed = widgets.Text(placeholder="or type keys (e.g. wwwww.....s) and press Enter",
                         layout=widgets.Layout(width="375px"), continuous_update=False)

    def on_typed(change):
        keys = change["new"]
        if not keys:
            return
        try:
            teleop.add_script(keys)
        except ValueError as err:
            status.value = str(err)
            return
        typed.value = ""
        robot.run(len(keys) / teleop.rate)
        x, y, th = robot.pose()
        status.value = f"v={teleop.v:+.2f} m/s  om={teleop.omega:+.2f} rad/s  pose=({x:+.2f}, {y:+.2f}, {th:+.2f})"

    typed.observe(on_typed, names="value")
    return widgets.VBox([grid, typed, status, out])


def ramp_keys(key: str, target: float, step: float) -> str:
    """The presses of `key` that ramp a rate from 0 to `target` in steps of `step`."""
    return key * int(round(abs(target) / step))


def ramp_distance(target: float, step: float, rate: float = RATE) -> float:
    """Distance (or angle) covered while ramping 0 -> target one step per tick: step/rate * sum k."""
    n = int(round(abs(target) / step))
    return step / rate * n * (n + 1) / 2


def keys_for_turn(angle: float, omega: float = 1.0, rate: float = RATE) -> str:
    """Keys that turn in place by `angle` (rad, + = left) at up to `omega`, then stop ('s')."""
    key = "a" if angle >= 0 else "d"
    ramp = ramp_keys(key, omega, ANG_STEP)
    remaining = max(0.0, abs(angle) - ramp_distance(omega, ANG_STEP, rate))
    return hold(ramp, len(ramp) / rate + remaining / omega, rate) + "s"


def keys_for_drive(distance: float, v: float = 0.2, rate: float = RATE) -> str:
    """Keys that drive straight by `distance` (m, + = forward) at up to `v`, then stop ('s')."""
    key = "w" if distance >= 0 else "x"
    ramp = ramp_keys(key, v, LIN_STEP)
    remaining = max(0.0, abs(distance) - ramp_distance(v, LIN_STEP, rate))
    return hold(ramp, len(ramp) / rate + remaining / v, rate) + "s"
