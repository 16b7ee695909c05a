"""Seeded procedural street and indoor scenes at human scale, for the pedestrian datasets.

A scene is an open area (a plaza, a street, a hall) that people can stand in, surrounded by what a
photo of pedestrians shows behind them: building facades with windows, doors and shop fronts,
parked cars, trees and hedges, poles with signs and lamps, fences, benches, tables and chairs,
bins, bollards and flat shadow-like patches on textured pavement, asphalt or grass; or, indoors,
walls with doors, columns, shelves and furniture. Everything is matte (specular <= 0.2).

    bank = textures.TextureBank(seed)                 # the procedural textures, drawn once
    scene = random_street(rng, bank, n_people=5)      # a StreetScene: MJCF + assets + where things are
    model = scene.model()                             # people are in geom group PEOPLE_GROUP
    cam = ViewCamera(model, width, height)            # a free camera: pose it, render with/without people

Objects that look like a person to a gradient detector (poles, posts, legs, door frames, trunks)
are listed in `scene.hard_targets` as (x, y, z_bottom, z_top) so a generator can aim negative views
at them. Same rng state and bank, same scene, same pixels.
"""

from dataclasses import dataclass, field

import mujoco
import numpy as np

from hw2lib.datasets import people
from hw2lib.sim import render, textures

PEOPLE_GROUP = 2
KINDS = ("street", "plaza", "indoor")


# --- scene --------------------------------------------------------------------------------------------

@dataclass
class StreetScene:
    xml: str
    assets: dict
    kind: str
    people: list = field(default_factory=list)  # PersonParts
    hard_targets: list = field(default_factory=list)  # (x, y, z_bottom, z_top)
    footprints: list = field(default_factory=list)  # (x, y, r): where a camera must not stand
    open_radius: float = 8.0  # people and cameras stay within this distance of the origin

    def model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.xml, self.assets)


class _Builder:
    """Collects geoms, materials and free spots while a scene is drawn."""

    def __init__(self, rng, bank):
        self.rng, self.bank = rng, bank
        self.geoms, self.materials, self.used = [], {}, set()
        self.hard, self.footprints = [], []
        self.n = 0
        self.meshes = set()

    def material(self, texture=None, rgba=(1, 1, 1, 1), repeat=(1, 1), uniform=True, specular=None):
        rng = self.rng
        name = f"m{len(self.materials)}"
        spec = specular if specular is not None else round(float(rng.uniform(0.0, 0.15)), 3)
        tex = ""
        if texture:
            self.used.add(texture)
            tex = (f'texture="{texture}" texrepeat="{repeat[0]:.4f} {repeat[1]:.4f}" '
                   f'texuniform="{"true" if uniform else "false"}" ')
        self.materials[name] = (f'<material name="{name}" {tex}rgba="{_f(rgba)}" specular="{spec}" '
                                f'shininess="0.2"/>')
        return name

    def colour(self, lo, hi, hue=0.2):
        """A muted rgba: brightness lo..hi, channels within `hue` of each other."""
        return (*np.round(np.clip(textures.muted_colour(self.rng, lo, hi, hue), 0, 1), 3), 1.0)

    def tint(self, lo=0.75, hi=1.15):
        """A material colour that scales a texture: mostly brightness, a little hue."""
        grey = self.rng.uniform(lo, hi)
        return (*np.round(np.clip(grey * self.rng.uniform(0.92, 1.08, 3), 0, 1.5), 3), 1.0)

    def geom(self, kind, pos, size, material, extra="", group=0):
        self.n += 1
        self.geoms.append(f'<geom name="g{self.n}" type="{kind}" pos="{_f(pos)}" size="{_f(size)}" '
                          f'material="{material}" group="{group}" {extra}/>')

    def free(self, radius, r_lo, r_hi, tries=60):
        """A spot at distance r_lo..r_hi from the origin clear of every footprint, or None."""
        for _ in range(tries):
            r, a = self.rng.uniform(r_lo, r_hi), self.rng.uniform(-np.pi, np.pi)
            x, y = r * np.cos(a), r * np.sin(a)
            if all(np.hypot(x - fx, y - fy) > radius + fr for fx, fy, fr in self.footprints):
                return x, y
        return None


def _f(values) -> str:
    return " ".join(f"{v:.4f}" for v in np.ravel(values))


def _yaw_axes(yaw):
    """xyaxes of a box whose local x runs along `yaw` and local y points up (texture upright on its z faces)."""
    return f'xyaxes="{np.cos(yaw):.5f} {np.sin(yaw):.5f} 0 0 0 1"'


def _building(b: _Builder, centre, yaw, width, height, depth):
    """A block whose face (local +-z, texture upright) looks along the yaw normal."""
    rng = b.rng
    mat = b.material(b.bank.pick(rng, "facade"), b.tint(0.7, 1.2), (max(1, round(width / 7)), 1), uniform=False)
    b.geom("box", (centre[0], centre[1], height / 2), (width / 2, height / 2, depth / 2), mat, _yaw_axes(yaw))


def _pole(b: _Builder, x, y):
    rng = b.rng
    h, r = rng.uniform(2.2, 5.5), rng.uniform(0.03, 0.12)
    mat = b.material(rgba=b.colour(0.1, 0.7))
    b.geom("cylinder", (x, y, h / 2), (r, h / 2), mat)
    b.hard.append((x, y, 0.0, min(h, 2.0)))
    b.footprints.append((x, y, r + 0.4))
    top = rng.random()
    if top < 0.4:  # a sign
        sign = b.material(rgba=(*np.round(rng.uniform(0.1, 0.95, 3), 3), 1))
        w = rng.uniform(0.3, 0.8)
        kind = "box" if rng.random() < 0.6 else "cylinder"
        z = h - rng.uniform(0.2, 1.0)
        if kind == "box":
            b.geom("box", (x, y, z), (w / 2, 0.015, w * rng.uniform(0.4, 0.7)), sign,
                   f'euler="0 0 {rng.uniform(0, 3.14):.3f}"')
        else:
            b.geom("cylinder", (x, y, z), (w / 2, 0.01), sign, f'euler="1.5708 0 {rng.uniform(0, 3.14):.3f}"')
    elif top < 0.7:  # a lamp head
        b.geom("box", (x, y, h), (0.3, 0.12, 0.06), mat)


def _tree(b: _Builder, x, y):
    rng = b.rng
    h, r = rng.uniform(1.8, 3.5), rng.uniform(0.08, 0.25)
    bark = b.material(b.bank.pick(rng, "bark"), b.tint(), (1, 1), uniform=False)
    b.geom("cylinder", (x, y, h / 2), (r, h / 2), bark)
    leaves = b.material(b.bank.pick(rng, "foliage"), b.tint(0.6, 1.2), (3, 3), uniform=False)
    for _ in range(int(rng.integers(1, 4))):
        s = rng.uniform(0.8, 2.2)
        b.geom("ellipsoid", (x + rng.normal(0, 0.4), y + rng.normal(0, 0.4), h + s * 0.6),
               (s, s * rng.uniform(0.7, 1.2), s * rng.uniform(0.6, 1.0)), leaves)
    b.hard.append((x, y, 0.0, h))
    b.footprints.append((x, y, r + 0.5))


def _car(b: _Builder, x, y, yaw):
    rng = b.rng
    L, W = rng.uniform(3.8, 4.8), rng.uniform(1.6, 1.9)
    paint = b.material(rgba=b.colour(0.05, 0.9, 0.4), specular=0.2)
    glass = b.material(rgba=(0.1, 0.12, 0.15, 1), specular=0.2)
    tyre = b.material(rgba=(0.05, 0.05, 0.05, 1))
    c, s = np.cos(yaw), np.sin(yaw)
    e = f'euler="0 0 {yaw:.4f}"'
    b.geom("box", (x, y, 0.65), (L / 2, W / 2, 0.35), paint, e)
    b.geom("box", (x - 0.2 * c, y - 0.2 * s, 1.2), (L * 0.28, W / 2 - 0.05, 0.25), glass, e)
    for dx in (-L * 0.32, L * 0.32):
        for dy in (-W / 2, W / 2):
            b.geom("cylinder", (x + c * dx - s * dy, y + s * dx + c * dy, 0.32), (0.32, 0.1), tyre,
                   f'euler="1.5708 0 {yaw:.4f}"')
    b.footprints.append((x, y, L / 2 + 0.3))


def _table_or_bench(b: _Builder, x, y, kind, colour, yaw):
    """A table (with up to two chairs) or a bench with a back rest: a top on four legs."""
    rng = b.rng
    c, s = np.cos(yaw), np.sin(yaw)
    e = f'euler="0 0 {yaw:.4f}"'
    w, d, h = (rng.uniform(0.7, 1.6), rng.uniform(0.6, 1.0), rng.uniform(0.7, 0.8)) if kind == "table" else \
              (rng.uniform(1.2, 2.0), 0.45, 0.45)
    b.geom("box", (x, y, h), (w / 2, d / 2, 0.025), colour, e)
    r = rng.uniform(0.02, 0.04)
    for dx in (-(w - 0.1) / 2, (w - 0.1) / 2):
        for dy in (-(d - 0.1) / 2, (d - 0.1) / 2):
            lx, ly = x + c * dx - s * dy, y + s * dx + c * dy
            b.geom("cylinder", (lx, ly, h / 2), (r, h / 2), colour)
            b.hard.append((lx, ly, 0.0, h))
    if kind == "bench":
        b.geom("box", (x - s * d / 2, y + c * d / 2, h + 0.3), (w / 2, 0.02, 0.2), colour, e)
    else:
        for _ in range(int(rng.integers(0, 3))):  # chairs
            cx, cy = x + rng.normal(0, 0.8), y + rng.normal(0, 0.8)
            b.geom("box", (cx, cy, 0.45), (0.22, 0.22, 0.02), colour)
            b.geom("box", (cx + 0.21, cy, 0.7), (0.02, 0.22, 0.25), colour)
            for dx in (-0.2, 0.2):
                for dy in (-0.2, 0.2):
                    b.geom("cylinder", (cx + dx, cy + dy, 0.225), (0.015, 0.225), colour)
    b.footprints.append((x, y, max(w, d) / 2 + 0.6))


def _furniture(b: _Builder, x, y, indoor):
    """A bench, table (with chairs), bin, bollard, hedge, shelf or column: many legs and posts."""
    rng = b.rng
    kind = rng.choice(["table", "bench", "bin", "bollards", "hedge", "shelf", "column"] if indoor else
                      ["table", "bench", "bin", "bollards", "hedge", "fence"])
    colour = b.material(rgba=b.colour(0.1, 0.8))
    yaw = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(yaw), np.sin(yaw)
    e = f'euler="0 0 {yaw:.4f}"'
    if kind in ("table", "bench"):
        _table_or_bench(b, x, y, kind, colour, yaw)
    elif kind == "bin":
        b.geom("cylinder", (x, y, 0.45), (rng.uniform(0.2, 0.35), 0.45), colour)
        b.footprints.append((x, y, 0.6))
    elif kind == "bollards":
        for k in range(int(rng.integers(2, 6))):
            bx, by = x + c * k * 1.2, y + s * k * 1.2
            b.geom("cylinder", (bx, by, 0.45), (0.08, 0.45), colour)
            b.hard.append((bx, by, 0.0, 0.9))
            b.footprints.append((bx, by, 0.4))
    elif kind == "hedge":
        leaves = b.material(b.bank.pick(rng, "foliage"), b.tint(0.6, 1.2), (3, 1), uniform=False)
        w, h = rng.uniform(1.5, 5.0), rng.uniform(0.6, 1.6)
        b.geom("box", (x, y, h / 2), (w / 2, 0.4, h / 2), leaves, e)
        b.footprints.append((x, y, w / 2 + 0.5))
    elif kind == "fence":
        n, h = int(rng.integers(10, 30)), rng.uniform(0.9, 1.8)
        gap = rng.uniform(0.1, 0.25)
        for k in range(n):
            bx, by = x + c * k * gap, y + s * k * gap
            b.geom("cylinder", (bx, by, h / 2), (0.015, h / 2), colour)
        b.geom("box", (x + c * n * gap / 2, y + s * n * gap / 2, h), (n * gap / 2, 0.02, 0.03), colour, e)
        b.hard.append((x + c * n * gap / 2, y + s * n * gap / 2, 0.0, h))
        b.footprints.append((x + c * n * gap / 2, y + s * n * gap / 2, n * gap / 2 + 0.4))
    elif kind == "shelf":
        w, h = rng.uniform(0.8, 2.0), rng.uniform(1.2, 2.2)
        wood = b.material(b.bank.pick(rng, "floor"), b.tint(), (1, 1), uniform=False)
        b.geom("box", (x, y, h / 2), (w / 2, h / 2, 0.2), wood, _yaw_axes(yaw))
        b.footprints.append((x, y, w / 2 + 0.4))
    else:  # column
        r, h = rng.uniform(0.15, 0.4), 3.5
        b.geom("cylinder", (x, y, h / 2), (r, h / 2), b.material(b.bank.pick(rng, "plaster"), b.tint(), (1, 2)))
        b.hard.append((x, y, 0.0, 2.0))
        b.footprints.append((x, y, r + 0.5))


def ring_mesh_xml(name="ring", radius=0.33, tube=0.015, n=24, m=6) -> str:
    """A torus (a bicycle wheel's tyre) in the local x-z plane, as an MJCF mesh."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False), np.linspace(0, 2 * np.pi, m, endpoint=False),
                       indexing="ij")
    r = radius + tube * np.cos(v)
    vertices = np.stack([r * np.cos(u), tube * np.sin(v), r * np.sin(u)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    a, b_, c, d = i * m + j, ((i + 1) % n) * m + j, ((i + 1) % n) * m + (j + 1) % m, i * m + (j + 1) % m
    faces = np.concatenate([np.stack([a, b_, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return f'<mesh name="{name}" vertex="{_f(vertices)}" face="{" ".join(map(str, faces.ravel()))}"/>'


def _bikes(b: _Builder, x, y):
    """A row of parked bicycles: two tyres, a frame of thin capsules, handlebars."""
    rng = b.rng
    yaw = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(yaw), np.sin(yaw)
    b.meshes.add("ring")
    tyre = b.material(rgba=(0.05, 0.05, 0.05, 1))
    n = int(rng.integers(1, 7))
    for k in range(n):
        frame = b.material(rgba=b.colour(0.05, 0.9, 0.5))
        bx, by = x - s * 0.6 * k, y + c * 0.6 * k  # side by side along the row
        e = f'euler="0 0 {yaw + rng.normal(0, 0.15):.4f}"'
        for dx in (-0.5, 0.5):
            b.geom("mesh", (bx + c * dx, by + s * dx, 0.34), (1, 1, 1), tyre, f'mesh="ring" {e}')
        pts = {"rear": (-0.5, 0.34), "front": (0.5, 0.34), "seat": (-0.2, 0.85), "bar": (0.4, 0.95),
               "crank": (-0.05, 0.3)}
        for p0, p1 in [("rear", "seat"), ("seat", "crank"), ("crank", "rear"), ("seat", "bar"), ("bar", "front"),
                       ("crank", "bar")]:
            (u0, z0), (u1, z1) = pts[p0], pts[p1]
            b.geoms.append(f'<geom type="capsule" fromto="{_f([bx + c * u0, by + s * u0, z0])} '
                           f'{_f([bx + c * u1, by + s * u1, z1])}" size="0.015" material="{frame}" group="0"/>')
        b.hard.append((bx, by, 0.0, 1.0))
    b.footprints.append((x - s * 0.3 * n, y + c * 0.3 * n, 0.3 * n + 0.8))


def _kerb(b: _Builder):
    """A long low kerb or step edge across the open area (concrete, sometimes painted)."""
    rng = b.rng
    a, off = rng.uniform(-np.pi, np.pi), rng.uniform(-6, 6)
    length, h = rng.uniform(6, 30), rng.uniform(0.08, 0.2)
    colour = b.colour(0.5, 0.85, 0.1) if rng.random() < 0.6 else b.colour(0.6, 0.95, 0.8)
    mat = b.material(rgba=colour)
    x, y = -np.sin(a) * off, np.cos(a) * off
    b.geom("box", (x, y, h / 2), (length / 2, rng.uniform(0.08, 0.2), h / 2), mat, f'euler="0 0 {a:.4f}"')


def _bush(b: _Builder, x, y):
    rng = b.rng
    leaves = b.material(b.bank.pick(rng, "foliage"), b.tint(0.6, 1.3), (2, 2), uniform=False)
    for _ in range(int(rng.integers(1, 4))):
        r = rng.uniform(0.3, 0.8)
        b.geom("ellipsoid", (x + rng.normal(0, 0.4), y + rng.normal(0, 0.4), r * 0.6),
               (r, r * rng.uniform(0.7, 1.3), r * rng.uniform(0.6, 1.0)), leaves)
    b.footprints.append((x, y, 1.2))


def _shadows(b: _Builder, n):
    """Dark translucent patches on the ground (shadows of things out of view: hard negatives)."""
    rng = b.rng
    for _ in range(n):
        x, y = rng.uniform(-8, 8, 2)
        a = rng.uniform(0.25, 0.55)
        mat = b.material(rgba=(0, 0, 0, round(float(a), 3)), specular=0)
        b.geom("ellipsoid", (x, y, 0.002), (rng.uniform(0.2, 1.5), rng.uniform(0.1, 0.6), 0.001), mat,
               f'euler="0 0 {rng.uniform(0, 3.14):.3f}" contype="0" conaffinity="0"', group=1)


def _lights(rng) -> str:
    sun = np.array([rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8), -1.0])
    d, a = rng.uniform(0.4, 0.85), rng.uniform(0.3, 0.6)
    tint = np.round(rng.uniform(0.9, 1.1, 3), 3)
    out = (f'<light name="sun" directional="true" pos="0 0 20" dir="{_f(sun)}" diffuse="{_f(d * tint)}" '
           f'ambient="{_f(a * tint)}" specular="0 0 0" castshadow="false"/>')
    if rng.random() < 0.5:
        fill = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), -rng.uniform(0.2, 1.0)])
        out += (f'<light name="fill" directional="true" pos="0 0 20" dir="{_f(fill)}" '
                f'diffuse="{_f(rng.uniform(0.1, 0.35) * np.ones(3))}" specular="0 0 0" castshadow="false"/>')
    return out


def _surroundings(b: _Builder, kind, open_radius):
    rng = b.rng
    if kind == "indoor":
        w, d, h = rng.uniform(2 * open_radius, 2 * open_radius + 8, 2).tolist() + [rng.uniform(2.6, 4.0)]
        wall = b.material(b.bank.pick(rng, "plaster" if rng.random() < 0.7 else "facade"), b.tint(0.8, 1.15),
                          (2, 1), uniform=False)
        for i, (cx, cy, yaw, length) in enumerate([(0, d / 2, 0, w), (0, -d / 2, 0, w), (w / 2, 0, np.pi / 2, d),
                                                   (-w / 2, 0, np.pi / 2, d)]):
            b.geom("box", (cx, cy, h / 2), (length / 2 + 0.1, h / 2, 0.1), wall, _yaw_axes(yaw))
            for _ in range(int(rng.integers(0, 3))):  # doors with frames
                t = rng.uniform(-length / 2 + 1, length / 2 - 1)
                dx, dy = (t, cy) if i < 2 else (cx, t)
                frame = b.material(rgba=b.colour(0.1, 0.9))
                door = b.material(rgba=b.colour(0.1, 0.9))
                b.geom("box", (dx, dy, 1.05), (0.5, 1.05, 0.13), frame, _yaw_axes(yaw))
                b.geom("box", (dx, dy, 1.0), (0.42, 1.0, 0.15), door, _yaw_axes(yaw))
                b.hard.append((dx, dy, 0.0, 2.1))
        ceiling = b.material(b.bank.pick(rng, "plaster"), b.tint(0.9, 1.1), (2, 2))
        b.geom("box", (0, 0, h + 0.05), (w / 2, d / 2, 0.05), ceiling)
        return b.material(b.bank.pick(rng, "floor"), b.tint(0.8, 1.1), (rng.uniform(0.3, 1.0),) * 2)
    n_buildings = int(rng.integers(3, 9))
    for k in range(n_buildings):
        a = rng.uniform(-np.pi, np.pi) if kind == "plaza" else (np.pi / 2 if k % 2 else -np.pi / 2) + rng.normal(0, 0.2)
        r = open_radius + rng.uniform(2, 12)
        width = rng.uniform(8, 25)
        _building(b, (r * np.cos(a), r * np.sin(a)), a + np.pi / 2, width, rng.uniform(4, 20), rng.uniform(4, 10))
    for _ in range(int(rng.integers(0, 5))):  # cars parked round the open area
        spot = b.free(2.8, open_radius * 0.6, open_radius + 3)
        if spot:
            _car(b, *spot, rng.uniform(-np.pi, np.pi))
    for _ in range(int(rng.integers(1, 6))):
        spot = b.free(1.0, 2.0, open_radius + 6)
        if spot:
            _tree(b, *spot)
    ground = "asphalt" if kind == "street" and rng.random() < 0.6 else ("grass" if rng.random() < 0.15 else "paving")
    return b.material(b.bank.pick(rng, ground), b.tint(0.8, 1.15), (rng.uniform(0.3, 1.0),) * 2)


def random_street(rng: np.random.Generator, bank: textures.TextureBank, n_people: int = 5, kind: str | None = None,
                  open_radius: float = 8.0) -> StreetScene:
    """Draw a scene with `n_people` random people (geom group PEOPLE_GROUP) and its clutter."""
    kind = kind or str(rng.choice(KINDS, p=[0.45, 0.3, 0.25]))
    b = _Builder(rng, bank)
    floor = _surroundings(b, kind, open_radius)
    items = [_pole, lambda b_, x, y: _furniture(b_, x, y, kind == "indoor")]
    if kind != "indoor":
        items += [_bikes, _bush]
        for _ in range(int(rng.integers(0, 3))):
            _kerb(b)
    for _ in range(int(rng.integers(3, 9))):
        spot = b.free(0.5, 0.5, open_radius + 2)
        if spot:
            items[rng.integers(len(items))](b, *spot)
    _shadows(b, int(rng.integers(0, 5)))
    persons = []
    for i in range(n_people):
        spot = b.free(0.45, 0.0, open_radius)
        if spot is None:
            continue
        person = people.random_person(rng)
        parts = people.person_parts(person, (*spot, rng.uniform(-np.pi, np.pi)), f"person{i}", group=PEOPLE_GROUP)
        b.footprints.append((*spot, 0.45))
        persons.append(parts)
    textures_xml = "".join(f'<texture name="{t}" type="2d" file="{t}.png"/>' for t in sorted(b.used))
    textures_xml += ring_mesh_xml() if "ring" in b.meshes else ""
    sky = np.round(rng.uniform(0.55, 0.95) * np.array([rng.uniform(0.75, 0.95), rng.uniform(0.85, 1.0), 1.0]), 3)
    xml = f"""<mujoco model="street">
  <compiler angle="radian"/>
  <visual><quality shadowsize="0" offsamples="0" numslices="14" numstacks="8" numquads="1"/>
    <global offwidth="320" offheight="320" fovy="30"/>
    <headlight ambient="0.05 0.05 0.05" diffuse="{_f(rng.uniform(0.1, 0.3) * np.ones(3))}" specular="0 0 0"/>
    <map znear="0.05" zfar="200"/></visual>
  <asset><texture name="sky" type="skybox" builtin="gradient" rgb1="{_f(sky * 0.8)}" rgb2="{_f(sky)}"
           width="64" height="64"/>{textures_xml}{''.join(b.materials.values())}
    {''.join(p.assets_xml for p in persons)}</asset>
  <worldbody>{_lights(rng)}
    <geom name="ground" type="plane" size="60 60 0.1" material="{floor}"/>
    {chr(10).join(b.geoms)}
    {chr(10).join(p.body_xml for p in persons)}
    <camera name="view" pos="0 0 1.6" fovy="30"/>
  </worldbody>
</mujoco>"""
    assets = {f"{t}.png": bank.png[f"{t}.png"] for t in b.used}
    for p in persons:
        assets |= p.assets
    return StreetScene(xml, assets, kind, persons, b.hard, b.footprints, open_radius)


class ViewCamera:
    """A free camera posed per view (position, look-at, vertical fov), rendering with or without people.

    The shared-context GL camera of `hw2lib.sim.render` (one OpenGL context per process, so a new scene
    costs only its texture upload) on the model's camera "view", whose pose `look_at` sets. Pinhole
    model as in `hw2lib.sim.render`: u = f X/Z + cx, v = f Y/Z + cy in the optical frame (x right,
    y down, z forward), f = (H/2)/tan(fovy/2).
    """

    def __init__(self, model, width, height):
        self.model, self.width, self.height = model, width, height
        self.cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "view")
        if self.cam < 0:
            raise ValueError("the model has no camera named 'view' (build it with random_street)")
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(f"view {width}x{height} px is larger than the model's offscreen buffer "
                             f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}")
        if render.choose_backend() == "raycast":
            raise RuntimeError("the street scenes need OpenGL (EGL or OSMesa; see hw2lib.sim.gl), and none "
                               "can be used here: install Mesa's libegl1 or libosmesa6")
        groups = np.array([g in (0, 1, PEOPLE_GROUP) for g in range(6)], np.uint8)
        self._gl = render.SharedContextGLCamera(model, self.cam, width, height, groups)
        self.max_size = (width, height)
        self.pos, self.R = np.zeros(3), np.eye(3)  # R: optical axes (x right, y down, z forward) as columns
        self.f = 1.0

    def resize(self, width, height):
        """Render width x height from now on (at most the size the camera was made with)."""
        if width > self.max_size[0] or height > self.max_size[1]:
            raise ValueError(f"view {width}x{height} px is larger than {self.max_size[0]}x{self.max_size[1]}")
        self.width, self.height = width, height
        self._gl.resize(width, height)

    def look_at(self, data, eye, target, fovy, roll=0.0):
        forward = np.asarray(target, float) - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0, 0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        c, s = np.cos(roll), np.sin(roll)
        right, down = c * right + s * down, -s * right + c * down
        self.pos, self.R = np.asarray(eye, float), np.column_stack([right, down, forward])
        self.f = (self.height / 2) / np.tan(fovy / 2)
        self.model.cam_fovy[self.cam] = np.degrees(fovy)
        data.cam_xpos[self.cam] = self.pos
        data.cam_xmat[self.cam] = (self.R @ render.optical_from_mujoco_camera()).ravel()  # MuJoCo camera axes

    def render(self, data, with_people=True) -> np.ndarray:
        self._gl.option.geomgroup[PEOPLE_GROUP] = int(with_people)
        return self._gl.render(data)

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        optical = (np.atleast_2d(points) - self.pos) @ self.R
        z = optical[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.f * optical[:, 0] / z + (self.width - 1) / 2
            v = self.f * optical[:, 1] / z + (self.height - 1) / 2
        return np.column_stack([u, v]), z

    def close(self):
        self._gl.close()
