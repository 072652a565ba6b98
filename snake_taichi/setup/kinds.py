"""Particle kinds: the integer tag every particle carries (numpy and Taichi alike)."""

FLUID = 0  # a fluid particle
WALL = 1  # a fixed wall particle (Adami et al. 2012)
BODY = 2  # a boundary particle riding on a metaball (Akinci et al. 2012)
