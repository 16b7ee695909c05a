"""Problem 5's run: detector, supervisor and pose controller on the simulated TurtleBot.

`run_mission(goal)` sends one goal on /nav_pose and runs until the supervisor is back in IDLE at
the goal (or `seconds` run out). Its summary is what `hw2 sim --json` prints: the stops (with the
ground-truth distance from the robot's base to the sign's centre, in the floor plane, when each stop
began), the mode timeline, whether the goal was reached, the path length and the speed.
"""

from dataclasses import dataclass, field

import numpy as np

from hw2lib.robot.detector import Detector
from hw2lib.robot.lab.run import Robot, RunSettings, at_goal, goal_errors, run_settings, warn_outside
from hw2lib.robot.pose_controller import PoseController, SupervisedPoseController
from hw2lib.robot.supervisor import Mode, Supervisor
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Node


class ModeRecorder(Node):
    """Ground truth at every mode change: (t, mode name, true pose) from /supervisor/mode."""

    name = "mode_recorder"

    def __init__(self, sim):
        super().__init__()
        self.sim = sim
        self.changes: list[tuple[float, str, np.ndarray]] = []

    def setup(self):
        self.subscribe("/supervisor/mode", self.on_mode, "std_msgs/msg/String")

    def on_mode(self, msg):
        self.changes.append((self.now, msg.data, self.sim.pose()))


@dataclass
class Mission:
    """The running pieces of a Problem 5 run."""

    robot: Robot
    detector: Detector
    controller: PoseController
    supervisor: Supervisor
    modes: ModeRecorder
    goal: tuple
    summary: dict = field(default_factory=dict)

    def signs(self) -> np.ndarray:
        """(n, 3) poses (x, y, yaw) of the world's stop signs."""
        world = self.robot.world
        signs = world.info.get("stop_signs") or ([world.stop_sign] if world.stop_sign else [])
        return np.asarray(signs, float).reshape(-1, 3)

    def done(self) -> bool:
        """Back in IDLE at the goal and standing still."""
        v, om = self.robot.sim.velocity()
        return (self.supervisor.mode is Mode.IDLE and self.supervisor.close_to_goal()
                and abs(v) < 0.01 and abs(om) < 0.02)


def build_mission(goal, world=None, start=None, settings: RunSettings | None = None, detector="color",
                  detector_rate=None, drop_rate: float = 0.0, detector_options: dict | None = None,
                  **changes) -> Mission:
    """The Problem 5 graph: drivers, detector, pose controller, supervisor; the goal sent on /nav_pose.

    `settings` (or the `RunSettings` fields in `changes`: seed, camera_hz, camera_size, keep_frames,
    video, bag, ...) set the run up; the detector's frame drops are seeded with the run's seed + 3."""
    robot = Robot(world, start=start, settings=run_settings(settings, **changes))
    try:
        det = robot.add(Detector(detector, rate=detector_rate, drop_rate=drop_rate, seed=robot.settings.seed + 3,
                                 **(detector_options or {})))
        controller = robot.add(SupervisedPoseController())
        supervisor = robot.add(Supervisor())
        modes = robot.add(ModeRecorder(robot.sim))
        robot.publish("/nav_pose", M.pose2d(*goal))
    except BaseException as err:  # a detector that cannot be made: nothing of the run is kept
        robot.close(failed=not isinstance(err, KeyboardInterrupt))
        raise
    return Mission(robot, det, controller, supervisor, modes, tuple(float(v) for v in goal))


def stop_records(mission: Mission) -> list[dict]:
    """Each stop: t_start, t_end, duration, and the true planar distance base -> nearest sign centre."""
    signs = mission.signs()
    out = []
    for t_start, t_end in mission.supervisor.stops:
        pose = next(p for t, mode, p in mission.modes.changes if mode == Mode.STOP.name and abs(t - t_start) < 1e-9)
        d = np.hypot(signs[:, 0] - pose[0], signs[:, 1] - pose[1]) if len(signs) else np.array([np.nan])
        ended = bool(np.isfinite(t_end))
        out.append({"t_start": round(t_start, 3), "t_end": round(t_end, 3) if ended else None,
                    "duration": round(t_end - t_start, 3) if ended else None,
                    "distance_to_sign": round(float(d.min()), 4), "sign": int(d.argmin())})
    return out


def summarise(mission: Mission, sim_seconds: float) -> dict:
    robot = mission.robot
    final = robot.pose()
    position_error, heading_error = goal_errors(final, mission.goal)
    pose = robot.recorder.trajectory.arrays()["pose"]
    path = float(np.hypot(*np.diff(pose[:, :2], axis=0).T).sum()) if len(pose) > 1 else 0.0
    return {
        "reached_goal": at_goal(final, mission.goal),
        "final_pose": [round(float(v), 4) for v in final],
        "goal": list(mission.goal),
        "position_error": round(position_error, 4),
        "heading_error": round(heading_error, 4),
        "stops": stop_records(mission),
        "modes": [[round(t, 3), m.name] for t, m in mission.supervisor.log],
        "path_length": round(path, 3),
        "detector": mission.detector.method,
        "detections": mission.detector.count,
        "sim_seconds": round(sim_seconds, 3),
        "wall_seconds": round(robot.wall_seconds, 3),
        "real_time_factor": round(sim_seconds / max(robot.wall_seconds, 1e-9), 2),
        "renderer": robot.sim.camera.backend if robot.sim._camera is not None else "none",
    }


def run_mission(goal=None, seconds: float = 40.0, close: bool = True, **options) -> tuple[dict, Mission]:
    """Run Problem 5 to `goal` (default: the signs world's (1.5, -4, 0)); returns (summary, mission).

    `options` are those of `build_mission` (world, start, settings, detector, detector_rate,
    drop_rate, detector_options) and the `RunSettings` fields (seed, camera_hz, lidar_hz, camera_size,
    camera_noise, renderer, keep_frames, video, bag, ...); `video` streams the camera into an MP4 as
    it runs. With `close=False` the simulator stays open (for more runs or plots).
    """
    from hw2lib.sim.worlds import SIGNS_GOAL

    goal = SIGNS_GOAL if goal is None else goal
    mission = build_mission(goal, **options)
    robot = mission.robot
    warn_outside(robot.world, goal, options.get("start"))
    try:
        sim_seconds = robot.run(seconds, until=mission.done)
        mission.summary = summarise(mission, sim_seconds)
    except BaseException as err:  # failed: the recordings are deleted (an older video stays); interrupted: kept
        robot.close(failed=not isinstance(err, KeyboardInterrupt))
        raise
    if close:
        robot.close()  # finishes the MP4 and the bag
    elif robot.video is not None:  # the simulator stays open; the MP4 is finished
        robot.video.close()
        robot.video = None
    for key in ("video", "bag"):
        if getattr(robot.settings, key) is not None:
            mission.summary[key] = str(getattr(robot.settings, key))
    return mission.summary, mission
