"""Richardson extrapolation over three resolutions, against exact power laws."""

import pytest

from snake_taichi.run.richardson import extrapolate


@pytest.mark.parametrize("order", [0.5, 1.0, 1.3, 2.0, 4.0])
@pytest.mark.parametrize("resolutions", [(10, 20, 40), (50, 100, 141), (12, 17, 40)])
def test_a_power_law_gives_back_its_order_and_limit(order, resolutions) -> None:
    """f = f_inf + C N^-p at any three resolutions, equal ratios or not, from either
    side: the estimate recovers p and f_inf to rounding."""
    for c in (-3.0, 2.0):
        values = [0.77 + c * n**-order for n in resolutions]
        est = extrapolate(resolutions, values)
        assert est is not None
        assert est.order == pytest.approx(order, rel=1e-6)
        assert est.limit == pytest.approx(0.77, abs=1e-9)
        assert est.resolutions == tuple(sorted(resolutions))


def test_the_three_finest_runs_decide_in_any_order() -> None:
    """A coarse run outside the asymptotic range, and the input's order, do not
    matter: the estimate uses the three finest resolutions that gave a value."""
    finest = {25: 0.5 - 1.0 * 25**-1.0, 50: 0.5 - 1.0 * 50**-1.0, 100: 0.5 - 1.0 * 100**-1.0}
    resolutions = [100, 5, 50, 25, 200]
    values = [finest[100], 0.9, finest[50], finest[25], None]
    est = extrapolate(resolutions, values)
    assert est is not None and est.resolutions == (25, 50, 100)
    assert est.order == pytest.approx(1.0, rel=1e-6)
    assert est.limit == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize(
    "values",
    [
        [0.40, 0.45],  # two runs: no order to observe
        [0.40, 0.45, 0.43],  # oscillating: the differences change sign
        [0.40, 0.45, 0.45],  # converged to the last digit: no order
        [0.40, 0.401, 0.45],  # the finer step larger: divergent, p < 0
    ],
)
def test_no_estimate_where_the_runs_do_not_converge(values) -> None:
    assert extrapolate([50, 100, 200][: len(values)], values) is None
