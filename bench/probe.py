"""The reference probe (../shared/perf-probe, not part of the product): its two
variants as its README runs them, at the bench's sizes and thread counts, in the same
run, and its rows beside the dam break's."""

import os
import subprocess
import sys
from pathlib import Path

from bench.cases import ROOT

PROBE = ROOT.parent / "shared" / "perf-probe" / "wcsph_probe.py"
PROBE_VARIANTS = {
    "sortc": ["--variant", "sortc", "--onediv", "--rx", "2", "--ry", "1"],
    "sort": ["--variant", "sort", "--branchy"],
}


def parse_probe(stdout: str) -> float:
    """The probe's figure to compare: ``median_blk`` of its RESULT line, particle-steps/s."""
    line = next(ln for ln in stdout.splitlines() if ln.startswith("RESULT"))
    field = next(f for f in line.split() if f.startswith("median_blk="))
    return float(field.split("=", 1)[1])


def run_probe(
    path: Path, variant: str, n: int, threads: int, steps: int = 150, pinned: bool = False
) -> dict:
    """One probe run in a child process: its fluid particle-steps per second. With
    ``pinned``, its workers pinned one to a CPU as ours are (``bench/pinned_probe.py``)."""
    lead = [sys.executable, "-m", "bench.pinned_probe"] if pinned else [sys.executable]
    cmd = [*lead, str(path), "--n", str(n), "--steps", str(steps), "--warm", "3"]
    cmd += [*PROBE_VARIANTS[variant], "--threads", str(threads)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, cwd=ROOT, env=env)
    if out.returncode != 0:
        raise RuntimeError(f"probe {variant} n={n}: {out.stderr.strip().splitlines()[-1:]}")
    return {
        "variant": variant,
        "n": n,
        "threads": threads,
        "pinned_workers": parse_pinned(out.stdout),
        "particle_steps_per_s": parse_probe(out.stdout),
    }


def parse_pinned(stdout: str) -> int:
    """How many of the probe's workers ``bench/pinned_probe.py`` pinned (0: none, or
    the probe run as it is)."""
    from bench.pinned_probe import PINNED

    line = next((ln for ln in stdout.splitlines() if ln.startswith(PINNED)), PINNED + "0")
    return int(line[len(PINNED) :])


def probe_markdown(probes: list[dict], rows: list[dict]) -> str:
    """The probe's rows, each beside the dam break of the same size and thread count."""
    lines = [
        "| probe variant | N fluid | threads | Mparticle-steps/s | dam_break / probe |",
        "|---|---|---|---|---|",
    ]
    for p in probes:
        dams = [r for r in rows if r["case"] == "dam_break" and r["threads"] == p["threads"]]
        dam = min(dams, key=lambda r: abs(r["n_fluid"] - p["n"]), default=None)
        ratio = f"{dam['particle_steps_per_s'] / p['particle_steps_per_s']:.2f}" if dam else "-"
        lines.append(
            f"| {p['variant']} | {p['n']} | {p['threads']} | "
            f"{p['particle_steps_per_s'] / 1e6:.2f} | {ratio} |"
        )
    return "\n".join(lines) + "\n"
