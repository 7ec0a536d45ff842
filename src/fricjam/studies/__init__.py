"""Sweeps over mu x p x realizations: study files and presets, task execution (local pool or
Dask), and the collected results."""
