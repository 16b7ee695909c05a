"""A small seeded set of pedestrian-like windows in the course npz layout, made here (no cached data)."""

import numpy as np
import pytest

from hw2lib.pedestrians.data import load_npz, real_dev_path


def _background(rng, n):
    """Smooth colour gradients, noise and a few bars (poles, door frames) in 128 x 64 windows."""
    rr, cc = np.mgrid[:128, :64] / 64.0
    base = rng.uniform(40, 200, (n, 1, 1, 3)) + rng.uniform(-40, 40, (n, 1, 1, 3)) * rr[..., None] \
        + rng.uniform(-40, 40, (n, 1, 1, 3)) * cc[..., None]
    img = base + rng.normal(0, 12, (n, 128, 64, 3))
    for i in range(n):
        for _ in range(rng.integers(0, 3)):
            if rng.random() < 0.6:  # vertical bar
                c0, w = rng.integers(0, 60), rng.integers(2, 10)
                img[i, :, c0:c0 + w] = rng.uniform(0, 255, 3)
            else:
                r0, h = rng.integers(0, 124), rng.integers(2, 12)
                img[i, r0:r0 + h] = rng.uniform(0, 255, 3)
    return img


def _figure(img, rng):
    """A crude upright figure: head, torso, two legs, in one colour, about 96 px tall, centred."""
    rr, cc = np.mgrid[:128, :64]
    dr, dc = rng.integers(-4, 5), rng.integers(-4, 5)
    top, mid = 16 + dr, 32 + dc
    head = (rr - top - 6) ** 2 + (cc - mid) ** 2 < 36
    torso = (rr >= top + 12) & (rr < top + 52) & (np.abs(cc - mid) < rng.integers(7, 11))
    step = rng.integers(0, 6)
    legs = (rr >= top + 52) & (rr < top + 96) & ((np.abs(cc - mid + 4 + step * (rr - top - 52) / 44) < 3)
                                                  | (np.abs(cc - mid - 4 - step * (rr - top - 52) / 44) < 3))
    body = head | torso | legs
    img[body] = rng.uniform(0, 255, 3) + rng.normal(0, 10, (body.sum(), 3))
    return img


def make_window_set(seed=0, sizes=(200, 300, 60, 90, 60, 90)):
    rng = np.random.default_rng(seed)
    data = {}
    for key, n in zip(("train_pos", "train_neg", "eval_pos", "eval_neg", "test_pos", "test_neg"), sizes, strict=True):
        img = _background(rng, n)
        if key.endswith("pos"):
            for i in range(n):
                _figure(img[i], rng)
        data[key] = np.clip(img, 0, 255).astype(np.uint8)
    return data


@pytest.fixture(scope="session")
def window_set():
    return make_window_set(0)


@pytest.fixture(scope="session")
def window_npz(tmp_path_factory, window_set):
    path = tmp_path_factory.mktemp("pedestrians") / "windows.npz"
    np.savez_compressed(path, **window_set)
    return path


@pytest.fixture(scope="session")
def real_windows():
    if not real_dev_path().exists():
        pytest.skip(f"real pedestrian windows not found at {real_dev_path()} (HW2_SHARED_DATA moves it)")
    return load_npz(real_dev_path())
