"""``snake-taichi run SCENE --show``: a live GGUI window that lasts until it is closed.

The window is the scene at its aspect with a band below it (at least MIN_HEIGHT in
all) where the panel sits, off the body: the gait sliders of the scene's mode, the
swimming numbers and a live plot of U(t). At ``run.duration`` the run pauses and
says so; "continue" runs on. Keys: space pauses and resumes, r resets (the current
gait from the starting state), s saves the frame as a PNG, h hides the panel. With
``--out DIR`` the usual run folder is written as the run goes, with the slider
history in changes.csv and the final gait in config.toml; without, nothing is.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import taichi as ti

from ..config.dump import dump_scene
from ..config.schema import Scene
from ..errors import ConfigError, SimulationError
from ..physics.model import Simulation
from ..render.png import write_png
from ..render.video import FrameWriter
from ..run.runner import EXIT_FAILED, EXIT_OK, EXIT_SIGNAL, Runner, RunOptions, Signals
from ..run.writers import CsvLog
from .live_panel import SwimStats, changed_scene, gait_value, sliders

STEPS_PER_FRAME = 4
MIN_HEIGHT = 480  # px: the window, scene and panel band together
PANEL_BAND = 300  # px below the scene at least
PLOT_POINTS = 200


def check_display() -> None:
    """A live window needs a display; say so in one line (exit 2) when there is none."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError(
            "--show",
            "display",
            "no display found (DISPLAY is unset); run without --show to render offscreen",
        )


def band_height(scene: Scene) -> int:
    """The panel band's height: PANEL_BAND, more to reach MIN_HEIGHT (even, for H.264)."""
    band = max(PANEL_BAND, MIN_HEIGHT - scene.render.height)
    return band + band % 2


class LiveSession:
    """The live window and its simulation; :meth:`frame` is one turn of its loop."""

    def __init__(self, scene: Scene, arch: str = "cpu", out: Path | None = None) -> None:
        self.scene, self.out = scene, out
        self.runner = None
        if out is not None:  # the usual run folder, written as the run goes
            out.mkdir(parents=True, exist_ok=True)
            opts = RunOptions(arch=arch, render=False, progress=False, source="--show")
            self.runner = Runner(scene, out, opts)
            self.sim = self.runner.sim
            self.changes = CsvLog(out / "changes.csv", ["t", "key", "value"])
            self.runner.begin()
        else:
            self.sim = Simulation(scene, arch=arch)
        self.start_state = self.sim.get_state()
        self.band = band_height(scene)
        self.live = FrameWriter(self.sim, None, show=True, band=self.band)
        self.window, self.gui = self.live.window, self.live.window.get_gui()
        self.canvas = self.live.canvas
        self.sliders = sliders(scene)
        self.stats = SwimStats(scene, PLOT_POINTS)
        self.numbers = self.stats.update(0.0, self.sim.metaballs(), self._frequency())
        self.paused = self.at_end = self.continued = self.collapsed = False
        self.message = ""
        self.history: list[dict] = []  # accepted changes: t, key, value
        self._plot = ti.Vector.field(2, ti.f32, 2 * PLOT_POINTS)

    # ------------------------------------------------------------ what the controls call
    def set_gait(self, key: str, value: float) -> str | None:
        """Change gait ``key`` of every body to ``value``, checked as ``--set`` is;
        returns the refusal (the old value stays), or None."""
        try:
            scene = changed_scene(self.scene, key, value)
        except ConfigError as err:
            self.message = str(err)
            return self.message
        self.scene = scene
        self.sim.set_gait(scene)
        self.message = ""
        self._record(key, float(value))
        if self.runner is not None:
            self.runner.scene = scene
            (self.out / "config.toml").write_text(dump_scene(scene))  # the gait in use
        return None

    def _record(self, key: str, value: float) -> None:
        self.history.append({"t": self.sim.t, "key": key, "value": value})
        if self.runner is not None:
            self.changes.write([self.sim.t, key, value])

    def toggle_pause(self) -> None:
        self.paused = not self.paused

    def go_on(self) -> None:
        """Past run.duration: run on until the window is closed."""
        self.continued, self.at_end, self.paused, self.message = True, False, False, ""
        self._record("continue", 0.0)

    def reset(self) -> None:
        """Back to the starting state, with the gait now in use."""
        self.sim.set_state(self.start_state)  # the state only: the gait in use stays
        self.stats.reset()
        self.at_end = False
        if self.runner is not None:  # rows start again from t = 0; changes.csv says when
            self.runner.outputs.count = 0
        self._record("reset", 0.0)

    def save_frame(self) -> Path:
        """The window's frame as a PNG beside the run folder (renders/ without one)."""
        base = (
            self.out if self.out is not None else Path("renders") / f"{self.scene.scene.name}-live"
        )
        base.parent.mkdir(parents=True, exist_ok=True)
        path = base.parent / f"{base.name}-frame-t{self.sim.t:07.3f}.png"
        write_png(path, self.live.render())  # the scene and band, stamped with t and U
        self.message = f"saved {path}"
        return path

    # ------------------------------------------------------------ the loop
    def frame(self) -> None:
        """Keys, panel, a few steps unless paused, the picture."""
        self._keys()
        if not self.paused and not self.at_end:
            self._advance()
        balls = self.live.draw()  # the metaballs it drew: one readback a frame
        self.numbers = self.stats.update(self.sim.t, balls, self._frequency())
        if not self.collapsed:
            self._panel()
            self._draw_plot()
        else:
            with self.gui.sub_window("panel (h)", 0.01, self._top() + 0.01, 0.16, 0.08):
                if self.gui.button("show panel"):
                    self.collapsed = False
        self.window.show()

    def _advance(self) -> None:
        for _ in range(STEPS_PER_FRAME):
            if self.runner is not None:
                self.runner.step()
            else:
                self.sim.step()
                self.sim.check()
            if self.sim.t >= self.scene.run.duration - 1e-12 and not self.continued:
                self.at_end = True
                self.message = (
                    f"reached run.duration = {self.scene.run.duration:g} s: paused; "
                    "continue runs on"
                )
                break

    def _keys(self) -> None:
        for event in self.window.get_events(ti.ui.PRESS):
            if event.key == " ":
                self.toggle_pause()
            elif event.key == "r":
                self.reset()
            elif event.key == "s":
                self.save_frame()
            elif event.key == "h":
                self.collapsed = not self.collapsed

    def _top(self) -> float:
        """Where the band starts, as a fraction of the window from its top."""
        return self.scene.render.height / (self.scene.render.height + self.band)

    def _panel(self) -> None:
        gui, top = self.gui, self._top()
        height = 0.98 - top
        with gui.sub_window("gait", 0.01, top + 0.01, 0.45, height):
            for s in self.sliders:
                value = gait_value(self.scene, s.key)
                new = gui.slider_float(s.label, value, s.low, s.high)
                if np.float32(new) != np.float32(value):  # ImGui hands back f32
                    self.set_gait(s.key, new)
            self.paused = gui.checkbox("pause (space)", self.paused)
            if gui.button("reset (r)"):
                self.reset()
            if gui.button("save frame (s)"):
                self.save_frame()
            if gui.button("hide panel (h)"):
                self.collapsed = True
            if self.at_end and gui.button("continue"):
                self.go_on()
            if self.message:
                gui.text(self.message)
        n = self.numbers
        with gui.sub_window("swimming", 0.47, top + 0.01, 0.52, 0.45 * height):
            gui.text(f"t = {n['t']:.3f} s" + ("   (paused)" if self.paused or self.at_end else ""))
            gui.text(f"U over the last cycle = {_show(n['U'], '.4f')} m/s")
            gui.text(f"St = {_show(n['St'], '.3g')}")
            gui.text(f"heading = {_show(n['heading'], '+.1f')} deg")
            if len(self.stats.u_history) > 1:
                u = [p[1] for p in self.stats.u_history]
                gui.text(f"below: U(t), {min(min(u), 0.0):.3f} to {max(max(u), 1e-6):.3f} m/s")

    def _plot_box(self) -> tuple[float, float, float, float]:
        """The U(t) plot's corners (x0, y0, x1, y1) on the canvas, y up from the bottom."""
        top = self._top()
        return 0.48, 0.03, 0.98, 0.03 + 0.45 * (1.0 - top)

    def _draw_plot(self) -> None:
        pts = list(self.stats.u_history)
        if len(pts) < 2:
            return
        t = np.array([p[0] for p in pts])
        u = np.array([p[1] for p in pts])
        x0, y0, x1, y1 = self._plot_box()
        lo, hi = min(u.min(), 0.0), max(u.max(), 1e-6)
        xs = x0 + (x1 - x0) * (t - t[0]) / max(t[-1] - t[0], 1e-9)
        ys = y0 + (y1 - y0) * (u - lo) / (hi - lo)
        seg = np.zeros((2 * PLOT_POINTS, 2), dtype=np.float32)
        line = np.stack([xs, ys], axis=1)
        seg[0 : 2 * (len(pts) - 1) : 2] = line[:-1]
        seg[1 : 2 * (len(pts) - 1) : 2] = line[1:]
        seg[2 * (len(pts) - 1) :] = line[-1]  # unused pairs collapse onto the last point
        self._plot.from_numpy(seg)
        self.canvas.lines(self._plot, width=0.003, color=(0.95, 0.8, 0.3))

    def _frequency(self) -> float:
        return self.scene.bodies[0].gait.frequency if self.scene.bodies else 0.0

    def close(self, status: str = "ok", error: str | None = None) -> None:
        """End the run: the folder (if any) is finished as a run's, with the gait at the
        end and the time of each change in run.json."""
        if self.runner is not None:
            self.changes.close()
            gait = {s.key: gait_value(self.scene, s.key) for s in self.sliders}
            self.runner.finish(status, error, {"live_gait": gait, "gait_changes": self.history})
            self.runner = None


def _show(value: float, fmt: str) -> str:
    return "-" if value is None or math.isnan(value) else format(value, fmt)


def run_interactive(scene: Scene, arch: str, out: Path | None = None) -> int:
    """Run ``scene`` in a window until it is closed; returns the exit status."""
    session = LiveSession(scene, arch, out)
    with Signals() as signals:  # SIGINT/SIGTERM end the session between frames
        try:
            while session.window.running and signals.received is None:
                session.frame()
                time.sleep(0)  # let the window's events in
        except SimulationError as err:
            session.close("failed", str(err))
            print(f"snake-taichi: run failed: {err}")
            return EXIT_FAILED
    if signals.received is not None:
        session.close("interrupted")
        return EXIT_SIGNAL[signals.received]
    session.close("ok")  # the window was closed: the session is over
    return EXIT_OK
