"""Every texture the project draws itself: the robot's rooms, the sign scenes' and the street scenes'.

Each function returns an RGB uint8 image (H x W x 3), drawn from a seed or a numpy Generator (same
seed, same pixels); `png_bytes` encodes one for MuJoCo's asset dictionary
(`MjModel.from_xml_string(xml, assets)`), so no texture file ever touches the disk.

    the robot's rooms    stop_sign_texture, checker_texture, wood_texture, noise_texture
    the sign scenes      background_texture: a wall or floor from a bank of kinds (facades, foliage,
                         bricks, asphalt, posters, palettes, sky and trees, plain and red walls)
    the street scenes    TextureBank: facades with framed windows and doors, foliage, asphalt, paving,
                         grass, floors, plaster and bark, drawn once per generator run

The sign scenes and the street scenes keep their own facade and noise recipes: each dataset's
images are made from them, pixel for pixel.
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


# --- the sign scenes' walls and floors ---------------------------------------------------------------

def _multiscale_noise(rng, size, octaves=4):
    out = np.zeros((size, size), np.float32)
    for o in range(octaves):
        sigma = size / (6 * 2 ** o)
        layer = cv2.GaussianBlur(rng.normal(0, 1, (size, size)).astype(np.float32), (0, 0), sigma)
        out += layer / (layer.std() + 1e-6) / (1.6 ** o)
    return out / (out.std() + 1e-6)


def _palette_noise(rng, size, colours):
    """Smooth noise mapped through a random palette (foliage, camouflage-like, abstract photo-ish)."""
    t = _multiscale_noise(rng, size)
    t = (np.clip(t, -2, 2) + 2) / 4 * (len(colours) - 1)
    lo = np.floor(t).astype(int).clip(0, len(colours) - 2)
    f = (t - lo)[..., None]
    colours = np.asarray(colours, np.float32)
    return colours[lo] * (1 - f) + colours[lo + 1] * f


def _flat_facade(rng, size):
    wall = rng.uniform(60, 220, 3)
    image = np.ones((size, size, 3), np.float32) * wall
    nx, ny = rng.integers(3, 8), rng.integers(2, 6)
    glass = rng.uniform(20, 120, 3)
    for i in range(nx):
        for j in range(ny):
            x0, y0 = int((i + 0.2) * size / nx), int((j + 0.2) * size / ny)
            x1, y1 = int((i + 0.8) * size / nx), int((j + 0.75) * size / ny)
            image[y0:y1, x0:x1] = glass + rng.normal(0, 15, 3)
    return image


def _bricks(rng, size):
    base = np.array([rng.uniform(120, 190), rng.uniform(50, 90), rng.uniform(30, 70)])
    image = np.zeros((size, size, 3), np.float32)
    rows = rng.integers(8, 20)
    h = size / rows
    for r in range(rows):
        w = h * rng.uniform(1.8, 2.6)
        offset = (r % 2) * w / 2
        for c in range(int(size / w) + 2):
            x0 = int(c * w - offset)
            image[int(r * h):int((r + 1) * h), max(x0, 0):max(int(x0 + w), 0)] = base * rng.uniform(0.75, 1.15)
    grout = np.zeros((size, size), bool)
    grout[(np.arange(size) % h) < max(1, h / 8)] = True
    image[grout] = rng.uniform(150, 210)
    return image


def _posters(rng, size):
    image = np.ones((size, size, 3), np.float32) * rng.uniform(80, 220, 3)
    for _ in range(rng.integers(3, 12)):
        x0, y0 = rng.integers(0, size, 2)
        w, h = rng.integers(size // 12, size // 3, 2)
        image[y0:y0 + h, x0:x0 + w] = rng.uniform(0, 255, 3)
    return image


def background_texture(rng, size: int = 256, red: bool = False) -> np.ndarray:
    """A wall or ground texture from the bank (seeded); `red`: a red wall (brick or painted)."""
    if red:
        kind = ("bricks", "red_paint")[rng.integers(2)]
    else:
        kind = ("facade", "foliage", "bricks", "asphalt", "posters", "palette", "plain", "sky_trees")[rng.integers(8)]
    if kind == "facade":
        image = _flat_facade(rng, size)
    elif kind == "foliage":
        image = _palette_noise(rng, size, [(20, 40, 15), (50, 90, 30), (90, 140, 50), (150, 170, 90)])
    elif kind == "bricks":
        image = _bricks(rng, size)
    elif kind == "asphalt":
        image = _palette_noise(rng, size, [(50, 50, 52), (90, 90, 92), (130, 128, 125)])
    elif kind == "posters":
        image = _posters(rng, size)
    elif kind == "palette":
        hues = rng.uniform(0, 180, int(rng.integers(2, 5)))
        hsv = np.stack([hues, rng.uniform(30, 160, len(hues)), rng.uniform(60, 230, len(hues))], 1)
        colours = cv2.cvtColor(hsv[None].astype(np.uint8), cv2.COLOR_HSV2RGB)[0]
        image = _palette_noise(rng, size, colours)
    elif kind == "red_paint":
        image = np.ones((size, size, 3), np.float32) * [rng.uniform(150, 220), rng.uniform(10, 60),
                                                        rng.uniform(10, 60)]
    elif kind == "sky_trees":
        image = np.ones((size, size, 3), np.float32) * [rng.uniform(120, 200), rng.uniform(160, 210), 235]
        trees = _palette_noise(rng, size, [(20, 50, 20), (60, 100, 40), (90, 130, 60)])
        line = (size * rng.uniform(0.3, 0.7) + 20 * _multiscale_noise(rng, size)[0]).astype(int)
        mask = np.arange(size)[:, None] > line[None, :]
        image[mask] = trees[mask]
    else:
        image = np.ones((size, size, 3), np.float32) * rng.uniform(60, 230, 3)
    image += rng.normal(0, rng.uniform(1, 8), image.shape[:2])[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


# --- the street scenes ---------------------------------------------------------------------------------

def _octave_noise(rng, size, sigma, octaves=3):
    """Zero-mean unit-std multi-octave noise (blurred white noise summed over scales)."""
    out = np.zeros((size, size))
    for k in range(octaves):
        s = max(sigma / 2 ** k, 0.5)
        out += cv2.GaussianBlur(rng.normal(0, 1, (size, size)), (0, 0), s) * (0.6 ** k)
    return (out - out.mean()) / (out.std() + 1e-9)


def muted_colour(rng, lo, hi, hue=0.12):
    """A colour of brightness lo..hi (0-255) with at most `hue` relative difference between channels."""
    return rng.uniform(lo, hi) * rng.uniform(1 - hue, 1 + hue, 3)


def _street_facade(rng, size=256):
    """A building face: wall (plaster or brick), rows of windows with frames, a ground floor with doors."""
    wall = muted_colour(rng, 110, 220)
    image = wall[None, None, :] * (1 + 0.06 * _octave_noise(rng, size, 6))[..., None]
    if rng.random() < 0.4:  # brick courses
        rows = np.arange(size) % int(rng.integers(5, 9)) == 0
        image[rows] *= 0.75
    floors, cols = int(rng.integers(3, 7)), int(rng.integers(2, 6))
    fh, cw = size / floors, size / cols
    glass = rng.uniform(20, 90, 3) * rng.uniform(0.7, 1.3)
    frame = rng.choice([rng.uniform(200, 250, 3), rng.uniform(30, 80, 3)])
    wf, hf = rng.uniform(0.35, 0.7), rng.uniform(0.4, 0.7)
    for r in range(floors - 1):
        for c in range(cols):
            x0, y0 = int(c * cw + cw * (1 - wf) / 2), int(r * fh + fh * (1 - hf) / 2)
            x1, y1 = int(x0 + cw * wf), int(y0 + fh * hf)
            cv2.rectangle(image, (x0 - 2, y0 - 2), (x1 + 2, y1 + 2), frame.tolist(), -1)
            shade = glass * rng.uniform(0.6, 1.6)
            cv2.rectangle(image, (x0, y0), (x1, y1), shade.tolist(), -1)
            if rng.random() < 0.5:  # mullion
                cv2.line(image, ((x0 + x1) // 2, y0), ((x0 + x1) // 2, y1), frame.tolist(), 2)
    y_ground = int((floors - 1) * fh)
    cv2.line(image, (0, y_ground), (size, y_ground), (wall * 0.6).tolist(), 3)
    for c in range(cols):  # doors and shop windows on the ground floor
        x0 = int(c * cw + cw * 0.15)
        if rng.random() < 0.5:
            dw = int(cw * rng.uniform(0.25, 0.4))
            cv2.rectangle(image, (x0 - 3, int(y_ground + fh * 0.2) - 3), (x0 + dw + 3, size), frame.tolist(), -1)
            cv2.rectangle(image, (x0, int(y_ground + fh * 0.2)), (x0 + dw, size), (glass * 0.8).tolist(), -1)
        else:
            cv2.rectangle(image, (x0, int(y_ground + fh * 0.25)), (int(x0 + cw * 0.7), int(size - fh * 0.2)),
                          (glass * rng.uniform(0.8, 2.0)).tolist(), -1)
    return np.clip(image, 0, 255).astype(np.uint8)


def _foliage(rng, size=128):
    green = np.array([rng.uniform(40, 90), rng.uniform(70, 130), rng.uniform(20, 60)])
    n = _octave_noise(rng, size, 3, octaves=4)
    speck = rng.random((size, size)) < 0.08
    image = green[None, None, :] * (1 + 0.35 * n + 0.4 * speck)[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


def _ground(rng, kind, size=256):
    if kind == "asphalt":
        base = np.full(3, rng.uniform(60, 120))
        image = base * (1 + 0.12 * _octave_noise(rng, size, 1.5) + 0.05 * _octave_noise(rng, size, 20))[..., None]
        if rng.random() < 0.5:  # lane / kerb line
            x = int(rng.integers(size))
            image[:, x:x + 6] = rng.uniform(180, 230)
        return np.clip(image, 0, 255).astype(np.uint8)
    if kind == "paving":
        base = muted_colour(rng, 110, 200)
        n = int(rng.integers(4, 12))
        image = base * (1 + 0.07 * _octave_noise(rng, size, 2))[..., None]
        tiles = rng.uniform(0.85, 1.1, (n, n))
        idx = np.arange(size) * n // size
        image *= tiles[idx[:, None], idx[None, :]][..., None]
        grout = (np.arange(size) % (size // n)) < 2
        image[grout] *= 0.6
        image[:, grout] *= 0.6
        return np.clip(image, 0, 255).astype(np.uint8)
    if kind == "grass":
        return _foliage(rng, size)
    # indoor floor: wood or tiles
    if rng.random() < 0.5:
        return wood_texture(size, muted_colour(rng, 90, 200) * [1.1, 0.9, 0.7], seed=int(rng.integers(1 << 30)))
    return checker_texture(size, int(rng.integers(4, 10)), muted_colour(rng, 120, 230), muted_colour(rng, 80, 200),
                                    seed=int(rng.integers(1 << 30)), grain=4)


def _plaster(rng, size=128):
    base = muted_colour(rng, 120, 235, 0.2)
    image = base * (1 + 0.05 * _octave_noise(rng, size, 8) + 0.03 * rng.normal(0, 1, (size, size)))[..., None]
    if rng.random() < 0.3:
        stripes = (np.arange(size) // int(rng.integers(6, 20))) % 2 == 0
        image[:, stripes] *= 0.88
    return np.clip(image, 0, 255).astype(np.uint8)


def _bark(rng, size=64):
    base = rng.uniform(50, 110) * np.array([1.0, 0.8, 0.6])
    streaks = cv2.GaussianBlur(rng.normal(0, 1, (size, size)), (0, 0), sigmaX=0.8, sigmaY=6)
    image = base * (1 + 0.5 * streaks / (streaks.std() + 1e-9))[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


class TextureBank:
    """Procedural textures drawn once per generator run (seeded) and shared by all its scenes."""

    def __init__(self, seed: int = 0, n: int = 8):
        rng = np.random.default_rng(seed)
        self.images = {"facade": [_street_facade(rng) for _ in range(2 * n)],
                       "foliage": [_foliage(rng) for _ in range(n)],
                       "asphalt": [_ground(rng, "asphalt") for _ in range(n)],
                       "paving": [_ground(rng, "paving") for _ in range(n)],
                       "grass": [_ground(rng, "grass") for _ in range(n // 2)],
                       "floor": [_ground(rng, "floor") for _ in range(n)],
                       "plaster": [_plaster(rng) for _ in range(n)], "bark": [_bark(rng) for _ in range(n // 2)]}
        self.png = {f"{kind}{i}.png": png_bytes(im) for kind, ims in self.images.items()
                    for i, im in enumerate(ims)}

    def pick(self, rng, kind) -> str:
        return f"{kind}{int(rng.integers(len(self.images[kind])))}"
