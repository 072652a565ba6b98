"""The main job's video: small (make run's 20 s under 15 MB) and faithful to its frames."""

import pytest

import snake_taichi as st
from snake_taichi.render.quality import video_quality

pytestmark = pytest.mark.usefixtures("vulkan")

MAKE_RUN_FRAMES = 601  # 20 s at 30 frames per simulated second, t = 0 included
MAKE_RUN_BYTES = 15e6


def test_the_hd_video_is_small_and_faithful(tmp_path) -> None:
    run = st.run("sea_snake_hd", out=tmp_path / "run", render=True, set={"run.duration": 0.2})
    q = video_quality(run.dir)
    assert q["frames"] == run.summary["frames"] == 7
    assert q["bytes_per_frame"] * MAKE_RUN_FRAMES < MAKE_RUN_BYTES
    # luma: the encoder's own loss; RGB adds yuv420p's chroma subsampling
    assert q["psnr_luma_min"] > 35.0 and q["psnr_rgb_min"] > 30.0
    assert q["png_bytes"] > 5 * q["video_bytes"]  # the frames are kept losslessly


def test_no_png_frames_when_asked(tmp_path) -> None:
    run = st.run(
        "sea_snake",
        out=tmp_path / "run",
        render=True,
        set={"run.duration": 0.1, "render.frames": "none", "render.video_quality": 30},
    )
    assert not run.frames and run.video.stat().st_size > 0
    assert run.summary["frames"] == 4
