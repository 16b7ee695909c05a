"""Photo effects: what a camera and its encoder do to an image, as seeded steps.

Every rendered dataset goes through one chain, `photograph(image, rng, effects)`: exposure (gamma,
then a gain or a contrast about mid-grey with an offset), white balance, defocus blur, sensor noise and
JPEG. The `PhotoEffects` of a dataset holds its ranges; the same seed draws the same effects. The
synthetic chessboards are grey physical renders (their light, defocus and noise are modelled in
`hw2lib.calibration.boards`) and take two steps from here: the motion-blur streak and `jpeg_like`,
JPEG's quantisation in pure numpy, so that their bytes do not depend on a libjpeg version.
"""

from dataclasses import dataclass

import cv2
import numpy as np

# The JPEG standard's luminance quantisation table (quality 50).
JPEG_Q50 = np.array([[16, 11, 10, 16, 24, 40, 51, 61], [12, 12, 14, 19, 26, 58, 60, 55],
                     [14, 13, 16, 24, 40, 57, 69, 56], [14, 17, 22, 29, 51, 87, 80, 62],
                     [18, 22, 37, 56, 68, 109, 103, 77], [24, 35, 55, 64, 81, 104, 113, 92],
                     [49, 64, 78, 87, 103, 121, 120, 101], [72, 92, 95, 98, 112, 100, 103, 99]], float)


@dataclass(frozen=True)
class PhotoEffects:
    """The ranges of one dataset's photo effects (each drawn uniformly, per image, in this order).

    Exposure is `gain` (x * g) or `contrast` ((x - 0.5) c + 0.5 + an `offset`). `noise` is the
    standard deviation of the sensor noise in grey levels / `noise_unit` (255: levels, 1: fractions
    of white). `jpeg_share` None: a quality is always drawn and returned for the caller's encoder;
    a number: that share of the images is JPEG-compressed here and decoded back. `balance_float32`
    and `round_half_up` keep each dataset's arithmetic (float32 white balance, x * 255 + 0.5
    truncated) as it was rendered, so that its bytes stay the same.
    """

    gamma: tuple[float, float]
    balance: tuple[float, float] = (0.88, 1.12)  # per channel
    blur_share: float = 0.5
    blur_sigma: tuple[float, float] = (0.3, 1.2)  # px
    noise: tuple[float, float] = (0.0, 7.0)
    noise_unit: float = 255.0
    jpeg_quality: tuple[int, int] = (55, 96)  # [low, high)
    jpeg_share: float | None = None
    gain: tuple[float, float] | None = None
    contrast: tuple[float, float] | None = None
    offset: tuple[float, float] = (0.0, 0.0)
    balance_float32: bool = False
    round_half_up: bool = False


def _exposure(x: np.ndarray, rng, effects: PhotoEffects) -> np.ndarray:
    x = x ** rng.uniform(*effects.gamma)
    if effects.gain is not None:
        x = x * rng.uniform(*effects.gain)
    if effects.contrast is not None:
        x = (x - 0.5) * rng.uniform(*effects.contrast) + 0.5 + rng.uniform(*effects.offset)
    gains = rng.uniform(*effects.balance, 3)
    return x * (gains.astype(np.float32) if effects.balance_float32 else gains)


def photograph(image: np.ndarray, rng: np.random.Generator, effects: PhotoEffects) -> tuple[np.ndarray, int | None]:
    """`image` (uint8 RGB) as photographed with `effects` (seeded by `rng`); returns (uint8 image, the JPEG
    quality to save it with, or None when it was compressed here or is to stay uncompressed)."""
    x = _exposure(image.astype(np.float32) / 255, rng, effects)
    if rng.random() < effects.blur_share:
        x = cv2.GaussianBlur(x, (0, 0), rng.uniform(*effects.blur_sigma))
    x = x + rng.normal(0, rng.uniform(*effects.noise) / effects.noise_unit, x.shape).astype(np.float32)
    if effects.round_half_up:
        out = np.clip(x * 255 + 0.5, 0, 255).astype(np.uint8)
    else:
        out = (np.clip(x, 0, 1) * 255).round().astype(np.uint8)
    if effects.jpeg_share is None:
        return out, int(rng.integers(*effects.jpeg_quality))
    if rng.random() < effects.jpeg_share:
        out = jpeg_roundtrip(out, int(rng.integers(*effects.jpeg_quality)))
    return out, None


def jpeg_roundtrip(image: np.ndarray, quality: int) -> np.ndarray:
    """`image` encoded as a JPEG of `quality` by OpenCV and decoded back (channel order kept)."""
    ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise RuntimeError("OpenCV could not encode the image as JPEG")
    return cv2.imdecode(buffer, cv2.IMREAD_UNCHANGED)


def jpeg_like(image: np.ndarray, quality: int) -> np.ndarray:
    """JPEG's lossy step on a grey float image: 8 x 8 block DCT, coefficients rounded to multiples of
    the luminance table scaled for `quality` (IJG scaling), inverse DCT. Pure numpy/scipy, so the same
    on every machine (no libjpeg version in the loop)."""
    from scipy.fft import dctn, idctn

    scale = 5000 / quality if quality < 50 else 200 - 2 * quality
    q = np.clip(np.floor((JPEG_Q50 * scale + 50) / 100), 1, 255)
    h, w = image.shape
    H, W = -(-h // 8) * 8, -(-w // 8) * 8
    padded = np.pad(image - 128.0, ((0, H - h), (0, W - w)), mode="edge")
    blocks = padded.reshape(H // 8, 8, W // 8, 8).transpose(0, 2, 1, 3)
    c = np.rint(dctn(blocks, axes=(2, 3), norm="ortho") / q) * q
    out = idctn(c, axes=(2, 3), norm="ortho").transpose(0, 2, 1, 3).reshape(H, W) + 128.0
    return out[:h, :w]


def motion_blur_kernel(length: float, angle: float) -> np.ndarray:
    """Normalised kernel of a straight streak `length` px long at `angle` (bilinear splats)."""
    n = 2 * int(np.ceil(length / 2)) + 3
    kernel = np.zeros((n, n))
    c = n // 2
    for s in np.linspace(-length / 2, length / 2, 41):
        x, y = c + s * np.cos(angle), c + s * np.sin(angle)
        x0, y0 = int(np.floor(x)), int(np.floor(y))
        a, b = x - x0, y - y0
        kernel[y0, x0] += (1 - a) * (1 - b)
        kernel[y0, x0 + 1] += a * (1 - b)
        kernel[y0 + 1, x0] += (1 - a) * b
        kernel[y0 + 1, x0 + 1] += a * b
    return kernel / kernel.sum()
