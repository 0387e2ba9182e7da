"""The paper's two targets as meshes of prisms (beams, tubes), in the pool frame.

``s`` the structure: a cube-like frame of aluminium T-slot profiles (MakerBeam-like)
hanging in mid-water on a post from a weighted base, with black corner cubes, a front
diagonal brace, a perforated grey plate at the back and orange cable ties.  The paper's
profiles are thin; here they are 24 mm square so that at 1.5 m they span ~6 px at
640x480 (thinner beams would alias to nothing in a 640x480 frame).

``l`` the ladder: a stainless pool ladder on the far end wall, two 42 mm tubes from the
surface down to 1.0 m that bend back to the wall, and three flat treads with dark
anti-slip grooves.  Only the part under water is modelled (from below, the surface
reflects everything above it).

Every face is a quad (so faces are one (F, 4) index array and render() is vectorised).
A :class:`Mesh` marks which vertices belong to the target: their projection is the
ground-truth box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ALUMINIUM = (196.0, 196.0, 190.0)
SLOT = (105.0, 105.0, 108.0)
BLACK = (38.0, 38.0, 40.0)
ORANGE = (40.0, 125.0, 235.0)
PLATE = (150.0, 152.0, 150.0)
STEEL = (214.0, 214.0, 206.0)


@dataclass
class Mesh:
    vertices: np.ndarray  # (N, 3) float64, pool frame
    faces: np.ndarray  # (F, 4) int
    normals: np.ndarray  # (F, 3)
    colors: np.ndarray  # (F, 3) BGR base colour
    group: np.ndarray  # (F,) prism index: faces of a prism are sorted together
    layer: np.ndarray  # (F,) 0 = face, 1 = detail drawn on top of its face
    target: np.ndarray  # (K,) vertex indices whose projection is the target's box
    specular: np.ndarray  # (F,) 0..1, shiny metal catches the vehicle's light


class _Builder:
    def __init__(self) -> None:
        self.v: list[np.ndarray] = []
        self.f: list[tuple[int, int, int, int]] = []
        self.n: list[np.ndarray] = []
        self.c: list[tuple[float, float, float]] = []
        self.g: list[int] = []
        self.layer: list[int] = []
        self.spec: list[float] = []
        self.target: list[int] = []
        self.groups = 0

    def quad(self, pts, normal, color, group, layer=0, spec=0.0) -> None:
        base = len(self.v)
        self.v.extend(np.asarray(p, float) for p in pts)
        self.f.append((base, base + 1, base + 2, base + 3))
        self.n.append(np.asarray(normal, float) / np.linalg.norm(normal))
        self.c.append(color)
        self.g.append(group)
        self.layer.append(layer)
        self.spec.append(spec)

    def prism(
        self,
        p0,
        p1,
        half: tuple[float, float],
        *,
        sides: int = 4,
        color=ALUMINIUM,
        slot: bool = False,
        caps: bool = True,
        target: bool = True,
        spec: float = 0.2,
    ) -> None:
        """A beam from p0 to p1: square/rectangular (sides=4) or round (sides=8) section, closed."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        axis = p1 - p0
        a = axis / np.linalg.norm(axis)
        ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        e1 = np.cross(a, ref)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(e1, a)
        g = self.groups
        self.groups += 1
        start = len(self.v)
        if sides == 4:
            corners = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
            ring = [half[0] * s1 * e1 + half[1] * s2 * e2 for s1, s2 in corners]
        else:
            r = half[0] / math.cos(math.pi / sides)
            ring = [
                r * (math.cos(t) * e1 + math.sin(t) * e2)
                for t in (2 * math.pi * (k + 0.5) / sides for k in range(sides))
            ]
        for k in range(sides):
            c0, c1 = ring[k], ring[(k + 1) % sides]
            normal = c0 + c1
            self.quad([p0 + c0, p0 + c1, p1 + c1, p1 + c0], normal, color, g, 0, spec)
            if slot:  # the T-slot down the middle of each face: a dark strip just above it
                lift = 0.0008 * normal / np.linalg.norm(normal)
                s0, s1 = c0 + 0.38 * (c1 - c0) + lift, c0 + 0.62 * (c1 - c0) + lift
                self.quad([p0 + s0, p0 + s1, p1 + s1, p1 + s0], normal, SLOT, g, 1, 0.0)
        if caps:  # an octagon cap is three quads: (0 1 2 3), (0 3 4 7), (4 5 6 7)
            parts = [(0, 1, 2, 3)] if sides == 4 else [(0, 1, 2, 3), (0, 3, 4, 7), (4, 5, 6, 7)]
            for idx in parts:
                self.quad([p0 + ring[i] for i in idx[::-1]], -a, color, g, 0, spec)
                self.quad([p1 + ring[i] for i in idx], a, color, g, 0, spec)
        if target:
            self.target.extend(range(start, len(self.v)))

    def build(self) -> Mesh:
        return Mesh(
            vertices=np.array(self.v),
            faces=np.array(self.f, dtype=np.int64),
            normals=np.array(self.n),
            colors=np.array(self.c),
            group=np.array(self.g),
            layer=np.array(self.layer),
            target=np.array(self.target, dtype=np.int64),
            specular=np.array(self.spec),
        )


def structure(center: tuple[float, float, float], floor_z: float) -> Mesh:
    """The beam structure: 0.30 m deep (x), 0.42 m wide (y), 0.42 m tall (z)."""
    b = _Builder()
    cx, cy, cz = center
    hx, hy, hz = 0.15, 0.21, 0.21
    t = 0.012  # half profile
    xs, ys, zs = (cx - hx, cx + hx), (cy - hy, cy + hy), (cz - hz, cz + hz)
    for x in xs:  # four edges along y and four along z on the front and back faces
        for z in zs:
            b.prism((x, ys[0] + t, z), (x, ys[1] - t, z), (t, t), slot=True)
        for y in ys:
            b.prism((x, y, zs[0] - t), (x, y, zs[1] + t), (t, t), slot=True)
    for y in ys:  # the four edges along x join them
        for z in zs:
            b.prism((xs[0] + t, y, z), (xs[1] - t, y, z), (t, t), slot=True)
    front = xs[0]
    b.prism(
        (front, ys[0] + t, zs[1] - t), (front, ys[1] - t, zs[0] + t), (t * 0.8, t * 0.8), slot=True
    )  # the diagonal brace
    b.prism((front, ys[0] + t, cz + 0.06), (front, ys[1] - t, cz + 0.06), (t, t), slot=True)
    for x in xs:  # black corner cubes
        for y in ys:
            for z in zs:
                c = 0.019
                b.prism((x - c, y, z), (x + c, y, z), (c, c), color=BLACK, spec=0.1)
    # the perforated plate at the back: a grey panel with a 4 x 3 grid of holes
    px = xs[1] - 0.004
    pw, ph = 0.13, 0.10
    b.prism((px, cy - pw, cz - 0.03), (px, cy + pw, cz - 0.03), (0.003, ph), color=PLATE, spec=0.0)
    for i in range(4):
        for j in range(3):
            hy0 = cy - pw + (i + 0.5) * 2 * pw / 4
            hz0 = cz - 0.03 - ph + (j + 0.5) * 2 * ph / 3
            b.quad(
                [
                    (px - 0.0035, hy0 - 0.015, hz0 + 0.015),
                    (px - 0.0035, hy0 + 0.015, hz0 + 0.015),
                    (px - 0.0035, hy0 + 0.015, hz0 - 0.015),
                    (px - 0.0035, hy0 - 0.015, hz0 - 0.015),
                ],
                (-1.0, 0.0, 0.0),
                BLACK,
                b.groups - 1,
                1,
            )
    for y, z in ((ys[0] + 0.09, zs[0]), (cy + 0.05, zs[1]), (ys[1], cz - 0.1)):  # cable ties
        along_y = abs(z - cz) > 0.15
        d = np.array((0.0, 0.006, 0.0)) if along_y else np.array((0.0, 0.0, 0.006))
        p = np.array((front, y, z))
        b.prism(p - d, p + d, (t + 0.003, t + 0.003), color=ORANGE, spec=0.0)
    # the post to a weighted base on the floor (scenery, not part of the target)
    b.prism(
        (cx, cy, zs[1] + t),
        (cx, cy, floor_z - 0.05),
        (0.014, 0.014),
        sides=8,
        color=(110.0, 110.0, 108.0),
        target=False,
    )
    b.prism(
        (cx, cy - 0.15, floor_z - 0.025),
        (cx, cy + 0.15, floor_z - 0.025),
        (0.15, 0.025),
        color=(70.0, 72.0, 74.0),
        target=False,
        spec=0.0,
    )
    return b.build()


def ladder(wall_x: float, y: float) -> Mesh:
    """The pool ladder on the wall at ``wall_x`` (the vehicle looks at it along +x)."""
    b = _Builder()
    r = 0.021
    stand_off = 0.14
    bottom = 1.0
    x = wall_x - stand_off
    for side in (-0.25, 0.25):
        b.prism((x, y + side, 0.0), (x, y + side, bottom), (r, r), sides=8, color=STEEL, spec=0.9)
        b.prism(
            (x - r, y + side, bottom),
            (wall_x, y + side, bottom),
            (r, r),
            sides=8,
            color=STEEL,
            spec=0.9,
        )  # the foot, back to the wall
        b.prism(
            (x, y + side, 0.12),
            (wall_x, y + side, 0.12),
            (0.012, 0.012),
            sides=8,
            color=STEEL,
            spec=0.9,
        )  # a wall bracket below the waterline
    for z in (0.22, 0.52, 0.82):
        b.prism(
            (x + 0.01, y - 0.25 + r, z),
            (x + 0.01, y + 0.25 - r, z),
            (0.04, 0.011),
            color=STEEL,
            slot=True,
            spec=0.6,
        )
    return b.build()
