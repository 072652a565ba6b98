"""3D frames painted in Taichi kernels: spheres and triangles, depth-tested per pixel.

The 3D counterpart of ``painter``: Taichi paints the whole image and GGUI shows it as
one textured quad (``canvas.set_image``), so lavapipe's rasteriser never draws the
particles: GGUI's own spheres cost about 4 us each on the software driver (the
100k dam break's picture took 420 ms at 1280 x 720 that way, and 67 ms so; the
numbers and the command are in bench/README.md).

Per frame, on a pinhole camera (position, look-at, up, vertical field of view, as
GGUI's ``Camera`` takes them):
1. ``clear``: every pixel's depth key to the farthest and its owner to none (on the
   one-pass path only before the first frame: ``shade`` clears each key it reads);
2. ``spheres`` and ``triangles``: each primitive's pixels with the distance from the
   camera to its surface there. A sphere is an impostor, its projected disc at the
   depth of a sphere of its radius behind each pixel; a triangle is hit by each
   pixel's ray in its screen box (Moller & Trumbore 1997). Each pixel keeps the
   nearest hit, and of equal ones the largest id, with atomics, so that the picture
   does not depend on the thread count. On the CPU and CUDA one pass does it, an
   atomic min of the distance's float bits (monotonic for positive floats) packed
   above the id in 64 bits. Vulkan's 64-bit atomics are optional, so elsewhere two
   passes do: the first keeps the nearest distance's bits in 32, the second gives
   the pixel to the largest id within ``SLACK`` ulps of it, since the two passes
   may round one hit differently;
3. ``shade``: each pixel's owner lit as GGUI's scene lights it, ambient 0.35 and a
   white point light 1 m above the camera (Lambert), on the background.
Fluid spheres are coloured by speed through the colormap, the body's are orange.
"""

import math

import numpy as np
import taichi as ti

from ..physics.model import Simulation
from ..setup.kinds import FLUID
from .painter import BACKGROUND, SNAKE_COLOUR, colormap_at, colormap_table, colour_range

BODY_COLOUR = tuple(SNAKE_COLOUR.tolist())  # the 2D frames' snake colour, as a constant
AMBIENT = 0.35
NEAR = 1e-3  # m: hits nearer than this to the pinhole are not drawn
FAR_KEY = 0x7F7FFFFF  # the bits of the largest f32: no hit yet
TOP_ID = 0x7FFFFFFF  # ids are packed as TOP_ID - id, so that the min takes the largest
SLACK = 4  # ulps between the two passes' roundings of one hit
EDGE = 1e-4  # barycentric overlap, so that no pixel falls between two triangles


def camera_basis(position, lookat, up, fov: float, height: int) -> tuple[np.ndarray, float]:
    """Rows (position, forward, right, up), unit axes, and the focal length in pixels
    for a vertical field of view ``fov`` (degrees) over ``height`` pixels."""
    pos, look = np.asarray(position, float), np.asarray(lookat, float)
    forward = (look - pos) / np.linalg.norm(look - pos)
    right = np.cross(forward, np.asarray(up, float))
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    focal = 0.5 * height / math.tan(math.radians(fov) / 2)
    return np.stack([pos, forward, right, true_up]), focal


@ti.data_oriented
class Raster3D:
    """Kernels and fields for one window's 3D frames of ``sim``.

    Sphere ids: the particles by pid, then the body's metaballs (drawn as spheres
    where there is no surface mesh); triangle ids follow them.
    """

    def __init__(
        self, sim: Simulation, width: int, height: int, radius: float, packed: bool | None = None
    ) -> None:
        """``radius``: the fluid spheres', m; ``packed``: the one-pass 64-bit path
        (by default on the CPU and CUDA)."""
        if packed is None:
            packed = ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64, ti.cuda)
        self.packed = packed
        cfg = sim.scene.render
        self.W, self.H, self.n = width, height, sim.n_particles
        n = max(self.n, 1)
        self.x = ti.Vector.field(3, ti.f32, n)  # positions by pid, m
        self.v = ti.Vector.field(3, ti.f32, n)  # velocities by pid, m/s
        # the fluid's pids, the only particles drawn (a particle's kind never changes):
        # the sphere pass loops over these alone, so that its blocks of the range (one
        # a thread) hold fluid, not walls
        fluid = np.flatnonzero(sim.kinds() == FLUID).astype(np.int32)
        self.n_fluid = len(fluid)
        self.fluid_ids = ti.field(ti.i32, max(self.n_fluid, 1))
        if self.n_fluid:
            self.fluid_ids.from_numpy(fluid)
        self.n_balls = max(len(sim.metaballs()["R"]), 1)
        # each drawn sphere's disc (x, y, radius; px) and colour, for the shade kernel
        self.disc = ti.Vector.field(3, ti.f32, n + self.n_balls)
        self.colour = ti.Vector.field(3, ti.f32, n + self.n_balls)
        self.ball_x = ti.Vector.field(3, ti.f32, self.n_balls)  # metaball centres, m
        self.ball_r = ti.field(ti.f32, self.n_balls)  # their radii, m
        lut = colormap_table(cfg.colormap)
        self.lut = ti.Vector.field(3, ti.f32, len(lut))
        self.lut.from_numpy(lut)
        self.n_lut = len(lut)
        self.lo, self.hi = colour_range(sim)
        self.radius = radius
        # the camera's position, forward, right and up; the point light (m); the focal
        # length (px) and the fluid's slab, z in [lo, hi] (m): one upload a frame
        self.cam = ti.Vector.field(3, ti.f32, 6)
        self.view = np.zeros((6, 3), np.float32)
        # the two-pass path's f32 bits of the nearest hit at each pixel
        self.depth = ti.field(ti.i32, ()) if packed else ti.field(ti.i32, (width, height))
        self.top = ti.field(ti.i32, (width, height))  # the primitive there, -1 for none
        # the packed path's nearest (distance bits, TOP_ID - id) at each pixel
        # (a stand-in elsewhere: a backend may lack 64-bit integers)
        self.packed_key = ti.field(ti.i64, (width, height)) if packed else ti.field(ti.i32, ())
        # RGBA8, y up: the format of GGUI's canvas, so set_image copies without converting
        self.image = ti.Vector.field(4, ti.u8, (width, height))
        self.no_verts = ti.Vector.field(3, ti.f32, 3)  # the shade kernel's mesh without one
        self.no_index = ti.field(ti.i32, 3)
        self.dirty = True  # the depth keys need a clear before the next paint

    def set_camera(self, position, lookat, up, fov: float) -> None:
        """Aim the pinhole camera (for the next ``load``); the light sits 1 m above it,
        as in GGUI's scene."""
        rows, focal = camera_basis(position, lookat, up, fov, self.H)
        self.view[:4] = rows
        self.view[4] = rows[0] + np.array([0.0, 1.0, 0.0])
        self.view[5, 0] = focal

    def load(self, sim: Simulation, centres: np.ndarray, radii: np.ndarray, slab) -> None:
        """The state to draw: the particles by pid through ``sim``'s public API, the
        metaballs at ``centres`` (shifted into view), the fluid within ``slab`` = (z_lo,
        z_hi), and the camera as ``set_camera`` aimed it."""
        sim.copy_by_pid("x", self.x, fluid_only=True)  # the walls are not drawn
        sim.copy_by_pid("v", self.v, fluid_only=True)
        if len(radii):
            self.ball_x.from_numpy(np.asarray(centres, np.float32))
            self.ball_r.from_numpy(np.asarray(radii, np.float32))
        self.view[5, 1:] = [max(slab[0], -1e30), min(slab[1], 1e30)]
        self.cam.from_numpy(self.view)

    @ti.func
    def _ray(self, px, py):
        """The unit direction of pixel (px, py)'s ray (y up)."""
        f = self.cam[5][0]
        d = (
            self.cam[1]
            + self.cam[2] * ((px + 0.5 - 0.5 * self.W) / f)
            + self.cam[3] * ((py + 0.5 - 0.5 * self.H) / f)
        )
        return d.normalized()

    @ti.func
    def _project(self, p):
        """Pixel coordinates (x, y, y up) and the depth along the view axis of p."""
        q = p - self.cam[0]
        z = q.dot(self.cam[1])
        f = self.cam[5][0] / ti.max(z, NEAR)
        s = ti.Vector([q.dot(self.cam[2]), q.dot(self.cam[3])]) * f
        return s + ti.Vector([0.5 * self.W, 0.5 * self.H]), z

    @ti.func
    def _sphere(self, i):
        """Centre, radius and whether sphere i (a fluid pid, or n + a metaball) is drawn."""
        c = ti.Vector([0.0, 0.0, 0.0])
        r, shown = 0.0, 1
        if i < self.n:
            c, r = self.x[i], self.radius
            lo, hi = self.cam[5][1], self.cam[5][2]
            if c[2] < lo or c[2] > hi:  # i is a fluid particle (fluid_ids)
                shown = 0
        else:
            c, r = self.ball_x[i - self.n], self.ball_r[i - self.n]
        return c, r, shown

    @ti.func
    def _disc(self, c, r):
        """Sphere (c, r) on the screen, drawn as an impostor: its centre's pixel
        coordinates s, its radius there in pixels (at least half a pixel's diagonal, so
        that it covers the pixel it is in), its centre's distance from the camera and
        its depth along the view axis."""
        s, z = self._project(c)
        rp = self.cam[5][0] * r / ti.sqrt(ti.max(z * z - r * r, NEAR * NEAR))
        return s, ti.max(rp, 0.7072), (c - self.cam[0]).norm(), z

    @ti.func
    def _on_disc(self, px, py, s, rp):
        """Pixel (px, py)'s offset from the disc's centre over its radius, (x, y up)."""
        return (ti.Vector([px + 0.5, py + 0.5]) - s) / rp

    @ti.func
    def _hit_triangle(self, d, a, b, c):
        """(t, u, v): the distance along the unit ray d to triangle abc and the hit's
        barycentric coordinates (Moller & Trumbore 1997); t = -1 on a miss."""
        e1, e2 = b - a, c - a
        p = d.cross(e2)
        det = e1.dot(p)
        t, u, v = -1.0, 0.0, 0.0
        if det != 0.0:
            inv = 1.0 / det
            s = self.cam[0] - a
            u = s.dot(p) * inv
            q = s.cross(e1)
            v = d.dot(q) * inv
            if u >= -EDGE and v >= -EDGE and u + v <= 1.0 + EDGE:
                t = e2.dot(q) * inv
        return t, u, v

    @ti.func
    def _keep(self, px, py, t, i, second: ti.template()):
        """One hit t of primitive i at pixel (px, py): the nearest distance in the
        first pass, the owner in the second."""
        # a plain read first (_may_keep): most hits lie behind the pixel's nearest so
        # far, and skipping their atomics leaves the minimum as it would be
        if t > NEAR and self._may_keep(px, py, t, i, second):
            key = ti.bit_cast(ti.cast(t, ti.f32), ti.i32)
            if ti.static(self.packed):
                ti.atomic_min(self.packed_key[px, py], self._packed(key, i))
            elif ti.static(not second):
                ti.atomic_min(self.depth[px, py], key)
            else:
                ti.atomic_max(self.top[px, py], i)

    @ti.func
    def _packed(self, key, i):
        """The one-pass path's 64-bit key: distance bits above TOP_ID - id."""
        return (ti.cast(key, ti.i64) << 32) | ti.cast(TOP_ID - i, ti.i64)

    @ti.func
    def _may_keep(self, px, py, lo, i, second: ti.template()):
        """Whether a hit of primitive i at pixel (px, py) at distance lo or beyond could
        be kept there: :meth:`_keep`'s test for a hit at lo. A sphere's hits are at
        dist - r sqrt(1 - e) >= lo when lo is at most dist - r, so where this says no
        for lo, ``_keep`` would keep none of them."""
        key = ti.bit_cast(ti.cast(lo, ti.f32), ti.i32)
        may = True
        if ti.static(self.packed):
            may = self._packed(key, i) < self.packed_key[px, py]
        elif ti.static(not second):
            may = key < self.depth[px, py]
        else:
            may = key <= self.depth[px, py] + SLACK
        return may

    @ti.func
    def _box(self, lo, hi):
        """The pixel range [x0, x1] x [y0, y1] of a screen box, clipped to the image."""
        x0 = ti.max(ti.cast(ti.floor(lo[0]), ti.i32), 0)
        y0 = ti.max(ti.cast(ti.floor(lo[1]), ti.i32), 0)
        x1 = ti.min(ti.cast(ti.floor(hi[0]), ti.i32), self.W - 1)
        y1 = ti.min(ti.cast(ti.floor(hi[1]), ti.i32), self.H - 1)
        return x0, x1, y0, y1

    @ti.kernel
    def clear(self):
        for px, py in self.top:
            if ti.static(self.packed):
                self.packed_key[px, py] = ti.cast(FAR_KEY, ti.i64) << 32
            else:
                self.depth[px, py] = FAR_KEY
            self.top[px, py] = -1

    @ti.func
    def _owner(self, px, py):
        """Pixel (px, py)'s owner, -1 for none, into ``top``; the packed path reads it
        from its key and clears the key for the next frame, so that ``shade``'s pass
        over the image does what a clear and an unpack pass did besides."""
        if ti.static(self.packed):
            key = self.packed_key[px, py]
            i = -1
            if key >> 32 < FAR_KEY:
                i = TOP_ID - ti.cast(key & TOP_ID, ti.i32)
            self.top[px, py] = i
            self.packed_key[px, py] = ti.cast(FAR_KEY, ti.i64) << 32
        return self.top[px, py]

    @ti.kernel
    def spheres(self, n_balls: ti.i32, back: ti.i32, second: ti.template()):
        """Each drawn sphere's disc on the screen, at the depth of the sphere's surface
        behind each pixel: the fluid particles, then the first ``n_balls`` metaballs;
        with ``back``, in the reverse order."""
        count = self.n_fluid + n_balls
        for k in range(count):
            q = ti.select(back, count - 1 - k, k)
            i = self.n + q - self.n_fluid  # a metaball
            if q < self.n_fluid:
                i = self.fluid_ids[q]
            c, r, shown = self._sphere(i)
            s, rp, dist, z = self._disc(c, r)
            if shown and z > r + NEAR:
                if ti.static(not second):  # the shade's disc and colour: the first pass's
                    self.disc[i] = ti.Vector([s[0], s[1], rp])
                    colour = ti.Vector(BODY_COLOUR)
                    if i < self.n:
                        colour = self._fluid_colour(i)
                    self.colour[i] = colour
                x0, x1, _, _ = self._box(s - rp, s + rp)
                inv = 1.0 / (rp * rp)
                # below the nearest of its hits (at the disc's centre), with 10 ppm to
                # spare for a square root the fast math may round up
                lo = dist - r * 1.00001
                for px in range(x0, x1 + 1):
                    # the column's run of pixel centres inside the disc: the pixels a
                    # box would test and miss are half of them at a few pixels across
                    ex = px + 0.5 - s[0]
                    half = ti.sqrt(ti.max(rp * rp - ex * ex, 0.0))
                    y0 = ti.max(ti.cast(ti.ceil(s[1] - half - 0.5), ti.i32), 0)
                    y1 = ti.min(ti.cast(ti.floor(s[1] + half - 0.5), ti.i32), self.H - 1)
                    for py in range(y0, y1 + 1):
                        # most pixels of a hidden sphere fail on its nearest hit: one
                        # read, no square root (the 100k dam break's pass 20 -> 15 ms)
                        if self._may_keep(px, py, lo, i, second):
                            ey = py + 0.5 - s[1]
                            e = ti.min((ex * ex + ey * ey) * inv, 1.0)
                            self._keep(px, py, dist - r * ti.sqrt(1.0 - e), i, second)

    @ti.kernel
    def triangles(
        self, verts: ti.template(), index: ti.template(), n_tris: ti.i32, second: ti.template()
    ):
        """Cast every pixel in each triangle's screen box (triangles with a corner
        behind the camera are left out)."""
        base = self.n + self.n_balls
        for k in range(n_tris):
            a, b, c = verts[index[3 * k]], verts[index[3 * k + 1]], verts[index[3 * k + 2]]
            sa, za = self._project(a)
            sb, zb = self._project(b)
            sc, zc = self._project(c)
            if ti.min(za, zb, zc) > NEAR:
                lo, hi = ti.min(sa, sb, sc) - 1.0, ti.max(sa, sb, sc) + 1.0
                x0, x1, y0, y1 = self._box(lo, hi)
                for px, py in ti.ndrange((x0, x1 + 1), (y0, y1 + 1)):
                    t, _, _ = self._hit_triangle(self._ray(px, py), a, b, c)
                    self._keep(px, py, t, base + k, second)

    @ti.func
    def _lit(self, colour, p, n):
        """``colour`` at surface point p with unit normal n: ambient plus the point
        light's Lambert term, as GGUI's scene lights it."""
        diffuse = ti.max(n.dot((self.cam[4] - p).normalized()), 0.0)
        return ti.min(colour * (AMBIENT + diffuse), 1.0)

    @ti.func
    def _fluid_colour(self, i):
        """The colormap at particle i's speed."""
        return colormap_at(self.lut, self.n_lut, self.lo, self.hi, self.v[i].norm())

    @ti.kernel
    def shade(self, verts: ti.template(), normals: ti.template(), index: ti.template()):
        """``image``: each pixel's owner, lit, or the background; ``top``: the owners."""
        base = self.n + self.n_balls
        for px, py in self.image:
            i = self._owner(px, py)
            rgb = ti.Vector(BACKGROUND)
            if i >= 0:
                if i < base:
                    c, r, _shown = self._sphere(i)
                    disc = self.disc[i]
                    e = self._on_disc(px, py, ti.Vector([disc[0], disc[1]]), disc[2])
                    toward = ti.sqrt(ti.max(1.0 - e.norm_sqr(), 0.0))  # the camera's way
                    n = e[0] * self.cam[2] + e[1] * self.cam[3] - toward * self.cam[1]
                    rgb = self._lit(self.colour[i], c + r * n, n)
                else:
                    k = i - base
                    d = self._ray(px, py)
                    ia, ib, ic = index[3 * k], index[3 * k + 1], index[3 * k + 2]
                    t, u, v = self._hit_triangle(d, verts[ia], verts[ib], verts[ic])
                    n = (1.0 - u - v) * normals[ia] + u * normals[ib] + v * normals[ic]
                    n = n.normalized()
                    n = n if n.dot(d) <= 0.0 else -n  # the side the ray sees
                    rgb = self._lit(ti.Vector(BODY_COLOUR), self.cam[0] + t * d, n)
            level = rgb * 255.0 + 0.5
            self.image[px, py] = ti.Vector([level[0], level[1], level[2], 255.0]).cast(ti.u8)

    def paint(self, mesh=None, n_balls: int = 0) -> None:
        """Paint ``image``: the particles, the first ``n_balls`` metaballs as spheres,
        and ``mesh`` (a ``BodyMesh`` with triangles, or None)."""
        if self.dirty:
            self.clear()
        self.dirty = True  # until shade has cleared the packed keys again
        tris = mesh.n_indices // 3 if mesh is not None else 0
        # the particles' ids follow the setup's lattices, z fastest: each column drawn
        # from the camera's side first, most hits fail the plain read before their
        # atomic (the 100k dam break seen from +z: 114k atomics, not 2.38M)
        back = int(self.view[1][2] < 0.0)  # the camera looks towards -z
        for second in (False,) if self.packed else (False, True):
            self.spheres(n_balls, back, second)
            if tris:
                self.triangles(mesh.vertices, mesh.indices, tris, second)
        if tris:
            self.shade(mesh.vertices, mesh.normals, mesh.indices)
        else:
            self.shade(self.no_verts, self.no_verts, self.no_index)
        self.dirty = not self.packed  # the two-pass path's shade leaves its keys
