"""What makes a packing solid: the options of a linearization, the dynamical matrix, its modes
(dense, sliced, KPM), the density of states, omega* from the collapse, elastic moduli by linear
response and by a strain run, and the scaling fits and claims of the seed paper."""
