"""How evenly a skinned chain's boundary particles fill the fluid's density beside it.

A fluid particle beside a body sums the body's boundary particles into its density
(Akinci et al. 2012, eqs. 4-5). Where that share varies along the body at a fixed
distance from the surface, a body sliding past the fluid, or bending, shakes the
fluid's density by as much, and WCSPH turns each 1% of density into rho0 c0^2 / 100 of
pressure: 2.4 kPa at the eel's c0 = 15.4 m/s, eight times the tail's dynamic pressure.

For the ``eel_2d`` preset held straight, this prints the boundary particles' share of
rho0 at probe points one and one and a half spacings outside the hull, along the
body's middle 70%: its mean and its ripple (the standard deviation along the body
about a smooth cubic trend, which the taper sets). It does so for the layout the code
builds (``setup/layout.py``: rings in the discs, skin lines in the crevices) and for a
body-fitted one (lines parallel to the whole outline, evenly spaced along the body,
the end discs' outer arcs as caps), both at the code's boundary spacing. No Taichi:
the set-up layer only.

    .venv/bin/python validation/boundary_ripple.py [SPACING ...]   # default 0.02 0.01
"""

from __future__ import annotations

import sys

import numpy as np

from snake_taichi.config.derived import derive
from snake_taichi.config.load import load_scene
from snake_taichi.setup.boundary import akinci_volumes, ring_offsets
from snake_taichi.setup.kernel_shapes import shape_numpy, sigma
from snake_taichi.setup.kinds import BODY
from snake_taichi.setup.layout import BOUNDARY_SPACING, build_layout


def body_share(points: np.ndarray, body: np.ndarray, mass: np.ndarray, kernel: str, h: float):
    """sum_b m_b W(x - x_b) / rho0 at each point (m_b = rho0 V_b), 2D."""
    r = np.sqrt(((points[:, None, :] - body[None, :, :]) ** 2).sum(-1))
    return (mass[None, :] * sigma(kernel, 2) / h**2 * shape_numpy(kernel, r / h)).sum(1)


def fitted_layout(centres: np.ndarray, radii: np.ndarray, dxb: float, depth: float):
    """Lines at depths (k + 1/2) dxb below the outline y = +-R(x) (R linear between the
    centres), evenly spaced along the body, staggered by half a spacing every other
    line; plus the outer half of each end disc's rings."""
    x0, x1 = centres[0, 0], centres[-1, 0]
    pts = []
    k = 0
    while k * dxb < depth:
        m = max(int(round((x1 - x0) / dxb)), 1)
        s = x0 + (np.arange(m + k % 2) + 0.5 * (1 - k % 2)) * (x1 - x0) / m
        w = np.interp(s, centres[:, 0], radii) - (k + 0.5) * dxb
        ok = w > 0
        for side in (1.0, -1.0):
            pts.append(np.stack([s[ok], centres[0, 1] + side * w[ok]], axis=1))
        k += 1
    for end, outward in ((0, -1.0), (len(radii) - 1, 1.0)):
        ring = ring_offsets(radii[end], dxb, depth)
        pts.append(ring[outward * ring[:, 0] > 0] + centres[end])
    return np.concatenate(pts)


def main(spacings: list[float]) -> None:
    print("| L/dx | layout | boundary particles | share at 1 dx: mean, ripple | at 1.5 dx |")
    print("|---|---|---|---|---|")
    for dx in spacings:
        scene = load_scene("eel_2d", set={"fluid.spacing": dx})
        der = derive(scene)
        kernel, h = scene.sph.kernel, der.h
        layout = build_layout(scene, der)
        body = layout.kind == BODY
        chain = layout.chains[0]  # the chain build_layout made its particles from
        centres, radii = np.asarray(chain.centres), np.asarray(chain.radii)
        if centres[0, 0] > centres[-1, 0]:  # head first along +x: order them tail to head
            centres, radii = centres[::-1], radii[::-1]
        fitted = fitted_layout(centres, radii, BOUNDARY_SPACING * dx, der.support)
        fitted_mass = scene.fluid.rest_density * akinci_volumes(fitted, kernel, h)
        span = centres[-1, 0] - centres[0, 0]
        s = np.linspace(centres[0, 0] + 0.15 * span, centres[-1, 0] - 0.15 * span, 400)
        rim = centres[0, 1] + np.interp(s, centres[:, 0], radii)
        for name, pts, mass in (
            ("the code's (rings and skin)", layout.x[body], layout.mass[body]),
            ("body-fitted lines", fitted, fitted_mass),
        ):
            cells = []
            for off in (1.0, 1.5):
                probe = np.stack([s, rim + off * dx], 1)
                share = body_share(probe, pts, mass, kernel, h) / scene.fluid.rest_density
                # the spread about a smooth cubic trend: the taper thins the share
                # smoothly, which a body sliding past the fluid hardly feels
                ripple = share - np.polyval(np.polyfit(s, share, 3), s)
                cells.append(f"{share.mean():.3f}, {ripple.std():.4f}")
            print(f"| {chain.length / dx:.0f} | {name} | {len(pts)} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [0.02, 0.01])
