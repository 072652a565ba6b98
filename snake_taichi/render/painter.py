"""Painting a frame in Taichi kernels, for GGUI's offscreen window.

Per frame, Taichi kernels paint the whole image and GGUI shows it:
1. ``fill`` colours fluid particles by speed, pressure or vorticity through a fixed
   colormap range (so frames compare), wall particles grey;
2. ``splat`` rasterises each particle as a disc of radius spacing/2 (times
   ``render.particle_scale``): each pixel keeps the largest particle id covering it,
   so later particles lie on top, as GGUI draws circles in vertex order, and the
   picture does not flicker when the neighbour grid re-sorts the particles;
3. ``paint`` colours the pixels, draws the reflecting faces of the domain as lines and
   the snake as a metaball implicit surface, a sum of compact falloffs
   (1 - (d / 2R)^2)^2 around the metaball centres thresholded at one ball's value at
   d = R, shaded from the field's gradient;
4. GGUI (``ti.ui.Window(show_window=False)``) draws that image as one textured quad
   (``canvas.set_image``) and reads its frame back, (W, H, 4) floats with y up, which
   ``to_rgb8`` transposes and flips into an (H, W, 3) uint8 image; numpy stamps the
   time and swimming speed with a built-in 5 x 7 bitmap font.
Painting in Taichi rather than as 100k GGUI circles keeps lavapipe's rasteriser to a
single quad: at 1280 x 720 the software rasteriser's circles alone took longer than
the whole frame now does. ``video`` writes the frames.
"""

import sys
from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..config.derived import reference_speed
from ..errors import ConfigError
from ..physics.domain import Box
from ..physics.model import Simulation
from ..setup.kinds import BODY, FLUID
from .surface import ISO

BACKGROUND = (0.06, 0.07, 0.10)
WALL_COLOUR = (0.55, 0.55, 0.58)
SNAKE_COLOUR = np.array([0.93, 0.62, 0.18])


@dataclass(frozen=True)
class View:
    """An orthographic 2D camera: world rectangle [lower, upper] fitted into the image."""

    lower: tuple[float, float]
    upper: tuple[float, float]
    width: int
    height: int

    @property
    def scale(self) -> float:
        """Pixels per metre."""
        return min(
            self.width / (self.upper[0] - self.lower[0]),
            self.height / (self.upper[1] - self.lower[1]),
        )

    @property
    def origin(self) -> tuple[float, float]:
        """World point at pixel (0, 0) (bottom-left), centring the rectangle."""
        s = self.scale
        cx = 0.5 * (self.lower[0] + self.upper[0]) - 0.5 * self.width / s
        cy = 0.5 * (self.lower[1] + self.upper[1]) - 0.5 * self.height / s
        return cx, cy


def colormap_table(name: str, n: int = 256) -> np.ndarray:
    """(n, 3) RGB samples of a matplotlib colormap."""
    import matplotlib

    try:
        cmap = matplotlib.colormaps[name]
    except KeyError:
        raise ConfigError(
            "render",
            "render.colormap",
            f"got {name!r}; allowed: a matplotlib colormap such as viridis, magma, coolwarm",
        ) from None
    return cmap(np.linspace(0, 1, n))[:, :3].astype(np.float32)


def colour_range(sim: Simulation) -> tuple[float, float]:
    """The configured range, or a fixed one derived from the scene's scales."""
    lo, hi = sim.scene.render.range
    if hi > lo:
        return lo, hi
    der, mode = sim.der, sim.scene.render.color_by
    u = reference_speed(sim.scene)  # U_ref as c0 takes it (0 in the scene: from the gait)
    if mode == "speed":
        return 0.0, u
    if mode == "pressure":
        g = float(np.linalg.norm(sim.scene.sph.gravity))
        depth = sim.scene.domain.upper[1] - sim.scene.domain.lower[1]
        p = max(der.rho0 * g * depth, der.rho0 * u * u)
        return -0.5 * p, p
    w = u / (0.5 * (sim.scene.domain.upper[1] - sim.scene.domain.lower[1]))
    return -4.0 * w, 4.0 * w


@ti.func
def colormap_at(lut: ti.template(), n_lut: ti.template(), lo, hi, q):
    """The colormap ``lut`` (``n_lut`` colours) at q on the scale [lo, hi], clamped."""
    s = ti.math.clamp((q - lo) / (hi - lo), 0.0, 1.0)
    return lut[ti.cast(s * (n_lut - 1), ti.i32)]


@ti.data_oriented
class Painter:
    """Taichi kernels that paint a frame: particle discs, walls and the metaball snake.

    It reads the simulation through its public API alone (``load``: positions,
    kinds and the colour quantity in pid order, the metaballs' centres and radii),
    into fields of its own.
    """

    def __init__(self, sim: Simulation, view: View, lines: list[tuple[float, ...]]) -> None:
        """``lines``: axis-aligned segments (x0, y0, x1, y1) in pixels, drawn over the
        particles."""
        cfg = sim.scene.render
        self.dim, self.n = sim.dim, sim.n_particles
        n = self.n
        self.x = ti.Vector.field(self.dim, ti.f32, n)  # positions, by pid, m
        self.v = ti.Vector.field(self.dim, ti.f32, n)  # velocities (colour by speed), m/s
        self.q = ti.field(ti.f32, n)  # pressure, Pa, or vorticity, 1/s (by pid)
        self.kind = ti.field(ti.i32, n)  # particle kinds, by pid
        self.col = ti.Vector.field(3, ti.f32, n)  # RGB of each particle, by pid
        lut = colormap_table(cfg.colormap)
        self.lut = ti.Vector.field(3, ti.f32, len(lut))
        self.lut.from_numpy(lut)
        self.n_lut = len(lut)
        self.lo, self.hi = colour_range(sim)
        self.mode = ("speed", "pressure", "vorticity").index(cfg.color_by)
        self.origin, self.scale = view.origin, view.scale
        self.W, self.H = view.width, view.height
        # disc radius in pixels; at least half a pixel diagonal, so that every particle
        # covers the pixel it sits in
        self.r_px = max(0.5 * sim.der.dx * view.scale * cfg.particle_scale, 0.7072)
        self.line_half = max(0.002 * view.height, 0.5)  # half line width, px
        self.lines = tuple(lines)
        self.top = ti.field(ti.i32, (view.width, view.height))  # pid on top at each pixel
        # RGBA8, y up: the format of GGUI's canvas, so set_image copies without converting
        self.image = ti.Vector.field(4, ti.u8, (view.width, view.height))
        balls = sim.metaballs()
        self.has_balls = len(balls["X"]) > 0
        self.n_balls = max(len(balls["X"]), 1)
        self.ball_x = ti.Vector.field(self.dim, ti.f32, self.n_balls)  # centres, m
        self.ball_r = ti.field(ti.f32, self.n_balls)  # radii, m
        dom = sim.domain
        self.box = Box(dom.lower, dom.upper, dom.periodic)  # metaballs' periodic images
        self.kind.from_numpy(sim.kinds().astype(np.int32))  # a particle's kind never changes

    def load(self, sim: Simulation, balls: dict[str, np.ndarray]) -> None:
        """The state to paint, through the simulation's public API (``balls``: its
        :meth:`~snake_taichi.physics.model.Simulation.metaballs` now)."""
        sim.copy_by_pid("x", self.x)
        if self.mode == 0:
            sim.copy_by_pid("v", self.v)
        elif self.mode == 1:
            sim.copy_by_pid("p", self.q)
        else:
            self.q.from_numpy(sim.vorticity().astype(np.float32))
        if self.has_balls:
            self.ball_x.from_numpy(balls["X"].astype(np.float32))
            self.ball_r.from_numpy(balls["R"].astype(np.float32))

    @ti.kernel
    def fill(self):
        """The colour of every fluid and wall particle (bodies are drawn as metaballs)."""
        for i in range(self.n):
            c = ti.Vector(WALL_COLOUR)
            if self.kind[i] == FLUID:
                q = 0.0
                if ti.static(self.mode == 0):
                    q = self.v[i].norm()
                else:
                    q = self.q[i]
                c = colormap_at(self.lut, self.n_lut, self.lo, self.hi, q)
            self.col[i] = c

    @ti.kernel
    def splat(self):
        """``top``: the largest pid of the fluid and wall discs covering each pixel."""
        for px, py in self.top:
            self.top[px, py] = -1
        r = self.r_px
        # the largest pid first: a later, smaller one fails the plain read and skips
        # its atomic, which the max would have ignored anyway
        for k in range(self.n):
            i = self.n - 1 - k
            if self.kind[i] != BODY:
                x = self.x[i]
                cx = (x[0] - self.origin[0]) * self.scale  # pixel coordinates, y up
                cy = (x[1] - self.origin[1]) * self.scale
                x0 = ti.max(ti.cast(ti.floor(cx - r), ti.i32), 0)
                x1 = ti.min(ti.cast(ti.floor(cx + r), ti.i32), self.W - 1)
                y0 = ti.max(ti.cast(ti.floor(cy - r), ti.i32), 0)
                y1 = ti.min(ti.cast(ti.floor(cy + r), ti.i32), self.H - 1)
                for px in range(x0, x1 + 1):
                    for py in range(y0, y1 + 1):
                        dx, dy = px + 0.5 - cx, py + 0.5 - cy
                        if dx * dx + dy * dy <= r * r and i > self.top[px, py]:
                            ti.atomic_max(self.top[px, py], i)

    @ti.func
    def _snake(self, px, py):
        """RGBA of the snake's implicit surface at pixel (px, py) (alpha 0 outside)."""
        light = ti.Vector([-0.4, 0.5, 0.77]).normalized()
        w = ti.Vector(
            [self.origin[0] + (px + 0.5) / self.scale, self.origin[1] + (py + 0.5) / self.scale]
        )
        f, gx, gy = 0.0, 0.0, 0.0
        for k in range(self.n_balls):
            d = self.box.nearest_image(w - self.ball_x[k])
            rr = 4.0 * self.ball_r[k] * self.ball_r[k]
            u = 1.0 - d.norm_sqr() / rr
            if u > 0.0:
                f += u * u
                gx += -4.0 * u * d[0] / rr
                gy += -4.0 * u * d[1] / rr
        rgba = ti.Vector([0.0, 0.0, 0.0, 0.0])
        if f >= ISO:
            n = ti.Vector([-gx, -gy, 6.0 / (self.scale * self.ball_r[0]) + 1.0]).normalized()
            shade = 0.35 + 0.65 * ti.max(n.dot(light), 0.0)
            edge = ti.math.clamp((f - ISO) * 8.0, 0.0, 1.0)
            rgba = ti.Vector(
                [
                    SNAKE_COLOUR[0] * shade,
                    SNAKE_COLOUR[1] * shade,
                    SNAKE_COLOUR[2] * shade,
                    0.6 + 0.4 * edge,
                ]
            )
        return rgba

    @ti.kernel
    def paint(self, x0: ti.i32, x1: ti.i32, y0: ti.i32, y1: ti.i32):
        """``image``: background, particle colours, wall lines, then the snake over
        them, which is sought in the pixel box [x0, x1) x [y0, y1) only."""
        hw = self.line_half
        for px, py in self.image:
            pid = self.top[px, py]
            rgb = ti.Vector(BACKGROUND)
            if pid >= 0:
                rgb = self.col[pid]
            cx, cy = px + 0.5, py + 0.5
            for seg in ti.static(self.lines):
                sx0, sy0, sx1, sy1 = seg
                if sx0 - hw <= cx <= sx1 + hw and sy0 - hw <= cy <= sy1 + hw:
                    rgb = ti.Vector(WALL_COLOUR)
            if ti.static(self.has_balls):
                if x0 <= px < x1 and y0 <= py < y1:
                    s = self._snake(px, py)
                    rgb = rgb * (1.0 - s[3]) + ti.Vector([s[0], s[1], s[2]]) * s[3]
            level = ti.math.clamp(rgb, 0.0, 1.0) * 255.0 + 0.5
            self.image[px, py] = ti.Vector([level[0], level[1], level[2], 255.0]).cast(ti.u8)


TILE = 16  # pixels a side: the transpose's reads and writes stay in cache lines
PACK = 4  # pixels whose RGB bytes one packed row write fills: 3 u32 words


def to_rgb8(buf: np.ndarray, out: np.ndarray) -> None:
    """GGUI's (W, H, 4) y-up float buffer into ``out``, an (H, W, 3) uint8 image with
    row 0 on top."""
    # flat views: the kernel computes each index itself, which LLVM keeps cheaper
    # than a 3-D ndarray's strided indexing
    w, h = buf.shape[:2]
    src = np.ascontiguousarray(buf).reshape(-1)
    flat = out.reshape(-1)
    if packs(w, flat):
        _to_rgb8(src, flat.view(np.uint32), w, h, True)
    else:
        _to_rgb8(src, flat, w, h, False)


def packs(w: int, flat: np.ndarray) -> bool:
    """Whether a row of ``w`` RGB8 pixels goes out as whole little-endian u32 words:
    3 words per 4 pixels, so the width must be a multiple of 4 and the image's bytes
    aligned to 4 (numpy's own allocations are)."""
    aligned = flat.flags.c_contiguous and flat.ctypes.data % 4 == 0
    return sys.byteorder == "little" and w % PACK == 0 and aligned


@ti.func
def _level(buf: ti.template(), src):
    """The 8-bit level of the float at ``buf[src]``, clamped to [0, 1]."""
    return ti.cast(ti.math.clamp(buf[src], 0.0, 1.0) * 255.0, ti.u32)


@ti.kernel
def _to_rgb8(
    buf: ti.types.ndarray(dtype=ti.f32, ndim=1),
    out: ti.types.ndarray(ndim=1),
    w: ti.i32,
    h: ti.i32,
    packed: ti.template(),
):
    # a transpose in tiles: row by row, one side's accesses would stride a whole
    # image row apart (half the time of the untiled loop at 1280 x 720). Packed (out
    # u32): each 4 pixels' 12 bytes as 3 words, the same bytes; the byte stores were
    # most of the time (2.0 to 2.3 against 5.7 to 6.7 ms at 1280 x 720)
    for bx, by in ti.ndrange((w + TILE - 1) // TILE, (h + TILE - 1) // TILE):
        if ti.static(packed):
            for j, g in ti.ndrange(TILE, TILE // PACK):
                px0, py = bx * TILE + g * PACK, by * TILE + j
                if px0 < w and py < h:
                    b = ti.Vector([0] * (3 * PACK), ti.u32)
                    for q in ti.static(range(PACK)):
                        for c in ti.static(range(3)):
                            b[3 * q + c] = _level(buf, ((px0 + q) * h + py) * 4 + c)
                    dst = ((h - 1 - py) * w + px0) * 3 // 4
                    for k in ti.static(range(3)):
                        word = b[4 * k] | (b[4 * k + 1] << 8) | (b[4 * k + 2] << 16)
                        out[dst + k] = word | (b[4 * k + 3] << 24)
        else:
            for i, j in ti.ndrange(TILE, TILE):
                px, py = bx * TILE + i, by * TILE + j
                if px < w and py < h:
                    src = (px * h + py) * 4
                    dst = ((h - 1 - py) * w + px) * 3
                    for c in ti.static(range(3)):
                        out[dst + c] = ti.cast(_level(buf, src + c), ti.u8)
