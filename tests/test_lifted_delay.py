"""The lifted certificate with a constant reaction delay, against the exact delayed maps.

Classic benchmark (Fridman 2010) with a reaction delay of 0.3 s: exact delayed
periodic limit 2.459 s, LK delay certificate 0.77 s.
"""

import itertools

import control
import numpy as np
import pytest

import sampledata as sd
from sampledata.lmi import stein

from test_scale_invariance import timed
from sampledata.lmi._interval import Verifier


def _worst_pattern(sys, sigma, delta, npts=6, lengths=(2, 3)):
    """The largest ``rho(Phi(h_k) ... Phi(h_1))^(1/k)`` over patterns of holds on a grid of [sigma, delta]."""
    Phis = [sys.delayed_lifted_matrix(h, sigma) if h > sigma else stein.delayed_family(sys, sigma).maps(h)[0]
            for h in np.linspace(sigma, delta, npts)]
    return max(max(abs(np.linalg.eigvals(np.linalg.multi_dot(c)))) ** (1 / k)
               for k in lengths for c in itertools.product(Phis, repeat=k))


@pytest.mark.parametrize("h", [0.3, 0.31, 0.8, 2.4])
def test_the_family_is_the_exact_delayed_lifted_map(classic, h):
    fam = stein.delayed_family(classic, 0.3)
    Phi, dPhi = fam.maps(h)
    if h > 0.3:
        assert np.allclose(Phi, classic.delayed_lifted_matrix(h, 0.3), atol=1e-13)
    # Phi' by central differences
    eps = 1e-6
    diff = (fam.maps(h + eps)[0] - fam.maps(h - eps)[0]) / (2 * eps)
    assert np.allclose(dPhi, diff, atol=1e-7) and np.allclose(diff[2:], 0)


@pytest.mark.parametrize("seed", range(3))
def test_the_delayed_interval_bound_is_an_upper_bound(seed):
    rng = np.random.default_rng(seed)
    plant = control.ss(rng.uniform(-1, 1, (2, 2)), rng.uniform(-1, 1, (2, 1)), np.eye(2), 0)
    sys = sd.SampledDataSystem(plant, rng.uniform(-1, 1, (1, 2)))
    X = rng.normal(size=(3, 3))
    v = Verifier(stein.delayed_family(sys, 0.2), X @ X.T + 0.1 * np.eye(3), budget=10)
    for a, b in ((0.2, 0.3), (0.5, 0.9), (1.0, 1.6)):
        ub = v.bound(a, b)
        for h in np.linspace(a, b, 41):
            Phi = v.family.maps(h)[0]
            assert np.linalg.eigvalsh(Phi.T @ v.P @ Phi - v.P).max() <= ub + 1e-12


def test_classic_delay_limit_is_certified_and_no_pattern_beats_it(classic):
    sigma = 0.3
    exact = sd.periodic_hold_limit(classic, reaction_delay=sigma)
    res = sd.lifted_hold_limit(classic, reaction_delay=sigma)
    cert = res.certificate
    assert res.certified and cert.form is sd.Form.LIFTED_DELAY
    assert cert.reaction_delay == sigma and cert.shortest_hold == sigma
    # far above the LK delay certificate (0.77 s), below the exact delayed periodic limit
    assert 1.2 <= res.delta <= exact
    assert _worst_pattern(classic, sigma, res.delta) < 1
    # P acts on (x, u_prev) and decreases along the delayed maps, re-checked here
    P = cert.matrices["P"]
    assert P.shape == (3, 3) and np.linalg.eigvalsh(P)[0] > 0
    for h in np.linspace(sigma, res.delta, 9)[1:]:
        Phi = classic.delayed_lifted_matrix(h, sigma)
        assert np.linalg.eigvalsh(Phi.T @ P @ Phi - P).max() < 0


def test_aperiodic_holds_destabilise_below_the_delayed_periodic_limit(classic):
    # Why no certificate for aperiodic holds reaches 2.459 s: holds 1.5, 0.3, 0.3, ... repeated are
    # unstable although every periodic hold up to 2.459 s is stable.
    sigma = 0.3
    assert sd.spectral_radius(classic, 1.5, reaction_delay=sigma) < 1
    Phi = [classic.delayed_lifted_matrix(h, sigma) if h > sigma else stein.delayed_family(classic, sigma).maps(h)[0]
           for h in (1.5, 0.3, 0.3)]
    assert max(abs(np.linalg.eigvals(Phi[2] @ Phi[1] @ Phi[0]))) > 1
    assert not sd.lifted_certificate(classic, 1.5, reaction_delay=sigma).certified


@pytest.mark.parametrize("f", [1e-6, 1.0, 1e6])
def test_the_delay_certificate_follows_the_time_unit(f):
    cert = sd.lifted_certificate(timed(f), 1.2 / f, reaction_delay=0.3 / f)
    assert cert.certified and cert.delta == 1.2 / f and cert.reaction_delay == 0.3 / f


@pytest.mark.parametrize("kwargs, exc, msg", [
    ({"reaction_delay": 0.3, "shortest": 0.2}, ValueError, r"shortest=0.2 is below reaction_delay=0.3"),
    ({"reaction_delay": -0.1}, ValueError, "reaction_delay must be >= 0"),
    ({"reaction_delay": 1.5}, ValueError, r"shortest=1.5 exceeds delta=1"),
])
def test_bad_delay_input(classic, kwargs, exc, msg):
    with pytest.raises(exc, match=msg):
        sd.lifted_certificate(classic, 1.0, **kwargs)


def test_a_system_without_input_data_cannot_be_delayed(classic):
    sys = sd.SampledDataSystem.from_matrices(classic.A, classic.A1)
    with pytest.raises(sd.MissingDataError, match="needs B and K separately"):
        sd.lifted_certificate(sys, 1.0, reaction_delay=0.3)
