"""The rendered pedestrian windows: the person centred and 96 px tall, crops placed where they should be."""

import numpy as np

from hw2lib.datasets import pedestrian_windows as pw


def test_positives_have_the_person_centred_and_upright():
    """Render one scene's positives and check, with MuJoCo's own segmentation of the same views, that the
    figure's pixels span about 96 of 128 rows and are centred (independent of the crop arithmetic)."""
    from hw2lib.datasets import people, streets
    from hw2lib.sim import textures

    _needs_opengl()
    rng = np.random.default_rng(0)
    bank = textures.TextureBank(0, n=2)
    scene = streets.random_street(rng, bank, n_people=3, kind="plaza")
    import mujoco

    model = scene.model()
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    cam = streets.ViewCamera(model, pw.FRAME[1], pw.FRAME[0])
    renderer = mujoco.Renderer(model, pw.FRAME[0], pw.FRAME[1])
    renderer.enable_segmentation_rendering()
    checked = 0
    for parts in scene.people:
        if pw._positive(scene, model, d, cam, parts, np.random.default_rng(1)) is None:
            continue
        renderer.update_scene(d, "view")
        seg = renderer.render()
        mask = np.isin(seg[..., 0], people.person_geom_ids(model, parts.name)) & (seg[..., 1] == 5)
        rows = np.flatnonzero(mask.any(axis=1))
        window_rows = pw.FRAME[0] / pw.FRAME_MARGIN
        height = (rows[-1] - rows[0] + 1) / window_rows * 128
        assert 0.85 * 96 < height < 1.15 * 96, f"{parts.name}: {height:.0f} px of 128"
        assert abs((rows[-1] + rows[0]) / 2 - (pw.FRAME[0] - 1) / 2) < 0.05 * window_rows
        checked += 1
    renderer.close()
    cam.close()
    assert checked >= 2


def test_crop_window_places_a_known_rectangle():
    image = np.zeros((400, 300, 3), np.uint8)
    image[150:250, 125:175] = 255  # the middle half (rows and columns) of a 200 x 100 px window at (149.5, 199.5)
    window = pw.crop_window(image, (149.5, 199.5), 200.0)
    assert window.shape == (128, 64, 3)
    cols, rows = np.flatnonzero(window[64, :, 0] > 127), np.flatnonzero(window[:, 32, 0] > 127)
    assert (cols[0], cols[-1], rows[0], rows[-1]) == (16, 47, 32, 95)
    turned = pw.crop_window(image, (149.5, 199.5), 200.0, angle=np.pi / 2)  # a quarter turn: 100 x 50 -> 50 x 100
    rows = np.flatnonzero(turned[:, 32, 0] > 127)
    assert abs(rows[-1] - rows[0] + 1 - 32) <= 1




def _needs_opengl():
    import pytest

    from hw2lib.sim import render

    if render.choose_backend() == "raycast":
        pytest.skip("the pedestrian scenes render with OpenGL (EGL or OSMesa), and none is available here")
