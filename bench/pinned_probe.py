"""The reference probe run with Taichi's workers pinned one to a CPU, as snake_taichi
pins its own (``physics/pinning.py``), so that the dam break can be read against it
like for like: ``python -m bench.pinned_probe PROBE.py ARGS...``.

The probe calls ``ti.init`` itself at its start; this wraps that call so that the
workers are pinned right after it, then runs the probe's file as its own ``__main__``
(Taichi reads its kernels' source from the file). The probe's code is not touched.
"""

import runpy
import sys

import taichi as ti

from snake_taichi.physics import blocks, pinning

PINNED = "PINNED workers="  # the line that says how many workers were pinned (run_probe)


def main() -> None:
    script, args = sys.argv[1], sys.argv[2:]
    init = ti.init

    def pinned_init(*a, **kw):
        out = init(*a, **kw)
        pinning.pin_workers(blocks.threads())
        print(f"{PINNED}{len(pinning.pinned())}", flush=True)
        return out

    ti.init = pinned_init
    sys.argv = [script, *args]
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    main()
