"""How a packing is made: neighbour lists, the integrator, the DEM engine, the preparation
protocols (``fricjam-2``, ``fricjam-1``), their checkpoints and trajectories."""
