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
