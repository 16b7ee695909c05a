"""The MuJoCo TurtleBot world: the robot model, worlds, sensors, textures and the renderer.

Importing this package chooses the OpenGL platform *before* MuJoCo is imported (MuJoCo reads
MUJOCO_GL once, at import): see `hw2lib.sim.gl`. Every hw2lib module that imports mujoco lives in
this package or in `hw2lib.datasets` (which imports this package first), so this file has always run
first. The simulator imports no perception code and no dataset.
"""

from hw2lib.sim.gl import choose_gl_platform

GL_PLATFORM = choose_gl_platform()

import mujoco  # noqa: E402,F401  (imported after MUJOCO_GL is set, on purpose)

_LAZY = {"TurtleBotSim": "hw2lib.sim.simulator", "signs_world": "hw2lib.sim.worlds",
         "room_world": "hw2lib.sim.worlds", "random_scene": "hw2lib.sim.scenes"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hw2lib.sim' has no attribute {name!r}")


__all__ = list(_LAZY)
