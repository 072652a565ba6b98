"""The drag coefficient of a towed cylinder against the Reynolds number.

    python examples/towed_drag.py [--tiny] [--out DIR]

The towed_cylinder preset (D = 0.1 m towed at U = 0.1 m/s) at several viscosities,
nu = U D / Re. Each run's run.json holds ``drag_coefficient`` (C_D over the last third
of the run) and ``reynolds_effective`` (with the artificial viscosity). The plot,
``drag.png``, marks Dennis & Chang (1970, J. Fluid Mech. 42, 471), C_D = 2.05 at
Re = 20, the value ``snake-taichi validate --case towed_cylinder`` compares with.
``--tiny``: one coarse Reynolds number for 0.5 s.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import snake_taichi as st  # noqa: E402

U, D = 0.1, 0.1  # the preset's towing speed (m/s) and diameter (m)
DENNIS_CHANG_RE20 = 2.05


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="the test suite's size")
    parser.add_argument("--out", default="renders/towed_drag", help="a new folder")
    args = parser.parse_args()
    if args.tiny:
        cases, sets = [20.0], {"run.duration": 0.5, "fluid.spacing": 0.025}
    else:
        cases, sets = [10.0, 20.0, 40.0], {"run.duration": 12.0}
    out = Path(args.out)
    drag = []
    for re in cases:
        run = st.run(
            "towed_cylinder", out=out / f"re{re:g}", set=sets | {"sph.viscosity": U * D / re}
        )
        drag.append(run.summary["drag_coefficient"])
        print(
            f"Re = {re:g} (with artificial viscosity {run.summary['reynolds_effective']:.3g}):"
            f" C_D = {drag[-1]:.3f}"
        )
    fig, ax = plt.subplots(figsize=(5, 3.5), layout="constrained")
    ax.plot(cases, drag, "o-", label="snake_taichi")
    ax.plot([20.0], [DENNIS_CHANG_RE20], "k*", ms=10, label="Dennis & Chang (1970)")
    ax.set(xscale="log", xlabel="Re = U D / nu", ylabel="drag coefficient C_D")
    ax.legend()
    fig.savefig(out / "drag.png", dpi=120)
    print(f"wrote {out / 'drag.png'}")


if __name__ == "__main__":
    main()
