"""Many Taichi fields to and from numpy with one kernel launch each way.

``Field.to_numpy()`` and ``from_numpy()`` compile a kernel for every field they touch
(~60 ms apiece from a cold offline cache, ~20 ms from a warm one, at every start) and
launch one per field: a simulation's state is ~30 fields. A :class:`FieldBlock` packs
fields that share their first axis into one float32 and one int32 array, so that the
state is read with one kernel and restored with another. Values are copied, never
converted: :meth:`FieldBlock.read` equals each field's ``to_numpy()`` bit for bit.
"""

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import taichi as ti

_INTS = (ti.i32,)  # packed as int32; f32 as float32; no other dtype is taken


class _Columns(NamedTuple):
    """Where one field sits in the packed arrays."""

    field: Any
    samples: int  # per row, for a field of shape (n, S); 0 for a 1-D field
    components: int  # of a vector; 0 for a scalar
    is_int: bool  # in the int32 array, else the float32 one
    first: int  # its first column there

    @property
    def width(self) -> int:
        return max(self.samples, 1) * max(self.components, 1)


def _columns(field, first: int) -> _Columns:
    samples = field.shape[1] if len(field.shape) == 2 else 0
    components = field.n if isinstance(field, ti.MatrixField) else 0
    return _Columns(field, samples, components, field.dtype in _INTS, first)


@ti.data_oriented
class FieldBlock:
    """Fields of one leading length n (1-D, or 2-D of shape (n, S); scalars or vectors
    of f32 or i32), read and written together."""

    def __init__(self, fields: Mapping[str, object]) -> None:
        self.names = tuple(fields)
        self.n = next(iter(fields.values())).shape[0]
        columns = {False: 0, True: 0}  # the next column of the float and int arrays
        specs = []
        for name, field in fields.items():
            if field.shape[0] != self.n or len(field.shape) > 2:
                raise ValueError(f"{name}: shape {field.shape}, not (n,) or (n, S)")
            if field.dtype not in (ti.f32, *_INTS):
                raise ValueError(f"{name}: dtype {field.dtype}, not f32 or i32")
            spec = _columns(field, columns[field.dtype in _INTS])
            columns[spec.is_int] += spec.width
            specs.append(spec)
        self.specs = tuple(specs)
        self.widths = (max(columns[False], 1), max(columns[True], 1))

    def _shape(self, spec: _Columns) -> tuple[int, ...]:
        inner = ((spec.samples,) if spec.samples else ()) + (
            (spec.components,) if spec.components else ()
        )
        return (self.n, *inner)

    def read(self) -> dict[str, np.ndarray]:
        """Every field as its ``to_numpy()`` would give it."""
        floats = np.empty((self.n, self.widths[0]), np.float32)
        ints = np.empty((self.n, self.widths[1]), np.int32)
        self._copy(floats, ints, True)
        out = {}
        for name, spec in zip(self.names, self.specs, strict=True):
            packed = ints if spec.is_int else floats
            block = packed[:, spec.first : spec.first + spec.width]
            # a contiguous array of its own, as to_numpy() gives
            out[name] = np.ascontiguousarray(block).reshape(self._shape(spec))
        return out

    def write(self, arrays: Mapping[str, np.ndarray]) -> None:
        """Set the fields named in ``arrays`` (shaped as ``to_numpy()`` gives them);
        the others keep their values."""
        current = self.read() if set(self.names) - set(arrays) else {}
        floats = np.empty((self.n, self.widths[0]), np.float32)
        ints = np.empty((self.n, self.widths[1]), np.int32)
        for name, spec in zip(self.names, self.specs, strict=True):
            value = np.asarray(arrays[name] if name in arrays else current[name])
            if value.shape != self._shape(spec):
                raise ValueError(f"{name}: shape {value.shape}, not {self._shape(spec)}")
            packed = ints if spec.is_int else floats
            packed[:, spec.first : spec.first + spec.width] = value.reshape(self.n, -1)
        self._copy(floats, ints, False)

    @ti.kernel
    def _copy(
        self,
        floats: ti.types.ndarray(dtype=ti.f32, ndim=2),
        ints: ti.types.ndarray(dtype=ti.i32, ndim=2),
        to_arrays: ti.template(),
    ):
        """Fields to the arrays (``to_arrays``) or the arrays to the fields."""
        for k in range(self.n):
            for spec in ti.static(self.specs):
                f, comps = ti.static(spec.field, max(spec.components, 1))
                sampled, vector = ti.static(spec.samples > 0, spec.components > 0)
                for s in range(max(spec.samples, 1)):  # a runtime loop: less code to compile
                    for d in ti.static(range(comps)):
                        col = spec.first + s * comps + d
                        if ti.static(to_arrays and spec.is_int):
                            ints[k, col] = self._get(f, k, s, d, sampled, vector)
                        elif ti.static(to_arrays):
                            floats[k, col] = self._get(f, k, s, d, sampled, vector)
                        elif ti.static(spec.is_int):
                            self._set(f, k, s, d, sampled, vector, ints[k, col])
                        else:
                            self._set(f, k, s, d, sampled, vector, floats[k, col])

    @ti.func
    def _get(
        self,
        field: ti.template(),
        k,
        s,
        d: ti.template(),
        sampled: ti.template(),
        vector: ti.template(),
    ):
        if ti.static(sampled and vector):
            return field[k, s][d]
        elif ti.static(sampled):
            return field[k, s]
        elif ti.static(vector):
            return field[k][d]
        else:
            return field[k]

    @ti.func
    def _set(
        self,
        field: ti.template(),
        k,
        s,
        d: ti.template(),
        sampled: ti.template(),
        vector: ti.template(),
        value,
    ):
        if ti.static(sampled and vector):
            field[k, s][d] = value
        elif ti.static(sampled):
            field[k, s] = value
        elif ti.static(vector):
            field[k][d] = value
        else:
            field[k] = value
