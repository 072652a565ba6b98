"""Offscreen rendering with Taichi GGUI: frames, a streamed H.264 video, overlay text.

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
the whole frame now does (bench/README.md). Frames go to ``frames/frame_000000.png``
and, as they arrive, to imageio-ffmpeg (libx264, yuv420p, fragmented MP4 so that a
run cut short still plays).
"""

import math
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import taichi as ti

from .config import ConfigError
from .outputs import write_png
from .particles import BODY, FLUID
from .simulation import Simulation

VIDEO = "swim.mp4"
BACKGROUND = (0.06, 0.07, 0.10)
WALL_COLOUR = (0.55, 0.55, 0.58)
SNAKE_COLOUR = np.array([0.93, 0.62, 0.18])
ISO = 0.5625  # (1 - (1/2)^2)^2: one metaball's falloff at d = R


def vulkan_available() -> bool:
    """Whether a Vulkan loader and at least one driver (ICD) are installed."""
    try:
        out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, check=False)
        loader = "libvulkan.so.1" in out.stdout
    except OSError:
        loader = any(Path(d).glob("libvulkan.so.1") for d in ("/usr/lib", "/usr/lib64"))
    icd_dirs = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
    icd = any(any(Path(d).glob("*.json")) for d in icd_dirs if Path(d).is_dir())
    return loader and icd


def check_vulkan() -> None:
    """Stop before simulating when GGUI cannot render (one line, exit 2)."""
    if not vulkan_available():
        raise ConfigError(
            "render",
            "vulkan",
            "no Vulkan driver found; install one with "
            "'apt-get install mesa-vulkan-drivers libvulkan1', or pass --no-render",
        )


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
    u = sim.scene.sph.reference_speed
    if mode == "speed":
        return 0.0, u
    if mode == "pressure":
        g = float(np.linalg.norm(sim.scene.sph.gravity))
        depth = sim.scene.domain.upper[1] - sim.scene.domain.lower[1]
        p = max(der.rho0 * g * depth, der.rho0 * u * u)
        return -0.5 * p, p
    w = u / (0.5 * (sim.scene.domain.upper[1] - sim.scene.domain.lower[1]))
    return -4.0 * w, 4.0 * w


@ti.data_oriented
class Painter:
    """Taichi kernels that paint a frame: particle discs, walls and the metaball snake."""

    def __init__(self, sim: Simulation, view: View, lines: list[tuple[float, ...]]) -> None:
        """``lines``: axis-aligned segments (x0, y0, x1, y1) in pixels, drawn over the
        particles."""
        self.sim, self.ps, self.dim = sim, sim.ps, sim.dim
        n = sim.ps.n
        self.col = ti.Vector.field(3, ti.f32, n)  # RGB of each particle, by pid
        lut = colormap_table(sim.scene.render.colormap)
        self.lut = ti.Vector.field(3, ti.f32, len(lut))
        self.lut.from_numpy(lut)
        self.n_lut = len(lut)
        self.lo, self.hi = colour_range(sim)
        self.mode = ("speed", "pressure", "vorticity").index(sim.scene.render.color_by)
        self.origin, self.scale = view.origin, view.scale
        self.W, self.H = view.width, view.height
        cfg = sim.scene.render
        # disc radius in pixels; at least half a pixel diagonal, so that every particle
        # covers the pixel it sits in
        self.r_px = max(0.5 * sim.der.dx * view.scale * cfg.particle_scale, 0.7072)
        self.line_half = max(0.002 * view.height, 0.5)  # half line width, px
        self.lines = tuple(lines)
        self.top = ti.field(ti.i32, (view.width, view.height))  # pid on top at each pixel
        # RGBA8, y up: the format of GGUI's canvas, so set_image copies without converting
        self.image = ti.Vector.field(4, ti.u8, (view.width, view.height))

    @ti.func
    def _vorticity_task(
        self, i, j, nb: ti.template(), rij, r, acc: ti.template(), fluid_j: ti.template()
    ):
        ps = self.ps
        g = self.sim.kernel.grad(rij, r)
        dv = nb["v"] - ps.v[i]  # zero for j = i
        w = self.sim.fluid.mass_of(j, fluid_j) / nb["rho"] * (dv[1] * g[0] - dv[0] * g[1])
        if ti.static(not fluid_j):
            w = ti.select(ps.kind[j] == FLUID, w, 0.0)
        acc += w

    @ti.kernel
    def fill(self):
        """The colour of every fluid and wall particle (bodies are drawn as metaballs)."""
        ps = self.ps
        for i in range(ps.n):
            c = ti.Vector(WALL_COLOUR)
            if ps.kind[i] == FLUID:
                q = 0.0
                if ti.static(self.mode == 0):
                    q = ps.v[i].norm()
                elif ti.static(self.mode == 1):
                    q = ps.p[i]
                else:
                    if ti.static(self.dim == 2):
                        self.sim.grid.for_each_neighbour(i, self._vorticity_task, q, ("v", "rho"))
                s = ti.math.clamp((q - self.lo) / (self.hi - self.lo), 0.0, 1.0)
                c = self.lut[ti.cast(s * (self.n_lut - 1), ti.i32)]
            self.col[ps.pid[i]] = c

    @ti.kernel
    def splat(self):
        """``top``: the largest pid of the fluid and wall discs covering each pixel."""
        ps = self.ps
        for px, py in self.top:
            self.top[px, py] = -1
        r = self.r_px
        for i in range(ps.n):
            if ps.kind[i] != BODY:
                x = ps.x[i]
                cx = (x[0] - self.origin[0]) * self.scale  # pixel coordinates, y up
                cy = (x[1] - self.origin[1]) * self.scale
                x0 = ti.max(ti.cast(ti.floor(cx - r), ti.i32), 0)
                x1 = ti.min(ti.cast(ti.floor(cx + r), ti.i32), self.W - 1)
                y0 = ti.max(ti.cast(ti.floor(cy - r), ti.i32), 0)
                y1 = ti.min(ti.cast(ti.floor(cy + r), ti.i32), self.H - 1)
                for px in range(x0, x1 + 1):
                    for py in range(y0, y1 + 1):
                        dx, dy = px + 0.5 - cx, py + 0.5 - cy
                        if dx * dx + dy * dy <= r * r:
                            ti.atomic_max(self.top[px, py], ps.pid[i])

    @ti.func
    def _snake(self, px, py):
        """RGBA of the snake's implicit surface at pixel (px, py) (alpha 0 outside)."""
        b = self.sim.bodies
        light = ti.Vector([-0.4, 0.5, 0.77]).normalized()
        w = ti.Vector(
            [self.origin[0] + (px + 0.5) / self.scale, self.origin[1] + (py + 0.5) / self.scale]
        )
        f, gx, gy = 0.0, 0.0, 0.0
        for k in range(b.n):
            d = b.min_image(w - b.X[k])
            rr = 4.0 * b.R[k] * b.R[k]
            u = 1.0 - d.norm_sqr() / rr
            if u > 0.0:
                f += u * u
                gx += -4.0 * u * d[0] / rr
                gy += -4.0 * u * d[1] / rr
        rgba = ti.Vector([0.0, 0.0, 0.0, 0.0])
        if f >= ISO:
            n = ti.Vector([-gx, -gy, 6.0 / (self.scale * b.R[0]) + 1.0]).normalized()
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
            if ti.static(self.sim.bodies.active):
                if x0 <= px < x1 and y0 <= py < y1:
                    s = self._snake(px, py)
                    rgb = rgb * (1.0 - s[3]) + ti.Vector([s[0], s[1], s[2]]) * s[3]
            level = ti.math.clamp(rgb, 0.0, 1.0) * 255.0 + 0.5
            self.image[px, py] = ti.Vector([level[0], level[1], level[2], 255.0]).cast(ti.u8)

    def to_rgb8(self, buf: np.ndarray, out: np.ndarray) -> None:
        """GGUI's (W, H, 4) y-up float buffer into an (H, W, 3) uint8 image, row 0 on top."""
        # flat views: the kernel computes each index itself, which LLVM keeps cheaper
        # than a 3-D ndarray's (1280 x 720 on 2 threads: 7.6 against 10.5 ms, min of 30)
        self._to_rgb8(np.ascontiguousarray(buf).reshape(-1), out.reshape(-1))

    @ti.kernel
    def _to_rgb8(
        self,
        buf: ti.types.ndarray(dtype=ti.f32, ndim=1),
        out: ti.types.ndarray(dtype=ti.u8, ndim=1),
    ):
        for px, py in ti.ndrange(self.W, self.H):
            src = (px * self.H + py) * 4
            dst = ((self.H - 1 - py) * self.W + px) * 3
            for c in ti.static(range(3)):
                level = ti.math.clamp(buf[src + c], 0.0, 1.0) * 255.0
                out[dst + c] = ti.cast(level, ti.u8)


# 5 x 7 bitmap glyphs, one string of 7 rows of 5 bits per character.
_GLYPHS = {
    "0": "01110 10001 10011 10101 11001 10001 01110",
    "1": "00100 01100 00100 00100 00100 00100 01110",
    "2": "01110 10001 00001 00010 00100 01000 11111",
    "3": "11110 00001 00001 01110 00001 00001 11110",
    "4": "00010 00110 01010 10010 11111 00010 00010",
    "5": "11111 10000 11110 00001 00001 10001 01110",
    "6": "00110 01000 10000 11110 10001 10001 01110",
    "7": "11111 00001 00010 00100 01000 01000 01000",
    "8": "01110 10001 10001 01110 10001 10001 01110",
    "9": "01110 10001 10001 01111 00001 00010 01100",
    ".": "00000 00000 00000 00000 00000 01100 01100",
    "-": "00000 00000 00000 11111 00000 00000 00000",
    "=": "00000 00000 11111 00000 11111 00000 00000",
    "/": "00001 00010 00010 00100 01000 01000 10000",
    " ": "00000 00000 00000 00000 00000 00000 00000",
    "t": "01000 01000 11110 01000 01000 01001 00110",
    "s": "00000 00000 01111 10000 01110 00001 11110",
    "m": "00000 00000 11010 10101 10101 10101 10101",
    "U": "10001 10001 10001 10001 10001 10001 01110",
    "e": "00000 00000 01110 10001 11111 10000 01110",
}
_BITMAPS = {c: np.array([[b == "1" for b in row] for row in g.split()]) for c, g in _GLYPHS.items()}


def stamp_text(img: np.ndarray, text: str, x: int, y: int, scale: int = 2) -> None:
    """Draw ``text`` in white with a dark outline on an (H, W, 3) uint8 image, in place."""
    cols = []
    for ch in text:
        cols.append(_BITMAPS.get(ch, _BITMAPS[" "]))
        cols.append(np.zeros((7, 1), dtype=bool))
    mask = np.kron(np.concatenate(cols, axis=1), np.ones((scale, scale), dtype=bool))
    h, w = mask.shape
    h, w = min(h, img.shape[0] - y), min(w, img.shape[1] - x)
    if h <= 0 or w <= 0:
        return
    mask = mask[:h, :w]
    region = img[y : y + h, x : x + w]
    halo = np.zeros_like(mask)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            halo |= np.roll(np.roll(mask, dy, axis=0), dx, axis=1)
    region[halo] = (region[halo] * 0.3).astype(img.dtype)
    region[mask] = 255


class FrameWriter:
    """Renders frames on the scene's schedule into PNGs and a streamed mp4."""

    def __init__(
        self,
        sim: Simulation,
        run_dir: Path | None,
        resume: bool = False,
        start_frame: int = 0,
        show: bool = False,
    ) -> None:
        cfg = sim.scene.render
        self.cfg, self.dir = cfg, run_dir
        self.window = ti.ui.Window("snake_taichi", (cfg.width, cfg.height), show_window=show)
        self.canvas = self.window.get_canvas()
        self.attach(sim)
        self.count = start_frame
        self.next_t = start_frame / cfg.fps
        self.frames_dir = run_dir / "frames" if run_dir is not None else None
        if cfg.frames and self.frames_dir is not None:
            self.frames_dir.mkdir(exist_ok=True)
        self.segment = VIDEO if not resume else f"swim_part{int(time.time())}.mp4"
        self._writer = None
        self.render_s = 0.0  # frames after the first, s
        self.first_s = 0.0
        self.rendered = 0

    def attach(self, sim: Simulation) -> None:
        """Draw ``sim`` from now on (a new simulation after a reset)."""
        cfg = sim.scene.render
        self.sim = sim
        lo, hi = sim.layout.grid_lower, sim.layout.grid_upper
        self.view = View((lo[0], lo[1]), (hi[0], hi[1]), cfg.width, cfg.height)
        self.painter = Painter(sim, self.view, self._wall_lines())

    def _wall_lines(self) -> list[tuple[float, float, float, float]]:
        """The reflecting faces of the domain as segments (x0, y0, x1, y1) in pixels."""
        sim, v = self.sim, self.view
        lo, hi = sim.lower, sim.upper
        ox, oy = v.origin

        def px(x: float, y: float) -> tuple[float, float]:
            return (x - ox) * v.scale, (y - oy) * v.scale

        faces = {
            0: (*px(lo[0], lo[1]), *px(lo[0], hi[1])),
            1: (*px(hi[0], lo[1]), *px(hi[0], hi[1])),
            2: (*px(lo[0], lo[1]), *px(hi[0], lo[1])),
            3: (*px(lo[0], hi[1]), *px(hi[0], hi[1])),
        }
        return [seg for i, seg in faces.items() if sim.modes[i] == "reflect"]

    def _open_video(self):
        import imageio_ffmpeg

        gen = imageio_ffmpeg.write_frames(
            str(self.dir / self.segment),
            (self.cfg.width, self.cfg.height),
            fps=self.cfg.fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            quality=None,
            macro_block_size=2,
            ffmpeg_log_level="error",
            # veryfast: a third of the CPU of x264's default preset (medium) at crf 20,
            # and no larger (HD snake, 1280 x 512: 39 against 126 ms and 59 against 62 KB
            # per frame); ffmpeg encodes beside the simulation, on the same cores
            output_params=[
                "-preset",
                "veryfast",
                "-crf",
                "20",
                "-g",
                str(max(1, int(self.cfg.fps))),
                "-movflags",
                "frag_keyframe+empty_moov+default_base_moof",
            ],
        )
        gen.send(None)
        return gen

    def snake_box(self) -> tuple[int, int, int, int]:
        """Pixels (x0, x1, y0, y1) of a box around every metaball's falloff (2R): the
        whole axis where the chain crosses or touches a periodic seam (it then shows at
        both ends); empty without bodies."""
        b, v = self.sim.bodies, self.view
        if not b.active:
            return 0, 0, 0, 0
        x, reach = b.X.to_numpy().astype(np.float64), 2.0 * float(b.R.to_numpy().max())
        box: list[int] = []
        for a, pixels in ((0, v.width), (1, v.height)):
            c, lower, length = x[:, a], b.lower[a], b.length[a]
            if b.periodic[a]:
                c = lower + (c - lower) % length
            lo, hi = c.min() - reach, c.max() + reach
            if b.periodic[a] and (hi - lo > 0.5 * length or lo < lower or hi > lower + length):
                box += [0, pixels]
                continue
            p0 = math.floor((lo - v.origin[a]) * v.scale)
            p1 = math.ceil((hi - v.origin[a]) * v.scale) + 1
            box += [min(max(p0, 0), pixels), min(max(p1, 0), pixels)]
        return box[0], box[1], box[2], box[3]

    def draw(self) -> None:
        """Paint the frame and put it on the GGUI canvas (the live window's whole frame)."""
        self.painter.fill()
        self.painter.splat()
        self.painter.paint(*self.snake_box())
        self.canvas.set_image(self.painter.image)

    def render(self) -> np.ndarray:
        """The current state as an (H, W, 3) uint8 image, row 0 at the top."""
        sim = self.sim
        self.draw()
        buf = self.window.get_image_buffer_as_numpy()  # (W, H, 4) float, y up
        img = np.empty((self.cfg.height, self.cfg.width, 3), dtype=np.uint8)
        self.painter.to_rgb8(buf, img)
        text = f"t = {sim.t:.2f} s"
        if sim.bodies.active:
            mb = sim.metaballs()
            m = mb["M"]
            u = float((m[:, None] * mb["V"]).sum(axis=0)[0] / m.sum())
            text += f"   U = {u:.3f} m/s"
        stamp_text(img, text, 6, 6, scale=2 if self.cfg.height >= 120 else 1)
        return img

    def maybe_render(self) -> None:
        """Render a frame if the simulated time has reached the next frame time."""
        if self.sim.t + 1e-12 < self.next_t:
            return
        t0 = time.perf_counter()
        img8 = self.render()
        if self.frames_dir is not None and self.cfg.frames:
            write_png(self.frames_dir / f"frame_{self.count:06d}.png", img8)
        if self._writer is None:
            self._writer = self._open_video()
        self._writer.send(img8)
        self.count += 1
        self.next_t = self.count / self.cfg.fps
        elapsed = time.perf_counter() - t0
        if self.rendered == 0:
            self.first_s = elapsed  # includes compiling the paint kernels
        else:
            self.render_s += elapsed
        self.rendered += 1

    def ms_per_frame(self) -> float:
        """Mean wall milliseconds per rendered frame (paint, readback, PNG, H.264); the
        first frame, which compiles the paint kernels, only when it is the only one."""
        if self.rendered > 1:
            return 1e3 * self.render_s / (self.rendered - 1)
        return 1e3 * self.first_s if self.rendered else 0.0

    def close(self) -> None:
        """Finish the video; a resumed run's segment is appended to swim.mp4."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            if self.segment != VIDEO:
                concat_videos(self.dir / VIDEO, self.dir / self.segment)


def concat_videos(main: Path, part: Path) -> None:
    """Append ``part`` to ``main`` in place (stream copy), then delete ``part``."""
    import imageio_ffmpeg

    if not main.exists():
        part.rename(main)
        return
    listing = main.with_name("concat.txt")
    listing.write_text(f"file '{main.name}'\nfile '{part.name}'\n")
    joined = main.with_name("swim_joined.mp4")
    subprocess.run(
        [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-y",
            "-loglevel",
            "error",
            "-f",
            "concat",
            "-safe",
            "0",
            "-i",
            listing.name,
            "-c",
            "copy",
            "-movflags",
            "frag_keyframe+empty_moov+default_base_moof",
            joined.name,
        ],
        cwd=main.parent,
        check=True,
    )
    shutil.move(joined, main)
    listing.unlink()
    part.unlink()
