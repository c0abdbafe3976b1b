"""A change of time unit or of state coordinates changes no answer beyond its resolution.

The classic benchmark (Fridman 2010; Prop. 2 1.61 s, periodic 1.7294 s) in time
scaled by 1e-8 .. 1e8 and in states scaled by up to 1e8.
"""

import warnings

import control
import numpy as np
import pytest

import sampledata as sd

A = np.array([[0, 1], [0, -0.1]])
B = np.array([[0], [0.1]])
K = np.array([[3.75, 11.5]])

TIME_SCALES = [1e-8, 1e-4, 1e-3, 0.37, 1.0, 3.0, 1e3, 1e4, 1e8]
STATE_SCALES = [np.diag([1e4, 1.0]), np.diag([1.0, 1e-8]), np.diag([1e8, 1.0]), np.diag([3e-5, 7e2])]


def timed(f):
    """The classic loop with every time divided by f (A and B times f)."""
    return sd.SampledDataSystem(control.ss(A * f, B * f, np.eye(2), 0), K)


def transformed(T):
    Ti = np.linalg.inv(T)
    return sd.SampledDataSystem(control.ss(T @ A @ Ti, T @ B, np.eye(2), 0), K @ Ti)


@pytest.fixture(scope="module")
def reference(classic):
    return {"exact": float(sd.periodic_hold_limit(classic)), "lk": sd.lk_hold_limit(classic).delta}


@pytest.mark.parametrize("f", TIME_SCALES)
def test_periodic_limit_follows_the_time_unit(f, reference):
    limit = sd.periodic_hold_limit(timed(f))
    assert limit.reason is sd.LimitReason.CROSSING  # a slow plant's limit is found, not inf
    assert limit * f == pytest.approx(reference["exact"], rel=1e-7)


@pytest.mark.parametrize("f", TIME_SCALES)
def test_prop_2_limit_follows_the_time_unit(f, reference):
    res = sd.lk_hold_limit(timed(f))
    assert res.certified
    # The default grid is relative: a hundredth of the bracket's decade.
    assert res.delta * f == pytest.approx(reference["lk"], rel=0.02)
    assert res.delta <= sd.periodic_hold_limit(timed(f))


@pytest.mark.parametrize("T", STATE_SCALES, ids=lambda T: f"diag{tuple(T.diagonal())}")
def test_answers_do_not_depend_on_the_state_coordinates(T, reference):
    sys = transformed(T)
    assert float(sd.periodic_hold_limit(sys)) == pytest.approx(reference["exact"], rel=1e-7)
    res = sd.lk_hold_limit(sys)
    assert res.certified and res.delta == pytest.approx(reference["lk"], abs=res.resolution)
    # The matrices are in the user's coordinates; taken back to the normalised ones
    # (exactly: powers of two) they satisfy the LMIs with the stated margin. An
    # eigenvalue check in coordinates scaled by 1e8 would only measure rounding.
    norm = sd.scaling.normalise(sys)
    m = norm.normalised_matrices(res.certificate)
    M1, M2 = sd.fridman_lmis(norm.system.A, norm.system.A1, norm.time(res.delta), **m)
    for M in (M1, M2):
        assert np.linalg.eigvalsh((M + M.T) / 2).max() <= -res.certificate.margin * (1 - 1e-9)


def test_certificate_holds_in_moderately_scaled_user_coordinates():
    sys = transformed(np.diag([1e4, 1.0]))
    res = sd.lk_hold_limit(sys)
    M1, M2 = sd.fridman_lmis(sys.A, sys.A1, res.delta, **res.certificate.matrices)
    for M in (M1, M2):
        assert np.linalg.eigvalsh((M + M.T) / 2).max() < 0


@pytest.mark.parametrize("f", [1e-6, 1.0, 1e6])
def test_lifted_and_delay_and_hinf_follow_the_time_unit(f, classic):
    sys = timed(f)
    lifted = sd.lifted_certificate(sys, 1.72 / f)
    assert lifted.certified
    delayed = sd.lk_certificate(sys, 0.9 / f, reaction_delay=0.1 / f)
    assert delayed.certified and delayed.form is sd.Form.SAWTOOTH_DELAY
    negative, positive = sd.delay_lmis(sys.A, sys.A1, delayed.delta, 0.1 / f, **delayed.matrices)
    assert max(np.linalg.eigvalsh((N + N.T) / 2).max() for N in negative) < 0
    # Prop. 4's level is a gain, the same in any time unit when d enters scaled alike.
    gamma = sd.hinf_min_gamma(sys, 1.0 / f, f * np.eye(2)).gamma
    assert gamma == pytest.approx(sd.hinf_min_gamma(classic, 1.0).gamma, rel=1e-4)


def test_normalisation_is_exact_powers_of_two(classic):
    norm = sd.scaling.normalise(transformed(np.diag([1e4, 1.0])))
    assert np.all(np.log2(norm.d) == np.round(np.log2(norm.d)))
    assert np.log2(norm.c) == round(np.log2(norm.c))
    M = np.arange(4.0).reshape(2, 2)
    assert np.array_equal(norm.normalised(norm.matrix(M, -1), -1), M)


def test_a_badly_conditioned_shear_stays_sound_and_quiet():
    # The balancing is diagonal, so a shear (cond 1090) is not undone and the certificates may
    # come out lower (docs/theory.md shows how much); they must still be sound, and the interval
    # check's Taylor bound, which overflows there, must come out as inf without a RuntimeWarning.
    sys = transformed(np.array([[10.0, 0.0], [3.0, 0.01]]))
    exact = float(sd.periodic_hold_limit(sys))
    assert exact == pytest.approx(1.7294, abs=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        lifted, lk = sd.lifted_hold_limit(sys), sd.lk_hold_limit(sys)
    assert lifted.delta <= exact and lk.delta <= exact
