import math

import numpy as np
import pytest
import scipy.linalg

import sampledata as sd
from sampledata.errors import HoldLimitWarning


def brute_force_radius(sys, h):
    return max(abs(np.linalg.eigvals(sys.lifted_matrix(h))))


def test_classic_periodic_limit(classic):
    # Literature: about 1.7294 s for periodic sampling (e.g. Fridman 2010).
    limit = sd.periodic_hold_limit(classic)
    assert limit == pytest.approx(1.7294, abs=1e-4)
    assert sd.spectral_radius(classic, limit - 1e-4) < 1 < sd.spectral_radius(classic, limit + 1e-4)


def test_walk_matches_fresh_exponentials(classic):
    hs = np.linspace(0.05, 3.0, 300)
    smap = sd.stability_map(classic, hs)
    expected = [brute_force_radius(classic, h) for h in hs]
    np.testing.assert_allclose(smap.radii, expected, rtol=1e-9)


def test_non_monotone_stability():
    # Unstable for small h, stable on about (0.2005, 2.0205), unstable just after;
    # stability recurs further out (rho(2.7) = 0.44 by a fresh exponential).
    sys = sd.SampledDataSystem.from_matrices([[0, 1], [-2, 0.1]], [[0, 0], [1, 0]])
    smap = sd.stability_map(sys, np.arange(0.01, 8.0, 0.01))
    assert len(smap.intervals) >= 2
    for a, b in smap.intervals:
        assert brute_force_radius(sys, (a + b) / 2) < 1
    for (_, b), (a, _) in zip(smap.intervals, smap.intervals[1:]):
        assert brute_force_radius(sys, (a + b) / 2) > 1
    lo, hi = smap.intervals[0]
    assert lo == pytest.approx(0.2005, abs=1e-3)
    assert hi == pytest.approx(2.0205, abs=1e-3)
    assert brute_force_radius(sys, lo - 1e-4) > 1 > brute_force_radius(sys, lo + 1e-4)
    assert brute_force_radius(sys, hi - 1e-4) < 1 < brute_force_radius(sys, hi + 1e-4)
    # The continuous loop is unstable, so the periodic limit is 0 with a reason.
    with pytest.warns(HoldLimitWarning, match="not Hurwitz"):
        out = sd.periodic_hold_limit(sys, full_output=True)
    assert out.delta == 0.0 and out.reason is sd.LimitReason.UNSTABLE_LOOP and "not Hurwitz" in out.detail


def test_a_scan_cap_is_a_bound_not_infinity():
    # A Hurwitz plant with zero gain: the hold never matters, but the scan can
    # only say "no crossing up to h_max", never "stable for every hold".
    sys = sd.SampledDataSystem.from_matrices([[-1.0, 0], [0, -2.0]], np.zeros((2, 2)))
    with pytest.warns(HoldLimitWarning, match="h_max"):
        limit = sd.periodic_hold_limit(sys, h_max=20.0)
    assert limit == 20.0 and math.isfinite(limit)
    assert limit.bounded and limit.reason is sd.LimitReason.SCAN_CAP


@pytest.mark.parametrize(
    "call, msg",
    [
        (lambda s: sd.spectral_radius(s, 0.0), "h must be > 0"),
        (lambda s: sd.spectral_radius(s, -1.0), "h must be > 0"),
        (lambda s: sd.stability_map(s, [0.2, 0.1]), "strictly increasing"),
        (lambda s: sd.stability_map(s, [[0.1, 0.2]]), "1-D"),
        (lambda s: sd.periodic_hold_limit(s, h_max=np.nan), "h_max must be finite"),
    ],
)
def test_bad_input(classic, call, msg):
    with pytest.raises(ValueError, match=msg):
        call(classic)


def _one_period(sys, h, sigma, x0, past, dt=1e-3):
    """Independent lifting: exact ZOH steps of dt with the delayed input schedule.

    `past` = [u_{k-1}, ..., u_{k-d-1}]; on [t_k, t_k + r) the input is u_{k-d-1},
    then u_{k-d} (u_k itself when d = 0).
    """
    A, B, K = sys.A, sys.B, sys.K
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    d = int(np.floor(sigma / h + 1e-12))
    r_steps = int(round((sigma - d * h) / dt))
    uk = float((-K @ x0)[0])
    inputs = [uk] + list(past)          # inputs[i] = u_{k-i}
    x = x0.copy()
    for step in range(int(round(h / dt))):
        u = inputs[d + 1] if step < r_steps else inputs[d]
        x = E[:n, :n] @ x + E[:n, n:][:, 0] * u
    return np.concatenate([x, inputs[:d + 1]])


@pytest.mark.parametrize("h, sigma", [(1.2, 0.3), (0.4, 0.5), (0.5, 1.0), (1.0, 0.0)])
def test_delayed_lifting_matches_independent_computation(classic, h, sigma):
    Phi = classic.delayed_lifted_matrix(h, sigma)
    n = classic.nstates
    d = int(np.floor(sigma / h + 1e-12))
    size = n + d + 1
    assert Phi.shape == (size, size)
    cols = [_one_period(classic, h, sigma, e[:n], e[n:]) for e in np.eye(size)]
    np.testing.assert_allclose(np.array(cols).T, Phi, atol=1e-9)
    if sigma == 0:
        rho0 = sd.spectral_radius(classic, h)
        assert max(abs(np.linalg.eigvals(Phi))) == pytest.approx(rho0, rel=1e-12)


def test_delay_needs_plant_and_gain():
    sys = sd.SampledDataSystem.from_matrices([[0, 1], [0, -0.1]], [[0, 0], [-0.375, -1.15]])
    with pytest.raises(sd.MissingDataError, match="B and K"):
        sd.spectral_radius(sys, 1.0, reaction_delay=0.1)
    with pytest.raises(sd.MissingDataError):
        sd.periodic_hold_limit(sys, reaction_delay=0.1)


def test_delayed_limit_is_a_crossing(classic):
    limit = sd.periodic_hold_limit(classic, reaction_delay=0.2)
    assert 0 < limit < math.inf
    assert sd.spectral_radius(classic, limit - 1e-4, reaction_delay=0.2) < 1
    assert sd.spectral_radius(classic, limit + 1e-4, reaction_delay=0.2) > 1
    # A small delay moves the limit a little (continuity in sigma).
    assert sd.periodic_hold_limit(classic, reaction_delay=1e-6) == pytest.approx(sd.periodic_hold_limit(classic),
                                                                                  abs=1e-3)
