import itertools
import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from hypothesis import HealthCheck, assume, given, settings

import sampledata as sd
import traffic
from sampledata.lmi import _static
from sampledata.lmi._interval import Verifier

from strategies import stabilised_plants


def test_classic_lifted_limit_beats_prop_2_and_respects_the_periodic_limit(classic):
    # Prop. 2 certifies 1.61 s (Fridman 2010); the periodic limit is 1.7294 s; the
    # discrete-time approach (Fujioka 2009) comes within a few hundredths of it.
    res = sd.lifted_hold_limit(classic, lower=1.61)
    exact = sd.periodic_hold_limit(classic)
    assert res.certified and 1.70 <= res.delta <= exact
    # Independent check of the claim at the grid points and between them.
    P = res.certificate.matrices["P"]
    for h in np.linspace(0.0, res.delta, 300):
        F = sd.lifted_lmi(classic.A, classic.A1, h, P)
        assert np.linalg.eigvalsh((F + F.T) / 2).max() < 0
    assert np.linalg.eigvalsh(P).min() > 0


def test_lifted_lmi_is_the_lifted_map_decrease(classic):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2, 2))
    P = X @ X.T + np.eye(2)
    for h in (0.3, 1.1):
        Phi = classic.lifted_matrix(h)
        assert sd.lifted_lmi(classic.A, classic.A1, h, P) == pytest.approx((Phi.T @ P @ Phi - P) / h, abs=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_interval_bound_is_an_upper_bound(seed):
    # The verifier's Taylor bound must dominate lambda_max(F(h)) everywhere on the interval.
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.uniform(-2, 2, (n, n))
    A1 = rng.uniform(-2, 2, (n, n))
    sys = sd.SampledDataSystem.from_matrices(A, A1)
    X = rng.normal(size=(n, n))
    v = Verifier(_static.StaticFamily.of(sys), X @ X.T + 0.1 * np.eye(n), budget=100)
    for a, b in ((0.0, 0.2), (0.5, 0.9), (1.0, 1.05)):
        ub = v.bound(a, b)
        for h in np.linspace(a, b, 41):
            F = _static.decrease(sys.closed_loop_matrix, _static.held_integrals(A, h)[0], v.P, h)
            assert np.linalg.eigvalsh((F + F.T) / 2).max() <= ub + 1e-12


def test_G_and_its_derivative_match_quadrature_and_differences(classic):
    A = classic.A
    for h in (0.0, 1e-7, 0.8):
        G, G1 = _static.held_integrals(A, h)
        us = np.linspace(0, 1, 2001)
        quad = scipy.integrate.trapezoid([scipy.linalg.expm(A * h * u) for u in us], us, axis=0)
        assert G == pytest.approx(quad, abs=1e-6)
        Gp, _ = _static.held_integrals(A, h + 1e-6)
        assert G1 == pytest.approx((Gp - G) / 1e-6, abs=1e-5)


def test_a_wrong_P_is_not_certified(classic):
    v = Verifier(_static.StaticFamily.of(classic), np.eye(2), budget=500)
    got, bad = v.run(0.0, 1.7, 1e-9)
    assert got == -math.inf and bad is not None
    assert not sd.lifted_certificate(classic, 1.74).certified  # beyond the periodic limit
    with pytest.raises(ValueError, match="grid must be an integer >= 2"), pytest.warns(DeprecationWarning):
        sd.lifted_certificate(classic, 1.0, grid=1)  # the deprecated spelling is validated under its own name


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stabilised_plants())
def test_lifted_lies_between_prop_2_and_the_exact_periodic_limit(sys):
    assume(sys is not None)
    exact = sd.periodic_hold_limit(sys, h_max=20.0)
    assume(exact >= 0.05)  # a limit below the grid is refused ("resolution exceeds the upper bracket")
    res = sd.lifted_hold_limit(sys, resolution=0.05, h_max=20.0)
    lk = sd.lk_hold_limit(sys, resolution=0.05, h_max=20.0)
    assert lk.delta <= res.delta <= exact
    if res.certified:
        # no pattern of pairs or triples of holds on a grid of (0, delta] destabilises
        Phis = [sys.lifted_matrix(h) for h in np.linspace(res.delta / 5, res.delta, 5)]
        for k in (2, 3):
            for combo in itertools.product(Phis, repeat=k):
                assert max(abs(np.linalg.eigvals(np.linalg.multi_dot(combo)))) < 1


@pytest.mark.slow
def test_lifted_limit_of_an_eight_vehicle_ring_nearly_reaches_the_periodic_limit():
    ring = traffic.RingRoad(8, 160.0)
    sys = ring.sampled_data(ring.h2_controller())
    exact = sd.periodic_hold_limit(sys)
    lk = sd.lk_hold_limit(sys)
    res = sd.lifted_hold_limit(sys, lower=lk.delta)
    assert res.certified and lk.delta < res.delta <= exact
    assert res.delta >= exact - 0.1


def test_the_moment_bounds_bound_the_integrals():
    # int_0^1 u^k e^{s u} du by adaptive quadrature: the modal curvature bound rests on these upper bounds
    s = np.array([-1e4, -300.0, -30.0, -3.0, -1.0, -1e-3, -1e-9, 0.0, 1e-9, 0.5, 3.0])
    got = _static._moments(s)
    for k in range(3):
        exact = np.array([scipy.integrate.quad(lambda u: u**k * math.exp(x * u), 0, 1, epsabs=0, epsrel=1e-12,
                                               limit=200)[0] for x in s])
        assert np.all(got[k] >= exact * (1 - 1e-9))
        # within a small factor for the stable modes it is used for: the bound is useful, not only safe
        assert np.all(got[k][s <= 0] <= 3 * exact[s <= 0])


@pytest.mark.parametrize("fast", [0.0, 30.0, 1e3])
def test_every_curvature_bound_dominates_the_second_derivative(fast):
    # F'' by central differences of the exact F' against each bound the verifier may use (norm, modal, P-relative)
    rng = np.random.default_rng(int(fast))
    A = rng.uniform(-1, 1, (3, 3))
    A[2, 2] -= fast
    B = rng.uniform(-1, 1, (3, 1))
    K = control.lqr(A, B, np.eye(3), 1)[0]
    fam = _static.StaticFamily.of(sd.SampledDataSystem(control.ss(A, B, np.eye(3), 0), K))
    X = rng.normal(size=(3, 3))
    P = X @ X.T + 0.1 * np.eye(3)
    P /= np.linalg.norm(P, 2)
    bounds = fam.curvature(P)
    assert len(bounds) == 3
    eps = 1e-5
    for a, b in ((0.0, 0.05), (0.2, 0.6), (1.0, 3.0)):
        worst = max(np.linalg.norm((fam.value(h + eps, P)[1] - fam.value(h - eps, P)[1]) / (2 * eps), 2)
                    for h in np.linspace(a + eps, b - eps, 25))
        for bound in bounds:
            assert bound(a, b) >= worst * (1 - 1e-4)


def test_a_moderately_stiff_loop_gets_its_lifted_limit():
    # A fast stable state read by nothing: with the norm bound alone the check of every P ran out of its budget at
    # fast = 100 and the search fell back to Prop. 2 (1.61 s); the modal bound proves the lifted limit.
    plant = control.ss([[0, 1, 0], [0, -0.1, 0], [1, 0, -100.0]], [[0], [0.1], [0]], np.eye(3), 0)
    stiff = sd.SampledDataSystem(plant, [[3.75, 11.5, 0.0]])
    res = sd.lifted_hold_limit(stiff, 0.01)
    exact = sd.periodic_hold_limit(stiff)
    assert res.certified and res.certificate.form is sd.Form.LIFTED
    assert 1.7 <= res.delta <= exact  # the exact periodic limit is the oracle: no certificate may exceed it
