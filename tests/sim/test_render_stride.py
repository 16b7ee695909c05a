"""The ray-cast camera with one ray per 2 x 2 pixels against the reference of one ray per pixel."""

import numpy as np
import pytest

from hw2lib.sim.render import Camera
from hw2lib.sim.simulator import TurtleBotSim
from hw2lib.sim.worlds import signs_world


@pytest.mark.parametrize("pose", [(0.15, -1.0, -np.pi / 2), (2.0, -3.0, 2.5), (0.6, -1.2, -2.2)])
def test_two_by_two_rays_give_the_image_of_a_ray_per_pixel(pose):
    world = signs_world()
    sim = TurtleBotSim(world)
    sim.reset(pose)
    ref = Camera(sim.model, backend="raycast", texture_maps=world.texture_maps, ray_stride=1)
    fast = Camera(sim.model, backend="raycast", texture_maps=world.texture_maps, ray_stride=2)
    a, b = ref.render(sim.data).astype(int), fast.render(sim.data).astype(int)
    # every pixel sees the same geom: silhouettes and box edges are cast exactly
    assert np.array_equal(ref._impl.geom_id, fast._impl.geom_id), "a pixel sees another geom with 2 x 2 rays"
    assert fast._impl.n_rays < 0.4 * ref._impl.n_rays, f"{fast._impl.n_rays} rays, expected < 40% of one per pixel"
    diff = np.abs(a - b).max(axis=2)
    assert diff.mean() < 3.0, f"mean difference {diff.mean():.2f} grey levels from a ray per pixel"
    # the sign (a detailed texture) is shaded per pixel: its lettering is unchanged
    red = (a[..., 0] > a[..., 1] + a[..., 2])
    v, u = np.nonzero(red)
    box = (slice(v.min(), v.max() + 1), slice(u.min(), u.max() + 1))
    assert np.abs(a[box] - b[box]).max(axis=2).mean() < 2.0, "the sign differs from a ray per pixel"
    for cam in (ref, fast):
        cam.close()
    sim.close()
    print("2 x 2 rays: same geom per pixel, within 3 grey levels of a ray per pixel")


def test_bad_ray_stride_is_a_clear_error():
    with pytest.raises(ValueError, match="ray_stride 3"):
        Camera(signs_world().model(), backend="raycast", ray_stride=3)


def test_a_still_scene_reuses_the_last_image_and_a_move_renders_anew():
    world = signs_world()
    sim = TurtleBotSim(world)
    sim.reset((0.15, -1.0, -np.pi / 2))
    cam = Camera(sim.model, backend="raycast", texture_maps=world.texture_maps)
    first = cam.render(sim.data)
    again = cam.render(sim.data)
    assert cam._impl.n_rays == 0 and np.array_equal(first, again), "a still scene should reuse the last image"
    sim.reset((0.15, -1.0, -np.pi / 2 + 0.05))
    turned = cam.render(sim.data)
    assert cam._impl.n_rays > 0 and not np.array_equal(turned, first), "a turned camera must render anew"
    fresh = Camera(sim.model, backend="raycast", texture_maps=world.texture_maps)
    assert np.array_equal(fresh.render(sim.data), turned)
    for c in (cam, fresh):
        c.close()
    sim.close()
