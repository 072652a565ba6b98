"""Drives the live window under Xvfb for tests/apps/test_interactive.py: one case per
call, the results as JSON on the last line of stdout."""

import json
import math
import sys
from pathlib import Path

import numpy as np

from snake_taichi.apps.interactive import LiveSession
from snake_taichi.config import load_scene


def force_mode() -> dict:
    """sea_snake: a slider's change of amplitude and frequency reaches the force."""
    s = LiveSession(load_scene("sea_snake"))
    s.frame()
    refused = s.set_gait("frequency", -1.0)  # as --set refuses it
    assert s.set_gait("amplitude", 0.12) is None and s.set_gait("frequency", 1.5) is None
    s.frame()
    sim, b = s.sim, s.sim.bodies
    t, w, mass = sim.t, 2 * math.pi * 1.5, b.M.to_numpy()
    theta = -np.arange(5) * s.scene.bodies[0].gait.phase_lag
    want = -0.12 * mass * w * w * np.sin(w * t + theta)  # the paper's F_i, along +y
    got = sim.metaballs()["Fa"][:, 1]
    return {"size": list(s.window.get_window_shape()), "refused": refused,
            "force_error": float(np.abs(got - want).max() / np.abs(want).max())}  # fmt: skip


def curvature_mode() -> dict:
    """sea_snake_hd: curvature and frequency reach the joints' rest angles."""
    s = LiveSession(load_scene("sea_snake_hd"))
    f0 = s.scene.bodies[0].gait.frequency  # the ramp keeps the starting frequency's length
    for key, value in (("heading_gain", 0.0), ("curvature", 7.0), ("frequency", 1.25)):
        assert s.set_gait(key, value) is None, key
    s.frame()
    sim, b, g = s.sim, s.sim.bodies, s.scene.bodies[0].gait
    t, w, n = sim.t, 2 * math.pi * 1.25, s.scene.bodies[0].count
    ramp_t = g.ramp_cycles / f0
    ramp = 0.5 * (1 - math.cos(math.pi * t / ramp_t)) if t < ramp_t else 1.0
    i = np.arange(n)
    envelope = g.head_amplitude + (1 - g.head_amplitude) * i / (n - 1)
    want = 7.0 * envelope * np.sin(w * t - i * g.phase_lag) * ramp * s.scene.bodies[0].spacing
    got = b.bend0.to_numpy()[:n]
    joints = slice(1, n - 1)
    err = np.abs(got[joints] - want[joints]).max() / np.abs(want[joints]).max()
    return {"size": list(s.window.get_window_shape()), "angle_error": float(err),
            "sliders": [sl.key for sl in s.sliders]}  # fmt: skip


def pauses_at_the_end(out: Path) -> dict:
    """A short run with --out: it pauses at run.duration, records the changes."""
    s = LiveSession(load_scene("sea_snake", set={"run.duration": 0.05}), out=out)
    s.set_gait("phase_lag", 0.4)
    frames = 0
    while not s.at_end and frames < 500:
        s.frame()
        frames += 1
    t_end = s.sim.t
    for _ in range(5):
        s.frame()
    still = s.sim.t == t_end and s.window.running
    s.go_on()
    s.frame()
    s.set_gait("amplitude", 0.1)
    saved = s.save_frame()
    s.close()
    return {"at_end": s.at_end, "still": still, "t_end": t_end, "after": s.sim.t,
            "saved": str(saved)}  # fmt: skip


if __name__ == "__main__":
    case = sys.argv[1]
    result = pauses_at_the_end(Path(sys.argv[2])) if case == "end" else globals()[case]()
    print(json.dumps(result))
