"""How faithful a run's video is to its PNG frames: PSNR, frame by frame.

``python -m snake_taichi.render.quality RUN_DIR`` prints the video's size, bit rate and
PSNR against the frames. Two PSNRs: over RGB, which includes the loss of yuv420p's
chroma subsampling itself (the pixel format every player decodes; on particle frames
it caps the RGB PSNR near 36 dB even without compression), and over luma (BT.601
weights), the usual measure of the encoder's own loss.
"""

from __future__ import annotations

import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np

LUMA = np.array([0.299, 0.587, 0.114])  # BT.601 (ITU-R BT.601-7, sec. 2.5.1)


def psnr(a: np.ndarray, b: np.ndarray, luma: bool = False) -> float:
    """PSNR in dB of two uint8 images, over RGB or over their luma."""
    d = a.astype(np.float64) - b.astype(np.float64)
    mse = float(np.mean((d @ LUMA) ** 2 if luma else d**2))
    return 10.0 * np.log10(255.0**2 / max(mse, 1e-12))


def video_quality(run_dir: Path) -> dict[str, float]:
    """Size, bit rate and mean/min PSNR of ``swim.mp4`` against ``frames/*.png``."""
    import imageio_ffmpeg

    video = run_dir / "swim.mp4"
    frames = sorted((run_dir / "frames").glob("frame_*.png"))
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    w, h = meta["size"]
    rgb, luma = [], []
    for path, buf in zip(frames, reader, strict=False):
        decoded = np.frombuffer(buf, np.uint8).reshape(h, w, 3)
        png = iio.imread(path)
        rgb.append(psnr(decoded, png))
        luma.append(psnr(decoded, png, luma=True))
    reader.close()
    size = video.stat().st_size
    seconds = len(frames) / meta["fps"] if meta["fps"] else 0.0
    return {
        "frames": len(rgb),
        "video_bytes": size,
        "bytes_per_frame": size / max(len(rgb), 1),
        "mbit_per_s": 8e-6 * size / seconds if seconds else 0.0,
        "png_bytes": sum(p.stat().st_size for p in frames),
        "psnr_rgb_mean": float(np.mean(rgb)),
        "psnr_rgb_min": float(np.min(rgb)),
        "psnr_luma_mean": float(np.mean(luma)),
        "psnr_luma_min": float(np.min(luma)),
    }


if __name__ == "__main__":
    for folder in sys.argv[1:]:
        print(folder)
        for key, value in video_quality(Path(folder)).items():
            print(f"  {key:<16} {value:.4g}")
