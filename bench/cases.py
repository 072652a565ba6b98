"""The bench's cases: their names, sizes and the fields of a row, and each case's
preset rescaled to a fluid particle count."""

import math
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIZES = (10_000, 100_000, 1_000_000)
SWIMMING = "sea_snake_hd_swimming"  # the HD snake restarted after SWIM_S of swimming
QUICK = {"dam_break": 2000, "sea_snake_hd": 4000, SWIMMING: 4000, "dam_break_3d": 2000}
QUICK["sea_snake_3d"] = 10_000  # fewer: dx would pass the spheres' radius (0.04 m)
CASES = ("dam_break", "sea_snake_hd", SWIMMING, "dam_break_3d", "sea_snake_3d")
MAX_N = {SWIMMING: 100_000, "dam_break_3d": 100_000, "sea_snake_3d": 100_000}  # larger: hours
THREE_D = {"dam_break_3d": "3D dam break", "sea_snake_3d": "3D snake"}
SWIM_S = {False: 5.0, True: 0.2}  # seconds swum before the restart (full, --quick)
CHECKPOINTS = ROOT / "renders" / "bench-checkpoints"
# the picture's: the whole frame, the picture, GGUI's floor and their paired ratio
RENDER_FIELDS = ("render_ms_per_frame", "render_draw_ms", "render_floor_ms", "render_ratio")
FIELDS = (
    "case",
    "n_fluid",
    "n_total",
    "threads",
    "arch",
    "steps",
    "ms_per_step",
    "particle_steps_per_s",
    "stages_ms",
    "rebuild_every",
    "cold_compile_s",
    "warm_compile_s",
    "peak_rss_mb",
    "bytes_per_particle",
    *RENDER_FIELDS,
)
NO_RENDER = dict.fromkeys(RENDER_FIELDS)  # a row without a picture measured


def scene_for(case: str, n: int):
    """The case's preset, rescaled to about ``n`` fluid particles."""
    from snake_taichi.config import load_scene

    path = ROOT / "scenes" / f"{'sea_snake_hd' if case == SWIMMING else case}.toml"
    if case == "dam_break":
        dx = 0.05715 * math.sqrt(2.0 / n)  # column a x 2a
    elif case == "dam_break_3d":
        dx = (0.1 * 0.15 * 0.1 / n) ** (1.0 / 3.0)  # the preset's column
    elif case == "sea_snake_3d":
        dx = (2.4 * 0.8 * 0.3 / n) ** (1.0 / 3.0)  # channel 2.4 m x 0.8 m x 0.3 m
    else:
        dx = math.sqrt(3.0 * 1.2 / n)  # channel 3 m x 1.2 m
    return load_scene(path, [f"fluid.spacing={dx!r}", "render.enabled=false"])
