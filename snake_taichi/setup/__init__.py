"""The initial state, in numpy before any Taichi field exists; never imports Taichi.

``layout`` places every particle; ``lattice`` the fluid and wall lattices; ``chain``
a metaball chain's rest geometry; ``boundary`` the rings and skin of boundary
particles and their Akinci volumes; ``kernel_shapes`` the kernels on numpy arrays;
``kinds`` the particle kinds.
"""
