"""Particle state as struct-of-arrays Taichi fields, sized once.

All particles (fluid, wall, metaball boundary) share one set of fields so that one
neighbour grid and one neighbour loop serve every interaction. The grid reorders the
*sorted* fields by cell every step; per-particle constants that are never read in the
inner loops (owner metaball, body-frame offset, skin link) are indexed by the original
id ``pid``.
"""

import numpy as np
import taichi as ti

from ..setup.kinds import BODY, FLUID, WALL

__all__ = ["BODY", "FLUID", "WALL", "Particles"]


@ti.data_oriented
class Particles:
    """Fields for ``n`` particles in ``dim`` dimensions (SI units)."""

    def __init__(
        self, n: int, dim: int, n_fluid: int | None = None, n_wall: int = 0, n_body: int = 0
    ) -> None:
        """``n_fluid``, ``n_wall``, ``n_body``: how many of the n are of each kind (all
        fluid, as the fields' zero kinds say, unless told); a loop over a kind that
        the scene lacks is left out."""
        self.n, self.dim = n, dim
        # The sorted order holds the fluid at [0, n_fluid) and the walls and boundary
        # particles after it: the layout puts them so and every sort keeps them so
        # (fluid is the sort's first layer). A loop over one kind runs over its range,
        # since Taichi gives each CPU thread one block of a range: over all n, one
        # block held the fluid and the other mostly walls (the 3D dam break's walls
        # outnumber its fluid).
        self.n_fluid = n if n_fluid is None else n_fluid
        self.n_wall, self.n_body = n_wall, n_body
        # --- dynamic state, reordered by cell every step
        self.x = ti.Vector.field(dim, ti.f32, n)  # position, m
        self.v = ti.Vector.field(dim, ti.f32, n)  # velocity, m/s
        self.rho = ti.field(ti.f32, n)  # density, kg/m^dim
        self.pid = ti.field(ti.i32, n)  # original index (stable identity)
        self.kind = ti.field(ti.i32, n)  # FLUID, WALL or BODY
        self.mass = ti.field(ti.f32, n)  # mass, kg (rho0 * Akinci volume for BODY)
        # --- derived each step, valid in the current order
        self.a = ti.Vector.field(dim, ti.f32, n)  # acceleration, m/s^2
        self.drho = ti.field(ti.f32, n)  # density rate (continuity), kg/m^dim/s
        self.p = ti.field(ti.f32, n)  # pressure, Pa
        self.pr = ti.field(ti.f32, n)  # p / rho^2, the pressure force's per-particle term
        self.vw = ti.Vector.field(dim, ti.f32, n)  # velocity pair forces see (walls: Adami), m/s
        self.fb = ti.Vector.field(dim, ti.f32, n)  # fluid force on a BODY particle, N
        # --- constants indexed by pid
        self.owner = ti.field(ti.i32, n)  # metaball of a disc's BODY particle, else -1
        self.offset = ti.Vector.field(dim, ti.f32, n)  # disc offset, m; skin (sigma, q)
        self.link = ti.field(ti.i32, n)  # skin particle: first metaball of its link, else -1
        self.where = ti.field(ti.i32, n)  # current sorted index of each pid
        # --- scratch for the reorder
        self._x = ti.Vector.field(dim, ti.f32, n)
        self._v = ti.Vector.field(dim, ti.f32, n)
        self._rho = ti.field(ti.f32, n)
        self._pid = ti.field(ti.i32, n)
        self._kind = ti.field(ti.i32, n)
        self._mass = ti.field(ti.f32, n)

    def width(self, name: str) -> int:
        """Components of field ``name``: its dimension for a vector, 0 for a scalar."""
        field = getattr(self, name)
        return self.dim if isinstance(field, ti.MatrixField) else 0

    def load(self, layout) -> None:
        """Copy an initial :class:`~snake_taichi.setup.layout.Layout` into the fields.

        One kernel for all of them: each ``from_numpy`` or ``fill`` is a Taichi kernel
        of its own, instantiated per field, and each adds to every (warm) start.
        """
        f32, i32 = np.float32, np.int32
        self._load(
            layout.x.astype(f32),
            layout.v.astype(f32),
            layout.offset.astype(f32),
            layout.rho.astype(f32),
            layout.mass.astype(f32),
            layout.kind.astype(i32),
            layout.owner.astype(i32),
            layout.link.astype(i32),
        )

    @ti.kernel
    def _load(
        self,
        x: ti.types.ndarray(dtype=ti.f32, ndim=2),
        v: ti.types.ndarray(dtype=ti.f32, ndim=2),
        offset: ti.types.ndarray(dtype=ti.f32, ndim=2),
        rho: ti.types.ndarray(dtype=ti.f32, ndim=1),
        mass: ti.types.ndarray(dtype=ti.f32, ndim=1),
        kind: ti.types.ndarray(dtype=ti.i32, ndim=1),
        owner: ti.types.ndarray(dtype=ti.i32, ndim=1),
        link: ti.types.ndarray(dtype=ti.i32, ndim=1),
    ):
        for i in range(self.n):
            for d in ti.static(range(self.dim)):
                self.x[i][d] = x[i, d]
                self.v[i][d] = v[i, d]
                self.offset[i][d] = offset[i, d]
            self.rho[i] = rho[i]
            self.mass[i] = mass[i]
            self.kind[i] = kind[i]
            self.owner[i] = owner[i]
            self.link[i] = link[i]
            self.pid[i] = i
            self.where[i] = i
            self.a[i] = ti.Vector.zero(ti.f32, self.dim)
            self.vw[i] = ti.Vector.zero(ti.f32, self.dim)
            self.fb[i] = ti.Vector.zero(ti.f32, self.dim)
            self.drho[i] = 0.0
            self.p[i] = 0.0
            self.pr[i] = 0.0

    @ti.func
    def permute(self, order: ti.template()):
        """Reorder the sorted fields so that new index k holds old index order[k]."""
        for k in range(self.n):
            s = order[k]
            self._x[k] = self.x[s]
            self._v[k] = self.v[s]
            self._rho[k] = self.rho[s]
            self._pid[k] = self.pid[s]
            self._kind[k] = self.kind[s]
            self._mass[k] = self.mass[s]
        for k in range(self.n):
            self.x[k] = self._x[k]
            self.v[k] = self._v[k]
            self.rho[k] = self._rho[k]
            self.pid[k] = self._pid[k]
            self.kind[k] = self._kind[k]
            self.mass[k] = self._mass[k]
            self.where[self._pid[k]] = k

    def numpy_by_pid(self, name: str) -> np.ndarray:
        """Field ``name`` as numpy, in original-id order (stable across reorders).

        One kernel writes each particle's value straight into its pid's row: a numpy
        scatter after ``to_numpy`` cost several times as long.
        """
        field, width = getattr(self, name), self.width(name)
        dtype = np.int32 if field.dtype == ti.i32 else np.float32
        out = np.empty((self.n, width) if width else (self.n,), dtype=dtype)
        if width:
            self._vector_by_pid(field, out, width)
        else:
            self._scalar_by_pid(field, out)
        return out

    def copy_by_pid(self, name: str, target, fluid_only: bool = False) -> None:
        """Field ``name`` into ``target``, a Taichi field of its shape and type, in
        original-id order: :meth:`numpy_by_pid` without leaving Taichi. ``fluid_only``:
        the fluid's entries alone (its range of the sorted order), the rest of
        ``target`` left as it was."""
        self._copy_by_pid(getattr(self, name), target, self.n_fluid if fluid_only else self.n)

    @ti.kernel
    def _copy_by_pid(self, field: ti.template(), target: ti.template(), count: ti.i32):
        for i in range(count):
            target[self.pid[i]] = field[i]

    @ti.kernel
    def _vector_by_pid(self, field: ti.template(), out: ti.types.ndarray(), width: ti.template()):
        for i in range(self.n):
            for d in ti.static(range(width)):
                out[self.pid[i], d] = field[i][d]

    @ti.kernel
    def _scalar_by_pid(self, field: ti.template(), out: ti.types.ndarray()):
        for i in range(self.n):
            out[self.pid[i]] = field[i]
