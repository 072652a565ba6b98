"""Rendered frames checked for content, the video, the plots and a cut-short run."""

import json
import os
import signal
import subprocess
import sys
import time

import imageio.v3 as iio
import numpy as np
import pytest
import taichi as ti
from conftest import ROOT, SCENES, periodic_box, preset

from snake_taichi.physics.model import Simulation
from snake_taichi.render.painter import BACKGROUND, SNAKE_COLOUR, View, packs, to_rgb8
from snake_taichi.render.video import FrameWriter

pytestmark = pytest.mark.usefixtures("vulkan")


def pixel_of(view: View, x: float, y: float) -> tuple[int, int]:
    """(row, column) of world point (x, y) in a top-row-first image."""
    ox, oy = view.origin
    col = int((x - ox) * view.scale)
    row = view.height - 1 - int((y - oy) * view.scale)
    return row, col


def is_snake(rgb: np.ndarray) -> bool:
    hue = rgb / max(rgb.max(), 1e-6)
    return rgb[0] > 0.3 and abs(hue - SNAKE_COLOUR / SNAKE_COLOUR.max()).max() < 0.15


def test_frame_content(tmp_path) -> None:
    # The snake sits below the centre line, so a flipped image would put it above.
    scene = preset("sea_snake", bodies__0__head=[3.5, 0.3], render__width=640, render__height=64)
    sim = Simulation(scene)
    fw = FrameWriter(sim, tmp_path)
    # the readback's conversion: transposed, flipped to row 0 on top, clamped, RGB;
    # packed into u32 words where the width is a multiple of 4, byte by byte where not
    for w, h, packed in ((640, 64, True), (642, 37, False)):
        buf = np.random.default_rng(1).uniform(-0.2, 1.2, (w, h, 4)).astype(np.float32)
        img = np.empty((h, w, 3), dtype=np.uint8)
        assert packs(w, img.reshape(-1)) == packed
        to_rgb8(buf, img)
        want = (np.clip(buf[:, ::-1, :3], 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)
        assert np.array_equal(img, want.transpose(1, 0, 2)), (w, h)
    first = fw.render() / 255.0
    sim.advance(0.25)
    second = fw.render() / 255.0
    mb = sim.metaballs()
    for x, y in mb["X"]:
        r, c = pixel_of(fw.view, x, y)
        assert is_snake(second[r, c]), (x, y, second[r, c])
        rf, cf = pixel_of(fw.view, x, 1.0 - y)  # where a vertical flip would put it
        assert not is_snake(second[rf, cf])
    # fluid-coloured pixels in the fluid, away from the snake
    r, c = pixel_of(fw.view, 8.0, 0.5)
    patch = second[r - 3 : r + 4, c - 3 : c + 4].reshape(-1, 3)
    assert np.abs(patch - np.asarray(BACKGROUND)).max(axis=1).max() > 0.2
    assert not any(is_snake(p) for p in patch)
    # successive frames differ while the snake moves
    assert np.abs(first - second).mean() > 1e-3


def test_snake_is_drawn_on_both_sides_of_a_periodic_seam(tmp_path) -> None:
    # the metaballs are sought only in a box around the chain; a chain across the
    # seam of a periodic axis shows at both ends, so its box spans the whole axis
    periodic = {"domain__walls__x_min": "periodic", "domain__walls__x_max": "periodic"}
    size = {"render__width": 640, "render__height": 64}
    sim = Simulation(preset("sea_snake", bodies__0__head=[1.0, 0.5], **periodic, **size))
    fw = FrameWriter(sim, tmp_path)
    x0, x1, y0, y1 = fw.snake_box(fw.sim.metaballs())
    assert (x0, x1) == (0, 640) and 0 < y0 < y1 < 64
    img = fw.render() / 255.0
    centres = sim.metaballs()["X"]
    assert centres[:, 0].min() < 0.0 < centres[:, 0].max()  # the tail is past the seam
    for x, y in centres:
        r, c = pixel_of(fw.view, x % 10.0, y)
        assert is_snake(img[r, c]), (x, y)
    # away from the seam the box is tight around the chain
    sim = Simulation(preset("sea_snake", bodies__0__head=[6.0, 0.5], **periodic, **size))
    fw = FrameWriter(sim, tmp_path)
    x0, x1, y0, y1 = fw.snake_box(fw.sim.metaballs())
    cols = [pixel_of(fw.view, x, y)[1] for x, y in sim.metaballs()["X"]]
    assert x0 < min(cols) and max(cols) < x1 and x1 - x0 < 0.4 * 640


@ti.kernel
def reorder(ps: ti.template(), order: ti.template()):
    ps.permute(order)


def test_frame_does_not_depend_on_particle_order(tmp_path) -> None:
    # Overlapping discs (particle_scale 3): each pixel shows the highest particle id
    # covering it, so the re-sort of every neighbour-list rebuild leaves the frame as
    # it was. Drawing in storage order (as GGUI's circles did) fails this.
    scene = preset("fluid_box", render__width=320, render__height=48, render__particle_scale=3.0)
    sim = Simulation(scene)
    sim.advance(0.3)  # the walls' push gives the particles different speeds (colours)
    fw = FrameWriter(sim, tmp_path)
    before = fw.render()
    n = sim.ps.n
    order = ti.field(ti.i32, n)
    order.from_numpy(np.random.default_rng(1).permutation(n).astype(np.int32))
    reorder(sim.ps, order)
    after = fw.render()
    assert len({tuple(c) for c in before.reshape(-1, 3)}) > 20  # many colours overlap
    assert np.array_equal(before, after)
    # the frame is the painted image, as GGUI read it back (8 bits per channel)
    painted = fw.painter.image.to_numpy()[:, ::-1, :3].transpose(1, 0, 2).astype(int)
    rows = slice(20, None)  # below the overlay text
    assert np.abs(painted[rows] - after[rows].astype(int)).max() <= 1


def small_run(duration: str, out, *extra: str) -> list[str]:
    """The command for a sea-snake run rendered at 320 x 32 into ``out``."""
    return [
        sys.executable,
        "-m",
        "snake_taichi",
        "run",
        str(SCENES / "sea_snake.toml"),
        "--duration",
        duration,
        "--set",
        "render.width=320",
        "--set",
        "render.height=32",
        *extra,
        "--out",
        str(out),
    ]


def test_run_writes_video_frames_and_plots(tmp_path) -> None:
    out = tmp_path / "run"
    cmd = small_run("0.5", out, "--set", "render.fps=20", "--set", "render.plot_size=[640, 480]")
    subprocess.run(
        cmd,
        check=True,
        capture_output=True,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    frames = sorted((out / "frames").glob("frame_*.png"))
    assert len(frames) == 11  # t = 0, 0.05, ..., 0.5
    assert iio.imread(frames[-1]).shape == (32, 320, 3)
    assert not list((out / "frames").glob("*.tmp"))
    count, size = decode(out / "swim.mp4")
    assert count == 11 and size == (320, 32)
    thrust = iio.imread(out / "thrust.png")
    assert thrust.shape[:2] == (480, 640)
    run = json.loads((out / "run.json").read_text())
    assert run["frames"] == 11 and run["render_ms_per_frame"] > 0


def decode(path, limit: int = 10_000) -> tuple[int, tuple[int, int]]:
    """Decode a video with imageio-ffmpeg: (frames decoded, (width, height))."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    n = 0
    for frame in gen:
        assert len(frame) == w * h * 3
        n += 1
        if n >= limit:
            break
    gen.close()
    return n, (w, h)


def test_sigint_leaves_playable_video_and_data(tmp_path) -> None:
    out = tmp_path / "run"
    cmd = small_run("60", out)
    proc = subprocess.Popen(
        cmd,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    # wait for a file condition, however long this machine takes: eight frames written
    while len(list(out.glob("frames/*.png"))) < 8:
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "interrupted"
    assert (out / "checkpoint.npz").exists()
    rows = (out / "thrust.csv").read_text().splitlines()
    assert len(rows) > 5
    n, _ = decode(out / "swim.mp4")
    assert n >= 8 and n == run["frames"]


def test_resume_appends_to_the_video(tmp_path) -> None:
    out = tmp_path / "run"
    common = ["--set", "render.fps=20", "--set", "render.width=320", "--set", "render.height=32"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    base = [sys.executable, "-m", "snake_taichi"]
    subprocess.run(
        [
            *base,
            "run",
            str(SCENES / "sea_snake.toml"),
            "--duration",
            "0.3",
            *common,
            "--out",
            str(out),
        ],
        check=True,
        capture_output=True,
        env=env,
    )
    first, _ = decode(out / "swim.mp4")
    subprocess.run(
        [*base, "resume", str(out), "--duration", "0.6"], check=True, capture_output=True, env=env
    )
    frames = sorted((out / "frames").glob("frame_*.png"))
    total, size = decode(out / "swim.mp4")
    assert first == 7 and len(frames) == 13 and total == 13 and size == (320, 32)
    assert not list(out.glob("swim_part*.mp4"))


def test_the_colour_range_follows_the_gait_when_no_reference_speed_is_given() -> None:
    """With sph.reference_speed = 0 the speed colours span U_ref as c0 takes it."""
    from types import SimpleNamespace

    from snake_taichi.config import derive
    from snake_taichi.config.derived import reference_speed
    from snake_taichi.render.painter import colour_range

    scene = preset("sea_snake", sph__reference_speed=0.0, render__range=[0.0, 0.0])
    fake = SimpleNamespace(scene=scene, der=derive(scene))
    lo, hi = colour_range(fake)
    assert lo == 0.0 and hi == reference_speed(scene) > 0.0


def test_each_pixel_shows_the_largest_pid_covering_it() -> None:
    # splat draws the largest pid first and skips the atomic of any smaller one: every
    # pixel must still hold the largest pid whose disc covers its centre (numpy oracle)
    from snake_taichi.render.painter import Painter

    sim = Simulation(periodic_box(10, 0.1, render__particle_scale=2.5))
    rng = np.random.default_rng(3)
    x = sim.positions() + rng.uniform(-0.03, 0.03, (sim.n_particles, 2))
    sim.ps.x.from_numpy(x[sim.ps.pid.to_numpy()].astype(np.float32))
    view = View((0.0, 0.0), (1.0, 1.0), 96, 96)
    painter = Painter(sim, view, [])
    painter.load(sim, sim.metaballs())
    painter.splat()
    top = painter.top.to_numpy()
    centres = (sim.positions() - np.asarray(view.origin)) * view.scale
    px, py = np.meshgrid(np.arange(96) + 0.5, np.arange(96) + 0.5, indexing="ij")
    want = np.full((96, 96), -1)
    for i, (cx, cy) in enumerate(centres.astype(np.float32)):
        want[(px - cx) ** 2 + (py - cy) ** 2 <= np.float32(painter.r_px) ** 2] = i
    assert (want >= 0).mean() > 0.9 and len(np.unique(want)) > 60
    dist = np.hypot(px[..., None] - centres[:, 0], py[..., None] - centres[:, 1])
    edge = np.abs(dist - painter.r_px)
    near = edge.min(axis=2) < 1e-3  # pixel centres on a disc's rim: f32 rounding decides
    assert np.array_equal(top[~near], want[~near])
