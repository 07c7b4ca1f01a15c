"""Scene generation: a pure function from ``(seed, split, config)`` to an apartment's
``mujoco.MjSpec`` and compiled model (floor plan, placement priors, the categories'
builders, materials and textures), with its occupancy grid."""
