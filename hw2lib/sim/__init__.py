"""The MuJoCo TurtleBot world: the robot model, worlds, sensors, textures and the renderer.

Importing this package chooses the OpenGL platform *before* MuJoCo is imported (MuJoCo reads
MUJOCO_GL once, at import): see `hw2lib.sim.gl`. Every hw2lib module that imports mujoco lives in
this package or in `hw2lib.datasets` (which imports this package first), so this file has always run
first. The simulator imports no perception code and no dataset.
"""

from hw2lib.sim.gl import choose_gl_platform

GL_PLATFORM = choose_gl_platform()

import mujoco  # noqa: E402,F401  (imported after MUJOCO_GL is set, on purpose)

from hw2lib.lazy import make_lazy  # noqa: E402

# module -> the public names it defines: imported on first use
__getattr__, __all__ = make_lazy(__name__, {
    "hw2lib.sim.simulator": ("TurtleBotSim",),
    "hw2lib.sim.worlds": ("room_world", "signs_world"),
    "hw2lib.sim.scenes": ("random_scene",),
})
