"""Inputs held on clocks of their own periods: the exact map over the hyperperiod, and the limit of one period."""

import dataclasses

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import sampledata as sd


@pytest.fixture(scope="module")
def two_inputs():
    # the classic double integrator with friction, each state driven by its own input
    A = np.array([[0.0, 1.0], [0.0, -0.1]])
    plant = control.ss(A, np.eye(2), np.eye(2), 0)
    return sd.SampledDataSystem(plant, [[1.0, 0.5], [0.2, 1.0]])


def _integrated(sys, periods, phases, step, z):
    """An independent oracle: the ODE integrated step by step, each input refreshed on its own clock."""
    n = sys.nstates
    x, u = z[:n].copy(), z[n:].copy()
    L = np.lcm.reduce([round(p / step) for p in periods])
    first = min(round(o / step) for o in phases)
    for k in range(first, first + L):
        for j, (p, o) in enumerate(zip(periods, phases)):
            if (k - round(o / step)) % round(p / step) == 0:
                u[j] = -(sys.K[j] @ x)
        x = scipy.integrate.solve_ivp(lambda t, y: sys.A @ y + sys.B @ u, (0, step), x, rtol=1e-11,
                                      atol=1e-13).y[:, -1]
    return np.concatenate([x, u])


def test_the_hyperperiod_map_is_the_integrated_loop(two_inputs):
    loop = sd.MultirateLoop(two_inputs, periods=[0.4, 0.6], phases=[0.1, 0.0], step=0.1)
    assert loop.hyperperiod == pytest.approx(1.2)
    assert sum(g for g, _ in loop.events()) == 12
    z = np.array([1.0, -0.5, 0.3, -0.2])
    expected = _integrated(two_inputs, loop.periods, loop.phases, loop.step, z)
    np.testing.assert_allclose(loop.lifted_matrix() @ z, expected, rtol=1e-8, atol=1e-10)


def test_one_period_for_every_input_is_the_synchronous_loop(two_inputs):
    # the (x, u) map's eigenvalues are the lifted map's and zeros (the inputs are forgotten at each update)
    for h in (0.3, 1.0, 1.6):
        loop = sd.MultirateLoop(two_inputs, periods=[h, h], step=h / 10)
        assert loop.spectral_radius() == pytest.approx(sd.spectral_radius(two_inputs, h), rel=1e-9)


def test_one_period_with_phases_is_the_staggered_loop(two_inputs):
    T = 1.2
    for o in (0.0, 0.3, 0.6):
        staggered = sd.StaggeredLoop(two_inputs, phases=[0.0, o / T])
        multirate = sd.MultirateLoop(two_inputs, periods=[T, T], phases=[0.0, o], step=0.1)
        assert multirate.spectral_radius() == pytest.approx(sd.spectral_radius(staggered, T), rel=1e-9)


def test_the_limit_of_one_input_held_alone_is_the_periodic_limit_on_its_grid(classic):
    # a single group: the scan's first loss of stability brackets the exact limit 1.7294 s (Fridman 2010)
    loop = sd.MultirateLoop(classic, periods=[0.01], step=0.01)
    lim = sd.multirate_periodic_limit(loop, 0)
    exact = float(sd.periodic_hold_limit(classic))
    assert lim.delta <= exact < lim.delta + 0.01 and not lim.bounded
    assert lim.radii[-1] >= 1 > lim.radii[-2]
    assert lim.kind is sd.AnswerKind.EXACT and "1.72 s" in lim.summary()


def test_the_answer_does_not_depend_on_the_time_unit(two_inputs):
    c = 60.0  # the same loop in minutes
    plant = control.ss(two_inputs.A * c, two_inputs.B * c, np.eye(2), 0)
    minutes = sd.SampledDataSystem(plant, two_inputs.K)
    a = sd.MultirateLoop(two_inputs, periods=[0.4, 0.6], phases=[0.2, 0.0], step=0.1)
    b = sd.MultirateLoop(minutes, periods=[0.4 / c, 0.6 / c], phases=[0.2 / c, 0.0], step=0.1 / c)
    assert a.spectral_radius() == pytest.approx(b.spectral_radius(), rel=1e-9)
    la, lb = sd.multirate_periodic_limit(a, 1), sd.multirate_periodic_limit(b, 1)
    assert la.delta == pytest.approx(lb.delta * c, rel=1e-9) and len(la.holds) == len(lb.holds)


def test_a_slower_second_clock_lowers_the_first_s_limit(two_inputs):
    fast = sd.multirate_periodic_limit(sd.MultirateLoop(two_inputs, periods=[0.05, 0.05], step=0.05), 0)
    slow = sd.multirate_periodic_limit(sd.MultirateLoop(two_inputs, periods=[0.05, 1.0], step=0.05), 0)
    assert slow.delta < fast.delta


@pytest.mark.parametrize("kwargs, match", [
    (dict(periods=[0.25, 0.5], step=0.1), r"periods\[0\] must be a positive multiple of step=0.1"),
    (dict(periods=[0.2, 0.5], phases=[0.2, 0.0], step=0.1), r"phases\[0\] must be below its period"),
    (dict(periods=[0.2], step=0.1), r"periods must be 2 periods"),
    (dict(periods=[0.2, 0.3], phases=[0.05, 0.0], step=0.1), r"phases\[0\] must be a multiple >= 0"),
    (dict(periods=[0.2, 0.3], step=0.0), r"step"),
    (dict(periods=[99991e-5, 99989e-5], step=1e-5), r"repeat only after more than"),
])
def test_bad_periods_are_refused_naming_the_argument(two_inputs, kwargs, match):
    with pytest.raises(sd.InvalidValueError, match=match):
        sd.MultirateLoop(two_inputs, **kwargs)


def test_bad_arguments_of_the_limit_are_refused(two_inputs):
    loop = sd.MultirateLoop(two_inputs, periods=[0.2, 0.3], step=0.1)
    with pytest.raises(sd.InvalidValueError, match=r"group must be an index in \[0, ngroups=2\)"):
        sd.multirate_periodic_limit(loop, 2)
    with pytest.raises(sd.InvalidValueError, match="MultirateLoop"):
        sd.multirate_periodic_limit(two_inputs, 0)
    with pytest.raises(sd.InvalidValueError, match="SampledDataSystem"):
        sd.MultirateLoop(control.ss(-1, 1, 1, 0), periods=[0.1], step=0.1)


def test_an_overflowing_flow_is_an_unstable_scan_end():
    plant = control.ss([[5.0]], [[1.0]], [[1.0]], 0)
    loop = sd.MultirateLoop(sd.SampledDataSystem(plant, [[6.0]]), periods=[1.0], step=1.0)
    lim = sd.multirate_periodic_limit(loop, 0, upper=400.0)
    assert lim.delta == 0.0 and lim.radii[-1] >= 1


def test_the_exact_limit_matches_the_flow_exponential_oracle(two_inputs):
    # the hyperperiod map from one expm per grid step: an independent product over every step
    loop = sd.MultirateLoop(two_inputs, periods=[0.3, 0.5], phases=[0.1, 0.2], step=0.1)
    n = 2
    Abar = np.zeros((4, 4))
    Abar[:n, :n], Abar[:n, n:] = two_inputs.A, two_inputs.B
    E = scipy.linalg.expm(Abar * 0.1)
    M = np.eye(4)
    for k in range(1, 16):  # from the first update (step 1) over 15 steps
        J = np.eye(4)
        for j, (p, o) in enumerate(((3, 1), (5, 2))):
            if (k - o) % p == 0:
                J[n + j] = 0.0
                J[n + j, :n] = -two_inputs.K[j]
        M = E @ J @ M
    assert loop.spectral_radius() == pytest.approx(max(abs(np.linalg.eigvals(M))), rel=1e-10)


# --- the certificate for every pattern of the instruction's gaps and every offset of the other clocks ---

def _consistent_run(maps, rng, a, b, L, steps=60):
    """A hold pattern and the clock it implies: the product of the maps over `steps` updates (an oracle run)."""
    c = int(rng.integers(L))
    M = np.eye(next(iter(maps.values())).shape[0])
    for _ in range(steps):
        h = int(rng.integers(a, b + 1))
        M = maps[h, c] @ M
        c = (c + h) % L
    return M


@pytest.fixture(scope="module")
def paced(two_inputs):
    # input 0 refreshed every 0.4 s on its own clock, input 1 (the instruction) held any pattern
    return sd.MultirateLoop(two_inputs, periods=[0.4, 0.1], step=0.1)


def test_a_certified_hold_is_stable_for_every_pattern_and_offset_tried(paced):
    from sampledata.lmi.multirate import event_maps

    cert = sd.multirate_certificate(paced, 1.0)
    assert cert.certified and cert.form is sd.Form.MULTIRATE and cert.shortest_hold == pytest.approx(0.4)
    assert sd.verify_certificate(paced, cert).certified
    # every periodic instruction at every offset of the other clock is stable (the exact oracle)
    for h in np.arange(0.4, 1.01, 0.1):
        for o in np.arange(0.0, 0.4, 0.1):
            loop = sd.MultirateLoop(paced.system, periods=[0.4, h], phases=[o, 0.0], step=0.1)
            assert loop.spectral_radius() < 1
    # and random aperiodic patterns, each with the clock it implies, decay (60 updates: at least 24 s)
    maps = event_maps(paced, 4, 10)
    rng = np.random.default_rng(0)
    worst = max(np.linalg.norm(_consistent_run(maps, rng, 4, 10, 4), 2) for _ in range(50))
    assert worst < 1e-2


def test_the_certified_limit_never_exceeds_the_exact_one(paced):
    lim = sd.multirate_hold_limit(paced)
    exact = sd.multirate_periodic_limit(paced, 1, upper=5.0)
    assert lim.certified and 0.4 <= lim.delta <= exact.delta
    # the exact limit at other offsets of the clock bounds it too
    for o in (0.1, 0.2, 0.3):
        shifted = sd.MultirateLoop(paced.system, periods=[0.4, 0.1], phases=[o, 0.0], step=0.1)
        assert lim.delta <= sd.multirate_periodic_limit(shifted, 1, upper=5.0).delta


def test_one_group_alone_is_the_lifted_certificate_on_a_grid(classic):
    # the classic loop (Fridman 2010): periodic limit 1.7294 s, the lifted certificate 1.72 s for every hold
    loop = sd.MultirateLoop(classic, periods=[0.1], step=0.1)
    assert sd.multirate_certificate(loop, 1.7).certified
    assert not sd.multirate_certificate(loop, 1.8).certified  # 1.8 s is unstable held periodically


def test_a_tampered_matrix_fails_the_recheck(paced):
    cert = sd.multirate_certificate(paced, 1.0)
    bad = dataclasses.replace(cert, matrices={"P": np.diag([1.0, 1e-6, 1.0])})
    assert sd.verify_certificate(paced, bad).status is sd.Status.NOT_VERIFIED


def test_the_certificate_does_not_depend_on_the_time_unit(paced):
    c = 60.0
    plant = control.ss(paced.A * c, paced.B * c, np.eye(2), 0)
    minutes = sd.MultirateLoop(sd.SampledDataSystem(plant, paced.K), periods=[0.4 / c, 0.1 / c], step=0.1 / c)
    a, b = sd.multirate_certificate(paced, 1.0), sd.multirate_certificate(minutes, 1.0 / c)
    assert a.status is b.status is sd.Status.CERTIFIED
    assert a.margin == pytest.approx(b.margin, rel=1e-6)


def test_a_gap_that_misses_another_clock_cannot_be_certified(paced):
    # shorter than the other period, a gap may keep that input as it was: an identity block, no strict decrease
    cert = sd.multirate_certificate(paced, 1.0, shortest=0.1)
    assert cert.status is sd.Status.NOT_FEASIBLE and not cert.matrices


@pytest.mark.parametrize("kwargs, match", [
    (dict(delta=0.45), r"delta must be a positive multiple of the loop's step=0.1"),
    (dict(delta=1.0, shortest=1.2), r"shortest=1.2 exceeds delta=1"),
    (dict(delta=1.0, shortest=0.05), r"shortest must be a positive multiple"),
])
def test_bad_gaps_are_refused(paced, kwargs, match):
    with pytest.raises(sd.InvalidValueError, match=match):
        sd.multirate_certificate(paced, **kwargs)


def test_the_safe_level_keeps_every_grid_state_inside_the_rows(paced):
    from sampledata.lmi.multirate import event_maps, state_maps

    cert = sd.multirate_certificate(paced, 1.0)
    H = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    safe = sd.multirate_safe_level(paced, cert, H, np.ones(4))
    assert safe.certified and safe.level > 0 and 0 <= safe.binding < 4
    P = cert.matrices["P"]
    maps, states = event_maps(paced, 4, 10), state_maps(paced, 10)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(200):  # starts on the level set's boundary, random patterns with the clock they imply
        z = rng.normal(size=P.shape[0])
        z *= np.sqrt(safe.level / (z @ P @ z))
        c = int(rng.integers(4))
        for _ in range(20):
            h = int(rng.integers(4, 11))
            for j in range(h):  # states[c * 10 + j]: j steps after an update at clock c (gaps up to 10 steps)
                worst = max(worst, float(np.max(H @ (states[c * 10 + j] @ z))))
            z, c = maps[h, c] @ z, (c + h) % 4
    assert worst <= 1 + 1e-9
    # and the level is tight: some state of the set reaches a row at some grid time
    assert safe.row_levels.min() == pytest.approx(safe.level)


def test_the_safe_level_refuses_what_is_not_its_certificate(paced, classic):
    with pytest.raises(sd.InvalidValueError, match="Form.MULTIRATE"):
        sd.multirate_safe_level(paced, sd.lifted_certificate(classic, 1.0), np.eye(2), np.ones(2))
    cert = sd.multirate_certificate(paced, 1.0)
    with pytest.raises(sd.InvalidValueError, match="b must be 2 offsets > 0"):
        sd.multirate_safe_level(paced, cert, np.eye(2), [1.0, 0.0])
    tampered = dataclasses.replace(cert, matrices={"P": -cert.matrices["P"]})
    assert not sd.multirate_safe_level(paced, tampered, np.eye(2), np.ones(2)).certified
