"""Run plots with matplotlib (Agg): thrust.png for bodies, diagnostics.png for every run."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..config.schema import Scene  # noqa: E402
from ..data import read_csv  # noqa: E402

DPI = 100


def _figure(scene: Scene, rows: int):
    w, h = scene.render.plot_size
    fig, axes = plt.subplots(rows, 1, figsize=(w / DPI, h / DPI), dpi=DPI, squeeze=False)
    return fig, axes[:, 0]


def cycle_means(t: np.ndarray, y: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean of y over each whole gait cycle from t[0]; returns cycle mid-times and
    means. A cycle holds its rows from its start to before the next one's; the row
    that closes the last whole cycle belongs to it, and a partial cycle after it is
    left out."""
    x = (t - t[0]) * f if f > 0 and len(t) > 1 else np.zeros(0)
    cycles = int(np.floor(x[-1] + 1e-9)) if len(x) else 0
    if cycles < 1:
        return np.zeros(0), np.zeros(0)
    k = np.minimum(np.floor(x + 1e-9).astype(int), cycles - 1)
    keep = x <= cycles + 1e-9
    ids = np.arange(cycles)
    return t[0] + (ids + 0.5) / f, np.asarray([y[keep & (k == i)].mean() for i in ids])


BINS_WITHOUT_GAIT = 20  # a towed body's force is averaged over 20 equal spans of the run


def force_parts(
    th: dict[str, np.ndarray], d: np.ndarray, f: float
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The fluid force along the unit direction ``d`` and its pressure and viscous
    parts (thrust.csv's fx_pressure... columns, when it has them), each as (mid-times,
    means) per gait cycle, or over BINS_WITHOUT_GAIT equal spans without a gait. A
    self-propelled swimmer's net mean is ~0: the parts show the pressure thrust and
    the viscous drag that cancel in it."""
    t = th["t"]
    along = {"net": along_body(th, d)}
    if "fx_pressure" in th:
        for part in ("pressure", "viscous"):
            along[part] = along_body(th, d, f"_{part}")
    if f > 0:
        return {k: cycle_means(t, y, f) for k, y in along.items()}
    return {k: span_means(t, y, BINS_WITHOUT_GAIT) for k, y in along.items()}


def along_body(th: dict[str, np.ndarray], d: np.ndarray, part: str = "") -> np.ndarray:
    """thrust.csv's force (``part`` "" for the whole, "_pressure" or "_viscous") along d."""
    return sum(th[f"f{a}{part}"] * d[i] for i, a in enumerate("xyz"[: len(d)]))


def span_means(t: np.ndarray, y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean of y over each of n equal spans of the record; mid-times and means."""
    if len(t) < 2:
        return np.zeros(0), np.zeros(0)
    edges = np.linspace(t[0], t[-1], n + 1)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n - 1)
    ids = np.unique(k)
    return 0.5 * (edges[ids] + edges[ids + 1]), np.asarray([y[k == i].mean() for i in ids])


def plot_thrust(run_dir: Path, scene: Scene) -> None:
    """thrust.png: the fluid force along the body's direction (raw, then per cycle
    with its pressure and viscous parts), the COM's motion and the tail's."""
    th = read_csv(run_dir / "thrust.csv")
    balls = read_csv(run_dir / "metaballs.csv")
    body = scene.bodies[0]
    d = np.asarray(body.direction) / np.linalg.norm(body.direction)
    fig, ax = _figure(scene, 4)
    ax[0].set_title(f"{scene.scene.name}: thrust")
    _force_panels(ax[0], ax[1], th, d, body.gait.frequency)
    _motion_panels(ax[2], ax[3], th, balls, d, body.count - 1)
    _save(fig, ax, run_dir / "thrust.png")


def _force_panels(raw_ax, mean_ax, th: dict, d: np.ndarray, f: float) -> None:
    """The raw force along d, and below it the per-cycle means of it and its parts
    (the raw force's swings would flatten them on one scale)."""
    raw_ax.plot(
        th["t"], along_body(th, d), lw=0.6, color="0.6", label="fluid force along the body (raw)"
    )
    raw_ax.axhline(0, color="k", lw=0.5)
    raw_ax.set_ylabel("force on body [N]")
    raw_ax.legend(loc="upper right")
    styles = {"net": ("o-", "C3"), "pressure": ("s--", "C0"), "viscous": ("^--", "C2")}
    for part, (mids, means) in force_parts(th, d, f).items():
        marker, color = styles[part]
        mean_ax.plot(mids, means, marker, color=color, ms=4, label=part)
    mean_ax.axhline(0, color="k", lw=0.5)
    mean_ax.set_xlim(raw_ax.get_xlim())
    mean_ax.set_ylabel(f"mean {'per cycle' if f > 0 else 'per 1/20 of the run'} [N]")
    mean_ax.legend(loc="best", ncol=3, fontsize="small", framealpha=0.6)


def _motion_panels(com_ax, tail_ax, th: dict, balls: dict, d: np.ndarray, tail_id: int) -> None:
    """The COM's displacement and speed along d, and the tail's excursion across it."""
    t = th["t"]
    along = th["com_x"] * d[0] + th["com_y"] * d[1]
    com_ax.plot(t, along - (along[0] if len(along) else 0), color="C0", label="COM displacement")
    com_ax.set_ylabel("displacement [m]")
    speed_ax = com_ax.twinx()
    speed_ax.plot(t, th["com_vx"] * d[0] + th["com_vy"] * d[1], color="C1", lw=0.8)
    speed_ax.set_ylabel("speed [m/s]", color="C1")
    com_ax.legend(loc="upper left")
    tail = balls["ball"] == tail_id
    normal = np.array([-d[1], d[0]])
    tt = balls["t"][tail]
    n = min(len(tt), len(t))
    rel = np.stack([balls[a][tail][:n] - th[f"com_{a}"][:n] for a in "xy"], axis=1) @ normal
    tail_ax.plot(tt[:n], rel, color="C2")
    tail_ax.set_ylabel("tail transverse [m]")
    tail_ax.set_xlabel("t [s]")


def plot_diagnostics(run_dir: Path, scene: Scene) -> None:
    """diagnostics.png: kinetic energy, density error and the scene's validation curve."""
    diag = read_csv(run_dir / "diagnostics.csv")
    dam = run_dir / "dam_break.csv"
    hydro = run_dir / "hydrostatic.csv"
    extra = dam.exists() or hydro.exists()
    fig, ax = _figure(scene, 3 if extra else 2)
    ax[0].plot(diag["t"], diag["kinetic_energy"], color="C0")
    ax[0].set_ylabel("kinetic energy [J]")
    ax[0].set_title(f"{scene.scene.name}: diagnostics")
    ax[1].plot(diag["t"], 100 * diag["max_density_error"], color="C3")
    ax[1].set_ylabel("max |rho/rho0 - 1| [%]")
    ax[1].set_xlabel("t [s]")
    if dam.exists():
        from ..data import martin_moyce

        d, ref = read_csv(dam), martin_moyce()
        ax[2].plot(d["T"], d["Z"], color="C0", label="SPH front")
        ax[2].plot(ref[:, 0], ref[:, 1], "ks", mfc="none", label="Martin & Moyce (1952)")
        ax[2].set_xlabel("T = t sqrt(2g/a)")
        ax[2].set_ylabel("Z = x/a")
        ax[2].legend()
    elif hydro.exists():
        hp = read_csv(hydro)
        ax[2].plot(hp["p_sph"], hp["depth"], "o", ms=3, label="SPH")
        ax[2].plot(hp["p_exact"], hp["depth"], "k-", label="rho0 g (H - y)")
        ax[2].invert_yaxis()
        ax[2].set_xlabel("pressure [Pa]")
        ax[2].set_ylabel("depth [m]")
        ax[2].legend()
    _save(fig, ax, run_dir / "diagnostics.png")


def _save(fig, axes, path: Path) -> None:
    """Grid every panel, lay the figure out, write it and free it."""
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_run(run_dir: Path, scene: Scene) -> None:
    """Every plot that the run's data supports."""
    if (run_dir / "diagnostics.csv").exists():
        plot_diagnostics(run_dir, scene)
    if scene.bodies and (run_dir / "thrust.csv").exists():
        plot_thrust(run_dir, scene)
