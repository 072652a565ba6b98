"""Metaball chains in Taichi: state and set-up (``chains``), the gaits
(``actuation``), springs, bending, contact and walls (``mechanics``), and the
coupling with the fluid (``coupling``)."""

from .chains import Bodies

__all__ = ["Bodies"]
