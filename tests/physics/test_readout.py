"""FieldBlock: many fields to numpy and back in one kernel each way, bit for bit."""

import numpy as np
import pytest
import taichi as ti

from snake_taichi.physics import backend
from snake_taichi.physics.readout import FieldBlock


def _fields(n: int = 5) -> dict:
    backend.init("cpu")
    return {
        "s": ti.field(ti.f32, n),
        "i": ti.field(ti.i32, n),
        "v": ti.Vector.field(3, ti.f32, n),
        "q": ti.Vector.field(4, ti.f32, n),
        "hist": ti.field(ti.f32, (n, 6)),  # a per-row history, as the heading hold's
        "vhist": ti.Vector.field(2, ti.f32, (n, 6)),
    }


def test_a_block_reads_what_to_numpy_reads_and_writes_what_from_numpy_writes() -> None:
    fields, rng = _fields(), np.random.default_rng(3)
    values = {}
    for name, f in fields.items():
        shape = f.shape + ((f.n,) if isinstance(f, ti.MatrixField) else ())
        a = rng.standard_normal(shape)
        if name == "i":
            a = rng.integers(-(2**31), 2**31 - 1, size=shape)
        values[name] = a.astype(np.int32 if name == "i" else np.float32)
        f.from_numpy(values[name])
    block = FieldBlock(fields)
    got = block.read()
    for name, f in fields.items():
        want = f.to_numpy()
        assert got[name].dtype == want.dtype and got[name].shape == want.shape, name
        assert np.array_equal(got[name], want), name  # the same bits, NaN-free values
    # write changes only the fields given, exactly; the others keep their values
    new = {k: (v + 1) if k != "i" else v ^ 0x55 for k, v in values.items() if k in ("v", "i")}
    block.write(new)
    for name, f in fields.items():
        assert np.array_equal(f.to_numpy(), new.get(name, values[name])), name


def test_a_block_refuses_other_shapes() -> None:
    fields = _fields()
    with pytest.raises(ValueError, match="other"):
        FieldBlock({"x": fields["s"], "other": ti.field(ti.f32, 4)})
    with pytest.raises(ValueError, match="dtype"):  # packed as f32, it would be rounded
        FieldBlock({"x": ti.field(ti.f64, 5)})
    block = FieldBlock(fields)
    with pytest.raises(ValueError, match="v: shape"):
        block.write({"v": np.zeros((5, 2), np.float32)})
