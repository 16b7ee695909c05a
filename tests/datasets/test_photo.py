"""hw2lib.photo: the photo-effects chain against its definition, JPEG's quantiser against libjpeg (OpenCV),
the motion-blur streak against its geometry."""

import cv2
import numpy as np
import pytest

from hw2lib.photo import PhotoEffects, jpeg_like, motion_blur_kernel, photograph

STILL = {"gamma": (1.0, 1.0), "balance": (1.0, 1.0), "blur_share": 0.0, "noise": (0.0, 0.0)}


def test_a_gain_scales_and_a_contrast_pivots_on_mid_grey():
    grey = np.full((8, 8, 3), 100, np.uint8)
    out, quality = photograph(grey, np.random.default_rng(0), PhotoEffects(gain=(1.5, 1.5), **STILL))
    assert (out == 150).all() and 55 <= quality < 96  # a quality drawn for the caller's encoder
    flat = np.full((8, 8, 3), 51, np.uint8)  # 0.2 of white: (0.2 - 0.5) * 0.5 + 0.5 + 0.1 = 0.45
    effects = PhotoEffects(contrast=(0.5, 0.5), offset=(0.1, 0.1), round_half_up=True, jpeg_share=0.0, **STILL)
    out, quality = photograph(flat, np.random.default_rng(0), effects)
    assert (out == round(0.45 * 255)).all() and quality is None


def test_white_balance_tints_each_channel_by_its_own_gain():
    grey = np.full((16, 16, 3), 120, np.uint8)
    effects = PhotoEffects(gamma=(1.0, 1.0), balance=(0.8, 1.2), blur_share=0.0, noise=(0.0, 0.0))
    out, _ = photograph(grey, np.random.default_rng(4), effects)
    rng = np.random.default_rng(4)
    rng.uniform(1.0, 1.0)  # the gamma, drawn first
    gains = rng.uniform(0.8, 1.2, 3)
    np.testing.assert_allclose(out.reshape(-1, 3).mean(0), 120 * gains, atol=0.51)


def test_same_seed_same_bytes_and_another_seed_other_bytes():
    image = np.random.default_rng(1).integers(0, 256, (40, 30, 3), dtype=np.uint8)
    effects = PhotoEffects(gamma=(0.6, 1.3), contrast=(0.8, 1.4), offset=(-0.1, 0.1), jpeg_share=0.8)
    a, b, c = (photograph(image, np.random.default_rng(s), effects)[0] for s in (7, 7, 8))
    assert a.tobytes() == b.tobytes() and a.tobytes() != c.tobytes()


@pytest.mark.parametrize("quality", [30, 60])
def test_jpeg_like_quantises_as_libjpeg_does(quality):
    """The same table and IJG scaling as libjpeg: its output is closer to OpenCV's JPEG round trip than
    either is to the original (by more than a factor two)."""
    rng = np.random.default_rng(0)
    smooth = cv2.GaussianBlur(rng.uniform(0, 255, (96, 128)), (0, 0), 3)
    image = np.rint(np.clip((smooth - smooth.mean()) * 6 + 128, 0, 255)).astype(np.uint8)
    ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    libjpeg = cv2.imdecode(buffer, cv2.IMREAD_GRAYSCALE).astype(float)
    ours = jpeg_like(image.astype(float), quality)
    assert np.abs(ours - libjpeg).mean() < 0.5 * np.abs(libjpeg - image).mean()


@pytest.mark.parametrize("length,angle", [(1.0, 0.0), (2.5, 0.6), (7.0, 2.0)])
def test_motion_blur_kernel_is_a_normalised_streak_along_its_angle(length, angle):
    kernel = motion_blur_kernel(length, angle)
    assert kernel.min() >= 0 and kernel.sum() == pytest.approx(1.0)
    ys, xs = np.indices(kernel.shape) - kernel.shape[0] // 2
    assert (kernel * xs).sum() == pytest.approx(0, abs=1e-9) and (kernel * ys).sum() == pytest.approx(0, abs=1e-9)
    along = (kernel * (xs * np.cos(angle) + ys * np.sin(angle)) ** 2).sum()
    across = (kernel * (-xs * np.sin(angle) + ys * np.cos(angle)) ** 2).sum()
    # A uniform streak of length L has variance L^2 / 12 along it; the bilinear splats add at most 1/4 per axis.
    assert length ** 2 / 12 <= along <= length ** 2 / 12 * 42 / 40 + 0.25 and across <= 0.25
