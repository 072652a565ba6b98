"""Swimming speed U against the gait frequency f: a loop of runs, then a plot.

    python examples/frequency_sweep.py [--tiny] [--out DIR]

Each case is an ordinary run folder under DIR (``snake-taichi runs DIR`` lists them);
``u_vs_f.png`` and ``u_vs_f.csv`` hold the result. ``--tiny`` is the test suite's size:
the paper's coarse snake for 0.4 s at two frequencies. The full size runs the resolved
snake (sea_snake_hd) for 6 s at four, about 15 minutes on 2 cores.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import snake_taichi as st  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="the test suite's size")
    parser.add_argument("--out", default="renders/frequency_sweep", help="a new folder")
    args = parser.parse_args()
    if args.tiny:
        base, duration, frequencies = "sea_snake", 0.4, [1.0, 2.0]
    else:
        base, duration, frequencies = "sea_snake_hd", 6.0, [0.5, 1.0, 1.5, 2.0]
    out = Path(args.out)
    speeds = []
    for f in frequencies:
        run = st.run(
            base,
            out=out / f"f{f:g}",
            set={"bodies.0.gait.frequency": f, "run.duration": duration},
        )
        speeds.append(run.summary["mean_speed"])
        print(f"f = {f:g} Hz: U = {speeds[-1]:.4g} m/s, St = {run.summary['strouhal']}")
    with (out / "u_vs_f.csv").open("w") as fh:
        fh.write("frequency,mean_speed\n")
        fh.writelines(f"{f!r},{u!r}\n" for f, u in zip(frequencies, speeds, strict=True))
    fig, ax = plt.subplots(figsize=(5, 3.5), layout="constrained")
    ax.plot(frequencies, speeds, "o-")
    ax.set(xlabel="gait frequency f (Hz)", ylabel="mean speed U (m/s)", title=base)
    ax.grid(alpha=0.3)
    fig.savefig(out / "u_vs_f.png", dpi=120)
    print(f"wrote {out / 'u_vs_f.png'}")


if __name__ == "__main__":
    main()
