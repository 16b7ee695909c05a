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
