"""The Mach monitor: WCSPH's Ma <= 0.1, followed through a run and warned about."""

import json

import pytest
from conftest import SCENES

from snake_taichi.apps.cli import main
from snake_taichi.run.mach import LONG_FRACTION, MACH_LIMIT, MachMonitor


def test_monitor_warns_once_after_five_percent_of_the_run_above_the_limit() -> None:
    mon = MachMonitor(c0=10.0, duration=2.0)
    dt = 1.0 / 64  # exact in binary: the sums below are exact
    assert mon.update(dt, dt, 0.9) is None  # under 0.1 c0: never counted
    warnings = []
    for k in range(16):  # 0.25 s at Ma 0.3: the warning is due at 5% of 2 s = 0.1 s
        w = mon.update((k + 2) * dt, dt, 3.0)
        if w:
            warnings.append((k, w))
    ((k, w),) = warnings  # once
    assert k * dt < LONG_FRACTION * 2.0 <= (k + 1) * dt
    assert "Ma up to 0.30" in w and "c0 = 10 m/s" in w and "at least 30 m/s" in w
    s = mon.summary()
    assert s["max_mach"] == pytest.approx(0.3) and s["mach_exceeded_s"] == 0.25
    assert s["mach_warning"] == w and MACH_LIMIT == 0.1


def test_a_run_with_too_slow_sound_warns_in_the_log_and_run_json(tmp_path, capsys) -> None:
    # the dam break's front runs at ~sqrt(2 g H) = 1.5 m/s: against c0 = 5 m/s, Ma ~ 0.3
    fast, slow = tmp_path / "fast", tmp_path / "slow"
    args = ["run", str(SCENES / "dam_break.toml"), "--no-render", "--duration", "0.06"]
    assert main([*args, "--set", "fluid.spacing=0.0057", "--out", str(fast)]) == 0
    capsys.readouterr()
    slow_args = ["--set", "fluid.spacing=0.0057", "--set", "sph.reference_speed=0.5"]
    assert main([*args, *slow_args, "--out", str(slow)]) == 0
    err = capsys.readouterr().err
    ok, bad = (json.loads((d / "run.json").read_text()) for d in (fast, slow))
    assert ok["mach_warning"] is None and ok["max_mach"] < MACH_LIMIT
    assert bad["max_mach"] > MACH_LIMIT and bad["mach_exceeded_s"] >= 0.05 * 0.06
    assert bad["mach_warning"] and "warning:" in err and "sph.sound_speed" in err
