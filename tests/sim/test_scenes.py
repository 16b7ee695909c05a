"""The procedural scene generator: seeded, varied, valid, and sensible around the robot."""

import numpy as np
import pytest

from hw2lib.sim.scenes import random_scene, random_scene_spec, scene_world
from hw2lib.sim.simulator import TurtleBotSim


def test_same_seed_same_scene_same_pixels():
    a, b = random_scene(11, n_signs=(1, 1)), random_scene(11, n_signs=(1, 1))
    assert a.xml == b.xml and a.assets.keys() == b.assets.keys()
    assert all(a.assets[k] == b.assets[k] for k in a.assets)
    images = []
    for world in (a, b):
        sim = TurtleBotSim(world, seed=11)
        sim.reset()
        images.append((sim.image(), sim.scan()))
        sim.close()
    assert np.array_equal(images[0][0], images[1][0]) and np.array_equal(images[0][1], images[1][1])


def test_seeds_vary_rooms_textures_and_objects():
    specs = [random_scene_spec(s) for s in range(12)]
    assert len({s.room for s in specs}) == 12
    assert len({s.floor["kind"] for s in specs}) >= 3 and len({s.wall["kind"] for s in specs}) >= 2
    assert len({len(s.objects) for s in specs}) >= 3
    assert len({len(s.lights) for s in specs}) >= 2


@pytest.mark.parametrize("seed", range(6))
def test_scene_compiles_and_leaves_the_robot_free(seed):
    spec = random_scene_spec(seed, n_distractors=(1, 3), n_signs=(1, 2))
    world = scene_world(spec)
    sim = TurtleBotSim(world)
    sim.reset()
    sim.set_cmd_vel(0.0, 0.5)
    sim.step(1.0)
    assert np.hypot(*sim.pose()[:2]) < 0.02  # nothing pushes the robot at its start
    for obj in spec.objects:
        assert np.hypot(obj.x, obj.y) > 0.6
        assert abs(obj.x) < spec.room[0] / 2 and abs(obj.y) < spec.room[1] / 2
    red = [o for o in spec.objects if o.role == "distractor"]
    assert red and all(o.rgba[0] > o.rgba[1] + o.rgba[2] for o in red)
    others = [o for o in spec.objects if o.role in ("furniture", "clutter")]
    assert all(o.rgba[0] <= o.rgba[1] + o.rgba[2] for o in others)
    sim.close()


def test_stop_signs_face_the_robot():
    for seed in range(20):
        spec = random_scene_spec(seed, n_signs=(1, 1), warn=False)
        assert len(spec.signs()) == 1
        for sign in spec.signs():
            normal = np.array([np.sin(sign.yaw), -np.cos(sign.yaw)])
            to_robot = -np.array([sign.x, sign.y]) / np.hypot(sign.x, sign.y)
            assert normal @ to_robot > 0.99


@pytest.mark.parametrize("counts", [{"n_signs": (1, 1)}, {"n_signs": (2, 2), "n_distractors": (3, 3)}, {}])
def test_requested_signs_and_distractors_are_all_placed(counts):
    for seed in range(50):
        spec = random_scene_spec(seed, warn=False, **counts)
        lo, hi = counts.get("n_signs", (0, 2))
        assert lo <= len(spec.signs()) <= hi, seed
        placed, requested = spec.counts["placed"], spec.counts["requested"]
        assert placed["sign"] == requested["sign"] == len(spec.signs()), seed
        assert placed["distractor"] == requested["distractor"], seed
        assert sum(placed.values()) == len(spec.objects)
        if "n_distractors" in counts:
            assert requested["distractor"] == 3


def test_impossible_counts_are_clear():
    with pytest.raises(ValueError, match="no room for stop sign"):
        random_scene_spec(0, n_signs=(40, 40), room_size=(4.0, 4.0))
    with pytest.warns(UserWarning, match="no room left for"):
        spec = random_scene_spec(0, n_furniture=(60, 60), room_size=(4.0, 4.0))
    assert spec.counts["placed"]["furniture"] < spec.counts["requested"]["furniture"] == 60
