"""The domain's faces, each concept once: wall modes, periodic images, wrapping and
reflection.

A face is ``reflect`` (the paper: a particle that leaves the field has its normal
velocity reversed and is mirrored back inside), ``periodic`` (positions wrap; pairs
use the nearest image) or ``particles`` (SPH wall particles, placed by the layout).
"""

import taichi as ti

from ..config.schema import WALL_NAMES, Scene


def wall_modes(scene: Scene) -> tuple[str, ...]:
    """The mode of each face: x_min, x_max, y_min, y_max(, z_min, z_max)."""
    return tuple(getattr(scene.domain.walls, WALL_NAMES[i]) for i in range(2 * scene.dim))


def periodic_axes(scene: Scene) -> tuple[bool, ...]:
    """Whether each axis is periodic (both of its faces are, by the config checks)."""
    modes = wall_modes(scene)
    return tuple(modes[2 * a] == "periodic" for a in range(scene.dim))


@ti.data_oriented
class Box:
    """An axis-aligned box [lower, upper] with some periodic axes."""

    def __init__(
        self, lower: tuple[float, ...], upper: tuple[float, ...], periodic: tuple[bool, ...]
    ) -> None:
        self.dim = len(lower)
        self.lower = tuple(float(v) for v in lower)
        self.upper = tuple(float(v) for v in upper)
        self.length = tuple(float(upper[a] - lower[a]) for a in range(self.dim))
        self.periodic = tuple(bool(p) for p in periodic)

    @ti.func
    def axis_image(self, s, a: ti.template()):
        """The offset s along axis a wrapped into [-L/2, L/2] (the axis's period L)."""
        # floor(s + 1/2), not round(s): LLVM lowers round to a libm call per pair,
        # floor to one (vectorisable) instruction
        return s - self.length[a] * ti.floor(s * (1.0 / self.length[a]) + 0.5)

    @ti.func
    def nearest_image(self, d):
        """d with each periodic component wrapped into [-L/2, L/2]."""
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                d[a] = self.axis_image(d[a], a)
        return d

    @ti.func
    def wrap(self, x):
        """x with each periodic component brought into [lower, upper)."""
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                x[a] = self.lower[a] + (x[a] - self.lower[a]) % self.length[a]
        return x


@ti.data_oriented
class Domain(Box):
    """The scene's domain: its box, periodic axes and face modes."""

    def __init__(self, scene: Scene) -> None:
        dom = scene.domain
        super().__init__(tuple(dom.lower), tuple(dom.upper), periodic_axes(scene))
        self.modes = wall_modes(scene)

    @ti.func
    def reflect(self, x, v, margin):
        """(x, v) mirrored back inside the ``reflect`` faces, ``margin`` inside them (a
        disc's radius; 0 for a particle), with the normal velocity pointing inwards."""
        for a in ti.static(range(self.dim)):
            if ti.static(self.modes[2 * a] == "reflect"):
                if x[a] < self.lower[a] + margin:
                    x[a] = 2.0 * (self.lower[a] + margin) - x[a]
                    v[a] = ti.abs(v[a])
            if ti.static(self.modes[2 * a + 1] == "reflect"):
                if x[a] > self.upper[a] - margin:
                    x[a] = 2.0 * (self.upper[a] - margin) - x[a]
                    v[a] = -ti.abs(v[a])
        return x, v
