"""The contact law: Hertz force and stiffness, Mindlin ratio, two-body collisions."""

import math

import numpy as np
import pytest
from helpers import control, momentum_and_spin, pair
from scipy.integrate import quad

import fricjam
from fricjam.core.contact import (
    ContactLaw,
    hertz,
    hertz_energy,
    lever_arms,
    tangential_update,
)


def test_hertz_force_stiffness_energy():
    law = ContactLaw(mu=0.5).params()
    rstar, delta = 0.3, 2e-3
    f, k = hertz(delta, rstar, law)
    assert f == pytest.approx(4 / 3 * math.sqrt(rstar) * delta**1.5, rel=1e-15)
    assert k == pytest.approx(2 * math.sqrt(rstar * delta), rel=1e-15)  # k_n = 2 E_eff a
    h = 1e-7 * delta  # central differences, error ~ (h/delta)^2
    assert k == pytest.approx((hertz(delta + h, rstar, law)[0] - hertz(delta - h, rstar, law)[0]) / (2 * h), rel=1e-8)
    dudd = (hertz_energy(delta + h, rstar, law) - hertz_energy(delta - h, rstar, law)) / (2 * h)
    assert f == pytest.approx(dudd, rel=1e-8)


def test_prefactor_and_mindlin_ratio():
    assert ContactLaw(mu=1).kt_ratio == 1.0  # nu = 0: k_t = k_n exactly
    assert ContactLaw(mu=1, poisson=0.3).kt_ratio == pytest.approx(2 * 0.7 / 1.7)
    half = ContactLaw(mu=1, hertz_prefactor=2 / 3).params()
    assert hertz(1e-3, 0.25, half)[0] == pytest.approx(0.5 * hertz(1e-3, 0.25, ContactLaw(mu=1).params())[0])


def test_lever_arms_sum_to_distance():
    for name in ("overlap", "proportional"):
        law = ContactLaw(mu=1, lever_arm=name).params()
        li, lj, lam_i, lam_j = lever_arms(0.4, 0.6, 0.97, 0.03, law)
        assert li + lj == pytest.approx(0.97, rel=1e-15)
        assert lam_i + lam_j == pytest.approx(1.0)  # d(l_i + l_j)/dr = 1
    assert lever_arms(0.4, 0.6, 0.97, 0.03, ContactLaw(mu=1, lever_arm="radius").params())[:2] == (0.4, 0.6)


@pytest.mark.parametrize("rule", ["mindlin_rescale/force", "mindlin/force", "mindlin"])
def test_tangential_rules_and_cap(rule):
    law = ContactLaw(mu=0.5, tangential=rule).params()
    hist = np.zeros(3)
    k_t, f_n, a = 2.0, 1.0, 0.1
    f_t, slide = tangential_update(hist, a, k_t, 0.1, f_n, law)
    assert f_t == pytest.approx(-0.2) and not slide
    f_t, slide = tangential_update(hist, a, k_t, 1.0, f_n, law)  # trial -2.2 beyond the cap 0.5
    assert f_t == pytest.approx(-0.5) and slide
    f_t, _ = tangential_update(hist, a, k_t, -0.1, f_n, law)  # history was reset at sliding
    assert f_t == pytest.approx(-0.3)
    # unloading: the contact radius halves at fixed slip
    f_t, _ = tangential_update(hist, a / 2, k_t / 2, 0.0, f_n, law)
    expected = {"mindlin_rescale/force": -0.15, "mindlin/force": -0.3, "mindlin": -0.15}[rule]
    assert f_t == pytest.approx(expected)


def hertz_contact_time(m_eff, rstar, v):
    """Analytic duration of a Hertz collision at approach speed v (E_eff = 1)."""
    dmax = (15 * m_eff * v**2 / (16 * math.sqrt(rstar))) ** 0.4
    integral = quad(lambda x: 1 / math.sqrt(1 - x**2.5), 0, 1)[0]
    return 2 * dmax / v * integral


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_head_on_collision(mu):
    e = pair(mu, 1.15, radii=(0.5, 0.6))  # 0.05 apart
    v = 0.05
    m = e.masses
    e.vel[:] = [[v * m[1] / m.sum(), 0], [-v * m[0] / m.sum(), 0]]  # centre of mass at rest
    m_eff = m[0] * m[1] / m.sum()
    rstar = 0.3 / 1.1
    tc = hertz_contact_time(m_eff, rstar, v)
    dt = tc / 4000
    ctl = control(dt)
    ke0 = e.kinetic_energy()
    contact_steps = 0
    for _ in range(int(3 * tc / dt) // 100):
        for _ in range(100):
            e.run(1, ctl)
            contact_steps += e.sc[8] > 0  # S_CONTACTS
    assert contact_steps * dt == pytest.approx(tc, rel=1e-2)  # the criterion: 1 %
    assert contact_steps * dt == pytest.approx(tc, rel=2e-3)  # and in fact much better
    assert e.kinetic_energy() == pytest.approx(ke0, rel=1e-6)  # elastic: all kinetic energy back
    assert e.vel[0, 0] < 0 < e.vel[1, 0]


@pytest.mark.parametrize("mu", [0.05, 1.0, math.inf])
def test_oblique_collision_conserves_angular_momentum(mu):
    e = pair(mu, 1.0)
    e.pos[1, 1] += 0.4  # impact parameter
    e.pos[1, 0] += 0.2
    e.vel[:] = [[0.1, 0.02], [-0.1, -0.02]]
    e.omega[:] = [0.3, -0.1]
    origin = e.pos.mean(axis=0)
    p0, l0 = momentum_and_spin(e, origin)
    ctl = control(2e-3)
    slid = touched = False
    for _ in range(6000):
        e.run(1, ctl)
        c = e.contacts()
        if len(c.f_n):
            touched = True
            slid |= bool(np.any(np.abs(c.f_t) >= mu * c.f_n * (1 - 1e-12)))  # at the cap
            assert np.all(np.abs(c.f_t) <= mu * c.f_n * (1 + 1e-12))
    assert touched
    if mu == 0.05:
        assert slid  # weak friction: the cap and its history reset are exercised
    p1, l1 = momentum_and_spin(e, origin)
    scale = np.sum(e.masses) * 0.1 * 1.0
    # exact in exact arithmetic (l_i + l_j = r); 6000 steps of round-off allow ~1e-11
    assert np.allclose(p1, p0, atol=1e-12 * scale)
    assert l1 == pytest.approx(l0, abs=1e-11 * scale)
    assert abs(e.omega).max() > 0  # friction did act


def test_bad_law_parameters():
    with pytest.raises(ValueError, match="mu"):
        ContactLaw(mu=-0.1)
    with pytest.raises(ValueError, match="mu"):
        ContactLaw(mu=float("nan"))
    with pytest.raises(ValueError, match="tangential"):
        ContactLaw(mu=1, tangential="cundall")
    with pytest.raises(ValueError, match="lever_arm"):
        ContactLaw(mu=1, lever_arm="middle")
    with pytest.raises(ValueError, match="poisson"):
        ContactLaw(mu=1, poisson=0.5)
    with pytest.raises(ValueError, match="e_eff"):
        ContactLaw(mu=1, e_eff=0)
    assert fricjam.ContactLaw(mu="inf").mu == math.inf
