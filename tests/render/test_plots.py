"""thrust.png's force panel: the net force along the body and its pressure and viscous
parts, per gait cycle (per span of the run without a gait)."""

import math

import numpy as np
import pytest

from snake_taichi.render.plots import force_parts, span_means


def _thrust(f: float, cycles: int, d: np.ndarray) -> dict[str, np.ndarray]:
    """Pressure thrust 3 + 4 sin and viscous drag -2.5 + cos along d, N, and a force
    across d that the panel must not count; 100 rows a cycle."""
    t = np.arange(cycles * 100 + 1) / (100 * f)
    w = 2 * math.pi * f * t
    across = np.array([-d[1], d[0]])
    parts = {"pressure": 3.0 + 4.0 * np.sin(w), "viscous": -2.5 + np.cos(w)}
    th = {"t": t}
    for name, along in parts.items():
        vec = along[:, None] * d[None, :] + 7.0 * np.sin(w)[:, None] * across[None, :]
        th[f"fx_{name}"], th[f"fy_{name}"] = vec[:, 0], vec[:, 1]
    th["fx"], th["fy"] = (th[f"f{a}_pressure"] + th[f"f{a}_viscous"] for a in "xy")
    return th


def test_the_parts_per_cycle_are_the_pressure_thrust_and_the_viscous_drag() -> None:
    d = np.array([math.cos(0.7), math.sin(0.7)])
    parts = force_parts(_thrust(0.5, 4, d), d, 0.5)
    # the 4 whole cycles of 100 rows, a sine's and a cosine's means 0 to round-off; the
    # last one's 101 rows close it, with the cosine's 1 at both ends: 1 / 101
    mids, net = parts["net"]
    assert mids == pytest.approx([1.0, 3.0, 5.0, 7.0])
    assert parts["pressure"][1] == pytest.approx([3.0] * 4, abs=1e-9)
    viscous = parts["viscous"][1]
    assert viscous == pytest.approx([-2.5] * 3 + [-2.5 + 1.0 / 101], abs=1e-9)
    assert net == pytest.approx(parts["pressure"][1] + viscous, abs=1e-12)


def test_a_run_without_gait_is_averaged_over_equal_spans() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    mids, means = span_means(t, t, 20)
    assert len(mids) == 20 and mids[0] == pytest.approx(0.25) and mids[-1] == pytest.approx(9.75)
    # a span's 50 rows from its start, every 0.01 s; the last span's 51 hold t = 10 too
    assert means[:-1] == pytest.approx(mids[:-1] - 0.005, abs=1e-9)
    assert means[-1] == pytest.approx(9.75, abs=1e-9)
    d = np.array([1.0, 0.0])
    th = {"t": t, "fx": -np.ones_like(t), "fy": np.zeros_like(t)}  # no parts in old runs
    parts = force_parts(th, d, 0.0)
    assert set(parts) == {"net"} and parts["net"][1] == pytest.approx([-1.0] * 20)
