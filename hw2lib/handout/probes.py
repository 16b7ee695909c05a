"""Small library functions the checks run where the student's code runs.

Each calls a student function in a way one proxied call cannot carry (autograd through the
student's expression) and returns plain values, which the check then judges against its own
ground truth. In a notebook they run in the kernel; under `hw2 grade` the judge sends them to the
worker whole (:data:`hw2lib.handout.checks.REMOTE_LIBRARY`), so what they return is the student's
side of the story, never a verdict.
"""

from __future__ import annotations

import numpy as np


def svm_loss_gradients(y_est, y, W, lam: float):
    """(loss, hinge, dL/dy_est, dL/dW) of the student's ``svm_loss`` by autograd; the gradients are
    None when the loss is not a differentiable torch expression of its inputs."""
    import torch

    from hw2lib.pedestrians import svm

    y_est = torch.as_tensor(np.asarray(y_est, np.float32)).requires_grad_(True)
    W = torch.as_tensor(np.asarray(W, np.float32)).requires_grad_(True)
    loss, hinge = svm.svm_loss(y_est, torch.as_tensor(np.asarray(y, np.float32)), W, lam)
    loss_value, hinge_value = float(torch.as_tensor(loss).detach()), float(torch.as_tensor(hinge).detach())
    if not (isinstance(loss, torch.Tensor) and loss.requires_grad):
        return loss_value, hinge_value, None, None
    d_y, d_W = torch.autograd.grad(loss, [y_est, W], allow_unused=True)
    zero_y, zero_W = np.zeros(tuple(y_est.shape), np.float32), np.zeros(tuple(W.shape), np.float32)
    return (loss_value, hinge_value, zero_y if d_y is None else d_y.numpy(), zero_W if d_W is None else d_W.numpy())


def unicycle_step(pose, V: float, om: float, dt: float) -> np.ndarray:
    """The unicycle x' = V cos th, y' = V sin th, th' = om over ``dt`` with (V, om) held: exact arcs."""
    x, y, th = (float(v) for v in pose)
    if abs(om) < 1e-9:
        return np.array([x + V * dt * np.cos(th), y + V * dt * np.sin(th), th])
    th2 = th + om * dt
    return np.array([x + V / om * (np.sin(th2) - np.sin(th)), y - V / om * (np.cos(th2) - np.cos(th)), th2])


def unicycle_rollout(start, goal, dt: float, steps: int, rho_stop: float) -> tuple[np.ndarray, np.ndarray]:
    """(poses (K, 3), commands (K, 2)): the unicycle driven by the student's ``get_ctrl_output`` from
    ``start``, one command per control period, until a pose within ``rho_stop`` of the goal (its
    command the last row) or ``steps`` commands."""
    from hw2lib.robot import pose_controller as pc

    pose, poses, commands = np.array(start, float), [], []
    for _ in range(steps):
        V, om = (float(v) for v in pc.get_ctrl_output(tuple(float(v) for v in pose), goal))
        poses.append(pose)
        commands.append((V, om))
        if np.hypot(pose[0] - goal[0], pose[1] - goal[1]) < rho_stop or not (np.isfinite(V) and np.isfinite(om)):
            break
        pose = unicycle_step(pose, V, om, dt)
    return np.array(poses), np.array(commands)


def commands_at(poses, goal) -> np.ndarray:
    """The student's ``get_ctrl_output`` at each pose (K, 3): commands (K, 2)."""
    from hw2lib.robot import pose_controller as pc

    return np.array([[float(v) for v in pc.get_ctrl_output(tuple(float(v) for v in pose), goal)] for pose in poses])


def train_steps(W, b, x, y, learning_rate: float, steps: int) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
    """(loss, accuracy, W, b) after each of ``steps`` calls of the student's ``train_step`` on one
    ``FinalLayer`` that starts at (W, b): the calls share the layer, so gradients left over from one
    step reach the next, as in a training loop."""
    import torch

    from hw2lib.transfer.retrain import FinalLayer, train_step

    W, b = np.asarray(W, np.float32), np.asarray(b, np.float32)
    layer = FinalLayer(*W.shape)
    with torch.no_grad():
        layer.W.copy_(torch.from_numpy(W))
        layer.b.copy_(torch.from_numpy(b))
    x, y = torch.as_tensor(np.asarray(x, np.float32)), torch.as_tensor(np.asarray(y, np.int64))
    out = []
    for _ in range(steps):
        loss, accuracy = train_step(layer, x, y, learning_rate)
        out.append((float(loss), float(accuracy), layer.W.detach().numpy().copy(), layer.b.detach().numpy().copy()))
    return out
