"""Problem 0's checks, one set for the notebook's check cells and `hw2 grade P0`.

The parking law is judged by geometry and by its closed loop on the unicycle x' = V cos th,
y' = V sin th, th' = om (the robot's kinematics, integrated exactly over each 0.1 s control period as
the 10 Hz node holds its command), never against a copy of the law: it must bring the robot within
RHO_STOP of the goal from every start, within the saturation limits, with the signs geometry gives.
"""

import numpy as np

from hw2lib.handout import CheckFailed, check
from hw2lib.robot import pose_controller as pc

STARTS = [(-1.0, 0.0, 0.0), (2.0, 1.0, np.pi), (0.5, -1.5, 1.0), (-2.0, -2.0, -2.5), (0.0, 2.5, -np.pi / 2),
          (1.0, 0.3, 2.0), (-0.6, 0.8, -1.2), (2.5, -2.5, 0.5)]
GOAL = (0.0, 0.0, 0.0)
DT = 1.0 / pc.RATE
T_MAX = 150.0


def _command(pose, goal):
    out = pc.get_ctrl_output(tuple(float(v) for v in pose), goal)
    try:
        V, om = (float(v) for v in out)
    except (TypeError, ValueError):
        raise CheckFailed(f"get_ctrl_output should return (V, om), two numbers; got {type(out).__name__}") from None
    if not (np.isfinite(V) and np.isfinite(om)):
        raise CheckFailed(f"get_ctrl_output gave V = {V}, om = {om} at pose {np.round(pose, 3).tolist()}: not finite "
                          "(sin(alpha) / alpha at alpha = 0 is 1)")
    return V, om


def _step(pose, V, om):
    """The unicycle over one control period with (V, om) held: exact arcs."""
    x, y, th = pose
    if abs(om) < 1e-9:
        return np.array([x + V * DT * np.cos(th), y + V * DT * np.sin(th), th])
    th2 = th + om * DT
    return np.array([x + V / om * (np.sin(th2) - np.sin(th)), y - V / om * (np.cos(th2) - np.cos(th)), th2])


def _drive(start):
    pose, steps = np.array(start, float), int(T_MAX / DT)
    for k in range(steps):
        V, om = _command(pose, GOAL)
        if abs(V) > pc.V_MAX + 1e-9 or abs(om) > pc.OM_MAX + 1e-9:
            raise CheckFailed(f"from start {start}: command V = {V:.3f}, om = {om:.3f}; expected |V| <= {pc.V_MAX} "
                              f"m/s and |om| <= {pc.OM_MAX} rad/s (saturate)")
        if np.hypot(*pose[:2]) < pc.RHO_STOP:
            if V != 0.0 or om != 0.0:
                raise CheckFailed(f"within {pc.RHO_STOP} m of the goal the law should stop (V = om = 0); got "
                                  f"V = {V:.3g}, om = {om:.3g}")
            return k * DT
        pose = _step(pose, V, om)
    raise CheckFailed(f"from start {start} the unicycle driven by get_ctrl_output is still {np.hypot(*pose[:2]):.2f} m "
                      f"from the goal after {T_MAX:.0f} s; expected within {pc.RHO_STOP} m (check the signs of "
                      "alpha and delta, and wrap them to (-pi, pi])")


@check("P0 (v) get_ctrl_output", timeout=60)
def check_parking_law() -> str:
    V, om = _command((-0.25, 0.0, 0.0), GOAL)
    if abs(V - pc.K1 * 0.25) > 1e-9 or abs(om) > 1e-9:
        raise CheckFailed(f"goal 0.25 m straight ahead, same heading: expected V = K1 rho = {pc.K1 * 0.25:.3f} m/s "
                          f"and om = 0; got V = {V:.4g}, om = {om:.4g}")
    V, om = _command((0.25, 0.0, 0.0), GOAL)
    if not V < 0:
        raise CheckFailed(f"goal 0.25 m straight behind the robot: expected V < 0 (V = K1 rho cos(alpha), alpha = pi); "
                          f"got V = {V:.4g}")
    V, om = _command((0.0, -1.0, 0.0), (0.0, 0.0, np.pi / 2))
    if not om > 0:
        raise CheckFailed(f"goal 1 m to the robot's left: expected om > 0 (turn left); got om = {om:.4g}")
    times = [_drive(start) for start in STARTS]
    return (f"reaches within {pc.RHO_STOP} m of the goal from {len(STARTS)} starts (unicycle, 10 Hz) in at most "
            f"{max(times):.0f} s, saturated, signs as geometry gives")
