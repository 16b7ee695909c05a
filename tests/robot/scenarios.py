"""Problem 5's robustness scenarios: seeded variations of the signs world, and a judge from ground truth.

`scenario_suite(seed)` draws the scenarios (at least 50): the course's route with the goal and the
sign perturbed (sign position and yaw, sign on either side of the route, goals on both sides of the
start), lighting and camera noise varied, detections dropped at random (up to 30%), a red box that
is not a sign, two signs on one route, a sign already behind the robot, and a sign first seen from
very close. Signs and boxes are placed beside the route the pose controller drives without them
(computed first, ~0.1 s), so the robot passes each at a stated lateral offset without touching it.

`judge(scenario, summary, mission)` checks a run against the simulator's truth only: which signs the
robot met (within STOP_MIN_DIST of the sign's centre with that centre in the camera's view and its
face toward the robot), which object each stop was nearest to, how long the robot really stood
still, and where it ended.
"""

from dataclasses import dataclass, field

import numpy as np

from hw2lib.robot.supervisor import POS_EPS, STOP_MIN_DIST, STOP_TIME

LATERAL = (0.24, 0.28)  # m, sign centre from the route: close enough to be seen < 0.5 m, far enough not to touch
BOX_LATERAL = 0.3  # m, red box centre from the route
STILL_SPEED = 0.02  # m/s: "standing still" during a stop (after the first 0.5 s of braking)
COURSE_GOAL = (1.5, -4.0, 0.0)
MIRRORED_YARD = (-1.5, 3.5, -1.5, 5.5)


@dataclass
class Scenario:
    name: str
    seed: int
    start: tuple = (0.0, 0.0, 0.0)
    goal: tuple = COURSE_GOAL
    signs: list = field(default_factory=list)  # (x, y, yaw)
    red_boxes: list = field(default_factory=list)  # (x, y, yaw, size)
    light: dict | None = None
    camera_noise: float = 0.0
    drop_rate: float = 0.0
    yard: tuple = (-1.5, 3.5, -5.5, 1.5)

    def world(self):
        from hw2lib.sim.worlds import signs_world

        return signs_world(self.start, goal=self.goal, stop_signs=self.signs, red_boxes=self.red_boxes,
                           light=self.light, yard=self.yard)

    def options(self) -> dict:
        """The keyword arguments of `run_mission` for this scenario."""
        return {"goal": self.goal, "world": self.world(), "start": self.start, "seed": self.seed,
                "camera_noise": self.camera_noise, "drop_rate": self.drop_rate}


def nominal_route(start, goal, yard) -> np.ndarray:
    """(n, 3) ground-truth poses of the pose controller alone from start to goal, in an empty yard."""
    from hw2lib.robot.lab.run import run_to_goal
    from hw2lib.sim.worlds import signs_world

    world = signs_world(start, goal=goal, stop_signs=[], yard=yard)
    _, robot = run_to_goal(goal, seconds=60, world=world, start=start, camera_hz=None, lidar_hz=None)
    return robot.recorder.trajectory.arrays()["pose"]


def beside_route(route: np.ndarray, along_y: float, side: int, lateral: float, yaw_error: float = 0.0):
    """A sign pose beside the route where it first reaches y = along_y: `lateral` m to the right (side -1)
    or left (+1) of the direction of travel, its face toward the oncoming robot (turned by yaw_error)."""
    i = int(np.argmin(np.abs(route[:, 1] - along_y)))
    j = min(i + 5, len(route) - 1)
    tangent = route[j, :2] - route[max(i - 5, 0), :2]
    tangent /= np.linalg.norm(tangent)
    left = np.array([-tangent[1], tangent[0]])
    x, y = route[i, :2] + side * lateral * left
    # face normal (sin yaw, -cos yaw) = -tangent  ->  yaw = atan2(-tx, ty)
    return (float(x), float(y), float(np.arctan2(-tangent[0], tangent[1]) + yaw_error))


def _variation(rng) -> dict:
    return {"light": {"diffuse": float(rng.uniform(0.35, 1.0)), "ambient": float(rng.uniform(0.15, 0.5)),
                      "direction": (float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-0.6, 0.6)), -1.0)},
            "camera_noise": float(rng.choice([0.0, 3.0, 6.0, 10.0])),
            "drop_rate": float(rng.choice([0.0, 0.1, 0.2, 0.3]))}


def _goal(rng, mirrored: bool) -> tuple:
    x, y, th = 1.5 + rng.uniform(-0.3, 0.3), -4.0 + rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5)
    return (float(x), float(-y if mirrored else y), float(-th if mirrored else th))


def _sign(rng, route, along_y, side=None):
    side = side if side is not None else int(rng.choice([-1, 1]))
    return beside_route(route, along_y, side, rng.uniform(*LATERAL), rng.uniform(-0.3, 0.3))


def scenario_suite(seed: int = 0, n_route: int = 24, n_mirrored: int = 8) -> list[Scenario]:
    """The seeded suite: route variations, mirrored goals, red boxes, two signs, a sign behind, a close start."""
    rng = np.random.default_rng(seed)
    out = [Scenario("course demo", seed, signs=[(0.15, -2.0, np.pi)])]
    routes = {}

    def route_for(goal, yard, start=(0.0, 0.0, 0.0)):
        key = (start, goal, yard)
        if key not in routes:
            routes[key] = nominal_route(start, goal, yard)
        return routes[key]

    for k in range(n_route + n_mirrored):
        mirrored = k >= n_route
        goal, yard = _goal(rng, mirrored), MIRRORED_YARD if mirrored else Scenario.yard
        route = route_for(goal, yard)
        along = rng.uniform(1.5, 2.3) * (1 if mirrored else -1)
        out.append(Scenario(f"{'mirrored' if mirrored else 'route'} {k}", seed + k, goal=goal, yard=yard,
                            signs=[_sign(rng, route, along)], **_variation(rng)))
    route = route_for(COURSE_GOAL, Scenario.yard)
    for k in range(6):  # a red box on the route (half the runs with a sign after it, half without)
        x, y, yaw = beside_route(route, -rng.uniform(0.9, 1.2), int(rng.choice([-1, 1])), BOX_LATERAL)
        signs = [_sign(rng, route, -rng.uniform(2.0, 2.4))] if k % 2 == 0 else []
        out.append(Scenario(f"red box {k}", seed + 100 + k, signs=signs,
                            red_boxes=[(x, y, yaw, float(rng.uniform(0.12, 0.2)))], **_variation(rng)))
    for k in range(6):  # two signs on one route, on alternating or equal sides
        side = int(rng.choice([-1, 1]))
        signs = [_sign(rng, route, -rng.uniform(1.0, 1.2), side),
                 _sign(rng, route, -rng.uniform(2.5, 2.7), side * (-1) ** k)]
        out.append(Scenario(f"two signs {k}", seed + 200 + k, signs=signs, **_variation(rng)))
    for k in range(4):  # a sign behind the start (facing the robot's back), and one on the route
        behind = (float(-rng.uniform(0.6, 1.0)), float(rng.uniform(-0.3, 0.3)),
                  float(np.pi / 2 + rng.uniform(-0.3, 0.3)))
        out.append(Scenario(f"sign behind {k}", seed + 300 + k, signs=[behind, _sign(rng, route, -2.0)],
                            **_variation(rng)))
    for k in range(4):  # a sign first seen from very close: 0.35-0.45 m ahead, beside the way out
        out.append(_close_start(rng, seed + 400 + k, k))
    return out


def _close_start(rng, seed: int, k: int) -> Scenario:
    """The robot starts with a sign 0.35-0.45 m ahead and 0.24-0.28 m to one side; the goal is 2.5 m on."""
    th = float(rng.uniform(-np.pi, np.pi))
    side = 1 if k % 2 else -1
    ahead, lateral = rng.uniform(0.25, 0.35), rng.uniform(*LATERAL)
    heading, left = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
    sx, sy = ahead * heading + side * lateral * left
    sign = (float(sx), float(sy), float(np.arctan2(-heading[0], heading[1]) + rng.uniform(-0.2, 0.2)))
    gx, gy = 2.5 * heading
    extent = 3.2
    return Scenario(f"close start {k}", seed, start=(0.0, 0.0, th), goal=(float(gx), float(gy), th), signs=[sign],
                    yard=(-extent, extent, -extent, extent), **_variation(rng))


def sign_in_view(poses: np.ndarray, sign) -> np.ndarray:
    """Per pose: the sign's centre inside the camera's horizontal field of view, its face toward the camera."""
    from hw2lib.sim.turtlebot import CAMERA_HFOV, CAMERA_OFFSET

    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    camera = poses[:, :2] + CAMERA_OFFSET[0] * np.column_stack([c, s])
    rel = np.asarray(sign[:2]) - camera
    bearing = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - poses[:, 2])))
    normal = np.array([np.sin(sign[2]), -np.cos(sign[2])])
    facing = -rel @ normal > 0
    return (np.abs(bearing) < CAMERA_HFOV / 2) & facing


def signs_met(poses: np.ndarray, signs) -> list[bool]:
    """Which signs the robot met: within STOP_MIN_DIST of the centre, the centre in view, the face toward it."""
    met = []
    for sign in signs:
        near = np.hypot(poses[:, 0] - sign[0], poses[:, 1] - sign[1]) < STOP_MIN_DIST
        met.append(bool((near & sign_in_view(poses, sign)).any()))
    return met


def judge(scenario: Scenario, summary: dict, mission) -> list[str]:
    """What is wrong with a run, from ground truth (an empty list: the run passed).

    One stop per sign met and none at a sign not met (so none at the red box and no second stop at a
    sign after crossing); each stop at most STOP_MIN_DIST + 0.1 m from the sign's centre when it began,
    at least STOP_TIME long, and standing still through it; the goal reached within POS_EPS.
    """
    trajectory = mission.robot.recorder.trajectory.arrays()
    t, poses, speed = trajectory["t"], trajectory["pose"], np.abs(trajectory["velocity"][:, 0])
    signs = np.asarray(scenario.signs, float).reshape(-1, 3)
    objects = [("sign", s[:2]) for s in signs] + [("red box", np.asarray(b[:2])) for b in scenario.red_boxes]
    problems = []
    per_sign = [0] * len(signs)
    for stop in summary["stops"]:
        i = int(np.argmin(np.abs(t - stop["t_start"])))
        d = [np.hypot(*(poses[i, :2] - xy)) for _, xy in objects]
        kind, k = objects[int(np.argmin(d))][0], int(np.argmin(d))
        if kind != "sign":
            problems.append(f"stopped at a red box at t = {stop['t_start']:.1f} s")
            continue
        per_sign[k] += 1
        if min(d) > STOP_MIN_DIST + 0.1:
            problems.append(f"stop at t = {stop['t_start']:.1f} s began {min(d):.2f} m from sign {k}")
        if stop["duration"] is None or stop["duration"] < STOP_TIME - 1e-6:
            problems.append(f"stop at t = {stop['t_start']:.1f} s lasted {stop['duration']} s < STOP_TIME")
        else:
            still = (t >= stop["t_start"] + 0.5) & (t <= stop["t_end"])
            if speed[still].max(initial=0.0) > STILL_SPEED:
                problems.append(f"moved at {speed[still].max():.3f} m/s during the stop at t = {stop['t_start']:.1f} s")
    for k, (met, n) in enumerate(zip(signs_met(poses, signs), per_sign, strict=True)):
        if n != (1 if met else 0):
            problems.append(f"sign {k} {'met' if met else 'not met'}: {n} stops")
    if summary["position_error"] >= POS_EPS:
        problems.append(f"ended {summary['position_error']:.3f} m from the goal")
    return problems


def run_scenario(scenario: Scenario, **overrides) -> tuple[dict, list[str]]:
    """Run one scenario (overrides: e.g. camera_size=120, detector="cnn") and judge it."""
    from hw2lib.robot.stop_sign.mission import run_mission

    options = scenario.options() | overrides
    summary, mission = run_mission(seconds=options.pop("seconds", 60.0), **options)
    return summary, judge(scenario, summary, mission)
