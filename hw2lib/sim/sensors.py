"""The robot's sensors: 360-beam lidar (mj_multiRay), wheel odometry with drift, ground-truth pose.

Invalid lidar returns follow ROS REP 117: +inf where nothing is within range_max, -inf where a
return is closer than range_min. Noise is Gaussian, from a seeded generator: same seed, same scans.
"""

import mujoco
import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.sim.turtlebot import ROBOT_GROUP, WHEEL_RADIUS, WHEEL_SEPARATION

LIDAR_GROUPS = np.array([g != ROBOT_GROUP for g in range(6)], np.uint8)


def yaw_from_quat(q) -> float:
    """Heading of a quaternion (w, x, y, z) about the world z axis, wrapped to (-pi, pi]."""
    w, x, y, z = q
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


class Lidar:
    """A planar scanner at an MJCF site: n beams over 2 pi from angle_min = 0, counter-clockwise."""

    def __init__(self, model: mujoco.MjModel, site: str = "lidar", n_beams: int = 360, range_min: float = 0.1,
                 range_max: float = 10.0, noise_std: float = 0.01, seed: int = 0):
        self.model = model
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        if self.site_id < 0:
            raise ValueError(f"no site named {site!r} for the lidar")
        self.n_beams, self.range_min, self.range_max, self.noise_std = n_beams, range_min, range_max, noise_std
        self.angle_increment = 2 * np.pi / n_beams
        self.angles = np.arange(n_beams) * self.angle_increment
        self.directions_local = np.column_stack([np.cos(self.angles), np.sin(self.angles), np.zeros(n_beams)])
        self.rng = np.random.default_rng(seed)
        self._geom = np.zeros(n_beams, np.int32)
        self._dist = np.zeros(n_beams)

    def origin(self, data: mujoco.MjData) -> np.ndarray:
        return data.site_xpos[self.site_id].copy()

    def true_ranges(self, data: mujoco.MjData) -> np.ndarray:
        """Noise-free distances along each beam (inf where no geom is hit)."""
        R_T = np.ascontiguousarray(data.site_xmat[self.site_id].reshape(3, 3).T)  # a copy: fast matmul
        directions = self.directions_local @ R_T
        mujoco.mj_multiRay(self.model, data, self.origin(data), directions.ravel(), LIDAR_GROUPS, 1, -1,
                           self._geom, self._dist, None, self.n_beams, self.range_max * 2)
        return np.where(self._geom >= 0, self._dist, np.inf)

    def scan(self, data: mujoco.MjData) -> np.ndarray:
        """Ranges as a LaserScan carries them: noisy, +inf beyond range_max, -inf below range_min."""
        ranges = self.true_ranges(data)
        finite = np.isfinite(ranges)
        ranges[finite] += self.rng.normal(0.0, self.noise_std, finite.sum()) if self.noise_std else 0.0
        ranges[ranges > self.range_max] = np.inf
        ranges[ranges < self.range_min] = -np.inf
        return ranges.astype(np.float32)


class WheelOdometry:
    """Dead reckoning from wheel encoder angles, as the TurtleBot's OpenCR board does.

    Per update, d_l = r_l dphi_l and d_r = r_r dphi_r (encoder angles quantised to `ticks` per turn),
    ds = (d_l + d_r)/2, dth = (d_r - d_l)/L, and the pose integrates at the midpoint heading:
        x += ds cos(th + dth/2),  y += ds sin(th + dth/2),  th += dth.
    Drift comes from the calibration: the odometry's r_l, r_r and L differ from the robot's true
    dimensions by small seeded errors (std `radius_error`, `separation_error`), plus the physical
    wheel slip of the simulation. The defaults (0.2 % per wheel radius, 0.5 % on the separation, as
    after a rough calibration) give a drift of ~2-3 % of the distance travelled on mixed arcs
    (tests/test_sim_world.py measures it), what a TurtleBot3's odometry does on a hard floor.
    """

    def __init__(self, pose=(0.0, 0.0, 0.0), seed: int = 0, ticks: int = 4096, radius_error: float = 0.002,
                 separation_error: float = 0.005):
        rng = np.random.default_rng(seed)
        self.radius_left, self.radius_right = WHEEL_RADIUS * (1 + radius_error * rng.standard_normal(2))
        self.separation = WHEEL_SEPARATION * (1 + separation_error * rng.standard_normal())
        self.ticks = ticks
        self.reset(pose)

    def reset(self, pose, wheel_angles=(0.0, 0.0)):
        self.pose = np.array(pose, float)
        self.last_ticks = self._to_ticks(wheel_angles)
        self.twist = np.zeros(2)

    def _to_ticks(self, angles):
        return np.floor(np.asarray(angles, float) / (2 * np.pi) * self.ticks)

    def update(self, wheel_angles, dt: float) -> np.ndarray:
        """Integrate the encoder change since the last update; returns the pose (x, y, theta)."""
        ticks = self._to_ticks(wheel_angles)
        dphi = (ticks - self.last_ticks) * 2 * np.pi / self.ticks
        self.last_ticks = ticks
        d_left, d_right = self.radius_left * dphi[0], self.radius_right * dphi[1]
        ds, dth = (d_left + d_right) / 2, (d_right - d_left) / self.separation
        x, y, th = self.pose
        self.pose = np.array([x + ds * np.cos(th + dth / 2), y + ds * np.sin(th + dth / 2),
                              float(wrap_angle(th + dth))])
        self.twist = np.array([ds, dth]) / dt if dt > 0 else np.zeros(2)
        return self.pose.copy()
