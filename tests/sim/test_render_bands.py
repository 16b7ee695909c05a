"""The ray-cast camera's bands of rows (one per thread) against one band of the whole image."""

import numpy as np
import pytest

from hw2lib.sim.render import Camera, _Band, _bands
from hw2lib.sim.simulator import TurtleBotSim
from hw2lib.sim.worlds import signs_world


@pytest.mark.parametrize("height", [300, 301, 7, 2, 1])
@pytest.mark.parametrize("stride", [1, 2])
@pytest.mark.parametrize("count", [1, 2, 3])
def test_bands_keep_every_row_once_and_split_at_even_rows(height, stride, count):
    bands = _bands(height, stride, count)
    kept = [row for top, _, keep in bands for row in range(top, top + keep)]
    assert kept == list(range(height)), f"{bands}: the kept rows do not tile the image"
    assert all(bottom <= height for _, bottom, _ in bands)
    for (top, bottom, keep), (next_top, _, _) in zip(bands, bands[1:], strict=False):
        if stride == 2:  # the pixels between two bands' rays need the next band's first row of rays
            assert top % 2 == 0 and next_top % 2 == 0 and bottom == next_top + 1, bands
        else:
            assert bottom == next_top == top + keep, bands


def _with_bands(camera: Camera, count: int) -> Camera:
    impl = camera._impl
    h, w = impl.shape
    impl._bands = [_Band(impl.rays_cam.reshape(h, w, 3), *rows, impl.stride) for rows in _bands(h, impl.stride, count)]
    return camera


@pytest.mark.parametrize("stride", [1, 2])
@pytest.mark.parametrize("pose", [(0.15, -1.0, -np.pi / 2), (0.6, -1.2, -2.2)])
def test_bands_give_the_image_and_geom_ids_of_one_band(pose, stride):
    world = signs_world()
    sim = TurtleBotSim(world)
    sim.reset(pose)
    one = _with_bands(Camera(sim.model, backend="raycast", texture_maps=world.texture_maps, ray_stride=stride,
                             height=121), 1)
    reference, reference_ids = one.render(sim.data), one._impl.geom_id.copy()
    reference_floor = one.segment(sim.data, groups=(0,))
    assert (reference_ids >= 0).any() and (reference_ids < 0).any(), "expected both hits and sky"
    for count in (2, 3):
        banded = _with_bands(Camera(sim.model, backend="raycast", texture_maps=world.texture_maps,
                                    ray_stride=stride, height=121), count)
        image = banded.render(sim.data)
        assert np.array_equal(image, reference), f"{count} bands: the image differs from one band"
        assert np.array_equal(banded._impl.geom_id, reference_ids), f"{count} bands: geom ids differ"
        assert np.array_equal(banded.segment(sim.data, groups=(0,)), reference_floor), f"{count} bands: segment_groups"
        banded.close()
    one.close()
    sim.close()
