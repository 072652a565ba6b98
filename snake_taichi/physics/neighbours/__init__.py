"""Neighbour search: a uniform grid (counting sort by cell) and Verlet neighbour lists,
with the pair loops that call each physics term as a per-pair task."""

from .grid import Grid
from .traversal import HEAVY_LANES, LIGHT_LANES

__all__ = ["HEAVY_LANES", "LIGHT_LANES", "Grid"]
