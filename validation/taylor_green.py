"""The SPH fluid's effective viscosity from the decay of a Taylor-Green vortex.

u = U sin(kx) cos(ky), v = -U cos(kx) sin(ky) in a periodic 1 m box (k = 2 pi / m)
decays as exp(-2 nu k^2 t) (Taylor & Green 1937). This runs it on the solver and
prints the viscosity fitted to the mode's decay, in windows of 0.6 s and over the
fit range, against nu + alpha h c0 / 8 (Monaghan 2005, 2D). docs/physics.md, "The
fluid's viscosity", tables what it gave.

    .venv/bin/python validation/taylor_green.py --dx 0.02 --c0 15.4 --alpha 0.02
    .venv/bin/python validation/taylor_green.py --dx 0.02 --c0 15.4 --alpha 0.02 --transport
    .venv/bin/python validation/taylor_green.py ... --relax 0.5   # from a shaken, settled lattice
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from snake_taichi.config import scene_from_dict
from snake_taichi.config.derived import derive
from snake_taichi.run import taylor_green as tg

K = 2.0 * math.pi  # one vortex pair across the 1 m box


def scene(args: argparse.Namespace):
    """The periodic box of fluid at rest."""
    walls = {w: "periodic" for w in ("x_min", "x_max", "y_min", "y_max")}
    data = {
        "scene": {"name": "taylor_green"},
        "domain": {"lower": [0.0, 0.0], "upper": [1.0, 1.0], "walls": walls},
        "fluid": {"spacing": args.dx},
        "sph": {
            "sound_speed": args.c0,
            "alpha": args.alpha,
            "viscosity": args.nu,
            "background_pressure": args.pb,
            "transport_velocity": args.transport,
            "kernel": args.kernel,
            "h_factor": args.h_factor,
        },
        "render": {"enabled": False},
    }
    return scene_from_dict(data, "<taylor_green>")


def parser() -> argparse.ArgumentParser:
    """The script's options, which ``run_all.py`` fills in too."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dx", type=float, default=0.02, help="particle spacing, m")
    p.add_argument("--c0", type=float, default=15.4, help="sound speed, m/s")
    p.add_argument("--alpha", type=float, default=0.02, help="artificial viscosity")
    p.add_argument("--nu", type=float, default=1e-3, help="kinematic viscosity, m^2/s")
    p.add_argument("--u0", type=float, default=0.3, help="the vortex's speed U, m/s")
    p.add_argument("--pb", type=float, default=100.0, help="background pressure, Pa")
    p.add_argument("--duration", type=float, default=3.0, help="s of decay")
    p.add_argument("--fit-from", type=float, default=1.2, help="fit over t >= this, s")
    p.add_argument("--relax", type=float, default=0.0, help="s of settling first; 0: lattice")
    p.add_argument("--transport", action="store_true", help="sph.transport_velocity = true")
    p.add_argument("--kernel", default="cubic", help="sph.kernel: cubic or wendland")
    p.add_argument("--h-factor", type=float, default=1.3, help="sph.h_factor")
    return p


def measure(args: argparse.Namespace) -> dict:
    """Run the vortex; the amplitudes, the fitted viscosity in windows and over the fit
    range, and nu_eff, m^2/s."""
    from snake_taichi.physics.model import Simulation

    sc = scene(args)
    sim = Simulation(sc)
    if args.relax > 0:
        tg.settle(sim, 1.0, 0.1 * args.dx, args.relax)
    t, a = tg.decay(sim, args.u0, K, args.duration)
    windows = []
    for start in np.arange(0.0, args.duration - 0.3, 0.6):
        w = (t > start) & (t <= start + 0.6)
        windows.append(tg.fitted_viscosity(t[w], a[w], K))
    late = t >= args.fit_from
    return {
        "amplitudes": a,
        "windows": windows,
        "nu": tg.fitted_viscosity(t[late], a[late], K),
        "nu_eff": derive(sc).nu_eff,
    }


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    m = measure(args)
    nu, nu_eff = m["nu"], m["nu_eff"]
    print(f"amplitude / U every 0.1 s: {' '.join(f'{x:.3f}' for x in m['amplitudes'][1::2])}")
    windows = ", ".join(f"{w:.2e}" for w in m["windows"])
    print(f"fitted nu in 0.6 s windows from t = 0: {windows} m^2/s")
    print(
        f"dx {args.dx} m, c0 {args.c0} m/s, alpha {args.alpha}, nu {args.nu} m^2/s, "
        f"transport velocity {'on' if args.transport else 'off'}: fitted nu {nu:.3e} over "
        f"t >= {args.fit_from} s against nu_eff {nu_eff:.3e} m^2/s, ratio {nu / nu_eff:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
