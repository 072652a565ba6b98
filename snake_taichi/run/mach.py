"""The run's Mach number: WCSPH holds the density to 1% only while Ma = |v| / c0 <= 0.1.

The density error of weakly compressible SPH scales as Ma^2 (Monaghan 1994): at
Ma = 0.1 it is 1%, at 0.3 it is 10%, and the wake tears. The monitor follows the
fastest fluid particle of every step and warns once, in the log and in run.json,
when the fluid has been faster than 0.1 c0 for 5% of the run's simulated time.
"""

from __future__ import annotations

MACH_LIMIT = 0.1  # |v| / c0 above which WCSPH's density error exceeds ~1%
LONG_FRACTION = 0.05  # the share of the run's duration above the limit that warns


class MachMonitor:
    """Accumulates the time the fluid spends above ``MACH_LIMIT`` c0."""

    def __init__(self, c0: float, duration: float) -> None:
        self.c0, self.duration = c0, duration
        self.max_mach = 0.0
        self.fast_s = 0.0  # simulated seconds with some particle above the limit
        self.warning: str | None = None

    def update(self, t: float, dt: float, max_speed: float) -> str | None:
        """Record one step; return the warning line the first time it is due."""
        mach = max_speed / self.c0
        self.max_mach = max(self.max_mach, mach)
        if mach > MACH_LIMIT:
            self.fast_s += dt
        if self.warning is None and self.fast_s >= LONG_FRACTION * self.duration:
            self.warning = (
                f"t = {t:.4g} s: the fluid has run faster than {MACH_LIMIT:g} c0 for "
                f"{self.fast_s:.3g} s (Ma up to {self.max_mach:.2f}, c0 = {self.c0:g} m/s): "
                f"the density errs by ~{100 * self.max_mach**2:.0f}%; raise sph.sound_speed "
                f"to at least {self.max_mach * self.c0 / MACH_LIMIT:.3g} m/s"
            )
            return self.warning
        return None

    def summary(self) -> dict[str, float | str | None]:
        """The run.json keys: the largest Ma, the time above the limit, the warning."""
        return {
            "max_mach": self.max_mach,
            "mach_exceeded_s": self.fast_s,
            "mach_warning": self.warning,
        }
