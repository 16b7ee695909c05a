"""The articulated figures: seeded, grounded, matte, and boxed where the renderer draws them."""

# isort: skip_file
import numpy as np
import pytest

import hw2lib.sim  # noqa: F401  (first: hw2lib.sim chooses the OpenGL platform before MuJoCo is imported)
from hw2lib.datasets import people
from hw2lib.sim.render import Camera
import mujoco


def _world(persons, poses):
    parts = [people.person_parts(p, pose, f"person{i}") for i, (p, pose) in enumerate(zip(persons, poses, strict=True))]
    xml = f"""<mujoco><compiler angle="degree"/><visual><quality offsamples="0"/></visual>
    <asset>{''.join(q.assets_xml for q in parts)}</asset>
    <worldbody><light directional="true" dir="0.3 0.2 -1"/>
      <geom name="floor" type="plane" size="20 20 0.1" rgba="0.5 0.5 0.5 1"/>
      <camera name="camera" pos="0 0 1.3" xyaxes="0 -1 0 0.15 0 1" fovy="60"/>
      {''.join(q.body_xml for q in parts)}</worldbody></mujoco>"""
    assets = {k: v for q in parts for k, v in q.assets.items()}
    model = mujoco.MjModel.from_xml_string(xml, assets)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_same_rng_same_person_same_xml():
    a, b = people.random_person(np.random.default_rng(5)), people.random_person(np.random.default_rng(5))
    assert a == b
    pa, pb = people.person_parts(a, (1, 2, 0.3), "p"), people.person_parts(b, (1, 2, 0.3), "p")
    assert pa.body_xml == pb.body_xml and pa.assets == pb.assets
    assert people.random_person(np.random.default_rng(6)) != a


def test_random_people_vary_in_pose_build_and_looks():
    rng = np.random.default_rng(0)
    crowd = [people.random_person(rng) for _ in range(60)]
    assert {p.kind for p in crowd} == set(people.POSE_KINDS)
    assert np.ptp([p.height for p in crowd]) > 0.3 and np.ptp([p.build for p in crowd]) > 0.2
    assert len({p.top for p in crowd}) > 40 and len({p.hair_style for p in crowd}) >= 3
    walking = [p for p in crowd if p.kind == "walking"]
    assert max(abs(p.hip[0] - p.hip[1]) for p in walking) > 0.4  # legs apart in some strides
    with pytest.raises(ValueError, match="person kind"):
        people.random_person(rng, kind="dancing")


@pytest.mark.parametrize("kind", people.POSE_KINDS)
def test_figures_stand_on_the_floor_at_their_height_and_are_matte(kind):
    rng = np.random.default_rng(1)
    crowd = [people.random_person(rng, kind=kind) for _ in range(6)]
    model, data = _world(crowd, [(4, -3 + i, rng.uniform(-np.pi, np.pi)) for i in range(6)])
    for i, p in enumerate(crowd):
        z = people.person_points(model, data, f"person{i}")[:, 2]
        assert abs(z.min()) < 0.02 * p.height, f"{kind} person {i}: lowest point {z.min():.3f} m, not on the floor"
        assert 0.93 * p.height < z.max() < 1.05 * p.height, f"{kind} person {i}: top {z.max():.3f} m, H {p.height}"
    assert model.nmat and (model.mat_specular <= people.SPECULAR + 1e-9).all()


def test_pixel_box_matches_the_rendered_figure():
    """The projected box of each figure against the pixels the renderer labels with its geoms."""
    rng = np.random.default_rng(2)
    crowd = [people.random_person(rng) for _ in range(3)]
    model, data = _world(crowd, [(5, 1.2, 2.0), (4, 0, np.pi), (6, -1.3, 0.5)])
    camera = Camera(model, width=320, height=240, hidden_groups=())
    if camera.backend == "raycast":
        camera.render(data)
        geom = camera._impl.geom_id.reshape(240, 320)
    else:
        renderer = mujoco.Renderer(model, 240, 320)
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, "camera")
        seg = renderer.render()
        renderer.close()
        geom = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
    camera.close()
    for i in range(3):
        mask = np.isin(geom, people.person_geom_ids(model, f"person{i}"))
        v, u = np.nonzero(mask)
        ymin, xmin, ymax, xmax = people.person_pixel_box(camera, data, f"person{i}")
        # The box holds every pixel of the figure and is at most a few pixels larger (surface samples).
        assert ymin <= v.min() + 0.5 and xmin <= u.min() + 0.5 and ymax >= v.max() - 0.5 and xmax >= u.max() - 0.5
        assert max(v.min() - ymin, u.min() - xmin, ymax - v.max(), xmax - u.max()) < 4, f"person {i}"
