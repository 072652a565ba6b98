"""The two errors a user meets: bad input (exit status 2) and a numerical failure (3)."""

from __future__ import annotations


class ConfigError(ValueError):
    """A user mistake in a scene or on the command line (exit status 2).

    Its message is one line naming the source (file or ``--set``), the dotted key, the
    value given and what is allowed.
    """

    def __init__(self, source: str, key: str, message: str) -> None:
        super().__init__(f"{source}: {key}: {message}")
        self.source, self.key, self.detail = source, key, message


class SimulationError(RuntimeError):
    """A numerical failure detected by the per-step checks (exit status 3)."""

    def __init__(self, step: int, t: float, check: str, hint: str) -> None:
        super().__init__(f"step {step}, t = {t:.6g} s: {check}. {hint}")
        self.step, self.t, self.check, self.hint = step, t, check, hint
