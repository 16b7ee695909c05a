"""The MuJoCo TurtleBot world: robot model, worlds, sensors and rendering.

Importing this package chooses the OpenGL platform *before* MuJoCo is imported (MuJoCo reads
MUJOCO_GL once, at import): see `hw2lib.sim.gl`. Every hw2lib module that imports mujoco lives in
this package, so this file has always run first. The simulator never imports perception code.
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
