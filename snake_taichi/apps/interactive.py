"""``snake-taichi run SCENE --show``: a live GGUI window with gait sliders, pause and reset."""

import math
import os

from ..config.schema import Scene
from ..errors import ConfigError
from ..physics.model import Simulation
from ..render.video import FrameWriter

STEPS_PER_FRAME = 4


def check_display() -> None:
    """A live window needs a display; say so in one line (exit 2) when there is none."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(
            "--show",
            "display",
            "no display found (DISPLAY is unset); run without --show to render offscreen",
        )


def run_interactive(scene: Scene, arch: str) -> int:
    """Run ``scene`` in a window until it is closed or ``run.duration`` is reached.

    Sliders act on the running gait of every body; pause stops time, reset restarts.
    """
    sim = Simulation(scene, arch=arch)
    live = FrameWriter(sim, None, show=True)
    gui = live.window.get_gui()
    gait = scene.bodies[0].gait if scene.bodies else None
    amp, freq, lag = (gait.amplitude, gait.frequency, gait.phase_lag) if gait else (0, 0, 0)
    paused = False
    while live.window.running and sim.t < scene.run.duration:
        if gait is not None:
            with gui.sub_window("gait", 0.01, 0.01, 0.32, 0.3):
                amp = gui.slider_float("amplitude [m]", amp, 0.0, 4 * max(gait.amplitude, 0.01))
                freq = gui.slider_float("frequency [Hz]", freq, 0.0, 4 * max(gait.frequency, 0.5))
                lag = gui.slider_float("phase lag [rad]", lag, -math.pi, math.pi)
                paused = gui.checkbox("pause", paused)
                if gui.button("reset"):
                    sim = Simulation(scene, arch=arch)
                    live.attach(sim)
            sim.set_force_gait(amp, freq, lag)
        if not paused:
            for _ in range(STEPS_PER_FRAME):
                sim.step()
            sim.check()
        live.draw()
        live.window.show()
    return 0
