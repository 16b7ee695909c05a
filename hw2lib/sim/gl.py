"""Choose the headless OpenGL platform for MuJoCo, once, before `import mujoco`.

Order: the user's MUJOCO_GL if set; else HW2_RENDERER (egl | osmesa | raycast); else EGL when
libEGL is found, else OSMesa when libOSMesa is found, else none (the pure ray-cast camera of
`hw2lib.sim.render` is then used). Every hw2lib module that imports mujoco imports `hw2lib.sim`
first, so this runs before MuJoCo reads the variable.
"""

import ctypes.util
import os

BACKENDS = ("egl", "osmesa", "raycast")
_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}


def _library_found(platform: str) -> bool:
    return ctypes.util.find_library(_LIBRARIES[platform]) is not None


def requested_backend() -> str | None:
    """The backend the user asked for with HW2_RENDERER, or None; a bad value is a clear error."""
    value = os.environ.get("HW2_RENDERER", "").strip().lower()
    if not value:
        return None
    if value not in BACKENDS:
        raise ValueError(f"HW2_RENDERER={value!r}: expected one of {', '.join(BACKENDS)}")
    return value


def choose_gl_platform() -> str | None:
    """Set MUJOCO_GL (if not set) and return the OpenGL platform MuJoCo will use, or None."""
    if os.environ.get("MUJOCO_GL"):
        platform = os.environ["MUJOCO_GL"].lower()
        return platform if platform in _LIBRARIES else None
    wanted = requested_backend()
    if wanted == "raycast":
        return None
    candidates = [wanted] if wanted else ["egl", "osmesa"]
    for platform in candidates:
        if _library_found(platform):
            os.environ["MUJOCO_GL"] = platform
            if platform == "osmesa":
                os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            return platform
    return None
