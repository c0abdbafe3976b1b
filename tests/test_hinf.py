import numpy as np
import pytest

import sampledata as sd


def assert_hinf_holds(sys, cert, Bd):
    m = cert.matrices
    M1, M2 = sd.hinf_lmis(sys.A, sys.A1, Bd, cert.delta, cert.gamma, m["P"], m["U"], m["P2"], m["P3"])
    for M in (M1, M2):
        assert np.linalg.eigvalsh((M + M.T) / 2).max() < 0
    assert np.linalg.eigvalsh(m["P"]).min() > 0 and np.linalg.eigvalsh(m["U"]).min() > 0


def test_large_gamma_feasible_wherever_prop2_is(classic):
    lk = sd.lk_hold_limit(classic)
    Bd = np.eye(2)
    for delta in (0.5, 1.0, lk.delta):
        assert sd.lk_certificate(classic, delta).certified
        cert = sd.hinf_min_gamma(classic, delta)
        assert cert.certified and np.isfinite(cert.gamma)
        assert_hinf_holds(classic, cert, Bd)
        assert sd.hinf_certificate(classic, delta, 1e4).certified
    # Prop. 4 implies Prop. 2, so it fails wherever Prop. 2 does.
    assert not sd.hinf_certificate(classic, lk.delta + 0.02, 1e6).certified


def test_gamma_grows_with_the_hold(classic):
    gammas = [sd.hinf_min_gamma(classic, d).gamma for d in (0.5, 1.0, 1.4, 1.55)]
    assert all(a < b for a, b in zip(gammas, gammas[1:]))
    # Below the verified minimum nothing is certified.
    g = sd.hinf_min_gamma(classic, 1.0).gamma
    assert not sd.hinf_certificate(classic, 1.0, 0.9 * g / 1.01).certified


def test_hold_limit_for_a_level(classic):
    res = sd.hinf_hold_limit(classic, 0.01, gamma=100.0)
    assert res.certificate.certified and res.certificate.gamma <= 100.0
    assert res.delta <= sd.lk_hold_limit(classic).delta
    assert not sd.hinf_certificate(classic, res.delta + 0.01, 100.0).certified


def test_disturbance_matrix_shape_checked(classic):
    with pytest.raises(sd.DimensionError, match="Bd has shape"):
        sd.hinf_min_gamma(classic, 1.0, Bd=np.eye(3))


def test_one_policy_for_an_unstable_loop():
    # Every search says UNSTABLE_LOOP for a loop that is not Hurwitz (H-infinity used to say NOT_FEASIBLE).
    sys = sd.SampledDataSystem.from_matrices([[0, 1], [-2, 0.1]], [[0, 0], [1, 0]])
    with pytest.warns(sd.HoldLimitWarning):
        results = [sd.lk_hold_limit(sys), sd.lifted_hold_limit(sys), sd.hinf_hold_limit(sys, gamma=10.0)]
    assert [r.certificate.status for r in results] == [sd.Status.UNSTABLE_LOOP] * 3
    assert all(isinstance(r, sd.CertifiedHoldLimit) and r.delta == 0 for r in results)
