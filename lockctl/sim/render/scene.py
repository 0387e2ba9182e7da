"""The rendered pool: a pinhole camera, a ray-cast tiled pool, the target meshes, the water.

Camera.  A pinhole with square pixels and the principal point at the frame centre, no
lens distortion.  Field of view: 80 deg horizontal, the figure Blue Robotics gives for
the BlueROV2 Low-Light HD USB camera under water (its dome port keeps the in-air field
of view); at 4:3 (640x480) that is f = 320 / tan 40 deg = 381 px and 64 deg vertical,
which matches the datasheet's vertical figure too.  ``SimConfig.hfov_deg`` changes it.
The camera sits ``camera_offset_m`` ahead of the yaw axis and looks along the vehicle's
heading, level (roll and pitch are held level by the physics).

Pool (pool frame: x forward/north, y right/east, z down, surface at z = 0): 12 m x 6 m x
2.2 m with pale tiles, two lane lines with their T-targets on the end walls, depth
markings and a darker waterline band.  The background (floor, walls, surface) is
ray-cast per pixel at ``background_scale`` of the frame and upscaled (water blurs it
anyway); the targets are drawn at full size as shaded, anti-aliased polygons with
sub-pixel positions, so that the box moves smoothly as the vehicle does.

Water.  Per channel (BGR) attenuation 0.13, 0.17, 0.55 per metre (red goes first: clear
chlorinated pool water is blue-green), scattering towards a veiling colour, light from
the surface falling off with depth, moving caustics on floor, walls and targets, the
vehicle's lights falling off with distance, vignetting and sensor noise.  All of it is
deterministic: the caustics depend on time, the noise on a key the world derives from
the seed and the frame time.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from lockctl.geometry import Box
from lockctl.sim.config import SimConfig
from lockctl.sim.render import objects as scene_objects
from lockctl.sim.render.textures import (
    CAUSTIC_FRAMES,
    CAUSTIC_PERIOD_S,
    PPM,
    PoolSize,
    caustic_frames,
    make_atlas,
    noise_bank,
    vignette,
)

POOL = PoolSize(12.0, 6.0, 2.2)
ATTENUATION = np.array([0.13, 0.17, 0.55], np.float32)  # per metre, B G R
WATER = np.array([150.0, 124.0, 38.0], np.float32)  # veiling light, BGR
DOWNWELL = 0.35  # per metre: surface light lost with depth
HEADLIGHT = 0.45  # the vehicle's lights at 1 m, relative to the surface light
NEAR_M = 0.05
_CAUSTIC_PPM = 256 / 2.0  # caustic texels per metre: cells of ~0.4 m
_HAZE_BINS_PER_M = 16.0
_CAUSTIC_PAD = 2  # a coordinate just under the period can round up to it: +1 beyond that
_PARTICLE_BOX = 4.0  # m, the periodic box of suspended particles around the camera
_PARTICLES = 500  # ~8 per cubic metre: a clean pool  # the haze tables cover 0-16 m in 1/16 m steps

# Where each target is and where the vehicle starts in front of it (the operator's
# framing): camera 1.5 m from the structure's front face, 1.7 m from the ladder.
STRUCTURE_CENTER = (6.3, 0.0, 1.0)
LADDER_Y = 1.2


class Camera(NamedTuple):
    """The camera's optical centre in the pool frame and its heading (rad, NED)."""

    x: float
    y: float
    z: float
    yaw: float


class Intrinsics(NamedTuple):
    width: int
    height: int
    f: float
    cx: float
    cy: float

    @classmethod
    def from_config(cls, config: SimConfig) -> Intrinsics:
        f = (config.width / 2.0) / math.tan(math.radians(config.hfov_deg) / 2.0)
        return cls(config.width, config.height, f, config.width / 2.0, config.height / 2.0)


def object_mesh(obj: str) -> scene_objects.Mesh:
    if obj == "s":
        return scene_objects.structure(STRUCTURE_CENTER, POOL.depth)
    return scene_objects.ladder(POOL.length, LADDER_Y)


def start_camera(obj: str, config: SimConfig) -> tuple[float, float, float]:
    """Where the camera starts for an object: (x, y, depth), looking along +x."""
    if obj == "s":
        depth = config.start_depth_m or STRUCTURE_CENTER[2]
        return STRUCTURE_CENTER[0] - 0.15 - 1.5, STRUCTURE_CENTER[1], depth
    depth = config.start_depth_m or 0.5
    return POOL.length - 0.14 - 1.7, LADDER_Y, depth


def project(points: np.ndarray, cam: Camera, intr: Intrinsics) -> tuple[np.ndarray, ...]:
    """Pool-frame points (N, 3) -> pixel u, v (continuous, pixel i spans [i, i+1)) and depth."""
    c, s = math.cos(cam.yaw), math.sin(cam.yaw)
    dx = points[:, 0] - cam.x
    dy = points[:, 1] - cam.y
    fwd = dx * c + dy * s
    right = -dx * s + dy * c
    down = points[:, 2] - cam.z
    safe = np.where(fwd > NEAR_M, fwd, NEAR_M)
    return intr.cx + intr.f * right / safe, intr.cy + intr.f * down / safe, fwd


def _wrap(x: np.ndarray, period: int) -> np.ndarray:
    """Non-negative float32 texel coordinates modulo a power-of-two period, exactly.

    x / period and floor are exact, and so is removing that multiple of the period (the
    result is smaller than x and on the same grid), so the fraction remap's fixed point
    takes is unchanged: sampling the wrap-padded frame there gives BORDER_WRAP's pixels.
    (np.fmod is exact too, but a libm call per element: slower than the remap it saves.)
    """
    m = np.floor(x * np.float32(1.0 / period))
    m *= np.float32(period)
    x -= m
    return x


def light_at(depth: np.ndarray | float) -> np.ndarray | float:
    """Downwelling light from the surface at a depth (1 at the surface)."""
    return np.exp(-DOWNWELL * np.asarray(depth, np.float32))


class Scene:
    """Everything needed to draw one object's pool for one config; render() is pure."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.intr = Intrinsics.from_config(config)
        self.atlas = make_atlas(POOL)
        # remap samples a 4-channel image ~2x faster than a 3-channel one (its vectorised
        # path), with the same B, G, R values: the atlas is sampled as BGRA
        self._atlas_bgra = cv2.cvtColor(self.atlas.image, cv2.COLOR_BGR2BGRA)
        self.caustic = caustic_frames()
        self.caustic_mean = np.float32(self.caustic.mean())
        # the frames with their first rows and columns repeated after the last, for
        # sampling with coordinates reduced modulo the period (see background())
        self._caustic_pad = np.pad(
            self.caustic, ((0, 0), (0, _CAUSTIC_PAD), (0, _CAUSTIC_PAD)), mode="wrap"
        )
        self.mesh = object_mesh(config.object)
        self.target_faces = np.isin(self.mesh.faces[:, 0], self.mesh.target)
        rng = np.random.default_rng([config.seed, 0x5A17])
        self._particles = rng.uniform(0.0, _PARTICLE_BOX, (_PARTICLES, 3))
        self._particle_vel = rng.normal(0.0, 0.01, (_PARTICLES, 3))
        self.noise = noise_bank(config.width, config.height, config.noise_sigma, config.seed)
        # the ray-cast background is at most 640 px wide: finer is lost in the water's blur
        scale = min(config.background_scale, 640.0 / config.width)
        bw = max(16, round(config.width * scale))
        bh = max(12, round(config.height * scale))
        self.bg_size = (bw, bh)
        # camera-frame rays of the background pixels' centres (forward = 1)
        u = ((np.arange(bw) + 0.5) * config.width / bw - self.intr.cx) / self.intr.f
        v = ((np.arange(bh) + 0.5) * config.height / bh - self.intr.cy) / self.intr.f
        self.ray_r = np.repeat(u[None, :], bh, axis=0).astype(np.float32)
        self.ray_d = np.repeat(v[:, None], bw, axis=1).astype(np.float32)
        self.ray_d[np.abs(self.ray_d) < 1e-6] = 1e-6
        self.ray_n = np.sqrt(1.0 + self.ray_r**2 + self.ray_d**2).astype(np.float32)
        self.ray_r_row = np.ascontiguousarray(self.ray_r[:1])  # every row is the same
        self.ray_d_col = np.ascontiguousarray(self.ray_d[:, :1])  # every column is the same
        self.bg_vignette = vignette(self.ray_r, self.ray_d).astype(np.float32)
        # haze by distance as lookup tables: transmission x255 and in-scattered light
        d = (np.arange(256, dtype=np.float32) + 0.5) / _HAZE_BINS_PER_M
        trans = np.exp(-d[:, None] * ATTENUATION)
        self.haze_t = np.round(trans * 255.0).astype(np.uint8).reshape(1, 256, 3)
        self.haze_c = np.round(WATER * (1.0 - trans)).astype(np.uint8).reshape(1, 256, 3)

    # -- background ---------------------------------------------------------------------------
    @staticmethod
    def caustic_index(t_s: float) -> int:
        return int(t_s / CAUSTIC_PERIOD_S * CAUSTIC_FRAMES) % CAUSTIC_FRAMES

    def caustic_frame(self, t_s: float) -> tuple[np.ndarray, float, float]:
        """The caustic animation frame at ``t_s`` and its drift (texels)."""
        k = self.caustic_index(t_s)
        return self.caustic[k], 0.09 * t_s * _CAUSTIC_PPM, 0.05 * t_s * _CAUSTIC_PPM

    def background(self, cam: Camera, t_s: float) -> np.ndarray:
        """Floor, walls and surface ray-cast at the background size, lit and hazed, BGR."""
        L, W, D = POOL
        c, s = math.cos(cam.yaw), math.sin(cam.yaw)
        # The camera is level: a ray's horizontal direction depends only on its column and
        # its vertical one only on its row.  So everything about the walls is computed on
        # one row (bw values) and about the floor and surface on one column (bh values),
        # then broadcast: the same float32 operations on the same values as per pixel, at
        # a fraction of the cost.
        wx = c - s * self.ray_r_row  # (1, bw)
        wy = s + c * self.ray_r_row
        wz = self.ray_d_col  # (bh, 1)
        wx[np.abs(wx) < 1e-6] = 1e-6
        wy[np.abs(wy) < 1e-6] = 1e-6
        f32 = np.float32
        tx = np.where(wx > 0, f32(L - cam.x), f32(-cam.x)) / wx
        ty = np.where(wy > 0, f32(W / 2 - cam.y), f32(-W / 2 - cam.y)) / wy
        tz = np.where(wz > 0, f32(D - cam.z), f32(-cam.z)) / wz
        txy = np.minimum(tx, ty)
        t = np.minimum(txy, tz)  # (bh, bw)
        hx, hy, hz = cam.x + t * wx, cam.y + W / 2 + t * wy, cam.z + t * wz
        hit_z = tz <= t
        hit_y = ~hit_z & (ty <= tx)
        a = self.atlas
        eps = 0.5 / PPM
        np.clip(hx, eps, L - eps, out=hx)
        np.clip(hy, eps, W - eps, out=hy)
        np.clip(hz, eps, D - eps, out=hz)
        # atlas texel coordinates of each hit (see scene_textures for the layout)
        map_u = np.where(hit_z | hit_y, hx, hy) * PPM
        map_u[~(hit_z | hit_y) & (wx < 0)] += a.near_u0
        band_v = np.where(hit_y, np.where(wy < 0, f32(a.left_v0), f32(a.right_v0)), f32(a.end_v0))
        band_v = np.where(hit_z, np.where(wz > 0, f32(a.floor_v0), f32(a.surface_v0)), band_v)
        map_v = np.where(hit_z, hy, hz) * PPM + band_v
        map_u -= 0.5
        map_v -= 0.5
        tex = cv2.remap(
            self._atlas_bgra, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        tex = cv2.cvtColor(tex, cv2.COLOR_BGRA2BGR)
        frame, du, dv = self.caustic_frame(t_s)
        # caustics are soft: sample them at half the background size and upscale
        hx2, hy2, hz2 = hx[::2, ::2], hy[::2, ::2], hz[::2, ::2]
        cu = _wrap((hx2 + 0.5 * hz2) * _CAUSTIC_PPM + du, frame.shape[1])
        cv_ = _wrap((hy2 + 0.3 * hz2) * _CAUSTIC_PPM + dv, frame.shape[0])
        # the same pixels as BORDER_WRAP on the frame, ~5x faster (remap's in-bounds path)
        caus = cv2.remap(
            self._caustic_pad[self.caustic_index(t_s)],
            cu,
            cv_,
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        # far away the web is finer than a pixel: fade it to its mean there (no aliasing)
        fade = np.clip((t[::2, ::2] * self.ray_n[::2, ::2] - 2.0) * 0.2, 0.0, 1.0)
        caus = caus * (1.0 - fade) + self.caustic_mean * fade
        caus = cv2.resize(caus, self.bg_size, interpolation=cv2.INTER_LINEAR)
        caus *= self.config.caustics / 255.0
        dist = t * self.ray_n
        gain = np.exp(-DOWNWELL * hz) * (0.72 + (1.2 * np.exp(-0.8 * hz)) * caus)
        gain += HEADLIGHT / (1.0 + 0.6 * dist * dist)
        surface = hit_z & (wz < 0)
        gain[surface] = 1.05 + 0.5 * caus[surface]
        gain *= self.bg_vignette
        g8 = np.clip(gain * 100.0, 0.0, 255.0).astype(np.uint8)
        lit = cv2.multiply(tex, cv2.merge((g8, g8, g8)), scale=0.01)
        idx = np.clip(dist * _HAZE_BINS_PER_M, 0, 255).astype(np.uint8)
        idx3 = cv2.merge((idx, idx, idx))
        out = cv2.multiply(lit, cv2.LUT(idx3, self.haze_t), scale=1.0 / 255.0)
        return cv2.add(out, cv2.LUT(idx3, self.haze_c))

    # -- objects ------------------------------------------------------------------------------
    def draw_mesh(
        self,
        img: np.ndarray,
        mesh: scene_objects.Mesh,
        cam: Camera,
        t_s: float,
        only: np.ndarray | None = None,
    ) -> None:
        """Draw a mesh (or the faces where ``only`` is True) into a full-size frame."""
        u, v, fwd = project(mesh.vertices, cam, self.intr)
        faces = mesh.faces
        in_front = (fwd[faces] > NEAR_M).all(axis=1)
        if only is not None:
            in_front &= only
        centroid = mesh.vertices[faces].mean(axis=1)
        view = centroid - np.array([cam.x, cam.y, cam.z])
        facing = np.einsum("ij,ij->i", mesh.normals, view) < 0.0
        keep = np.nonzero(in_front & facing)[0]
        if keep.size == 0:
            return
        view = view[keep]
        dist = np.linalg.norm(view, axis=1)
        n = mesh.normals[keep]
        up = np.clip(-n[:, 2], 0.0, 1.0)  # facing the surface light
        toward = np.clip(-np.einsum("ij,ij->i", n, view) / dist, 0.0, 1.0)
        cz = centroid[keep, 2]
        frame, du, dv = self.caustic_frame(t_s)
        size = frame.shape[0]
        ci = ((centroid[keep, 0] + 0.5 * cz) * _CAUSTIC_PPM + du).astype(int) % size
        cy_ = centroid[keep, 1] + POOL.width / 2 + 0.3 * cz
        cj = (cy_ * _CAUSTIC_PPM + dv).astype(int) % size
        caus = frame[cj, ci] * (self.config.caustics / 255.0)
        head = HEADLIGHT * toward / (1.0 + 0.6 * dist * dist)
        pc = centroid[keep] - np.array([cam.x, cam.y, cam.z])
        cs, sn = math.cos(cam.yaw), math.sin(cam.yaw)
        fw = np.maximum(pc[:, 0] * cs + pc[:, 1] * sn, NEAR_M)
        vig = vignette((-pc[:, 0] * sn + pc[:, 1] * cs) / fw, pc[:, 2] / fw)
        gain = light_at(cz) * (0.75 + 0.35 * up + 0.8 * caus * up) + head
        color = mesh.colors[keep] * (gain * vig)[:, None]
        color += (mesh.specular[keep] * 200.0 * toward**8 / (1.0 + dist * dist))[:, None]
        trans = np.exp(-dist[:, None] * ATTENUATION)
        color = np.clip(color * trans + WATER * (1.0 - trans), 0.0, 255.0)
        group = mesh.group[keep]
        gsum = np.bincount(group, weights=dist)
        gcount = np.maximum(np.bincount(group), 1)
        gdist = (gsum / gcount)[group]
        order = np.lexsort((-dist, mesh.layer[keep], -gdist))
        pts = np.stack([u, v], axis=1)
        pts = np.clip(pts, -1e5, 1e5)
        fixed = np.round((pts - 0.5) * 16.0).astype(np.int32)
        polys = fixed[faces[keep[order]]]  # (n, 4, 2), drawn far to near
        for poly, bgr in zip(polys, color[order].tolist(), strict=True):
            cv2.fillConvexPoly(img, poly, bgr, cv2.LINE_AA, 4)

    def target_box(self, cam: Camera) -> Box | None:
        """The unclipped box of the target's projection; None when any of it is behind us."""
        pts = self.mesh.vertices[self.mesh.target]
        u, v, fwd = project(pts, cam, self.intr)
        if (fwd <= NEAR_M).any():
            return None
        x0, x1, y0, y1 = float(u.min()), float(u.max()), float(v.min()), float(v.max())
        return Box(x0, y0, x1 - x0, y1 - y0)

    # -- suspended particles -------------------------------------------------------------------
    def draw_particles(self, img: np.ndarray, cam: Camera, t_s: float) -> None:
        """Specks of suspended matter lit by the vehicle's lights (backscatter).

        A periodic 4 m box of slowly drifting particles follows the camera: the field is
        fixed in the pool (it moves with the water, not with the vehicle) and endless.
        """
        p = self._particles + self._particle_vel * t_s
        origin = np.array([cam.x, cam.y, cam.z]) - _PARTICLE_BOX / 2.0
        p = (p - origin) % _PARTICLE_BOX + origin
        u, v, fwd = project(p, cam, self.intr)
        h, w = img.shape[:2]
        ok = (fwd > 0.15) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        if not ok.any():
            return
        ui, vi, d = u[ok].astype(np.intp), v[ok].astype(np.intp), fwd[ok]
        glow = (110.0 * HEADLIGHT / (0.2 + d * d))[:, None] * np.array([1.0, 1.0, 0.8])
        px = img[vi, ui].astype(np.float32)
        img[vi, ui] = np.clip(px + glow, 0, 255).astype(np.uint8)

    # -- the frame ----------------------------------------------------------------------------
    def finish(self, img: np.ndarray, noise_key: int) -> np.ndarray:
        """Sensor noise, in place (the noise slice picked by the key).

        Vignetting is already in the background and the faces' colours; lens softness
        comes from the upscaled background and the anti-aliased polygons.
        """
        if self.config.noise_sigma > 0:
            nb = self.noise
            oy = noise_key % nb.margin
            ox = (noise_key // nb.margin) % nb.margin
            h, w = img.shape[:2]
            cv2.add(img, nb.plus[oy : oy + h, ox : ox + w], dst=img)
            cv2.subtract(img, nb.minus[oy : oy + h, ox : ox + w], dst=img)
        return img

    def render_base(self, cam: Camera, t_s: float, *, show_target: bool = True) -> np.ndarray:
        """The pool and the target, before overlays (bubbles, pole) and finishing."""
        bg = self.background(cam, t_s)
        img = cv2.resize(bg, (self.intr.width, self.intr.height), interpolation=cv2.INTER_LINEAR)
        self.draw_mesh(img, self.mesh, cam, t_s, None if show_target else ~self.target_faces)
        self.draw_particles(img, cam, t_s)
        return img
