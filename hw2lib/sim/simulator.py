"""`TurtleBotSim`: one world, one TurtleBot3, its wheel servos and sensors, stepped in sim time."""

import mujoco
import numpy as np

from hw2lib.sim.render import Camera
from hw2lib.sim.sensors import Lidar, WheelOdometry, yaw_from_quat
from hw2lib.sim.turtlebot import CAMERA_SIZE, saturate_twist, twist_to_wheel_speeds
from hw2lib.sim.worlds import World, signs_world


class TurtleBotSim:
    """The physics and sensors of a TurtleBot in a `World`.

    `set_cmd_vel(v, omega)` saturates the twist to the robot's limits and sets the wheel servo
    references; `step(seconds)` advances the physics; `pose()` is the ground truth (x, y, theta).
    """

    def __init__(self, world: World | None = None, seed: int = 0, renderer: str | None = None,
                 camera_size: int = CAMERA_SIZE, lidar_noise: float = 0.01):
        self.world = world or signs_world()
        self.model = self.world.model()
        self.data = mujoco.MjData(self.model)
        self.seed = seed
        self.renderer_request = renderer
        self.camera_size = camera_size
        self._camera = None
        self.lidar = Lidar(self.model, noise_std=lidar_noise, seed=seed)
        self.odometry = WheelOdometry(self.world.start, seed=seed + 1)
        self.base_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "base_footprint")
        self.wheel_qpos = [self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n)]
                           for n in ("wheel_left", "wheel_right")]
        self.cmd = (0.0, 0.0)
        mujoco.mj_forward(self.model, self.data)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def camera(self) -> Camera:
        if self._camera is None:
            self._camera = Camera(self.model, "camera", self.camera_size, self.camera_size,
                                  backend=self.renderer_request, texture_maps=self.world.texture_maps)
        return self._camera

    def set_cmd_vel(self, v: float, omega: float) -> tuple[float, float]:
        """Command a body twist; returns the saturated (v, omega) actually sent to the wheels."""
        self.cmd = saturate_twist(v, omega)
        self.data.ctrl[:2] = twist_to_wheel_speeds(*self.cmd)
        return self.cmd

    def step(self, seconds: float) -> None:
        n = max(1, int(round(seconds / self.timestep)))
        mujoco.mj_step(self.model, self.data, nstep=n)

    def step_n(self, n: int) -> None:
        if n > 0:
            mujoco.mj_step(self.model, self.data, nstep=n)

    def pose(self) -> np.ndarray:
        """Ground-truth pose (x, y, theta) of base_footprint."""
        x, y = self.data.xpos[self.base_body][:2]
        return np.array([x, y, yaw_from_quat(self.data.xquat[self.base_body])])

    def velocity(self) -> np.ndarray:
        """Ground-truth body twist (v forward, omega yaw rate) from the free joint's velocity.

        The free joint's qvel holds the world-frame linear velocity, then the body-frame angular one.
        """
        lin, ang = self.data.qvel[0:3], self.data.qvel[3:6]
        R = self.data.xmat[self.base_body].reshape(3, 3)
        return np.array([lin @ R[:, 0], (R @ ang)[2]])

    def wheel_angles(self) -> np.ndarray:
        return self.data.qpos[self.wheel_qpos].copy()

    def update_odometry(self, dt: float) -> np.ndarray:
        return self.odometry.update(self.wheel_angles(), dt)

    def scan(self) -> np.ndarray:
        return self.lidar.scan(self.data)

    def image(self) -> np.ndarray:
        return self.camera.render(self.data)

    @property
    def K(self) -> np.ndarray:
        return self.camera.K

    def reset(self, pose=None) -> None:
        """Put the robot at `pose` (default: the world's start), at rest, and zero the odometry."""
        pose = self.world.start if pose is None else pose
        mujoco.mj_resetData(self.model, self.data)
        x, y, th = pose
        self.data.qpos[:7] = [x, y, 0.001, np.cos(th / 2), 0, 0, np.sin(th / 2)]
        self.cmd = (0.0, 0.0)
        self.data.ctrl[:] = 0
        mujoco.mj_forward(self.model, self.data)
        self.odometry.reset(pose, self.wheel_angles())

    def close(self):
        if self._camera is not None:
            self._camera.close()
            self._camera = None
