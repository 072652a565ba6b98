"""Cell-centred lattices: the fluid's initial positions and the wall layers' shell."""

from __future__ import annotations

import numpy as np

from ..config.schema import WALL_NAMES, Scene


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
