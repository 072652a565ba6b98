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
    """Mean of y over each whole gait cycle; returns cycle mid-times and means."""
    if f <= 0 or len(t) < 2:
        return np.zeros(0), np.zeros(0)
    k = np.floor((t - t[0]) * f + 1e-9).astype(int)
    full = k < k.max() if (t[-1] - t[0]) * f % 1 > 1e-6 else k <= k.max()
    ids = np.unique(k[full])
    mids = t[0] + (ids + 0.5) / f
    return mids, np.asarray([y[k == i].mean() for i in ids])


def plot_thrust(run_dir: Path, scene: Scene) -> None:
    """thrust.png: fluid force along x (raw and per cycle), COM motion, tail motion."""
    th = read_csv(run_dir / "thrust.csv")
    balls = read_csv(run_dir / "metaballs.csv")
    body = scene.bodies[0]
    f = body.gait.frequency
    t = th["t"]
    fig, ax = _figure(scene, 3)
    ax[0].plot(t, th["fx"], lw=0.6, color="0.6", label="fluid force $F_x$ (raw)")
    mids, means = cycle_means(t, th["fx"], f)
    ax[0].plot(mids, means, "o-", color="C3", label="mean per cycle")
    ax[0].axhline(0, color="k", lw=0.5)
    ax[0].set_ylabel("force on body [N]")
    ax[0].legend(loc="upper right")
    ax[0].set_title(f"{scene.scene.name}: thrust")
    d = np.asarray(body.direction) / np.linalg.norm(body.direction)
    along = th["com_x"] * d[0] + th["com_y"] * d[1]
    ax[1].plot(t, along - (along[0] if len(along) else 0), color="C0", label="COM displacement")
    ax[1].set_ylabel("displacement [m]")
    ax2 = ax[1].twinx()
    ax2.plot(t, th["com_vx"] * d[0] + th["com_vy"] * d[1], color="C1", lw=0.8, label="COM speed")
    ax2.set_ylabel("speed [m/s]", color="C1")
    ax[1].legend(loc="upper left")
    tail = balls["ball"] == body.count - 1
    normal = np.array([-d[1], d[0]])
    tt = balls["t"][tail]
    n = min(len(tt), len(t))
    rel = (
        np.stack(
            [balls["x"][tail][:n] - th["com_x"][:n], balls["y"][tail][:n] - th["com_y"][:n]], axis=1
        )
        @ normal
    )
    ax[2].plot(tt[:n], rel, color="C2")
    ax[2].set_ylabel("tail transverse [m]")
    ax[2].set_xlabel("t [s]")
    _save(fig, ax, run_dir / "thrust.png")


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
