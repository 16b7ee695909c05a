"""Choose the headless OpenGL platform for MuJoCo, once, before `import mujoco`.

Order:
1. MUJOCO_GL, if you set it (egl, osmesa, glfw, ...): respected as it is, and reported with the
   camera renderer (disable: no OpenGL at all, the ray-cast camera); if no context can be made on it,
   the camera falls back to ray casting (MuJoCo reads MUJOCO_GL once, at import, so nothing else can
   be tried in that process).
2. HW2_RENDERER (egl | osmesa | raycast): that backend or a clear error when the camera is made
   ("libEGL not found", "cannot create an EGL context: ...").
3. Otherwise automatic: EGL, else OSMesa, else none (the pure ray-cast camera of
   `hw2lib.sim.render`). A platform counts only if a context can really be made on it: a small
   subprocess (~0.4 s) imports MuJoCo on it and renders 8x8 pixels. The result is cached for the
   process and, through the environment (HW2_GL_AUTO), for its child processes.

Every hw2lib module that imports mujoco imports `hw2lib.sim` first, so this runs before MuJoCo
reads the variable.
"""

import ctypes.util
import os
import subprocess
import sys

from hw2lib.validate import InputError

BACKENDS = ("egl", "osmesa", "raycast")
_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
_LABELS = {"egl": "EGL", "osmesa": "OSMesa", "glfw": "GLFW"}
# What MuJoCo accepts in MUJOCO_GL on Linux (mujoco/rendering/classic/gl_context.py); anything else
# makes `import mujoco` raise, so it is refused here with one line first.
MUJOCO_GL_VALUES = ("egl", "osmesa", "glfw", "glx", "enable", "enabled", "on", "true", "1",
                    "disable", "disabled", "off", "false", "0")
GL_OFF = ("disable", "disabled", "off", "false", "0")  # MuJoCo then loads no OpenGL library at all
AUTO_ENV = "HW2_GL_AUTO"  # set alongside MUJOCO_GL when this module chose it (so children trust it)

REASONS: dict[str, str] = {}  # platform -> why it cannot be used, filled by choose_gl_platform
SOURCE = "automatic"  # how the platform was chosen, for reports
_PROBED: dict[str, str | None] = {}

_PROBE_CODE = """\
import mujoco
r = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
r.render()
r.close()
"""


def label(platform: str) -> str:
    return _LABELS.get(platform, platform)


def library_found(platform: str) -> bool:
    return ctypes.util.find_library(_LIBRARIES[platform]) is not None


def context_error(platform: str, err) -> str:
    """The one-line reason a context could not be made, worded the same everywhere."""
    text = str(err).strip().splitlines()[-1] if str(err).strip() else type(err).__name__
    article = "a" if label(platform) in ("GLFW",) else "an"
    return f"cannot create {article} {label(platform)} context ({text})"


def probe(platform: str) -> str | None:
    """None if MuJoCo can make an OpenGL context on `platform` (egl | osmesa), else the reason."""
    if platform in _PROBED:
        return _PROBED[platform]
    if not library_found(platform):
        reason = f"lib{_LIBRARIES[platform]} not found"
    else:
        env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
        env |= {"MUJOCO_GL": platform, "PYOPENGL_PLATFORM": platform}
        try:
            proc = subprocess.run([sys.executable, "-c", _PROBE_CODE], env=env, capture_output=True, text=True,
                                  timeout=60)
            reason = None if proc.returncode == 0 else context_error(platform, proc.stderr or proc.returncode)
        except (OSError, subprocess.TimeoutExpired) as err:
            reason = context_error(platform, err)
    _PROBED[platform] = reason
    return reason


def requested_backend(environ=None) -> str | None:
    """The backend the user asked for with HW2_RENDERER, or None; a bad value is a clear error."""
    value = (os.environ if environ is None else environ).get("HW2_RENDERER", "").strip().lower()
    if not value:
        return None
    if value not in BACKENDS:
        raise InputError(f"HW2_RENDERER={value!r}: expected one of {', '.join(BACKENDS)}")
    return value


def choose_gl_platform(environ=None, probe_fn=None, library_fn=None) -> str | None:
    """Set MUJOCO_GL (if not set by the user) and return the OpenGL platform MuJoCo will use, or None.

    `environ`, `probe_fn` and `library_fn` default to os.environ, `probe` and `library_found` (tests
    pass fakes). Reasons for platforms passed over are left in REASONS, the choice's origin in SOURCE.
    """
    global SOURCE
    environ = os.environ if environ is None else environ
    probe_fn = probe_fn or probe
    library_fn = library_fn or library_found
    REASONS.clear()
    user_gl = environ.get("MUJOCO_GL", "").strip().lower()
    if environ is os.environ and "mujoco" in sys.modules:  # too late to choose: MuJoCo has read MUJOCO_GL
        SOURCE = f"mujoco was imported before hw2lib.sim, with MUJOCO_GL={user_gl or '(unset: glfw)'}"
        return user_gl or "glfw"
    if user_gl and user_gl not in MUJOCO_GL_VALUES:
        raise InputError(f"MUJOCO_GL={user_gl!r} is not a platform MuJoCo knows: use egl or osmesa, or unset "
                         "it to let hw2lib choose (HW2_RENDERER=raycast needs no OpenGL)")
    if user_gl in GL_OFF:  # no OpenGL in this process: the ray-cast camera only
        SOURCE = f"MUJOCO_GL={user_gl}: no OpenGL"
        return None
    if user_gl:
        if environ.get(AUTO_ENV) == user_gl:
            SOURCE = "automatic, chosen by the parent process"
        else:
            SOURCE = f"MUJOCO_GL={user_gl} from your environment"
        return user_gl
    wanted = requested_backend(environ)
    if wanted == "raycast":
        SOURCE = "HW2_RENDERER=raycast"
        return None
    if wanted:
        SOURCE = f"HW2_RENDERER={wanted}"
        # An explicit request: only the library is checked here; a context that cannot be made is a clear
        # error when the camera is created (see hw2lib.sim.render.choose_backend).
        if not library_fn(wanted):
            REASONS[wanted] = f"lib{_LIBRARIES[wanted]} not found"
            return None
        candidates = [wanted]
    else:
        SOURCE = "automatic"
        candidates = []
        for platform in ("egl", "osmesa"):
            reason = probe_fn(platform)
            if reason is None:
                candidates = [platform]
                break
            REASONS[platform] = reason
    if not candidates:
        return None
    platform = candidates[0]
    environ["MUJOCO_GL"] = platform
    environ[AUTO_ENV] = platform
    # PyOpenGL must agree with MuJoCo; a value inherited from a parent process that used another platform
    # (MuJoCo sets PYOPENGL_PLATFORM at import) would make the import fail.
    environ["PYOPENGL_PLATFORM"] = platform
    return platform
