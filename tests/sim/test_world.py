"""The MuJoCo TurtleBot world: wheel tracking, camera intrinsics, lidar geometry, noise, odometry."""

import numpy as np
import pytest

from hw2lib.sim.gl import BACKENDS
from hw2lib.sim.render import Camera, choose_backend
from hw2lib.sim.sensors import Lidar, wrap_angle
from hw2lib.sim.simulator import TurtleBotSim
from hw2lib.sim.turtlebot import CAMERA_OFFSET, MAX_ANGULAR, MAX_LINEAR, MAX_WHEEL_SPEED, twist_to_wheel_speeds
from hw2lib.sim.worlds import World, room_world, signs_world

TWISTS = [(0.1, 0.0), (0.22, 0.0), (0.15, 0.5), (0.0, 2.0), (0.05, -1.5), (-0.1, 0.3), (0.0, -2.75)]


@pytest.fixture(scope="module")
def sim():
    s = TurtleBotSim(signs_world())
    yield s
    s.close()


def steady_twist(sim, v, om, settle=1.5, average=1.0):
    sim.reset((0, 0, 0))
    sim.set_cmd_vel(v, om)
    sim.step(settle)
    samples = []
    for _ in range(20):
        sim.step(average / 20)
        samples.append(sim.velocity())
    return np.mean(samples, axis=0)


@pytest.mark.parametrize("v,om", TWISTS)
def test_twist_tracked_within_5_percent(sim, v, om):
    measured = steady_twist(sim, v, om)
    for want, got, scale in [(v, measured[0], MAX_LINEAR), (om, measured[1], MAX_ANGULAR)]:
        # 5% of the command, with a floor of 1% of the range for commands of zero
        assert abs(got - want) <= max(0.05 * abs(want), 0.01 * scale), (v, om, measured)


def test_commands_beyond_limits_are_saturated(sim):
    v, om = sim.set_cmd_vel(1.0, 0.0)
    assert v == pytest.approx(MAX_LINEAR)
    v, om = sim.set_cmd_vel(0.0, -10.0)
    assert abs(om) <= MAX_ANGULAR
    v, om = sim.set_cmd_vel(0.2, 1.0)  # each fine alone, together too fast for the outer wheel
    wheels = np.abs(twist_to_wheel_speeds(v, om))
    assert wheels.max() == pytest.approx(MAX_WHEEL_SPEED) and om / v == pytest.approx(1.0 / 0.2)
    measured = steady_twist(sim, 1.0, 0.0)
    assert measured[0] <= MAX_LINEAR * 1.01


def world_with_markers(points, radius=0.03) -> World:
    """The signs world with small red balls at `points` (everything else has R <= G + B)."""
    world = signs_world()
    balls = "".join(f'<geom type="sphere" size="{radius}" pos="{x} {y} {z}" rgba="1 0 0 1" '
                    f'contype="0" conaffinity="0"/>' for x, y, z in points)
    world.xml = world.xml.replace("</worldbody>", balls + "</worldbody>")
    world.xml = world.xml.replace('material="stop_mat"', 'rgba="0.5 0.5 0.5 1"')
    return world


def project_with_K(K, cam_pos, cam_mat, point):
    """Pinhole projection with CameraInfo's K of a world point; the optical frame is MuJoCo's (x, -y, -z)."""
    p_cam = cam_mat.T @ (np.asarray(point) - cam_pos)
    X, Y, Z = p_cam[0], -p_cam[1], -p_cam[2]
    uvw = K @ np.array([X, Y, Z])
    return uvw[:2] / uvw[2]


BACKEND_PARAMS = [b for b in BACKENDS if b == "raycast" or b == choose_backend()]


K_MARKERS = [(1.5, 0.0, 0.198), (1.2, 0.45, 0.35), (1.0, -0.5, 0.05), (2.0, 0.9, 0.6), (1.4, -0.6, 0.5),
             (1.0, -0.7, 0.85), (1.0, 0.72, 0.85), (1.0, 0.72, 0.05)]


def k_projection_errors(backend) -> list[float]:
    """Pixel error of each marker's K projection against the centroid of the red blob matched to it.

    Markers and blobs are matched one-to-one (Hungarian assignment on distance), so two markers can
    never both claim the same blob. Used in-process and, for a second GL platform, in a subprocess.
    """
    from scipy import ndimage
    from scipy.optimize import linear_sum_assignment

    from hw2lib.ros.messages import camera_info

    # Points ahead of the robot at (0, 0, 0), from the image centre out to ~20 px from its corners.
    sim = TurtleBotSim(world_with_markers(K_MARKERS), renderer=backend)
    sim.reset((0, 0, 0))
    cam = sim.camera
    assert cam.backend == backend
    info = camera_info(0.0, cam.K, cam.width, cam.height)
    K = np.asarray(info.k).reshape(3, 3)
    assert len(info.k) == 9 and len(info.p) == 12
    assert np.allclose(np.asarray(info.p).reshape(3, 4)[:, :3], K)
    cam_id = cam.camera_id
    cam_pos, cam_mat = sim.data.cam_xpos[cam_id], sim.data.cam_xmat[cam_id].reshape(3, 3)
    assert np.allclose(cam_pos, CAMERA_OFFSET, atol=2e-3)  # the original frame offset from the base
    rgb = sim.image().astype(int)
    sim.close()
    red = (rgb[..., 0] > rgb[..., 1] + rgb[..., 2])
    labels, n = ndimage.label(red)
    centroids = np.array(ndimage.center_of_mass(red, labels, range(1, n + 1)))[:, ::-1]  # (u, v)
    assert n == len(K_MARKERS), f"{backend}: {n} red blobs for {len(K_MARKERS)} markers"
    projected = np.array([project_with_K(K, cam_pos, cam_mat, p) for p in K_MARKERS])
    cost = np.linalg.norm(projected[:, None, :] - centroids[None, :, :], axis=2)
    rows, cols = linear_sum_assignment(cost)
    assert len(set(cols)) == len(K_MARKERS)
    return [float(e) for e in cost[rows, cols]]


@pytest.mark.parametrize("backend", BACKEND_PARAMS)
def test_camera_info_K_projects_within_one_pixel(backend):
    errors = k_projection_errors(backend)
    assert max(errors) < 1.0, f"{backend}: K projection errors {np.round(errors, 3)} px"


def test_camera_info_K_projects_within_one_pixel_on_osmesa():
    """The same check on OSMesa, in its own process (MuJoCo fixes its GL platform at import)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from hw2lib.sim import gl

    if not gl.library_found("osmesa"):
        pytest.skip("libOSMesa not found (apt install libosmesa6)")
    reason = gl.probe("osmesa")
    if reason is not None:
        pytest.skip(f"OSMesa: {reason}")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "HW2_GL_AUTO")} | {"HW2_RENDERER": "osmesa"}
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); from test_world import k_projection_errors; "
            "print(json.dumps(k_projection_errors('osmesa')))")
    proc = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent)], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-1500:]
    errors = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(errors) == len(K_MARKERS) and max(errors) < 1.0, f"osmesa: K projection errors {errors} px"


ROOM_POSES = [(5.0, 5.0, 0.0), (4.0, 9.0, 1.0), (7.0, 2.0, -2.5), (1.2, 3.0, 0.7), (6.5, 6.5, 3.0)]


@pytest.mark.parametrize("pose", ROOM_POSES)
def test_room_scan_agrees_with_lidar_ray_caster(pose):
    from hw2lib import room

    sim = TurtleBotSim(room_world(start=pose), lidar_noise=0.0)
    sim.reset(pose)
    ranges = sim.lidar.true_ranges(sim.data)
    origin = sim.lidar.origin(sim.data)
    theta = wrap_angle(pose[2] + sim.lidar.angles)
    expected = room.cast_scan(origin[:2], theta)
    finite = np.isfinite(expected)
    assert np.array_equal(finite, np.isfinite(ranges))
    error = np.abs(ranges[finite] - expected[finite])
    assert error.max() < 0.01, f"max |sim - hw2lib.room| = {error.max():.4f} m at {pose}"


def test_lidar_noise_is_seeded_and_gaussian():
    world = room_world()
    scans = []
    for seed in (3, 3, 4):
        sim = TurtleBotSim(world, seed=seed)
        sim.reset((5, 5, 0))
        scans.append(np.array([sim.scan() for _ in range(20)]))
    assert np.array_equal(scans[0], scans[1])
    assert not np.array_equal(scans[0], scans[2])
    truth = TurtleBotSim(world, lidar_noise=0.0)
    truth.reset((5, 5, 0))
    residual = scans[0] - truth.lidar.true_ranges(truth.data)[None, :]
    assert 0.008 < residual.std() < 0.012 and abs(residual.mean()) < 0.002


def test_invalid_returns_follow_rep_117():
    sim = TurtleBotSim(signs_world())
    # The lidar 5 cm from the yard's west wall (x = -1.5) facing it; a 2 m range so far beams find nothing.
    lidar = Lidar(sim.model, range_max=2.0, noise_std=0.0)
    sim.reset((-1.5 + 0.05 - 0.032, 0.0, np.pi))  # facing -x, the lidar sits 0.032 m behind the base
    ranges = lidar.scan(sim.data)
    assert ranges[0] == -np.inf  # straight ahead: the wall, closer than range_min
    assert ranges[180] == np.inf  # behind: the far wall is 5 m away, beyond range_max
    assert np.isfinite(ranges).any()


def drive_and_measure_drift(world, seed, odometry=None, seconds_per_leg=3):
    """Drive arcs (~4.4 m) in the open; returns (odometry position error m, distance travelled m, end odometry)."""
    sim = TurtleBotSim(world, seed=seed)
    if odometry is not None:
        sim.odometry = odometry
    sim.reset((5.0, 5.0, 0.0))
    travelled, last = 0.0, sim.pose()[:2]
    for v, om in [(0.2, 0.0), (0.1, 0.8), (0.2, -0.4)] * 3:
        sim.set_cmd_vel(v, om)
        for _ in range(30 * seconds_per_leg):
            sim.step(1 / 30)
            sim.update_odometry(1 / 30)
            pose = sim.pose()[:2]
            travelled, last = travelled + np.hypot(*(pose - last)), pose
    return float(np.hypot(*(sim.odometry.pose[:2] - sim.pose()[:2]))), travelled, sim.odometry.pose.copy()


# Wheel odometry of a small differential-drive robot on a hard floor drifts a few per cent of the distance
# travelled (TurtleBot3: ~1-4 %/m, growing with turns); WheelOdometry's calibration errors (wheel radii
# 0.2 %, separation 0.5 %) plus the physics' wheel slip land there. Measured on this path: mean 2.9 %/m over
# seeds 0-5 (worst seed 8.2 %/m); a perfect calibration still drifts 1.8 %/m (slip).
DRIFT_PER_METRE_BAND = (0.01, 0.04)


def test_odometry_drift_per_metre_is_realistic_and_deterministic():
    from hw2lib.sim.sensors import WheelOdometry

    world = room_world()
    runs = [drive_and_measure_drift(world, seed) for seed in range(6)]
    per_metre = np.array([drift / travelled for drift, travelled, _ in runs])
    assert all(4.0 < travelled < 5.0 for _, travelled, _ in runs)
    lo, hi = DRIFT_PER_METRE_BAND
    assert lo < per_metre.mean() < hi, f"mean odometry drift {per_metre.mean():.2%}/m, outside {lo:.0%}-{hi:.0%}/m"
    assert per_metre.max() < 0.10, per_metre  # no seed wildly off
    again = drive_and_measure_drift(world, 0)
    assert np.array_equal(again[2], runs[0][2]) and not np.array_equal(runs[0][2], runs[1][2])  # seeded
    # A perfectly calibrated odometry still drifts (wheel slip in the physics), but less.
    perfect = drive_and_measure_drift(world, 0, WheelOdometry((5.0, 5.0, 0.0), radius_error=0, separation_error=0))
    assert perfect[0] / perfect[1] < per_metre.mean()


def test_raycast_camera_sees_the_stop_sign():
    sim = TurtleBotSim(signs_world(), renderer="raycast")
    sim.reset((0.15, -1.0, -np.pi / 2))
    rgb = sim.image().astype(int)
    red = rgb[..., 0] > rgb[..., 1] + rgb[..., 2]
    v, u = np.nonzero(red)
    assert red.sum() > 500 and abs(u.mean() - 149.5) < 10  # the sign, centred ahead
    white_inside = (rgb[v.min():v.max(), u.min():u.max()].min(axis=2) > 200).mean()
    assert white_inside > 0.1  # the STOP lettering and border are drawn from the texture


def test_raycast_rays_go_through_their_pixels():
    """The ray-cast camera's ray of pixel (u, v), followed into the world, projects back onto (u, v)
    through the camera's K (`world_to_pixel`): one camera model for rays and projections."""
    sim = TurtleBotSim(signs_world(), renderer="raycast")
    sim.reset((0.3, -0.2, 0.7))
    cam = sim.camera
    rays = cam._impl.rays_cam  # MuJoCo camera axes, one per pixel, row by row
    R = sim.data.cam_xmat[cam.camera_id].reshape(3, 3)
    points = sim.data.cam_xpos[cam.camera_id] + 2.5 * rays @ R.T
    uv, z = cam.world_to_pixel(sim.data, points)
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    sim.close()
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
    assert np.all(z > 0)
    np.testing.assert_allclose(uv, np.column_stack([u.ravel(), v.ravel()]), atol=1e-9)


@pytest.mark.parametrize("pose", [(0.15, -1.0, -np.pi / 2), (0.0, 0.0, -1.3), (0.6, -1.2, -2.2)])
def test_stop_sign_label_box_matches_its_red_pixels(pose):
    from hw2lib.sim.worlds import STOP_SIGN_POSE, stop_sign_outline

    sim = TurtleBotSim(signs_world())
    sim.reset(pose)
    box = sim.camera.bounding_box(sim.data, stop_sign_outline(STOP_SIGN_POSE))
    rgb = sim.image().astype(int)
    v, u = np.nonzero(rgb[..., 0] > rgb[..., 1] + rgb[..., 2])
    assert box is not None and len(u) > 50
    # The face's red region lies inside its outline, up to the white border ring (~12% of the radius).
    ymin, xmin, ymax, xmax = box
    assert xmin - 1 <= u.min() and u.max() <= xmax + 1 and ymin - 1 <= v.min() and v.max() <= ymax + 1
    assert (u.max() - u.min()) > 0.7 * (xmax - xmin) and (v.max() - v.min()) > 0.7 * (ymax - ymin)


@pytest.mark.parametrize("scene,poses", [("signs", [(0, 0, 0), (0.5, -1, -1.2), (2.0, -3.0, 2.5), (0.5, 0.5, 1.57)]),
                                         ("scene8", [(0, 0, 1.0)]), ("room", [(5, 5, 0), (2, 3, 1)])])
def test_raycast_camera_matches_mujocos_render_on_floor_and_walls(scene, poses):
    """The ray-cast camera places plane and wall textures where MuJoCo's OpenGL renderer does."""
    import mujoco

    if choose_backend() not in ("egl", "osmesa"):
        pytest.skip("no OpenGL renderer (EGL or OSMesa) in this process to compare with")
    from hw2lib.sim.scenes import random_scene

    world = {"signs": signs_world, "room": room_world, "scene8": lambda: random_scene(8)}[scene]()
    sim = TurtleBotSim(world)
    ray = Camera(sim.model, backend="raycast", texture_maps=world.texture_maps)
    floor = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    walls = [g for g in range(sim.model.ngeom)
             if (mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith("wall")]
    for pose in poses:
        sim.reset(pose)
        gl_image, ray_image = sim.image().astype(float).mean(axis=2), ray.render(sim.data).astype(float).mean(axis=2)
        geom = ray._impl.geom_id.reshape(ray_image.shape)
        for name, region in [("floor", geom == floor), ("walls", np.isin(geom, walls))]:
            if region.sum() < 2000:
                continue
            r = np.corrcoef(gl_image[region], ray_image[region])[0, 1]
            assert r > 0.8, f"{scene} {pose} {name}: correlation {r:.3f} of the ray-cast and OpenGL renders"
    ray.close()
    sim.close()


def test_bad_renderer_is_a_clear_error():
    with pytest.raises(ValueError, match="expected one of"):
        Camera(signs_world().model(), backend="vulkan")


@pytest.mark.parametrize("request_name,expect", [("", None), ("raycast", "raycast"), ("bogus", "error")])
def test_backend_choice_happens_before_mujoco_import(request_name, expect):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"} | {"HW2_RENDERER": request_name}
    code = ("import sys, os; import hw2lib.sim; from hw2lib.sim.render import choose_backend; "
            "print(os.environ.get('MUJOCO_GL', '-'), choose_backend())")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    if expect == "error":
        assert proc.returncode != 0 and "HW2_RENDERER='bogus'" in proc.stderr
        return
    platform, backend = proc.stdout.split()
    if expect == "raycast":
        assert (platform, backend) == ("-", "raycast")
    else:
        assert platform in ("egl", "osmesa", "-") and backend in BACKENDS


@pytest.fixture
def gl_state(monkeypatch):
    """hw2lib.sim.gl's module state, restored after a test that calls choose_gl_platform with fakes."""
    from hw2lib.sim import gl

    monkeypatch.setattr(gl, "SOURCE", gl.SOURCE)
    saved = dict(gl.REASONS)
    yield gl
    gl.REASONS.clear()
    gl.REASONS.update(saved)


def test_automatic_choice_falls_back_egl_osmesa_raycast(gl_state):
    gl = gl_state
    no_egl_context = {"egl": gl.context_error("egl", "EGL_NOT_INITIALIZED"), "osmesa": None}
    env = {}
    assert gl.choose_gl_platform(env, probe_fn=no_egl_context.get) == "osmesa"  # libEGL there, no context
    assert env["MUJOCO_GL"] == "osmesa" and env["PYOPENGL_PLATFORM"] == "osmesa"
    assert gl.REASONS == {"egl": "cannot create an EGL context (EGL_NOT_INITIALIZED)"}
    nothing = {"egl": "libEGL not found", "osmesa": "libOSMesa not found"}
    env = {}
    assert gl.choose_gl_platform(env, probe_fn=nothing.get) is None and "MUJOCO_GL" not in env
    assert gl.REASONS == nothing
    env = {}
    env = {"PYOPENGL_PLATFORM": "osmesa"}  # inherited from a parent that used OSMesa
    assert gl.choose_gl_platform(env, probe_fn=lambda p: None) == "egl" and env["MUJOCO_GL"] == "egl"
    assert env["PYOPENGL_PLATFORM"] == "egl"


def test_explicit_requests_and_user_mujoco_gl(gl_state):
    gl = gl_state
    def never(platform):
        raise AssertionError("no probe for an explicit choice")

    env = {"MUJOCO_GL": "glfw"}  # the user's own MUJOCO_GL is respected, whatever it is
    assert gl.choose_gl_platform(env, probe_fn=never) == "glfw" and "MUJOCO_GL=glfw" in gl.SOURCE
    env = {"HW2_RENDERER": "egl"}
    assert gl.choose_gl_platform(env, probe_fn=never, library_fn=lambda p: False) is None
    assert gl.REASONS == {"egl": "libEGL not found"}
    env = {"MUJOCO_GL": "egl", gl.AUTO_ENV: "egl"}  # chosen by a parent process: trusted
    assert gl.choose_gl_platform(env, probe_fn=never) == "egl" and "parent" in gl.SOURCE


def test_the_real_probe_finds_what_is_installed():
    from hw2lib.sim import gl

    for platform in ("egl", "osmesa"):
        reason = gl.probe(platform)
        if gl.library_found(platform):
            assert reason is None or reason.startswith(f"cannot create an {gl.label(platform)} context"), reason
        else:
            assert reason == f"lib{gl._LIBRARIES[platform]} not found"


def _run_python(code, **env_changes):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "HW2_RENDERER", "HW2_GL_AUTO")}
    env |= env_changes
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)


def test_hw2_renderer_egl_without_libegl_says_so():
    code = ("import ctypes.util; find = ctypes.util.find_library; "
            "ctypes.util.find_library = lambda name: None if name == 'EGL' else find(name); "
            "import hw2lib.sim; from hw2lib.sim.render import choose_backend; choose_backend()")
    proc = _run_python(code, HW2_RENDERER="egl")
    assert proc.returncode != 0
    assert "ValueError: HW2_RENDERER=egl: libEGL not found" in proc.stderr, proc.stderr[-500:]


def test_users_mujoco_gl_is_respected_and_reported():
    code = ("import hw2lib.sim, os; from hw2lib.sim.render import choose_backend; "
            "print(os.environ['MUJOCO_GL'], hw2lib.sim.GL_PLATFORM, choose_backend())")
    proc = _run_python(code, MUJOCO_GL="glfw", DISPLAY="")
    assert proc.returncode == 0, proc.stderr[-500:]
    mujoco_gl, platform, backend = proc.stdout.split()
    assert (mujoco_gl, platform) == ("glfw", "glfw") and backend in ("glfw", "raycast")
    if backend == "raycast":  # no display here: said so, naming the user's setting
        assert "MUJOCO_GL=glfw from your environment" in proc.stderr and "cannot create a GLFW context" in proc.stderr


def test_lidar_plane_cuts_the_stop_sign_board_as_documented():
    import inspect

    import mujoco

    from hw2lib.sim import worlds
    from hw2lib.sim.turtlebot import LIDAR_OFFSET
    from hw2lib.sim.worlds import SIGN_CENTRE_HEIGHT, SIGN_RADIUS

    sim = TurtleBotSim(signs_world(), lidar_noise=0.0)
    sim.reset((0.15, -1.0, -np.pi / 2))  # 1 m in front of the sign, facing it
    z = sim.lidar.origin(sim.data)[2]
    assert z == pytest.approx(LIDAR_OFFSET[2] + 0.001, abs=1e-3)
    half = SIGN_RADIUS * np.cos(np.pi / 8)  # the octagon's flat top and bottom
    assert SIGN_CENTRE_HEIGHT - half < z < SIGN_CENTRE_HEIGHT + half
    assert f"lidar plane ({LIDAR_OFFSET[2]:.3f} m" in inspect.getsource(worlds)  # the comment says the same
    ranges = sim.lidar.true_ranges(sim.data)
    board = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "stop_sign_board")
    assert sim.lidar._geom[0] == board  # the beam straight ahead hits the board, 3.2 cm more for the lidar offset
    assert ranges[0] == pytest.approx(1.0 + 0.032 - 0.01, abs=0.005)


def test_top_view_draws_the_stop_sign_red_and_labelled():
    import matplotlib.pyplot as plt

    from hw2lib.sim import plots
    from hw2lib.sim.topview import footprints

    sim = TurtleBotSim(signs_world())
    signs = [f for f in footprints(sim.model, sim.data) if f.get("label") == "stop sign"]
    assert len(signs) == 1
    r, g, b = signs[0]["rgba"][:3]
    assert r > g + b  # red, not the material's white
    assert np.allclose(signs[0]["xy"].mean(axis=0), (0.15, -2.0), atol=0.02)
    fig, ax = plt.subplots()
    plots.draw_world(ax, sim)
    assert "stop sign" in [t.get_text() for t in ax.texts]
    plt.close(fig)
