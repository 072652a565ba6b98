"""The live window's panel: the gait sliders of each mode, and the swimming numbers.

A slider's change goes through :func:`changed_scene`, the same validation as
``--set`` (a negative frequency is refused with the command line's message), and
reaches every body's running gait.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..config.load import load_scene
from ..config.schema import Scene


@dataclass(frozen=True)
class Slider:
    """One gait key's slider: its label and range."""

    key: str  # the [bodies.gait] key
    label: str
    low: float
    high: float


def sliders(scene: Scene) -> list[Slider]:
    """The sliders of the first body's gait mode, with ranges around its values."""
    if not scene.bodies:
        return []
    g = scene.bodies[0].gait
    lag = Slider("phase_lag", "phase lag [rad]", -math.pi, math.pi)
    freq = Slider("frequency", "frequency [Hz]", 0.0, 4.0 * max(g.frequency, 0.5))
    if g.mode == "curvature":
        return [
            Slider("curvature", "curvature [1/m]", 0.0, 3.0 * max(g.curvature, 1.0)),
            Slider("head_amplitude", "head amplitude", 0.0, 1.0),
            freq,
            lag,
            Slider("heading_gain", "heading gain [1/(m rad)]", 0.0, 4.0 * max(g.heading_gain, 1.0)),
        ]
    amp = Slider("amplitude", "amplitude [m]", 0.0, 4.0 * max(g.amplitude, 0.01))
    if g.mode == "prescribed":  # the midline's envelope; a change the links cannot take is refused
        return [amp, Slider("head_amplitude", "head amplitude", 0.0, 1.0), freq, lag]
    return [amp, freq, lag]


def gait_value(scene: Scene, key: str) -> float:
    """The running value of gait key ``key`` (the first body's)."""
    return float(getattr(scene.bodies[0].gait, key))


def changed_scene(scene: Scene, key: str, value: float) -> Scene:
    """``scene`` with gait ``key`` = ``value`` on every body, validated as ``--set`` is
    (raises its :class:`ConfigError`)."""
    sets = {f"bodies.{i}.gait.{key}": float(value) for i in range(len(scene.bodies))}
    return load_scene(scene, set=sets)


class SwimStats:
    """t, U over the last gait cycle, St and the heading of the first body, from the
    metaballs each frame; and the U(t) history the panel plots."""

    def __init__(self, scene: Scene, points: int = 200) -> None:
        self.scene = scene
        body = scene.bodies[0] if scene.bodies else None
        self.count = body.count if body else 0
        d = np.asarray(body.direction if body else (1.0, 0.0), dtype=np.float64)[:2]
        self.e = d / np.linalg.norm(d)
        self.samples: deque = deque()  # (t, com along e, tail across e)
        self.u_history: deque = deque(maxlen=points)

    def reset(self) -> None:
        self.samples.clear()
        self.u_history.clear()

    def update(self, t: float, balls: dict[str, np.ndarray], frequency: float) -> dict[str, float]:
        """Add the frame at time ``t``; returns t, U (m/s), St and heading (deg)."""
        out = {"t": t, "U": math.nan, "St": math.nan, "heading": math.nan}
        if not self.count:
            return out
        x, m = balls["X"][: self.count], balls["M"][: self.count]
        com = (m[:, None] * x).sum(axis=0) / m.sum()
        n = np.array([-self.e[1], self.e[0]])
        self.samples.append((t, float(com @ self.e), float((x[-1] - com) @ n)))
        window = 1.0 / frequency if frequency > 0 else 1.0
        while len(self.samples) > 2 and self.samples[1][0] <= t - window:
            self.samples.popleft()
        if self.count > 1:
            head = x[0] - x[1]
            angle = math.atan2(head[1], head[0]) - math.atan2(self.e[1], self.e[0])
            out["heading"] = math.degrees(math.remainder(angle, 2 * math.pi))
        (t0, a0, _), (t1, a1, _) = self.samples[0], self.samples[-1]
        if t1 - t0 >= 0.5 * window:
            out["U"] = (a1 - a0) / (t1 - t0)
            across = [s[2] for s in self.samples]
            amp = 0.5 * (max(across) - min(across))
            if out["U"] != 0 and frequency > 0:
                out["St"] = frequency * 2 * amp / out["U"]
            self.u_history.append((t, out["U"]))
        return out
