"""Jitter: the lifted certificate on a box of holds and delays, and the jitter margin's three bounds.

Oracles: the exact spectral radius at constant delays (no certificate may
reach a constant delay that is unstable), and a search of products of the
maps on the same box (a certified box must hold no destabilising pattern).
"""

import dataclasses

import control
import numpy as np
import pytest
import scipy.linalg

import sampledata as sd


def test_a_jitter_certificate_holds_no_destabilising_pattern_and_is_checked_again(classic):
    cert = sd.lifted_certificate(classic, 1.0, reaction_delay=sd.Delay.range(0.1, 0.3))
    assert cert.certified and cert.form is sd.Form.LIFTED_JITTER
    assert (cert.shortest_hold, cert.reaction_delay, cert.longest_delay) == (0.3, 0.1, 0.3)
    assert "[0.1, 0.3]" in cert.claim and "[0.3, 1]" in cert.claim
    assert len(cert.delays) == len(cert.grid) and min(cert.delays) == 0.1 and max(cert.delays) == 0.3
    pattern = sd.destabilising_pattern(classic, 1.0, reaction_delay=sd.Delay.range(0.1, 0.3), length=3, grid=8)
    assert not pattern.destabilising and pattern.delays and all(0.1 <= t <= 0.3 for t in pattern.delays)
    assert sd.verify_certificate(classic, cert).certified
    # the same P does not cover a longer delay: its box is checked, not its status
    wider = sd.verify_certificate(classic, dataclasses.replace(cert, longest_delay=0.9, shortest_hold=0.9))
    assert not wider.certified


def test_a_constant_range_of_delays_agrees_with_the_delayed_certificate(classic):
    box = sd.lifted_certificate(classic, 1.2, reaction_delay=sd.Delay.range(0.3, 0.3))
    line = sd.lifted_certificate(classic, 1.2, reaction_delay=0.3)
    assert box.certified and line.certified
    # each P passes the other's check: the box of zero width is the delayed family
    assert sd.verify_certificate(classic, dataclasses.replace(line, form=sd.Form.LIFTED_DELAY)).certified
    assert sd.verify_certificate(classic, dataclasses.replace(
        box, matrices=line.matrices)).certified


def test_the_jitter_margin_lies_below_the_exact_bound_and_no_pattern_breaks_it(classic):
    res = sd.jitter_margin(classic, 0.1, period=1.0)
    assert 0 < res.lifted <= res.upper and 0 < res.frequency <= res.upper
    # the exact bound: the constant delay L + upper is unstable, just below it stable
    assert sd.spectral_radius(classic, 1.0, reaction_delay=0.1 + res.upper) >= 1.0
    assert sd.spectral_radius(classic, 1.0, reaction_delay=0.1 + res.upper - 1e-3) < 1.0
    cert = res.certificate
    assert cert.certified and cert.reaction_delay == 0.1 and cert.longest_delay == pytest.approx(0.1 + res.lifted)
    assert any(not ok for _, ok in res.probes)  # it searched beyond what it certified
    # periodic sampling with delays anywhere in the frequency test's range: no pattern grows
    for J in (res.lifted, res.frequency):
        pattern = sd.destabilising_pattern(classic, 1.0, shortest=1.0, reaction_delay=sd.Delay.range(0.1, 0.1 + J),
                                           length=4, grid=1, delay_grid=8)
        assert not pattern.destabilising
    # and beyond the exact bound the search finds the constant delay that fails
    beyond = sd.destabilising_pattern(classic, 1.0, shortest=1.0,
                                      reaction_delay=sd.Delay.range(0.1, 0.1 + 1.05 * res.upper),
                                      length=2, grid=1, delay_grid=8)
    assert beyond.destabilising
    assert "Kao-Lincoln" in res.summary()


def test_the_jitter_margin_does_not_depend_on_the_time_unit_or_the_coordinates(classic):
    base = sd.jitter_margin(classic, 0.2, period=1.0, resolution=1e-3)
    # minutes instead of seconds: every duration scales by 1/60
    plant = control.ss(np.asarray(classic.A) * 60, np.array([[0], [0.1]]) * 60, np.eye(2), 0)
    slow = sd.jitter_margin(sd.SampledDataSystem(plant, [[3.75, 11.5]]), 0.2 / 60, period=1 / 60,
                            resolution=1e-3 / 60)
    assert slow.upper * 60 == pytest.approx(base.upper, abs=1e-3)
    # each frequency margin is proved below the true one and within FREQUENCY_RTOL of it (the supremum's bracket)
    tol = 2 * sd.jitter.FREQUENCY_RTOL
    assert slow.frequency * 60 == pytest.approx(base.frequency, rel=tol)
    assert slow.lifted * 60 == pytest.approx(base.lifted, abs=2e-3)
    # the state in other coordinates (x = T z)
    T = np.array([[2.0, 1.0], [0.0, 0.5]])
    A, B = np.linalg.solve(T, np.asarray(classic.A) @ T), np.linalg.solve(T, np.array([[0], [0.1]]))
    moved = sd.SampledDataSystem(control.ss(A, B, np.eye(2), 0), np.array([[3.75, 11.5]]) @ T)
    other = sd.jitter_margin(moved, 0.2, period=1.0, method="frequency")
    assert other.frequency == pytest.approx(base.frequency, rel=tol) and np.isnan(other.lifted)


def direct_alias_sum(A, B, K, L, h, omega, aliases=20_000):
    """S(w) by summing the aliases one by one (|k| <= aliases), spectral norms: the closed form's oracle."""
    from sampledata.jitter import alias_sums

    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    lags, Lp = int(L // h), L - (L // h) * h
    Eh, Er, Ep = (scipy.linalg.expm(aug * s)[:n] for s in (h, h - Lp, Lp))
    z = np.exp(1j * omega)
    Pz = np.linalg.solve(z * np.eye(n) - Eh[:, :n], Er[:, n:] + Er[:, :n] @ Ep[:, n:] / z) * z ** (-lags)
    T = (1 - 1 / z) * np.linalg.solve(np.eye(m) + K @ Pz, K)
    s = 1j * (omega + 2 * np.pi * np.arange(-aliases, aliases + 1)) / h
    M = T @ np.linalg.solve(s[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (s.size, n, m)))
    return float(np.sum(np.linalg.norm(M, ord=2, axis=(1, 2)) ** 2)), alias_sums(A, B, K, L, h, np.array([omega]))[0]


@pytest.mark.parametrize("omega", [1e-3, 0.3, 1.0, 2.5, np.pi])
def test_the_closed_form_alias_sum_is_the_sum_of_the_aliases(classic, omega):
    K = np.array([[3.75, 11.5]])
    direct, closed = direct_alias_sum(np.asarray(classic.A), np.array([[0], [0.1]]), K, 0.2, 1.0, omega)
    assert closed == pytest.approx(direct, rel=1e-4)  # the direct sum misses ~1 / aliases of it
    assert closed >= direct
    # two inputs, a Jordan block (no eigenvector basis), a delay of more than a period: Frobenius bounds spectral
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.eye(2)
    K2 = np.array([[1.0, 0.5], [0.2, 1.5]])
    direct, closed = direct_alias_sum(A, B, K2, 0.7, 0.5, omega)
    assert closed >= direct * (1 - 1e-4)


def test_jitter_needs_a_static_gain_and_a_box_with_one_pending_instruction(classic):
    with pytest.raises(sd.InvalidValueError, match="reaction_delay as a range"):
        sd.lifted_certificate(classic, 1.0, reaction_delay=sd.Delay.range(0.3, 0.1))
    with pytest.raises(sd.InvalidValueError, match="below reaction_delay"):
        sd.lifted_certificate(classic, 1.0, reaction_delay=sd.Delay.range(0.1, 0.3), shortest=0.2)
    with pytest.raises(sd.InvalidValueError, match="method must be"):
        sd.jitter_margin(classic, 0.1, period=1.0, method="exact")
    with pytest.raises(sd.InvalidValueError, match="period"):
        sd.jitter_margin(classic, 0.1, period=-1.0)
    with pytest.raises(sd.InvalidValueError, match="shortest=2 exceeds period=1"):
        sd.jitter_margin(classic, 0.1, period=1.0, shortest=2.0)
    # a delay at or beyond the shortest hold leaves no box: nothing certified, the frequency test still runs
    late = sd.jitter_margin(classic, 0.6, period=0.5)
    assert late.lifted == 0.0 and late.certificate is None and 0 < late.frequency <= late.upper
    # an unstable nominal loop has no margin at all
    none = sd.jitter_margin(classic, 0.1, period=3.0)
    assert none.upper == 0.0 and none.frequency == 0.0 and none.lifted == 0.0


def test_the_frequency_margin_is_proved_between_grid_points():
    # issue 34: a grid supremum missed a sharp resonance and the margin exceeded what its small-gain test proves.
    # A lightly damped plant: the proved supremum must bound S on a grid 5 times denser than the test's
    A = np.array([[0.0, 1.0, 0.0, 0.0], [-25.0, -0.02, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, -4.0, -0.5]])
    B = np.array([[0.0], [0.0], [0.0], [1.0]])
    K, *_ = control.lqr(A, B, np.eye(4), np.eye(1))
    loop = sd.SampledDataSystem(control.ss(A, B, np.eye(4), 0), K)
    h, L = 0.05, 0.01
    res = sd.jitter_margin(loop, L, period=h, method="frequency")
    from sampledata.jitter import alias_sums
    dense = np.linspace(1e-6, np.pi, 10_000)
    S = alias_sums(np.asarray(loop.A), B, K, L, h, dense)
    assert S.max() <= res.frequency_supremum * (1 + 1e-12)
    # the small-gain test J < h / sup S holds at the reported margin, with the densely sampled S too
    assert res.frequency <= min(h, h / res.frequency_supremum) * (1 + 1e-12)
    assert res.frequency * S.max() <= h * (1 + 1e-12)


def test_no_crash_where_the_box_rounds_past_the_shortest_hold(classic):
    # issue 34: L + (shortest - L) rounded 1 ulp above shortest and the lifted search crashed
    res = sd.jitter_margin(classic, 0.035, period=1.0, shortest=0.462, method="lifted")
    assert 0.0 <= res.lifted <= 0.462 - 0.035 + 1e-12


def test_the_constant_delay_bound_does_not_step_over_an_unstable_window(classic):
    # every constant delay up to resolution / 16 below `upper` is proved stable: check it on a dense grid of delays
    res = sd.jitter_margin(classic, 0.0, period=1.0, method="frequency")
    assert res.upper_proved
    for tau in np.linspace(0.0, res.upper - 1.0 / 200 / 16, 400):
        assert sd.spectral_radius(classic, 1.0, reaction_delay=float(tau)) < 1.0
    assert sd.spectral_radius(classic, 1.0, reaction_delay=res.upper + 1e-6) >= 1.0 - 1e-6
