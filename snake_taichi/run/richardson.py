"""A validation result's limit at infinite resolution, from its three finest runs.

Richardson extrapolation with the observed order of convergence: f(N) = f_inf +
C N^-p through three resolutions N1 < N2 < N3 (particles per length), solved for p,
C and f_inf. The refinement ratios need not be equal: p solves (N1^-p - N2^-p) /
(N2^-p - N3^-p) = (f2 - f1) / (f3 - f2), as in Celik et al. (2008, J. Fluids Eng.
130, 078001, eqs. 3 to 4, for unequal ratios), found here by bisection. Where the
differences change sign (oscillatory convergence) or p falls outside ORDER_RANGE,
there is no estimate: Celik et al. report none in that case either.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

# the orders an estimate may take: below, the three runs are not yet in the
# asymptotic range; above, the differences are noise over a converged value
ORDER_RANGE = (0.25, 8.0)


@dataclass(frozen=True)
class Extrapolation:
    """The observed order p and the limit f_inf, from the runs at ``resolutions``."""

    order: float
    limit: float
    resolutions: tuple[int, int, int]


def _ratio(n: tuple[float, float, float], p: float) -> float:
    """(N1^-p - N2^-p) / (N2^-p - N3^-p): the ratio of successive differences of
    C N^-p, which grows with p."""
    a, b, c = (x**-p for x in n)
    return (a - b) / (b - c)


def _order(n: tuple[float, float, float], target: float) -> float | None:
    """The p in ORDER_RANGE at which _ratio(n, p) = target, by bisection on its log."""

    def f(p: float) -> float:
        return math.log(_ratio(n, p)) - math.log(target)

    lo, hi = ORDER_RANGE
    if f(lo) * f(hi) > 0.0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def extrapolate(resolutions: Sequence[int], values: Sequence[float | None]) -> Extrapolation | None:
    """The limit of ``values`` (one per resolution) from the three finest runs that
    gave one; None with fewer than three, or where they do not converge monotonically
    at an order in ORDER_RANGE."""
    runs = sorted((n, v) for n, v in zip(resolutions, values, strict=True) if v is not None)
    if len(runs) < 3:
        return None
    (n1, f1), (n2, f2), (n3, f3) = runs[-3:]
    if len({n1, n2, n3}) < 3:
        return None
    d21, d32 = f2 - f1, f3 - f2
    if d21 * d32 <= 0.0:
        return None
    n = (float(n1), float(n2), float(n3))
    p = _order(n, d21 / d32)
    if p is None:
        return None
    c = d32 / (n3**-p - n2**-p)
    return Extrapolation(order=p, limit=f3 - c * n3**-p, resolutions=(n1, n2, n3))
