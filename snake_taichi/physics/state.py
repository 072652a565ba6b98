"""A simulation's exact state as numpy arrays, and its restoration.

The arrays are the fields in their current (sorted) order with the neighbour lists'
reference positions, so that a restored simulation steps bit for bit as the one that
was saved (the lists are rebuilt on the same steps).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..setup.kinds import FLUID
from .diagnostics import stats_from
from .readout import FieldBlock

PARTICLE_FIELDS = ("x", "v", "rho", "pid", "kind", "mass", "a", "drho", "p", "vw", "fb", "where")
# FluidModel fields in the particle block where the scene uses them (one element
# otherwise): the boundary particles' last velocities, by pid, for the extrapolated
# body pressure, and the fluid's transport acceleration, by pid, for the transport
# velocity; states saved before them, or by a scene without them, lack them
FLUID_FIELDS = ("rim_v", "transport_a")
# key -> Bodies field ("hbar": the heading hold's mean heading, so that states
# saved before the field's rename still load)
BODY_FIELDS = {
    **{k: k for k in ("X", "V", "phi", "omega", "F", "tau", "Ff", "Fa")},
    "hbar": "heading_mean",
    **{k: k for k in ("pk_com", "pk_vcom", "pk_theta", "pk_L")},
    **{k: k for k in ("course_offset", "course_speed", "hold_h", "hold_d", "hold_u")},
    **{k: k for k in ("hold_next", "hold_slot", "tau_j", "hold_z", "course_rise")},
}
# body fields that states saved before them lack (their starting values stay)
NEWER_BODY_FIELDS = ("pk_com", "pk_vcom", "pk_theta", "pk_L", "course_offset", "course_speed")
NEWER_BODY_FIELDS += ("hold_h", "hold_d", "hold_u", "hold_next", "hold_slot", "tau_j")
NEWER_BODY_FIELDS += ("hold_z", "course_rise")
SCALARS = ("t", "steps", "dt", "stats")


def get_state(sim: Any) -> dict[str, np.ndarray]:
    """Every array an exact restart of ``sim`` needs (keys ``ps_*``, ``b_*``,
    ``grid_*``, ``t``, ``steps``, ``dt``, ``stats``)."""
    particles, bodies = blocks(sim)
    data = {f"ps_{k}": a for k, a in particles.read().items()}
    data["grid_x_ref"] = data.pop("ps_x_ref")
    if bodies is not None:
        data.update({f"b_{k}": a for k, a in bodies.read().items()})
    data["grid_shape"] = np.asarray(sim.grid.shape)
    data.update(
        t=np.float64(sim.t),
        steps=np.int64(sim.steps),
        dt=np.float64(sim.dt),
        stats=np.asarray(dataclasses.astuple(sim.stats), dtype=np.float64),
    )
    return data


def set_state(sim: Any, data: Mapping[str, np.ndarray]) -> None:
    """Restore what :func:`get_state` returned (raises ValueError for another scene)."""
    if data["ps_x"].shape != sim.ps.x.shape + (sim.dim,):
        raise ValueError("the state does not match this scene's particle count")
    fluid = np.asarray(data["ps_kind"]) == FLUID
    if fluid.sum() != sim.n_fluid or not fluid[: sim.n_fluid].all():
        # the physics' loops run over each kind's range of the sorted order (Particles)
        raise ValueError("the state's particles are not in the solver's order (fluid first)")
    particles, bodies = blocks(sim)
    # the saved order is sorted by the writer's cells: the lists are restored only
    # into the same cells (not, say, from the API with another neighbour skin)
    same_cells = "grid_shape" not in data or tuple(data["grid_shape"]) == sim.grid.shape
    restore_lists = "grid_x_ref" in data and same_cells
    arrays = {k: data[f"ps_{k}"] for k in PARTICLE_FIELDS}
    for k in FLUID_FIELDS:  # in use in this scene, and saved by one that used it too
        if k in particles.names and f"ps_{k}" in data and len(data[f"ps_{k}"]) == sim.ps.n:
            arrays[k] = data[f"ps_{k}"]
    if restore_lists:
        arrays["x_ref"] = data["grid_x_ref"]
    particles.write(arrays)
    if bodies is not None:
        for k in BODY_FIELDS:
            if f"b_{k}" not in data and k not in NEWER_BODY_FIELDS:
                raise KeyError(f"b_{k}")
        bodies.write({k: data[f"b_{k}"] for k in BODY_FIELDS if f"b_{k}" in data})
    if restore_lists:
        sim.grid.rebuild_at_reference()
    else:  # written before the neighbour lists, or for other cells: rebuild them
        sim.state_changed()
    sim.t = float(data["t"])
    sim.steps = int(data["steps"])
    sim.dt = float(data["dt"])
    sim.stats = stats_from(data["stats"])


def blocks(sim: Any) -> tuple[FieldBlock, FieldBlock | None]:
    """The state's fields as two blocks, the particles' (with the lists' reference
    positions, ``x_ref``) and the metaballs' (None without bodies), made once per
    simulation: each reads or writes its fields with one kernel."""
    made = getattr(sim, "_state_blocks", None)
    if made is None:
        fields = {k: getattr(sim.ps, k) for k in PARTICLE_FIELDS} | {"x_ref": sim.grid.x_ref}
        fields |= {k: f for k in FLUID_FIELDS if (f := getattr(sim.fluid, k)).shape[0] == sim.ps.n}
        bodies = None
        if sim.bodies.active:
            bodies = FieldBlock({k: getattr(sim.bodies, f) for k, f in BODY_FIELDS.items()})
        made = sim._state_blocks = (FieldBlock(fields), bodies)
    return made


def is_state_key(key: str) -> bool:
    """Whether ``key`` of a saved file belongs to the state (the rest are extras)."""
    return key in SCALARS or key.startswith(("ps_", "b_", "grid_"))
