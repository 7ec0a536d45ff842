"""Shared fixtures: small converged packings, made once per test session."""

import pytest

import fricjam


@pytest.fixture(scope="session")
def frictionless_packing():
    """A converged frictionless packing, N = 64, p = 1e-2."""
    pk = fricjam.prepare(64, 0.0, 1e-2, seed=3)
    assert pk.converged
    return pk


@pytest.fixture(scope="session")
def frictional_packing():
    """A converged frictional packing, N = 64, mu = 0.3, p = 1e-3."""
    pk = fricjam.prepare(64, 0.3, 1e-3, seed=4)
    assert pk.converged
    return pk


#: the tiny study of the study and report tests: 12 tasks of N = 64
TINY = {"name": "tiny", "n": 64, "mu": [0, "0+", 1], "pressure": [1e-3, 1e-2], "realizations": 2,
        "seed": 1}


@pytest.fixture(scope="session")
def tiny_study(tmp_path_factory):
    """The tiny study, run (not collected) in a directory of its own."""
    from fricjam.studies.executors import LocalExecutor
    from fricjam.studies.study import load_study, run_study

    root = tmp_path_factory.mktemp("tiny")
    assert run_study(load_study(TINY), root, LocalExecutor(2), progress=False) == 12
    return root
