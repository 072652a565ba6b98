"""The vorticity behind a towed cylinder, read back from a run's snapshots.

    python examples/vorticity_snapshots.py [--tiny] [--out DIR]

The run writes a snapshot every K steps (``snapshots=K``); ``st.open_run`` reads the
folder back, and each snapshot holds the particles' x, v, rho, p, kind and the 2D
vorticity omega (1/s). The plot, ``vorticity.png``, shows the last three snapshot times.
``--tiny``: a coarse fluid for 0.3 s.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import snake_taichi as st  # noqa: E402

FLUID = 0  # the kind of a fluid particle in a snapshot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="the test suite's size")
    parser.add_argument("--out", default="renders/vorticity", help="a new folder")
    args = parser.parse_args()
    sets = {"run.duration": 0.3, "fluid.spacing": 0.025} if args.tiny else {"run.duration": 10.0}
    every = 20 if args.tiny else 2000  # steps between snapshots
    st.run("towed_cylinder", out=args.out, set=sets, snapshots=every)
    run = st.open_run(args.out)  # the same folder, read from disk
    snaps, times = [], []
    for i in range(len(run.snapshots)):  # the final snapshot may repeat the last step's
        snap = run.snapshot(i)
        if not times or float(snap["t"]) > times[-1]:
            snaps.append(snap)
            times.append(float(snap["t"]))
    shown = snaps[-3:]
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.4), layout="constrained")
    for ax, snap in zip(np.atleast_1d(axes), shown, strict=True):
        fluid = snap["kind"] == FLUID
        x, omega = snap["x"][fluid], snap["omega"][fluid]
        lim = max(float(np.percentile(np.abs(omega), 99)), 1e-9)
        art = ax.scatter(x[:, 0], x[:, 1], c=omega, s=1, cmap="RdBu_r", vmin=-lim, vmax=lim)
        ax.set(aspect="equal", title=f"t = {float(snap['t']):.2f} s", xlabel="x (m)")
        fig.colorbar(art, ax=ax, label="omega_z (1/s)", shrink=0.7)
    path = Path(args.out) / "vorticity.png"
    fig.savefig(path, dpi=110)
    print(f"{len(run.snapshots)} snapshots; wrote {path}")


if __name__ == "__main__":
    main()
