"""The solver, in Taichi: the only layer that imports it.

``backend`` is the one ``ti.init``; ``particles`` the struct-of-arrays state;
``kernels`` W and its gradient; ``neighbours`` the cell grid, sort and Verlet lists
with the pair traversals; ``fluid`` density, equation of state, pressure, viscosity
and walls; ``bodies`` the metaball chains (gait, springs, coupling); ``integrator``
the kick and drift with the sponge; ``model`` the :class:`Simulation` that steps
them all.
"""
