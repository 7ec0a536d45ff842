"""How a packing is made: neighbour lists, the integrator, the DEM engine and its thread policy,
the preparation protocols (``fricjam-5`` to ``fricjam-1``) and their convergence
criteria, their checkpoints and trajectories."""
