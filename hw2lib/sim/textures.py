"""Textures the project draws itself: the stop sign face, floor and wall patterns.

Each function returns an RGB uint8 image (H x W x 3); `png_bytes` encodes one for MuJoCo's asset
dictionary (`MjModel.from_xml_string(xml, assets)`), so no texture file ever touches the disk.
"""

import cv2
import numpy as np

STOP_RED = (196, 18, 30)
WHITE = (255, 255, 255)


def octagon_vertices(radius: float = 1.0) -> np.ndarray:
    """(8, 2) corners of a regular octagon with flat top and bottom edges, counter-clockwise."""
    angles = np.pi / 8 + np.arange(8) * np.pi / 4
    return radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def stop_sign_texture(size: int = 256) -> np.ndarray:
    """A stop sign face: red octagon, white border ring, white "STOP" lettering.

    The octagon's circumscribed circle fills the square image, so texture coordinate
    (u, w) = ((y/R + 1)/2, (z/R + 1)/2) maps a point (y, z) of a sign of circumradius R onto it.
    """
    image = np.full((size, size, 3), 128, np.uint8)
    centre = np.array([size / 2 - 0.5, size / 2 - 0.5])
    scale = 16  # cv2 fixed-point shift 4: sub-pixel vertices, smooth edges

    def fill(radius, colour):
        corners = centre + octagon_vertices(radius) * [1, -1]
        cv2.fillPoly(image, [np.round(corners * scale).astype(np.int32)], colour, cv2.LINE_AA, shift=4)

    half = size / 2
    fill(half, WHITE)
    fill(half * 0.88, STOP_RED)
    fill(half * 0.84, WHITE)
    fill(half * 0.80, STOP_RED)
    text, font, thickness = "STOP", cv2.FONT_HERSHEY_DUPLEX, max(1, size // 28)
    (w, h), _ = cv2.getTextSize(text, font, 1.0, thickness)
    font_scale = 1.05 * size / w * 0.6
    thickness = max(1, int(round(thickness * font_scale)))
    (w, h), _ = cv2.getTextSize(text, font, font_scale, thickness)
    origin = (int(round(half - w / 2)), int(round(half + h / 2)))
    cv2.putText(image, text, origin, font, font_scale, WHITE, thickness, cv2.LINE_AA)
    return image


def checker_texture(size: int, squares: int, colour_a, colour_b, seed: int = 0, grain: float = 0.0):
    """A checkerboard of `squares` x `squares` tiles, with optional seeded per-pixel grain."""
    index = (np.arange(size) * squares // size)
    tiles = (index[:, None] + index[None, :]) % 2
    image = np.where(tiles[..., None] == 0, np.array(colour_a), np.array(colour_b)).astype(float)
    if grain:
        image += np.random.default_rng(seed).normal(0, grain, image.shape[:2])[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


def wood_texture(size: int, base_colour, seed: int = 0, planks: int = 6) -> np.ndarray:
    """Floor planks: stripes of slightly different shade with a seeded wavy grain."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    plank = np.floor(y * planks).astype(int)
    shade = rng.uniform(0.85, 1.1, planks)[plank]
    grain = 0.06 * np.sin(2 * np.pi * (x * rng.uniform(3, 8) + 4 * y + 0.3 * np.sin(12 * x)))
    seam = (np.abs(y * planks - np.round(y * planks)) < 0.02) * -0.25
    image = np.array(base_colour)[None, None, :] * (shade + grain + seam)[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


def noise_texture(size: int, base_colour, seed: int = 0, amplitude: float = 18.0) -> np.ndarray:
    """Plaster-like wall: a base colour with smooth seeded noise (blurred white noise)."""
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.normal(0, 1, (size, size)), (0, 0), size / 40)
    noise /= noise.std() + 1e-9
    image = np.array(base_colour)[None, None, :] + amplitude * noise[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


def png_bytes(image: np.ndarray) -> bytes:
    """PNG encoding of an RGB uint8 image (for MuJoCo's in-memory assets)."""
    ok, buffer = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("could not encode texture as PNG")
    return buffer.tobytes()
