"""Road signs of several shapes for the rendered datasets: stop-sign face variants and other signs.

A sign is a flat prism in its body's x-z plane (face normal -y: `hw2lib.sim.worlds.sign_mesh_xml`, the one sign mesh)
whose front face carries a square texture: a point (x, z) of a sign of circumradius R maps to the
texture at u = (x/R + 1)/2, w = (1 - z/R)/2, so `worlds.sign_texture_map(R, 0)` serves the ray-cast
camera for every shape. `sign_assets()` returns the MJCF assets (meshes, textures, materials) and
PNG bytes; `sign_body_xml()` places one sign on a post.
"""

import cv2
import numpy as np

from hw2lib.sim import textures
from hw2lib.sim.worlds import SIGN_CENTRE_HEIGHT, SIGN_RADIUS, SIGN_THICKNESS, sign_mesh_xml

POST_BELOW = 0.6  # m of post under the floor
SHAPES = {  # shape -> unit polygon (n, 2), counter-clockwise, in the square [-1, 1]^2
    "octagon": textures.octagon_vertices(1.0),
    "circle": np.stack([np.cos(a := np.linspace(0, 2 * np.pi, 32, endpoint=False)), np.sin(a)], 1),
    "triangle_down": np.array([[0.0, -1.0], [0.93, 0.62], [-0.93, 0.62]]),
    "triangle_up": np.array([[-0.93, -0.62], [0.93, -0.62], [0.0, 1.0]]),
    "diamond": np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]]),
    "square": np.array([[-0.75, -0.75], [0.75, -0.75], [0.75, 0.75], [-0.75, 0.75]]),
    "wide": np.array([[-0.98, -0.45], [0.98, -0.45], [0.98, 0.45], [-0.98, 0.45]]),
    "tall": np.array([[-0.6, -0.95], [0.6, -0.95], [0.6, 0.95], [-0.6, 0.95]]),
}
FONTS = (cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_COMPLEX)
RED, WHITE, BLACK = textures.STOP_RED, textures.WHITE, (20, 20, 20)
YELLOW, BLUE, GREEN, ORANGE = (240, 190, 20), (20, 70, 170), (20, 110, 60), (235, 110, 20)


def _fill(image, unit_polygon, scale, colour):
    size = image.shape[0]
    centre = np.array([size / 2 - 0.5, size / 2 - 0.5])
    corners = centre + unit_polygon * scale * (size / 2) * [1, -1]
    cv2.fillPoly(image, [np.round(corners * 16).astype(np.int32)], colour, cv2.LINE_AA, shift=4)


def _text(image, text, colour, width_frac, font, centre_v=0.5, thickness_frac=1 / 28):
    size = image.shape[0]
    thickness = max(1, int(size * thickness_frac))
    (w, h), _ = cv2.getTextSize(text, font, 1.0, thickness)
    scale = width_frac * size / w
    thickness = max(1, int(round(thickness * scale ** 0.5)))
    (w, h), _ = cv2.getTextSize(text, font, scale, thickness)
    cv2.putText(image, text, (int(size / 2 - w / 2), int(size * centre_v + h / 2)), font, scale, colour, thickness,
                cv2.LINE_AA)


def _weathered(image, rng, amount):
    """Fade, tint and dirt: a seeded per-sign look (amount 0 = pristine)."""
    if amount <= 0:
        return image
    out = image.astype(np.float32)
    out = out * (1 - 0.3 * amount * rng.random()) + 40 * amount * rng.random()
    noise = cv2.GaussianBlur(rng.normal(0, 1, image.shape[:2]).astype(np.float32), (0, 0), image.shape[0] / 30)
    out += (25 * amount * noise / (noise.std() + 1e-6))[..., None]
    return np.clip(out, 0, 255).astype(np.uint8)


def stop_face(rng, size: int = 256) -> np.ndarray:
    """A stop-sign face with seeded variation: red shade, border width, font, letter width, weathering."""
    image = np.full((size, size, 3), 128, np.uint8)
    red = tuple(int(np.clip(c + d, 0, 255)) for c, d in zip(RED, rng.normal(0, [18, 10, 10]), strict=True))
    ring = rng.uniform(0.03, 0.1)
    _fill(image, SHAPES["octagon"], 1.0, WHITE)
    _fill(image, SHAPES["octagon"], 1 - ring, red)
    _text(image, "STOP", WHITE, rng.uniform(0.58, 0.72), FONTS[rng.integers(len(FONTS))], rng.uniform(0.47, 0.53),
          rng.uniform(1 / 34, 1 / 20))
    return _weathered(image, rng, rng.uniform(0, 0.8))


OTHER_SIGNS = {  # name -> (shape, background, border, text, text colour)
    "yield": ("triangle_down", WHITE, RED, "YIELD", BLACK),
    "no_entry": ("circle", RED, RED, "", WHITE),
    "do_not_enter": ("circle", RED, WHITE, "DO NOT ENTER", WHITE),
    "speed": ("tall", WHITE, BLACK, "30", BLACK),
    "no_parking": ("circle", WHITE, RED, "P", BLACK),
    "warning": ("diamond", YELLOW, BLACK, "!", BLACK),
    "exit": ("wide", GREEN, WHITE, "EXIT", WHITE),
    "red_rect": ("wide", RED, WHITE, "ONE WAY", WHITE),
    "red_square": ("square", RED, WHITE, "NO", WHITE),
    "blue_circle": ("circle", BLUE, WHITE, "", WHITE),
    "triangle_warn": ("triangle_up", WHITE, RED, "", BLACK),
    "slow": ("triangle_up", ORANGE, BLACK, "SLOW", BLACK),
    "hotel": ("square", BLUE, WHITE, "H", WHITE),
    "red_diamond": ("diamond", RED, WHITE, "", WHITE),
}


def other_face(name: str, rng, size: int = 256) -> np.ndarray:
    """The face of a non-stop sign (OTHER_SIGNS), seeded weathering."""
    shape, background, border, text, text_colour = OTHER_SIGNS[name]
    image = np.full((size, size, 3), 128, np.uint8)
    _fill(image, SHAPES[shape], 1.0, border)
    _fill(image, SHAPES[shape], 0.86 if border != background else 1.0, background)
    if name == "no_entry":
        cv2.rectangle(image, (int(size * 0.2), int(size * 0.43)), (int(size * 0.8), int(size * 0.57)), WHITE, -1)
    if name == "no_parking":
        cv2.line(image, (int(size * 0.25), int(size * 0.25)), (int(size * 0.75), int(size * 0.75)), RED, size // 14)
    if text:
        width = {"triangle_down": 0.45, "circle": 0.6, "diamond": 0.15, "tall": 0.5}.get(shape, 0.7)
        centre_v = 0.38 if shape == "triangle_down" else 0.5
        _text(image, text, text_colour, width if len(text) > 1 else 0.25, FONTS[rng.integers(len(FONTS))], centre_v)
    return _weathered(image, rng, rng.uniform(0, 0.8))


def sign_assets(faces: dict) -> tuple[str, dict]:
    """MJCF assets for signs: `faces` maps a material name to (shape, face image). Returns (xml, png assets)."""
    xml, pngs, shapes = [], {}, set()
    for material, (shape, image) in faces.items():
        if shape not in shapes:
            xml.append(sign_mesh_xml(f"sign_{shape}", SHAPES[shape]))
            shapes.add(shape)
        xml.append(f'<texture name="{material}_tex" type="2d" file="{material}.png"/>'
                   f'<material name="{material}" texture="{material}_tex" specular="0.1" shininess="0.2"/>')
        pngs[f"{material}.png"] = textures.png_bytes(image)
    return "".join(xml), pngs


def sign_body_xml(name: str, shape: str, material: str, pose=(0.0, 0.0, 0.0), height: float = SIGN_CENTRE_HEIGHT,
                  post_rgba=(0.55, 0.55, 0.57, 1), group: int = 0) -> str:
    """A sign of `shape` with `material` on a post, face normal the body's -y axis, centre `height` up.

    The board geom is `{name}_board` (for segmentation and the ray-cast texture map). The post reaches
    `POST_BELOW` m under the floor, so the body may be raised (`body_pos` z up to POST_BELOW - 0.05)
    to lift the sign without a gap under its post. Both geoms are in geom `group`.
    """
    x, y, yaw = pose
    top = height - SIGN_RADIUS * 0.9
    half, centre = (top + POST_BELOW) / 2, (top - POST_BELOW) / 2
    return (f'<body name="{name}" pos="{x} {y} 0" euler="0 0 {yaw}">'
            f'<geom name="{name}_board" type="mesh" mesh="sign_{shape}" material="{material}" pos="0 0 {height}" '
            f'group="{group}" contype="0" conaffinity="0"/>'
            f'<geom name="{name}_post" type="cylinder" pos="0 {SIGN_THICKNESS / 2 + 0.012} {centre}" '
            f'size="0.012 {half}" rgba="{" ".join(map(str, post_rgba))}" group="{group}" contype="0" conaffinity="0"/>'
            f'</body>')
