"""Particle fields: the packed copies of x and v that the continuity pass gathers."""

import numpy as np
import pytest
import taichi as ti

from snake_taichi import backend
from snake_taichi.particles import Particles


@ti.kernel
def _round_trip(ps: ti.template(), x: ti.template(), v: ti.template()):
    ps.pack_motion()
    for i in range(ps.n):
        x[i] = ps.x_of(i)
        v[i] = ps.v_of(i)


@pytest.mark.parametrize(("dim", "packed"), [(2, True), (3, True), (2, False)])
def test_packing_round_trips_every_bit(dim: int, packed: bool) -> None:
    # packed: through xq and vq; not packed (GPU backends): x_of and v_of read x and v
    backend.init("cpu")
    rng = np.random.default_rng(2)
    n = 64
    x = (rng.normal(size=(n, dim)) * 10.0 ** rng.integers(-30, 30, (n, 1))).astype(np.float32)
    x[0] = -0.0
    x[1] = np.float32(1e-42)  # subnormal
    x[2] = np.finfo(np.float32).max
    v = -x[::-1].copy()
    ps = Particles(n, dim, packed=packed)
    ps.x.from_numpy(x)
    ps.v.from_numpy(v)
    xo, vo = ti.Vector.field(dim, ti.f32, n), ti.Vector.field(dim, ti.f32, n)
    _round_trip(ps, xo, vo)
    assert np.array_equal(xo.to_numpy().view(np.uint32), x.view(np.uint32))
    assert np.array_equal(vo.to_numpy().view(np.uint32), v.view(np.uint32))
