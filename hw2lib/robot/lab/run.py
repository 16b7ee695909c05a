"""Wire a simulated TurtleBot to the robot nodes and run it: `Robot` and `run_to_goal`.

`Robot` is the running graph of Problem 0: the simulator's driver nodes (base, lidar, camera), any
nodes you add (pose controller, teleop, later the detector and supervisor), a recorder for plots,
and optionally a ROS 2 bag of every topic.
"""

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from hw2lib.robot.pose_controller import PoseController, wrap_angle
from hw2lib.robot.supervisor import POS_EPS, THETA_EPS
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Graph, Node, Scheduler
from hw2lib.ros.sim_nodes import CameraNode, LidarNode, TurtleBotBase


@dataclass(frozen=True)
class RunSettings:
    """How a simulated run is set up: the seed, the sensors, the camera's renderer and the recordings.

    `seed` seeds the simulator (odometry drift), the camera noise (seed + 2) and Problem 5's detector
    (seed + 3); `camera_hz` / `lidar_hz` None (or 0) turn a sensor off; `camera_size` None is the
    TurtleBot's camera size; `sim_param` is the graph parameter `sim` (True: the controller reads the
    ground-truth pose, False: wheel odometry); `video` an .mp4 path, `bag` a new folder.
    """

    seed: int = 0
    camera_hz: float | None = 10.0
    lidar_hz: float | None = 5.0
    renderer: str | None = None
    camera_size: int | None = None
    camera_noise: float = 0.0
    sim_param: bool = True
    keep_frames: bool = False
    video: str | Path | None = None
    bag: str | Path | None = None
    bag_storage: str = "sqlite3"


def run_settings(settings: RunSettings | None = None, **changes) -> RunSettings:
    """`settings` (default `RunSettings()`) with the fields in `changes` replaced; an unknown name is a TypeError."""
    return replace(settings or RunSettings(), **changes)


@dataclass
class Trajectory:
    """Time series recorded at the base's rate: ground truth, odometry, commanded and actual twist."""

    t: list = field(default_factory=list)
    pose: list = field(default_factory=list)
    odom: list = field(default_factory=list)
    cmd: list = field(default_factory=list)
    velocity: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, float) for k, v in self.__dict__.items()}


class Recorder(Node):
    """Keeps what the notebook plots: the trajectory and (optionally) every `keep_every`-th camera frame."""

    name = "recorder"

    def __init__(self, sim, keep_frames: bool = False, keep_every: int = 1):
        super().__init__()
        self.sim = sim
        self.keep_frames, self.keep_every = keep_frames, keep_every
        self.trajectory = Trajectory()
        self.frames: list[np.ndarray] = []
        self.frame_times: list[float] = []
        self._odom = None
        self._cmd = (0.0, 0.0)
        self._n_images = 0

    def setup(self):
        self.subscribe("/ground_truth/pose", self.on_pose)
        self.subscribe("/odom", self.on_odom)
        self.subscribe("/cmd_vel", self.on_cmd)
        self.subscribe("/camera/image_raw", self.on_image)

    def on_odom(self, msg):
        p = M.odometry_pose2d(msg)
        self._odom = (p.x, p.y, p.theta)

    def on_cmd(self, msg):
        self._cmd = (msg.linear.x, msg.angular.z)

    def on_pose(self, msg):
        tr = self.trajectory
        tr.t.append(self.now)
        tr.pose.append((msg.x, msg.y, msg.theta))
        tr.odom.append(self._odom if self._odom is not None else (msg.x, msg.y, msg.theta))
        tr.cmd.append(self._cmd)
        tr.velocity.append(tuple(self.sim.velocity()))

    def on_image(self, msg):
        if self.keep_frames and self._n_images % self.keep_every == 0:
            self.frames.append(M.image_array(msg).copy())
            self.frame_times.append(self.now)
        self._n_images += 1


class VideoRecorder(Node):
    """Streams every camera image into an MP4 as it arrives (`hw2lib.sim.video.VideoWriter`)."""

    name = "video"

    def __init__(self, path, fps: float):
        super().__init__()
        from hw2lib.sim.video import VideoWriter

        self.writer = VideoWriter(path, fps)

    def setup(self):
        self.subscribe("/camera/image_raw", lambda msg: self.writer.write(M.image_array(msg)))

    def close(self, failed: bool = False):
        if failed:
            return self.writer.abort()
        return self.writer.close()


class Robot:
    """A TurtleBot in a world with its driver nodes, ready for more nodes and `run(seconds)`.

    `video`: an .mp4 path the camera stream is encoded into as it comes (memory stays flat);
    `bag`: a new folder every message is recorded into. Both are whole files after `close()`,
    which `run_to_goal` calls in a `finally` (also on SIGTERM / Ctrl-C in `hw2 sim`).
    """

    def __init__(self, world=None, start=None, params: dict | None = None, settings: RunSettings | None = None,
                 **changes):
        """`settings` (or the `RunSettings` fields in `changes`, e.g. camera_hz=None, keep_frames=True)
        set the run up; `params` are more graph parameters (they override `sim`)."""
        from hw2lib.sim.simulator import TurtleBotSim
        from hw2lib.sim.turtlebot import CAMERA_SIZE
        from hw2lib.sim.video import check_video_path

        self.settings = settings = run_settings(settings, **changes)
        if settings.video is not None:
            check_video_path(settings.video)  # before the world is built, not after the run
            if not settings.camera_hz:
                raise ValueError("a video needs the camera: give camera_hz > 0")
        self.sim = TurtleBotSim(world, seed=settings.seed, renderer=settings.renderer,
                                camera_size=settings.camera_size or CAMERA_SIZE)
        self.bag = self.video = None
        try:
            self.sim.reset(start)
            self.graph = Graph({"sim": settings.sim_param, **(params or {})})
            self.scheduler = Scheduler(self.sim, self.graph)
            self.recorder = Recorder(self.sim, settings.keep_frames)
            self._add_drivers(settings)
            if settings.bag is not None:
                from hw2lib.ros.bag import BagRecorder

                self.bag = BagRecorder(settings.bag, self.graph, storage=settings.bag_storage)
        except BaseException as err:
            self.close(failed=not isinstance(err, KeyboardInterrupt))
            raise
        self.wall_seconds = 0.0

    def _add_drivers(self, settings: RunSettings) -> None:
        """The base, the sensors that are on, the recorder and the video encoder, in the scheduler's order."""
        self.add(TurtleBotBase(self.sim))
        if settings.lidar_hz:
            self.add(LidarNode(self.sim, rate=settings.lidar_hz))
        if settings.camera_hz:
            self.add(CameraNode(self.sim, rate=settings.camera_hz, noise_std=settings.camera_noise,
                                seed=settings.seed + 2))
        self.add(self.recorder)
        if settings.video is not None:
            self.video = self.add(VideoRecorder(settings.video, settings.camera_hz))

    @property
    def world(self):
        return self.sim.world

    def add(self, node: Node) -> Node:
        return self.scheduler.add(node)

    def run(self, seconds: float, until=None) -> float:
        start = time.perf_counter()
        t = self.scheduler.run(seconds, until)
        self.wall_seconds += time.perf_counter() - start
        return t

    def publish(self, topic: str, msg) -> None:
        self.graph.publish(topic, msg)

    def rostopic_pub(self, topic: str, type_name: str, yaml_text: str) -> None:
        """`rostopic pub TOPIC TYPE 'YAML'`, e.g. ('/cmd_pose', 'geometry_msgs/Pose2D', '{x: 1.5, y: -4}')."""
        values = yaml.safe_load(yaml_text) or {}
        if not isinstance(values, dict):
            raise ValueError(f"message {yaml_text!r}: expected a YAML mapping such as '{{x: 1.0, y: 2.0}}'")
        self.publish(topic, M.from_dict(type_name, values))

    def pose(self) -> np.ndarray:
        return self.sim.pose()

    def close(self, failed: bool = False) -> None:
        """Close the recordings (bag metadata, MP4 trailer) and the simulator; safe to call twice.

        `failed`: the run failed (an error, not an interrupt): the recordings are deleted instead, so an
        existing video at the path stays as it was and no partial bag or file is left."""
        try:
            if self.video is not None:
                self.video_path = self.video.close(failed=failed)
                self.video = None
            if self.bag is not None:
                self.bag.discard() if failed else self.bag.close()
                self.bag = None
        finally:
            self.sim.close()

    def closing(self):
        """A context manager that closes the robot when the block ends: the recordings kept when it ends
        normally or by an interrupt (Ctrl-C, SIGTERM), deleted when it raises an error."""
        import contextlib

        @contextlib.contextmanager
        def manager():
            try:
                yield self
            except BaseException as err:
                self.close(failed=not isinstance(err, KeyboardInterrupt))
                raise
            self.close()

        return manager()


def outside_world(world, xy) -> bool:
    """Whether the point (x, y) lies outside the world's extent (its walls plus a small margin)."""
    xmin, xmax, ymin, ymax = world.extent
    return not (xmin <= xy[0] <= xmax and ymin <= xy[1] <= ymax)


def warn_outside(world, goal, start=None) -> None:
    """One warning line on stderr for a goal or start outside the world (the run still goes)."""
    import sys

    for name, pose in (("goal", goal), ("start", start)):
        if pose is not None and outside_world(world, pose):
            xmin, xmax, ymin, ymax = world.extent
            print(f"warning: {name} ({pose[0]:g}, {pose[1]:g}) lies outside the {world.name} world "
                  f"(x in [{xmin:g}, {xmax:g}], y in [{ymin:g}, {ymax:g}]); the robot cannot reach it",
                  file=sys.stderr)


def goal_errors(pose, goal) -> tuple[float, float]:
    """(position error m, |heading error| rad) of a pose from a goal."""
    return (float(np.hypot(pose[0] - goal[0], pose[1] - goal[1])),
            float(abs(wrap_angle(pose[2] - goal[2]))))


def at_goal(pose, goal, pos_eps: float = POS_EPS, theta_eps: float = THETA_EPS) -> bool:
    position, heading = goal_errors(pose, goal)
    return position < pos_eps and heading < theta_eps


def parked(robot: Robot, controller: PoseController) -> bool:
    """The controller has parked at its goal (position, then heading) and the robot stands still."""
    return controller.parked and abs(robot.sim.velocity()[1]) < 1e-2


def run_to_goal(goal, seconds: float = 40.0, world=None, start=None, settings: RunSettings | None = None,
                stop_when_parked: bool = True, align_heading: bool = True, **changes) -> tuple[dict, Robot]:
    """Run the pose controller to `goal` in the signs world (default); returns (summary dict, robot).

    `settings` (or the `RunSettings` fields in `changes`: seed, camera_hz, lidar_hz, renderer, video,
    bag, sim_param, ...) set the run up. The summary is what `hw2 sim --json` prints: reached_goal
    (within POS_EPS, THETA_EPS), final_pose, sim_seconds, wall_seconds, real_time_factor, renderer.
    `align_heading=False` runs the pure HW1 law (no turn in place at the goal; see `PoseController`).
    """
    robot = Robot(world, start=start, settings=run_settings(settings, **changes))
    warn_outside(robot.world, goal, start)
    with robot.closing():
        controller = robot.add(PoseController(align_heading=align_heading))
        robot.publish("/cmd_pose", M.pose2d(*goal))
        sim_seconds = robot.run(seconds, until=(lambda: parked(robot, controller)) if stop_when_parked else None)
        renderer_name = robot.sim.camera.backend if robot.settings.camera_hz else "none"
    final = robot.pose()
    position_error, heading_error = goal_errors(final, goal)
    summary = {
        "reached_goal": at_goal(final, goal),
        "final_pose": [round(float(v), 4) for v in final],
        "goal": [float(v) for v in goal],
        "position_error": round(position_error, 4),
        "heading_error": round(heading_error, 4),
        "sim_seconds": round(sim_seconds, 3),
        "wall_seconds": round(robot.wall_seconds, 3),
        "real_time_factor": round(sim_seconds / max(robot.wall_seconds, 1e-9), 2),
        "renderer": renderer_name,
    }
    for key in ("video", "bag"):
        if getattr(robot.settings, key) is not None:
            summary[key] = str(getattr(robot.settings, key))
    return summary, robot
