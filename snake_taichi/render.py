"""Offscreen rendering with Taichi GGUI: frames, a streamed H.264 video, overlay text.

Per frame:
1. a Taichi kernel maps particles into the view and colours fluid particles by speed,
   pressure or vorticity through a fixed colormap range (so frames compare);
2. GGUI (``ti.ui.Window(show_window=False)``) draws them as circles, wall particles in
   grey and reflecting faces as lines;
3. a second kernel rasterises the snake as a metaball implicit surface, a sum of
   compact falloffs (1 - (d / 2R)^2)^2 around the metaball centres thresholded at one
   ball's value at d = R, shaded from the field's gradient;
4. numpy composites the snake over the GGUI image (whose buffer is (W, H, 4) with
   y up: it is transposed and flipped) and stamps the time and swimming speed with a
   built-in 5 x 7 bitmap font.
Frames go to ``frames/frame_000000.png`` and, as they arrive, to imageio-ffmpeg
(libx264, yuv420p, fragmented MP4 so that a run cut short still plays).
"""

import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import taichi as ti

from .config import ConfigError
from .particles import BODY, FLUID, WALL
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
    """Taichi kernels that fill GGUI's vertex buffers and rasterise the metaballs."""

    def __init__(self, sim: Simulation, view: View) -> None:
        self.sim, self.ps, self.dim = sim, sim.ps, sim.dim
        n = sim.ps.n
        self.pos = ti.Vector.field(2, ti.f32, n)  # canvas coordinates in [0, 1]^2
        self.col = ti.Vector.field(3, ti.f32, n)  # per-particle RGB
        lut = colormap_table(sim.scene.render.colormap)
        self.lut = ti.Vector.field(3, ti.f32, len(lut))
        self.lut.from_numpy(lut)
        self.n_lut = len(lut)
        self.lo, self.hi = colour_range(sim)
        self.mode = ("speed", "pressure", "vorticity").index(sim.scene.render.color_by)
        self.origin, self.scale = view.origin, view.scale
        self.W, self.H = view.width, view.height
        self.snake = ti.Vector.field(4, ti.f32, (view.width, view.height))  # RGBA, y up
        self.hidden = (-10.0, -10.0)  # off-canvas spot for particles not drawn

    @ti.kernel
    def compose(
        self,
        buf: ti.types.ndarray(dtype=ti.f32, ndim=3),
        out: ti.types.ndarray(dtype=ti.u8, ndim=3),
        with_snake: ti.i32,
    ):
        """GGUI's (W, H, 4) y-up float buffer, with the snake over it, into (H, W, 3) uint8."""
        for px, py in ti.ndrange(self.W, self.H):
            rgb = ti.Vector([buf[px, py, 0], buf[px, py, 1], buf[px, py, 2]])
            if with_snake:
                s = self.snake[px, py]
                rgb = rgb * (1.0 - s[3]) + ti.Vector([s[0], s[1], s[2]]) * s[3]
            for c in ti.static(range(3)):
                level = ti.math.clamp(rgb[c], 0.0, 1.0) * 255.0
                out[self.H - 1 - py, px, c] = ti.cast(level, ti.u8)

    @ti.func
    def _vorticity_task(self, i, j, rij, r, acc: ti.template()):
        ps = self.ps
        if ps.kind[j] == FLUID and j != i:
            g = self.sim.kernel.grad(rij, r)
            dv = ps.v[j] - ps.v[i]
            acc += ps.mass[j] / ps.rho[j] * (dv[1] * g[0] - dv[0] * g[1])

    @ti.kernel
    def fill(self, fluid_only: ti.i32):
        """Canvas positions and colours of every particle (walls grey, bodies hidden)."""
        ps = self.ps
        for i in range(ps.n):
            x = ps.x[i]
            p = ti.Vector(
                [
                    (x[0] - self.origin[0]) * self.scale / self.W,
                    (x[1] - self.origin[1]) * self.scale / self.H,
                ]
            )
            k = ps.kind[i]
            c = ti.Vector(WALL_COLOUR)
            if k == FLUID:
                q = 0.0
                if ti.static(self.mode == 0):
                    q = ps.v[i].norm()
                elif ti.static(self.mode == 1):
                    q = ps.p[i]
                else:
                    if ti.static(self.dim == 2):
                        self.sim.grid.for_each_neighbour(i, self._vorticity_task, q)
                s = ti.math.clamp((q - self.lo) / (self.hi - self.lo), 0.0, 1.0)
                c = self.lut[ti.cast(s * (self.n_lut - 1), ti.i32)]
            if k == BODY or (fluid_only == 1 and k == WALL):
                p = ti.Vector(self.hidden)
            self.pos[i] = p
            self.col[i] = c

    @ti.kernel
    def metaballs(self):
        """RGBA of the snake's implicit surface at each pixel (alpha 0 outside)."""
        b = self.sim.bodies
        light = ti.Vector([-0.4, 0.5, 0.77]).normalized()
        for px, py in self.snake:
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
            self.snake[px, py] = rgba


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
        self.render_s = 0.0
        self.rendered = 0

    def attach(self, sim: Simulation) -> None:
        """Draw ``sim`` from now on (a new simulation after a reset)."""
        cfg = sim.scene.render
        self.sim = sim
        lo, hi = sim.layout.grid_lower, sim.layout.grid_upper
        self.view = View((lo[0], lo[1]), (hi[0], hi[1]), cfg.width, cfg.height)
        self.painter = Painter(sim, self.view)
        self.radius = 0.5 * sim.der.dx * self.view.scale / cfg.height * cfg.particle_scale
        self._lines = self._wall_lines()

    def _wall_lines(self) -> ti.Field | None:
        """Canvas segments for the reflecting faces of the domain."""
        sim, v = self.sim, self.view
        lo, hi = sim.lower, sim.upper
        ox, oy = v.origin

        def c(x: float, y: float) -> list[float]:
            return [(x - ox) * v.scale / v.width, (y - oy) * v.scale / v.height]

        segs = []
        faces = {
            0: (c(lo[0], lo[1]), c(lo[0], hi[1])),
            1: (c(hi[0], lo[1]), c(hi[0], hi[1])),
            2: (c(lo[0], lo[1]), c(hi[0], lo[1])),
            3: (c(lo[0], hi[1]), c(hi[0], hi[1])),
        }
        for i, seg in faces.items():
            if sim.modes[i] == "reflect":
                segs.extend(seg)
        if not segs:
            return None
        field = ti.Vector.field(2, ti.f32, len(segs))
        field.from_numpy(np.asarray(segs, dtype=np.float32))
        return field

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
            output_params=[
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

    def draw(self) -> None:
        """Draw particles and walls on the GGUI canvas (the live window's whole frame)."""
        self.canvas.set_background_color(BACKGROUND)
        self.painter.fill(0)
        self.canvas.circles(self.painter.pos, radius=self.radius, per_vertex_color=self.painter.col)
        if self._lines is not None:
            self.canvas.lines(self._lines, width=0.004, color=WALL_COLOUR)

    def render(self) -> np.ndarray:
        """The current state as an (H, W, 3) uint8 image, row 0 at the top."""
        sim = self.sim
        self.draw()
        buf = self.window.get_image_buffer_as_numpy()  # (W, H, 4) float, y up
        if sim.bodies.active:
            self.painter.metaballs()
        img = np.empty((self.cfg.height, self.cfg.width, 3), dtype=np.uint8)
        self.painter.compose(buf, img, int(sim.bodies.active))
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
            # zlib level 1: 3x faster than the default 6, files ~25% larger
            iio.imwrite(self.frames_dir / f"frame_{self.count:06d}.png", img8, compress_level=1)
        if self._writer is None:
            self._writer = self._open_video()
        self._writer.send(img8)
        self.count += 1
        self.next_t = self.count / self.cfg.fps
        self.render_s += time.perf_counter() - t0
        self.rendered += 1

    def ms_per_frame(self) -> float:
        """Mean wall milliseconds per rendered frame (drawing, readback, encode, PNG)."""
        return 1e3 * self.render_s / self.rendered if self.rendered else 0.0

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
