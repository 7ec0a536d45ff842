"""How a packing is made: neighbour lists, the integrator, the DEM engine and its thread policy,
the preparation protocols (``fricjam-3``, ``fricjam-2``, ``fricjam-1``) and their convergence
criteria, their checkpoints and trajectories."""
