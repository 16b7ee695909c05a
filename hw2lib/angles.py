"""Angle conventions shared by every module: radians, wrapped to (-pi, pi]."""

import numpy as np


def wrap_angle(a):
    """Wrap angles (scalar or array) to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)
