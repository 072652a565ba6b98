"""A study's figures: sweep.png (a line per objective for one swept axis, a heat map
per objective for two) and optimise.png (the objective against evaluations)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .spec import Optimiser, Study
from .tables import number

OBJECTIVES = ("mean_speed", "stride_length", "cost_of_transport", "strouhal")


def _figure(n: int, width: float, height: float):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n, figsize=(width * n, height), layout="constrained", squeeze=False)
    return plt, fig, axes[0]


def sweep_axes(study: Study) -> list[str]:
    """The keys that vary independently: each grid key, and the first key of each zip."""
    seen, axes = set(), []
    for case in study.cases:
        for key in case:
            if key not in seen:
                seen.add(key)
                axes.append(key)
    independent: list[str] = []
    for key in axes:  # a zip's other keys change exactly when its first key does
        if not any(_tied(study, k, key) for k in independent):
            independent.append(key)
    return independent


def _tied(study: Study, a: str, b: str) -> bool:
    pairs = {(repr(c[a]), repr(c[b])) for c in study.cases}
    return len(pairs) == len({p[0] for p in pairs}) == len({p[1] for p in pairs})


def plot_sweep(study: Study, rows: list[dict[str, str]], path: Path) -> None:
    """Objectives against one swept axis (lines) or two (heat maps)."""
    axes_keys = sweep_axes(study)
    objectives = [k for k in OBJECTIVES if any(number(r.get(k)) is not None for r in rows)]
    objectives = objectives or ["wall_s"]
    plt, fig, axes = _figure(len(objectives), 4.2, 3.4)
    for ax, obj in zip(axes, objectives, strict=True):
        if len(axes_keys) == 2:
            _heat_map(fig, ax, study, rows, axes_keys, obj)
        else:
            key = axes_keys[0]
            pts = sorted(
                (number(r[key]), number(r.get(obj))) for r in rows if number(r[key]) is not None
            )
            ax.plot([p[0] for p in pts], [np.nan if p[1] is None else p[1] for p in pts], "o-")
            ax.set(xlabel=key, ylabel=obj)
            ax.grid(alpha=0.3)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _heat_map(fig, ax, study: Study, rows, keys: list[str], obj: str) -> None:
    xs = sorted({number(str(c[keys[0]])) for c in study.cases})
    ys = sorted({number(str(c[keys[1]])) for c in study.cases})
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        x, y, v = number(r[keys[0]]), number(r[keys[1]]), number(r.get(obj))
        if x in xs and y in ys and v is not None and r["status"] == "ok":
            grid[ys.index(y), xs.index(x)] = v
    art = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
    ax.set(xlabel=keys[0], ylabel=keys[1], title=obj)
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, "failed" if np.isnan(v) else f"{v:.3g}", ha="center", va="center",
                color="w", fontsize=8)  # fmt: skip
    fig.colorbar(art, ax=ax, shrink=0.8)


def plot_optimise(opt: Optimiser, rows: list[dict[str, str]], path: Path) -> None:
    """Each evaluation's objective (feasible ones) and the best so far."""
    plt, fig, axes = _figure(1, 5.5, 3.6)
    ax = axes[0]
    values = [number(r["objective"]) if r["status"] == "ok" else None for r in rows]
    n = np.arange(1, len(values) + 1)
    ax.plot(n, [np.nan if v is None else v for v in values], "o", ms=4, label="case")
    best, curve = None, []
    for v in values:
        if v is not None and (best is None or (v > best if opt.goal == "maximise" else v < best)):
            best = v
        curve.append(np.nan if best is None else best)
    ax.plot(n, curve, "-", label="best so far")
    ax.set(xlabel="evaluation", ylabel=opt.objective, title=f"CMA-ES, {opt.goal}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)
