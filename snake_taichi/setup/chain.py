"""A metaball chain as the layout places it: rest centres, radii, mass and heading."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.chain import body_radii, chain_centres, rest_length, unit_direction
from ..config.schema import Body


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
        return rest_length(self.centres, self.radii)


def make_chain(body: Body, particle_mass: float) -> Chain:
    """The chain ``body`` starts as; ``mass_ratio`` is relative to ``particle_mass``."""
    mass = body.mass if body.mass > 0 else body.mass_ratio * particle_mass
    return Chain(
        chain_centres(body), np.asarray(body_radii(body)), mass, unit_direction(body), body
    )
