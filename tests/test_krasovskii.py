import math

import control
import cvxpy as cp
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import sampledata as sd
from sampledata.lmi import delay as krasovskii_delay
from sampledata.lmi import krasovskii, solve as solve_mod
from sampledata.lmi.krasovskii import paper_lmi_feasible

from strategies import stabilised_plants



def assert_certificate_holds(sys, cert):
    assert cert.certified and cert.form is sd.Form.PROP2
    sym = lambda X: (X + X.T) / 2  # noqa: E731
    # In the user's coordinates the LMIs hold; in the normalised ones (where the
    # margin is measured, independent of time unit and state scaling) with the margin.
    m = cert.matrices
    M1, M2 = sd.fridman_lmis(sys.A, sys.A1, cert.delta, m["P"], m["U"], m["P2"], m["P3"])
    assert np.linalg.eigvalsh(sym(M1)).max() < 0 and np.linalg.eigvalsh(sym(M2)).max() < 0
    assert np.linalg.eigvalsh(sym(m["P"])).min() > 0
    assert np.linalg.eigvalsh(sym(m["U"])).min() > 0
    norm = sd.scaling.normalise(sys)
    n = norm.normalised_matrices(cert)
    M1, M2 = sd.fridman_lmis(norm.system.A, norm.system.A1, norm.time(cert.delta), n["P"], n["U"], n["P2"], n["P3"])
    assert np.linalg.eigvalsh(sym(M1)).max() <= -cert.margin * (1 - 1e-9)
    assert np.linalg.eigvalsh(sym(M2)).max() <= -cert.margin * (1 - 1e-9)
    assert cert.margin >= solve_mod.DEFAULT_MARGIN


def test_classic_lk_limit(classic):
    # Li, Dong, Wu Prop. 2 (Fridman 2010's LMIs) certify about 1.61 s on this benchmark;
    # the older descriptor method certified 0.869 s, the periodic limit is 1.7294 s.
    res = sd.lk_hold_limit(classic)
    assert res.delta == pytest.approx(1.61, abs=1e-9)
    assert res.delta <= sd.periodic_hold_limit(classic)
    assert_certificate_holds(classic, res.certificate)
    assert res.probes and res.probes[0].kind == "supremum"
    # Same value as the paper's formulation solved as written (full U, 3n x 3n).
    assert paper_lmi_feasible(classic, res.delta).certified
    assert not paper_lmi_feasible(classic, res.delta + res.resolution).certified
    assert not sd.lk_certificate(classic, res.delta + res.resolution).certified


def test_fixed_delta_certificate(classic):
    cert = sd.lk_certificate(classic, 1.0)
    assert_certificate_holds(classic, cert)
    assert cert.stats.solver == "CLARABEL" and cert.stats.raw_status == "optimal"
    bad = sd.lk_certificate(classic, 1.7)
    assert not bad.certified and bad.status in (sd.Status.NOT_FEASIBLE, sd.Status.SOLVER_FAILED, sd.Status.INACCURATE)


def test_problem_is_built_once_and_dpp(classic):
    problem = krasovskii.fixed_delta_problem(classic).problem
    assert problem.is_dpp()
    assert krasovskii.fixed_delta_problem(classic).problem is problem


def test_tampered_matrices_fail_the_recheck(classic):
    fp = krasovskii.fixed_delta_problem(classic)
    v, f = fp.variables, fp.factored
    good = krasovskii.solve_fixed(classic, 1.0, "CLARABEL", 1e-9)
    assert good.certified
    red = v.values()
    assert krasovskii.paper_certificate(f, 1.0, red, None, 1e-9).certified
    red["P3"] = -red["P3"]
    assert krasovskii.paper_certificate(f, 1.0, red, None, 1e-9).status is sd.Status.NOT_VERIFIED


def test_two_input_plant_bisects_and_matches_reference():
    # Rank-2 A1: no single-SDP supremum, so the grid is bisected.
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, -1.0, -0.2]])
    B = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    K, _, _ = control.lqr(A, B, np.eye(3), np.eye(2))
    sys = sd.SampledDataSystem(control.ss(A, B, np.eye(3), 0), K)
    res = sd.lk_hold_limit(sys, resolution=0.02)
    assert math.isnan(res.supremum)
    assert res.delta > 0
    assert_certificate_holds(sys, res.certificate)
    assert res.delta <= sd.periodic_hold_limit(sys)
    assert paper_lmi_feasible(sys, res.delta).certified
    assert not paper_lmi_feasible(sys, res.delta + res.resolution).certified


def test_unstable_loop_is_a_result_not_an_exception():
    sys = sd.SampledDataSystem.from_matrices([[0, 1], [-2, 0.1]], [[0, 0], [1, 0]])
    cert = sd.lk_certificate(sys, 0.5)
    assert cert.status is sd.Status.UNSTABLE_LOOP and not cert.certified
    with pytest.warns(sd.HoldLimitWarning):
        res = sd.lk_hold_limit(sys)
    assert res.delta == 0.0 and not res.certified


@pytest.mark.parametrize("delta, msg", [(0.0, "delta must be > 0"), (-1.0, "delta must be > 0"),
                                        (np.nan, "delta must be finite")])
def test_bad_delta(classic, delta, msg):
    with pytest.raises(sd.InvalidValueError, match=msg):
        sd.lk_certificate(classic, delta)


def test_bad_solver_name(classic):
    with pytest.raises(sd.InvalidValueError, match="solver must be"):
        sd.lk_certificate(classic, 1.0, solver="nope")


class _FakeProblem:
    def __init__(self, status=None, raises=False):
        self.status, self.raises = status, raises
        self.solver_stats = None

    def solve(self, **kwargs):
        if self.raises:
            raise cp.error.SolverError("numerical trouble")


@pytest.mark.parametrize(
    "problem, expected",
    [
        (_FakeProblem(raises=True), sd.Status.SOLVER_FAILED),
        (_FakeProblem(cp.OPTIMAL_INACCURATE), sd.Status.INACCURATE),
        (_FakeProblem(cp.INFEASIBLE), sd.Status.NOT_FEASIBLE),
        (_FakeProblem(cp.INFEASIBLE_INACCURATE), sd.Status.NOT_FEASIBLE),
        (_FakeProblem(cp.UNBOUNDED), sd.Status.SOLVER_FAILED),
        (_FakeProblem(cp.OPTIMAL), None),
    ],
)
def test_status_mapping(problem, expected):
    failure, stats = solve_mod.solve(problem, "CLARABEL", fallback=False)
    assert failure is expected
    assert stats.solver == "CLARABEL"


class _ClarabelFails(_FakeProblem):
    def solve(self, solver=None, **kwargs):
        if solver == "CLARABEL":
            raise cp.error.SolverError("numerical trouble")
        self.status = cp.OPTIMAL


def test_fallback_retries_with_scs_and_says_so():
    failure, stats = solve_mod.solve(_ClarabelFails(), "CLARABEL")
    assert failure is None and stats.solver == "SCS"
    assert "CLARABEL: error" in stats.raw_status and "SCS: optimal" in stats.raw_status


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stabilised_plants())
def test_lk_never_beats_the_exact_periodic_limit(sys):
    assume(sys is not None)
    exact = sd.periodic_hold_limit(sys, h_max=20.0)
    assume(exact >= 0.02)  # a limit below the grid is refused ("resolution exceeds the upper bracket")
    res = sd.lk_hold_limit(sys, resolution=0.02, h_max=20.0)
    assert res.delta <= exact
    if res.certified:
        assert_certificate_holds(sys, res.certificate)
    for probe in res.probes:
        if probe.status is sd.Status.CERTIFIED:
            assert probe.delta <= exact and probe.margin >= solve_mod.DEFAULT_MARGIN


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stabilised_plants(), st.sampled_from([0.05, 0.2, 0.5, 1.0]))
def test_delay_lk_never_beats_the_exact_delayed_limit(sys, sigma):
    # Oracle: a certificate for every hold <= delta with reaction delay sigma
    # covers the periodic holds, whose exact answer is the delayed lifted map.
    assume(sys is not None)
    exact = sd.periodic_hold_limit(sys, h_max=20.0, reaction_delay=sigma)
    assume(exact == 0 or exact >= 0.02)  # a limit below the grid is refused
    res = sd.lk_hold_limit(sys, resolution=0.02, upper=min(exact, 20.0), reaction_delay=sigma)
    assert res.delta <= exact
    if not res.certified:
        return
    m = res.certificate.matrices
    negative, positive = sd.delay_lmis(sys.A, sys.A1, res.delta, sigma, **m)
    assert max(np.linalg.eigvalsh((N + N.T) / 2).max() for N in negative) < 0
    assert min(np.linalg.eigvalsh((M + M.T) / 2).min() for M in positive) > 0
    for h in (res.delta / 3, res.delta):
        for s in ((0.0, sigma) if "U" in m else (sigma,)):
            assert sd.spectral_radius(sys, h, reaction_delay=s) < 1


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
def test_reaction_delay_limit_falls_with_sigma_and_every_certificate_is_sound(classic):
    limits = {}
    for sigma in (0.1, 0.3, 0.5):
        res = sd.lk_hold_limit(classic, reaction_delay=sigma)
        assert res.certified
        limits[sigma] = res.delta
        assert res.delta <= sd.periodic_hold_limit(classic, reaction_delay=sigma)
        m = res.certificate.matrices
        negative, positive = krasovskii_delay.delay_lmis(classic.A, classic.A1, res.delta, sigma, **m)
        assert max(np.linalg.eigvalsh((N + N.T) / 2).max() for N in negative) < 0
        assert min(np.linalg.eigvalsh((M + M.T) / 2).min() for M in positive) > 0
        # Every hold <= delta with the delay it covers: every constant delay <= sigma
        # for the sawtooth form, sigma itself for the interval form.
        delays = (0.0, sigma / 2, sigma) if "U" in m else (sigma,)
        for h in (0.1, res.delta / 2, res.delta):
            for s in delays:
                assert sd.spectral_radius(classic, h, reaction_delay=s) < 1
    # Falls with the delay, by about Sigma (between half and twice the increase).
    assert limits[0.1] > limits[0.3] > limits[0.5]
    assert 0.2 <= limits[0.1] - limits[0.5] <= 0.8
    # Both forms are in use: the sawtooth one for short delays, the interval one for long.
    forms = {s: "U" in sd.lk_certificate(classic, limits[s], reaction_delay=s).matrices for s in (0.1, 0.5)}
    assert forms == {0.1: True, 0.5: False}


def test_sawtooth_delay_form_tends_to_prop_2(classic):
    # Sigma -> 0: the sawtooth LMIs become Prop. 2's (1.61 s), from below.
    near = sd.lk_hold_limit(classic, reaction_delay=1e-3, resolution=0.01).delta
    assert 1.5 <= near <= sd.lk_hold_limit(classic).delta


def test_delay_certificate_fails_the_recheck_when_tampered(classic):
    cert = sd.lk_certificate(classic, 1.0, reaction_delay=0.1)
    assert cert.certified and "U" in cert.matrices
    m = dict(cert.matrices)
    m["P3"] = -m["P3"]
    negative, _ = krasovskii_delay.delay_lmis(classic.A, classic.A1, 1.0, 0.1, **m)
    assert max(np.linalg.eigvalsh((N + N.T) / 2).max() for N in negative) > 0


def test_the_papers_direct_reaction_delay_extension_is_unsound(classic):
    # Prop. 2 certifies Delta + Sigma = 1.61 s; the paper's extension would then
    # certify Delta = 0.41 s with Sigma = 1.2 s, but that periodic hold is unstable.
    assert sd.lk_certificate(classic, 1.61).certified
    assert sd.spectral_radius(classic, 0.41, reaction_delay=1.2) > 1.04
    assert not sd.lk_certificate(classic, 0.41, reaction_delay=1.2).certified
