"""The dam break against the probe's tuned variant, round by round (issue 23, target 1).

The machines' speed moves up to two times within minutes, so one reading of each, a
minute apart, gives a ratio anywhere from 0.4 to 0.8 for the same code. Here each
round runs the dam break's child, the probe, and the probe with its workers pinned one
to a CPU as snake_taichi pins its own (``bench/pinned_probe.py``; who goes first turns
every round), and the ratios are taken within the round; the table gives every
round's and their median and range.
"""

import statistics
import tempfile
from collections.abc import Callable
from pathlib import Path

from bench.probe import run_probe

TUNED = "sortc"  # the probe's tuned variant, target 1's yardstick
# each round: the dam break (its workers pinned where it takes every CPU, as any run),
# the probe as it is, and the probe with its workers pinned as ours are
WHO = ("ours", "probe", "pinned")


def versus_rounds(
    measure: Callable[..., dict],
    probe: Path,
    n: int,
    threads: int,
    arch: str,
    rounds: int,
    probe_steps: int = 150,
) -> dict:
    """``rounds`` pairs of the dam break (``measure``: the bench's ``run_child``) and
    the probe's tuned variant at about ``n`` fluid particles on ``threads`` threads."""
    got: dict[str, list[float]] = {who: [] for who in WHO}
    ratios, ratios_pinned, pinned_workers = [], [], []
    with tempfile.TemporaryDirectory() as cache:
        measure("dam_break", n, threads, arch, 1, 1, False, cache)  # compile once
        for k in range(rounds):
            pair = {}
            for who in WHO[k % len(WHO) :] + WHO[: k % len(WHO)]:  # each goes first in turn
                if who == "ours":
                    row = measure("dam_break", n, threads, arch, 5, 20, False, cache)
                    pair[who] = row["particle_steps_per_s"]
                else:
                    res = run_probe(probe, TUNED, n, threads, probe_steps, who == "pinned")
                    pair[who] = res["particle_steps_per_s"]
                    if who == "pinned":  # whether the pinning found the probe's workers
                        pinned_workers.append(res["pinned_workers"])
            for who in WHO:
                got[who].append(pair[who])
            ratios.append(pair["ours"] / pair["probe"])
            ratios_pinned.append(pair["ours"] / pair["pinned"])
            print(
                f"versus probe N={n} threads={threads} round {k + 1}: "
                f"{pair['ours'] / 1e6:.2f} against {pair['probe'] / 1e6:.2f} M "
                f"particle-steps/s ({ratios[-1]:.2f}), against its workers pinned "
                f"{pair['pinned'] / 1e6:.2f} M ({ratios_pinned[-1]:.2f})",
                flush=True,
            )
    return {
        "n": n,
        "n_fluid": row["n_fluid"],
        "threads": threads,
        "rounds": rounds,
        "dam_break": got["ours"],
        "probe": got["probe"],
        "probe_pinned": got["pinned"],
        "probe_pinned_workers": pinned_workers,
        "ratios": ratios,
        "ratio": statistics.median(ratios),
        "ratios_pinned": ratios_pinned,
        "ratio_pinned": statistics.median(ratios_pinned),
    }


def versus_markdown(results: list[dict]) -> str:
    """One row per size and thread count: the medians and the rounds' ratios, against
    the probe as it is and with its workers pinned as ours are."""
    lines = [
        f"| N fluid | threads | rounds | dam_break M/s (median) | probe {TUNED} M/s (median) "
        "| dam_break / probe: median (range) | each round | probe pinned M/s (median) "
        "| dam_break / probe pinned: median (range) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        each = ", ".join(f"{x:.2f}" for x in r["ratios"])
        pinned = r["ratios_pinned"]
        lines.append(
            f"| {r['n_fluid']} | {r['threads']} | {r['rounds']} | "
            f"{statistics.median(r['dam_break']) / 1e6:.2f} | "
            f"{statistics.median(r['probe']) / 1e6:.2f} | "
            f"{r['ratio']:.2f} ({min(r['ratios']):.2f} to {max(r['ratios']):.2f}) | {each} | "
            f"{statistics.median(r['probe_pinned']) / 1e6:.2f} | "
            f"{statistics.median(pinned):.2f} ({min(pinned):.2f} to {max(pinned):.2f}) |"
        )
    return "\n".join(lines) + "\n"
