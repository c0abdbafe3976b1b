"""Regression tests for the defects an independent audit found (issue 9), one per defect."""

import math
import time
import warnings

import control
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

import sampledata as sd
from sampledata.lmi import _static

from strategies import stabilised_plants
from sampledata.lmi._interval import Verifier

CLASSIC_A = np.array([[0, 1], [0, -0.1]])
CLASSIC_B = np.array([[0], [0.1]])
CLASSIC_K = np.array([[3.75, 11.5]])


def plant_system(A, B, K):
    A = np.asarray(A, dtype=float)
    return sd.SampledDataSystem(control.ss(A, B, np.eye(A.shape[0]), 0), K)


@pytest.fixture(scope="module")
def stiff():
    # A large Taylor bound: the interval check used to halve to float resolution forever.
    return plant_system([[-1, 20], [0, -2]], [[0], [1]], [[0, 0.1]])


def test_the_lifted_check_always_ends_within_its_budget(stiff):
    start = time.perf_counter()
    cert = sd.lifted_certificate(stiff, 10.0, budget=20, rounds=1)  # 100 splits certify 10 s (modal bound)
    assert time.perf_counter() - start < 60
    assert not cert.certified and cert.status is sd.Status.BUDGET_SPENT
    # The verifier stops on its split budget and on intervals float arithmetic cannot halve.
    v = Verifier(_static.StaticFamily.of(stiff), np.eye(2), budget=50)
    assert v.run(0.0, 10.0, 1e-9) == (-math.inf, None) or v.run(0.0, 10.0, 1e-9)[1] is not None
    assert len(v.cache) <= 2 * 50 + 2


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
def test_the_lifted_search_ends_and_is_sound_on_the_stiff_plant(stiff):
    res = sd.lifted_hold_limit(stiff, 1.0, upper=40.0, budget=300, time_limit=120)
    assert res.certified
    # Periodic holds up to the certified length are stable (the exact oracle).
    for h in np.linspace(res.delta / 5, res.delta, 5):
        assert sd.spectral_radius(stiff, h) < 1


def test_no_overflow_in_badly_scaled_coordinates():
    T = np.diag([1e4, 1.0])
    Ti = np.linalg.inv(T)
    sys = plant_system(T @ CLASSIC_A @ Ti, T @ CLASSIC_B, CLASSIC_K @ Ti)
    # The plain log-norm of A is about 5e3 here: exp(mu * delta) overflowed before.
    bound = _static._Curvature(sys.A, sys.closed_loop_matrix)
    assert bound.norm_bounds(1.0)[0] == math.inf
    cert = sd.lifted_certificate(sys, 1.0)
    assert cert.certified and cert.form is sd.Form.LIFTED


@pytest.fixture(scope="module")
def delay_plant():
    return plant_system([[-0.0574, -0.6782], [-0.1892, -0.0244]], [[0.7078], [0.7075]], [[-3.8505, 7.1904]])


def test_each_delay_form_states_what_it_covers(delay_plant):
    res = sd.lk_hold_limit(delay_plant, reaction_delay=0.3)
    cert = res.certificate
    assert cert.certified and cert.reaction_delay == 0.3
    assert cert.form in (sd.Form.SAWTOOTH_DELAY, sd.Form.INTERVAL_DELAY)
    if cert.form is sd.Form.INTERVAL_DELAY:
        # It covers the delay 0.3 exactly ...
        assert "exactly" in cert.claim and "does not cover other constant delays" in cert.claim
        assert sd.spectral_radius(delay_plant, res.delta, reaction_delay=0.3) < 1
        # ... and not the constant delay 0.3 + delta that a reading as "[Sigma, Sigma + delta]" suggests.
        assert sd.spectral_radius(delay_plant, res.delta, reaction_delay=0.3 + res.delta) > 1
    else:
        assert "[0, 0.3]" in cert.claim
    for form in sd.Form:
        assert form.claim  # every form says what it certifies


@pytest.mark.parametrize("K, what", [([[3.75 + 1j, 11.5]], "complex"), ([[True, False]], "boolean"),
                                     ([["3.75", "11.5"]], "string"),
                                     (np.array([[3.75, 11.5]], dtype=object), "object")])
def test_non_real_input_raises(K, what):
    plant = control.ss(CLASSIC_A, CLASSIC_B, np.eye(2), 0)
    with pytest.raises(sd.InvalidValueError, match=f"K must be a real numeric array; got {what}"):
        sd.SampledDataSystem(plant, K)


def test_complex_disturbance_matrix_and_hold_are_refused(classic):
    with pytest.raises(sd.InvalidValueError, match="Bd must be a real numeric array; got complex"):
        sd.hinf_min_gamma(classic, 1.0, Bd=[[1j], [1]])
    with pytest.raises(sd.InvalidValueError, match="h must be a real number"):
        sd.spectral_radius(classic, 1.0 + 0j)
    with pytest.raises(sd.InvalidValueError, match="hs must be a real numeric array"):
        sd.stability_map(classic, [0.1j, 0.2])


def test_missing_gain_is_named():
    with pytest.raises(sd.InvalidValueError, match="K is required"):
        sd.SampledDataSystem(control.ss(CLASSIC_A, CLASSIC_B, np.eye(2), 0), None)


def test_long_delay_against_the_hold_is_refused_not_allocated(classic):
    with pytest.raises(sd.InvalidValueError, match="pending instructions; at most MAX_PENDING"):
        sd.spectral_radius(classic, 1e-4, reaction_delay=100.0)
    # The scan starts where the lifted map stays small, so the limit is still an answer.
    slow = plant_system(CLASSIC_A * 1e-3, CLASSIC_B * 1e-3, CLASSIC_K)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        limit = sd.periodic_hold_limit(slow, reaction_delay=50.0)
        assert limit.reason in (sd.LimitReason.CROSSING, sd.LimitReason.UNSTABLE_FROM_START)
        assert sd.lk_hold_limit(slow, reaction_delay=50.0).delta <= limit


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
def test_no_stable_hold_is_not_called_an_unstable_loop(classic):
    res = sd.lk_hold_limit(classic, reaction_delay=50)
    assert sd.continuous_abscissa(classic) < 0
    assert res.delta == 0 and res.certificate.status is sd.Status.NO_STABLE_HOLD
    assert "no stable hold" in res.certificate.message
    assert sd.periodic_hold_limit(classic, reaction_delay=50).reason is sd.LimitReason.UNSTABLE_FROM_START


def test_lifted_search_never_lands_below_prop_2():
    sys = plant_system([[-0.346, 0.1514, 0.3116], [0.1115, 0.2528, -0.0767], [-0.3117, -0.0647, 0.2467]],
                       [[0.2412], [-0.0574], [-0.2722]], [[14.9755, 72.0238, -6.0195]])
    lk = sd.lk_hold_limit(sys)
    assert lk.delta == pytest.approx(1.38, abs=0.011)  # the audit's Prop. 2 value
    for res in (sd.lifted_hold_limit(sys, lower=lk.delta), sd.lifted_hold_limit(sys)):
        assert res.certified and res.delta >= lk.delta
        assert res.delta <= sd.periodic_hold_limit(sys)


def test_prop_2s_P_is_a_lifted_certificate(classic):
    lk = sd.lk_hold_limit(classic)
    cert = sd.lifted_certificate(classic, lk.delta, candidates=[lk.certificate.matrices["P"]], rounds=1)
    assert cert.certified and cert.stats is None  # verified without any SDP


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stabilised_plants())
def test_lifted_is_never_below_prop_2(sys):
    assume(sys is not None)
    upper = sd.periodic_hold_limit(sys, h_max=20.0)
    assume(upper >= 0.05)  # a limit below the grid is refused ("resolution exceeds the upper bracket")
    lk = sd.lk_hold_limit(sys, 0.05, upper=upper)
    res = sd.lifted_hold_limit(sys, 0.05, upper=upper)
    assert res.delta >= lk.delta
    assert res.delta <= upper


def test_lk_state_feedback_documents_its_objectives():
    doc = sd.lk_state_feedback.__doc__
    assert '{"max_margin", "feasibility"}' in doc and "min_gain" not in doc


def test_search_budget_ends_with_not_certified():
    # Two inputs: no supremum SDP, the grid is bisected, and the budget stops it at once.
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, -1.0, -0.2]])
    B = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    K, _, _ = control.lqr(A, B, np.eye(3), np.eye(2))
    sys = plant_system(A, B, K)
    res = sd.lk_hold_limit(sys, 0.02, time_limit=1e-9)
    assert [p.status for p in res.probes] == [sd.Status.BUDGET_SPENT]
    assert res.delta == 0 and not res.certified
    lifted_res = sd.lifted_hold_limit(sys, 0.02, lower=0.1, time_limit=1e-9)
    assert lifted_res.probes[-1].status is sd.Status.BUDGET_SPENT
