"""The initial particle layout, built with numpy before any Taichi field exists.

Fluid on a square lattice (cell-centred, spacing dx), wall particles in layers outside
each ``particles`` face, metaball boundary particles in rings inside each disc and, for
chains with ``skin``, in lines that fill the crevices between neighbouring discs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import body_radii
from .derived import Derived
from .kernels import SUPPORT, shape_numpy, sigma
from .particles import BODY, FLUID, WALL
from .schema import WALL_NAMES, Body, Scene

BOUNDARY_SPACING = 0.5  # metaball boundary particles at dx/2: no gaps for fluid to enter
FLUID_GAP = 0.45  # fluid starts ~dx/2 outside a metaball's rim, as beside a wall
BYTES_PER_PARTICLE = 160  # Taichi fields per particle (see particles.py), with scratch


@dataclass
class Chain:
    """Rest geometry of one metaball chain."""

    centres: np.ndarray  # (K, dim) metaball centres, m
    radii: np.ndarray  # (K,) radii, m
    mass: float  # mass of each metaball, kg
    tangent: np.ndarray  # (dim,) unit head direction
    body: Body

    @property
    def length(self) -> float:
        """Body length L, head rim to tail rim at rest, m."""
        ends = np.linalg.norm(self.centres[0] - self.centres[-1])
        return float(ends + self.radii[0] + self.radii[-1])


@dataclass
class Layout:
    """Initial particle arrays, in pid order."""

    x: np.ndarray  # (N, dim) positions, m
    v: np.ndarray  # (N, dim) velocities, m/s
    rho: np.ndarray  # (N,) densities, kg/m^dim
    kind: np.ndarray  # (N,) FLUID, WALL or BODY
    mass: np.ndarray  # (N,) masses, kg
    owner: np.ndarray  # (N,) metaball index of a disc's BODY particles, else -1
    offset: np.ndarray  # (N, dim) body-frame offsets (disc), m; (sigma, q) (skin)
    link: np.ndarray  # (N,) skin particles: first metaball k of the link (k, k+1), else -1
    chains: list[Chain]
    grid_lower: tuple[float, ...]  # region the neighbour grid covers, m
    grid_upper: tuple[float, ...]

    @property
    def n(self) -> int:
        return len(self.kind)

    def count(self, kind: int) -> int:
        """Number of particles of ``kind``."""
        return int(np.count_nonzero(self.kind == kind))


def _axes(lower, upper, dx: float) -> list[np.ndarray]:
    """Cell-centre coordinates of the lattice over [lower, upper], per axis."""
    axes = []
    for lo, hi in zip(lower, upper, strict=True):
        n = max(int(round((hi - lo) / dx)), 0)
        axes.append(lo + (np.arange(n) + 0.5) * dx)
    return axes


def _mesh(axes: list[np.ndarray]) -> np.ndarray:
    """Every point of the lattice over ``axes``, the last axis fastest."""
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def lattice(lower, upper, dx: float) -> np.ndarray:
    """Cell-centred square lattice filling the box [lower, upper]."""
    return _mesh(_axes(lower, upper, dx))


def shell_lattice(lower, upper, inner_lower, inner_upper, dx: float) -> np.ndarray:
    """The points of ``lattice(lower, upper, dx)`` outside the open box (inner_lower,
    inner_upper), in the same order, built from the shell alone: the dam break's
    tank holds 7.5 times as many lattice points as its water column."""
    axes = _axes(lower, upper, dx)
    inside = [(c > lo) & (c < hi) for c, lo, hi in zip(axes, inner_lower, inner_upper, strict=True)]
    return _shell(axes, inside)


def _shell(axes: list[np.ndarray], inside: list[np.ndarray]) -> np.ndarray:
    """Lattice points over ``axes`` with some coordinate outside (``inside`` False),
    axis 0 slowest: each run of axis-0 rows takes the whole lattice of the other
    axes where its rows are outside, and their shell where inside."""
    first = axes[0]
    if len(first) == 0:
        return np.zeros((0, len(axes)))
    if len(axes) == 1:
        return first[~inside[0]][:, None]
    full, shell = _mesh(axes[1:]), _shell(axes[1:], inside[1:])
    edges = np.flatnonzero(np.diff(inside[0].astype(np.int8))) + 1
    blocks = []
    for r0, r1 in zip(np.r_[0, edges], np.r_[edges, len(first)], strict=True):
        sub = shell if inside[0][r0] else full
        col = np.repeat(first[r0:r1], len(sub))[:, None]
        blocks.append(np.concatenate([col, np.tile(sub, (r1 - r0, 1))], axis=1))
    return np.concatenate(blocks)


def wall_extent(scene: Scene) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Domain bounds extended by the wall layers of every ``particles`` face."""
    depth = scene.domain.walls.layers * scene.fluid.spacing
    lo, hi = list(scene.domain.lower), list(scene.domain.upper)
    for ax in range(scene.dim):
        if getattr(scene.domain.walls, WALL_NAMES[2 * ax]) == "particles":
            lo[ax] -= depth
        if getattr(scene.domain.walls, WALL_NAMES[2 * ax + 1]) == "particles":
            hi[ax] += depth
    return tuple(lo), tuple(hi)


def estimate_counts(scene: Scene) -> dict[str, int]:
    """Particle counts from the geometry alone, without building arrays."""
    dx, dim = scene.fluid.spacing, scene.dim
    dom = scene.domain
    if not scene.fluid.enabled:
        n_fluid = 0.0
    elif scene.fluid.fill_domain:
        n_fluid = math.prod((dom.upper[a] - dom.lower[a]) / dx for a in range(dim))
    else:
        n_fluid = sum(
            math.prod((b.upper[a] - b.lower[a]) / dx for a in range(dim))
            for b in scene.fluid.blocks
        )
    lo, hi = wall_extent(scene)
    total = math.prod((hi[a] - lo[a]) / dx for a in range(dim))
    inner = math.prod((dom.upper[a] - dom.lower[a]) / dx for a in range(dim))
    n_wall = total - inner
    n_body = 0.0
    bdx, support = BOUNDARY_SPACING * dx, SUPPORT * scene.sph.h_factor * dx
    for body in scene.bodies:
        radii = body_radii(body)
        n_body += sum(math.pi * (r / bdx) ** 2 for r in radii)
        if body.skin:
            n_body += sum(
                len(skin_offsets(radii[k], radii[k + 1], body.spacing, bdx, support))
                for k in range(body.count - 1)
            )
    return {"fluid": int(n_fluid), "wall": int(n_wall), "body": int(n_body)}


def gait_envelope(body: Body) -> np.ndarray:
    """A_i / A per metaball, head first: r + (1 - r) i / (n - 1), r = gait.head_amplitude.

    r = 1 is the paper's uniform amplitude; r < 1 grows the wave towards the tail, as
    in anguilliform swimmers (small head motion, largest at the tail).
    """
    r = body.gait.head_amplitude
    return r + (1.0 - r) * np.arange(body.count) / max(body.count - 1, 1)


def gait_amplitudes(body: Body) -> np.ndarray:
    """A_i per metaball, head first, m."""
    return body.gait.amplitude * gait_envelope(body)


def chain_centres(body: Body) -> np.ndarray:
    """Initial metaball centres, head first.

    On the rest line behind the head; with ``gait.start = "velocity"`` each metaball
    starts on the wave, displaced by A_i sin(theta_i) along the normal, so that it
    oscillates about the rest line. Links keep their rest length L0 either way.
    """
    t = np.asarray(body.direction, dtype=np.float64)
    t = t / np.linalg.norm(t)
    n = np.array([-t[1], t[0]])
    g = body.gait
    lateral = np.zeros(body.count)
    if g.start == "velocity":
        lateral = gait_amplitudes(body) * np.sin(-np.arange(body.count) * g.phase_lag)
    along = np.zeros(body.count)
    for i in range(1, body.count):
        dy = lateral[i] - lateral[i - 1]
        along[i] = along[i - 1] - math.sqrt(max(body.spacing**2 - dy * dy, 0.0))
    return np.asarray(body.head)[None, :] + along[:, None] * t + lateral[:, None] * n


def _chain(body: Body, particle_mass: float) -> Chain:
    t = np.asarray(body.direction, dtype=np.float64)
    mass = body.mass if body.mass > 0 else body.mass_ratio * particle_mass
    return Chain(
        chain_centres(body), np.asarray(body_radii(body)), mass, t / np.linalg.norm(t), body
    )


def body_length(body: Body) -> float:
    """Body length L of the chain that ``body`` starts as (``Chain.length``), m."""
    return _chain(body, 0.0).length


def ring_offsets(radius: float, dx: float, depth: float) -> np.ndarray:
    """Boundary-particle offsets filling a disc of ``radius`` to ``depth`` below its surface.

    Rings at radius - (k + 1/2) dx with about 2 pi r / dx particles each; a disc too
    small for a ring gets one particle at its centre.
    """
    pts = [np.zeros((0, 2))]
    k = 0
    while k * dx < depth:
        r = radius - (k + 0.5) * dx
        if r < 0.25 * dx:
            pts.append(np.zeros((1, 2)))
            break
        n = max(3, int(round(2 * math.pi * r / dx)))
        ang = (np.arange(n) + 0.5 * (k % 2)) * 2 * math.pi / n
        pts.append(np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1))
        k += 1
    return np.concatenate(pts)


def skin_offsets(ra: float, rb: float, length: float, dx: float, depth: float) -> np.ndarray:
    """Skin samples of the link from disc a (at 0) to disc b (at ``length`` along the axis).

    They fill the crevices of the two discs' hull, whose half-width runs linearly from
    ra to rb, outside both discs, in lines parallel to the hull surface at depths
    (k + 1/2) dx down to ``depth``, dx apart along the link. Returned as (sigma, q):
    sigma = s / length along the link, q across it (m).
    """
    n_s = max(int(round(length / dx)), 1)
    pts = [np.zeros((0, 2))]
    k = 0
    while k * dx < depth:
        s = (np.arange(n_s) + 0.5 * (1 + k % 2)) * length / n_s
        w = ra + (rb - ra) * s / length - (k + 0.5) * dx
        for q in (w, -w):
            keep = (w > 0) & (np.hypot(s, q) >= ra) & (np.hypot(s - length, q) >= rb)
            pts.append(np.stack([s[keep] / length, q[keep]], axis=1))
        k += 1
    return np.concatenate(pts)


def akinci_volumes(points: np.ndarray, kernel: str, h: float, block: int = 1 << 21) -> np.ndarray:
    """Boundary-particle volumes V_b = 1 / sum_b' W(x_b - x_b') (Akinci et al. 2012, eq. 4).

    Pairs come from cells one support (2h) wide, sorted by column, then by row: the
    three cells of a column that can hold a point's partners are one range of the
    sorted points. W is symmetric, so each pair is evaluated once and added to both
    points: a point meets the points after it in its own cell and the cell above,
    and the three cells of the next column. ``block`` bounds the pairs held at once.
    The HD snake at 1M fluid particles (27,372 points): 224 ms, against 847 ms for a
    band along x around chunks of 64 points.
    """
    if len(points) == 0:
        return np.zeros(0)
    cell = np.floor((points - points.min(axis=0)) / (2.0 * h)).astype(np.int64)
    rows = int(cell[:, 1].max()) + 3  # a spare row at both ends: no range crosses a column
    key = cell[:, 0] * rows + cell[:, 1] + 1
    order = np.argsort(key, kind="stable")
    p, k = points[order], key[order]
    n = len(p)
    total = np.full(n, shape_numpy(kernel, np.zeros(1))[0])  # each point's own W(0)
    for lo, hi in (
        (np.arange(1, n + 1), np.searchsorted(k, k + 1, "right")),
        (np.searchsorted(k, k + rows - 1, "left"), np.searchsorted(k, k + rows + 1, "right")),
    ):
        cnt = hi - lo
        ends = np.cumsum(cnt)
        b0 = 0
        while b0 < n:
            done = int(ends[b0 - 1]) if b0 else 0
            b1 = max(int(np.searchsorted(ends, done + block, "right")), b0 + 1)
            c = cnt[b0:b1]
            i = np.repeat(np.arange(b0, b1), c)
            j = np.arange(len(i)) + np.repeat(lo[b0:b1] - (ends[b0:b1] - c - done), c)
            d = p[i] - p[j]
            w = shape_numpy(kernel, np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) / h)
            total += np.bincount(i, w, n) + np.bincount(j, w, n)
            b0 = b1
    vol = np.empty(n)
    vol[order] = 1.0 / (sigma(kernel, 2) / h**2 * total)
    return vol


def _link_frame(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    d = b - a
    length = float(np.linalg.norm(d))
    e = d / length
    return e, np.array([-e[1], e[0]]), length


def in_skin_hull(x: np.ndarray, chain: Chain, margin: float) -> np.ndarray:
    """Whether each point lies within ``margin`` of the hull between neighbouring discs."""
    inside = np.zeros(len(x), dtype=bool)
    for j in range(len(chain.radii) - 1):
        a, b = chain.centres[j], chain.centres[j + 1]
        e, n, length = _link_frame(a, b)
        s, q = (x - a) @ e, (x - a) @ n
        ra, rb = chain.radii[j], chain.radii[j + 1]
        w = ra + (rb - ra) * np.clip(s / length, 0.0, 1.0)
        inside |= (s >= 0) & (s <= length) & (np.abs(q) < w + margin)
    return inside


def _chain_particles(
    ch: Chain, ball: int, rings: dict, scene: Scene, der: Derived
) -> list[tuple[np.ndarray, ...]]:
    """Boundary particles of one chain: (x, mass, owner, offset, link) per disc and link.

    Without a skin each disc's volumes are its own samples' (cached per radius, since
    the discs move independently). With a skin the discs and crevices form one surface,
    and the volumes are computed over all of the chain's samples at rest.
    """
    bdx = BOUNDARY_SPACING * der.dx
    out = []
    for k, (c, r) in enumerate(zip(ch.centres, ch.radii, strict=True)):
        if float(r) not in rings:
            ring = ring_offsets(float(r), bdx, der.support)
            rings[float(r)] = ring, akinci_volumes(ring, scene.sph.kernel, der.h)
        off, vol = rings[float(r)]
        owner = np.full(len(off), ball + k, dtype=np.int32)
        out.append((c + off, der.rho0 * vol, owner, off, np.full(len(off), -1, dtype=np.int32)))
    if ch.body.skin:
        for k in range(len(ch.radii) - 1):
            a, b = ch.centres[k], ch.centres[k + 1]
            _, n, length = _link_frame(a, b)
            sq = skin_offsets(ch.radii[k], ch.radii[k + 1], length, bdx, der.support)
            x = a + sq[:, :1] * (b - a) + sq[:, 1:] * n
            link = np.full(len(sq), ball + k, dtype=np.int32)
            out.append((x, np.zeros(len(sq)), np.full(len(sq), -1, dtype=np.int32), sq, link))
        allx = np.concatenate([o[0] for o in out])
        vol = akinci_volumes(allx, scene.sph.kernel, der.h)
        i0 = 0
        for j, (x, _, owner, off, link) in enumerate(out):
            out[j] = (x, der.rho0 * vol[i0 : i0 + len(x)], owner, off, link)
            i0 += len(x)
    return out


def build_layout(scene: Scene, der: Derived) -> Layout:
    """All particles of the scene's initial state."""
    dim, dx = scene.dim, der.dx
    chains = [_chain(b, der.mass) for b in scene.bodies]
    blocks: list[np.ndarray] = []
    kinds: list[int] = []
    if scene.fluid.enabled:
        if scene.fluid.fill_domain:
            fluid = lattice(scene.domain.lower, scene.domain.upper, dx)
        else:
            fluid = np.concatenate([lattice(b.lower, b.upper, dx) for b in scene.fluid.blocks])
        keep = np.ones(len(fluid), dtype=bool)
        gap = FLUID_GAP * dx
        for ch in chains:
            # only lattice points within the chain's bounding box (widened by a radius
            # and the gap) can fall in a disc or a link's hull: test those alone
            pad = float(np.max(ch.radii)) + gap
            lo, hi = ch.centres.min(axis=0) - pad, ch.centres.max(axis=0) + pad
            near = np.flatnonzero(np.all((fluid >= lo) & (fluid <= hi), axis=1))
            pts = fluid[near]
            clear = np.ones(len(near), dtype=bool)
            for c, r in zip(ch.centres, ch.radii, strict=True):
                clear &= np.linalg.norm(pts - c, axis=1) >= r + gap
            if ch.body.skin:
                clear &= ~in_skin_hull(pts, ch, gap)
            keep[near[~clear]] = False
        blocks.append(fluid[keep])
        kinds.append(FLUID)
    glo, ghi = wall_extent(scene)
    blocks.append(shell_lattice(glo, ghi, scene.domain.lower, scene.domain.upper, dx))
    kinds.append(WALL)
    n_fw = sum(len(b) for b in blocks)
    kind = np.concatenate(
        [np.full(len(b), k, dtype=np.int32) for b, k in zip(blocks, kinds, strict=True)]
    )
    x = np.concatenate(blocks) if blocks else np.zeros((0, dim))
    mass = np.full(n_fw, der.mass)
    owner = np.full(n_fw, -1, dtype=np.int32)
    offset = np.zeros((n_fw, dim))
    link = np.full(n_fw, -1, dtype=np.int32)
    ball = 0
    body = [(x, mass, owner, offset, link)]
    rings: dict[float, tuple[np.ndarray, np.ndarray]] = {}  # per radius: offsets, volumes
    for ch in chains:
        if ch.body.coupling == "boundary" and scene.fluid.enabled:
            body += _chain_particles(ch, ball, rings, scene, der)
        ball += len(ch.radii)
    x, mass, owner, offset, link = (np.concatenate(cols) for cols in zip(*body, strict=True))
    kind = np.concatenate([kind, np.full(len(x) - n_fw, BODY, dtype=np.int32)])
    n = len(kind)
    rho = np.full(n, der.rho0)
    if scene.fluid.enabled and any(scene.sph.gravity):
        rho[kind == FLUID] = hydrostatic_density(scene, der, x[kind == FLUID])
    return Layout(
        x=x.astype(np.float64),
        v=np.zeros((n, dim)),
        rho=rho,
        kind=kind,
        mass=mass,
        owner=owner,
        offset=offset,
        link=link,
        chains=chains,
        grid_lower=glo,
        grid_upper=ghi,
    )


def hydrostatic_density(scene: Scene, der: Derived, x: np.ndarray) -> np.ndarray:
    """Tait density of the hydrostatic pressure rho0 |g| (top - y) of each fluid block.

    Under gravity the fluid starts in equilibrium (continuity density) instead of
    collapsing from a uniform density; ``top`` is the block's (or domain's) upper face.
    """
    g = np.asarray(scene.sph.gravity, dtype=np.float64)
    gmag = float(np.linalg.norm(g))
    up = -g / gmag
    if scene.fluid.fill_domain:
        boxes = [(scene.domain.lower, scene.domain.upper)]
    else:
        boxes = [(b.lower, b.upper) for b in scene.fluid.blocks]
    depth = np.zeros(len(x))
    for lo, hi in boxes:
        inside = np.all((x >= np.asarray(lo)) & (x <= np.asarray(hi)), axis=1)
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(len(lo), -1).T
        top = float((corners @ up).max())
        depth[inside] = top - x[inside] @ up
    p = der.rho0 * gmag * np.clip(depth, 0.0, None)
    return der.rho0 * (p / der.p0 + 1.0) ** (1.0 / der.gamma)


def memory_estimate(scene: Scene) -> int:
    """Bytes the particle fields will take, from :func:`estimate_counts`."""
    n = sum(estimate_counts(scene).values())
    return int(n * BYTES_PER_PARTICLE)
