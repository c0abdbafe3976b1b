"""Groups of inputs refreshed one after another: the exact cycle map and the per-phase certificate."""

import dataclasses

import control
import numpy as np
import pytest
import scipy.integrate

import sampledata as sd


@pytest.fixture(scope="module")
def two_inputs():
    # the classic double integrator with friction, each state driven by its own input
    A = np.array([[0.0, 1.0], [0.0, -0.1]])
    plant = control.ss(A, np.eye(2), np.eye(2), 0)
    return sd.SampledDataSystem(plant, [[1.0, 0.5], [0.2, 1.0]])


def test_equal_phases_are_the_synchronous_loop(two_inputs):
    loop = sd.StaggeredLoop(two_inputs, phases=[0.0, 0.0])
    for h in (0.3, 1.0, 1.6):
        assert sd.spectral_radius(loop, h) == pytest.approx(sd.spectral_radius(two_inputs, h), rel=1e-10)
    assert sd.periodic_hold_limit(loop) == pytest.approx(sd.periodic_hold_limit(two_inputs), rel=1e-8)


def test_the_cycle_map_is_the_integrated_loop(two_inputs):
    # an independent oracle: the ODE integrated between the updates, each group refreshing its own input
    loop = sd.StaggeredLoop(two_inputs, phases=[0.6, 0.1])
    assert loop.groups == ((1,), (0,)) and loop.fractions == pytest.approx((0.5, 0.5))
    T, K = 1.3, two_inputs.K
    x, u = np.array([1.0, -0.5]), np.array([0.3, -0.2])
    z = np.concatenate([x, u])
    for group, gap in zip(loop.groups, np.array(loop.fractions) * T):
        u[list(group)] = -(K @ x)[list(group)]
        x = scipy.integrate.solve_ivp(lambda t, y: two_inputs.A @ y + u, (0, gap), x, rtol=1e-11, atol=1e-13).y[:, -1]
    np.testing.assert_allclose(loop.lifted_matrix(T) @ z, np.concatenate([x, u]), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(loop.lifted_matrix(T), loop.cycle_map(np.array(loop.fractions) * T), atol=1e-12)


def test_staggering_changes_the_exact_limit_of_the_classic_pair(two_inputs):
    even = sd.periodic_hold_limit(sd.StaggeredLoop(two_inputs))
    assert even.reason is sd.LimitReason.CROSSING
    assert sd.spectral_radius(sd.StaggeredLoop(two_inputs), 0.999 * even) < 1 < sd.spectral_radius(
        sd.StaggeredLoop(two_inputs), 1.001 * even)
    # a stability map over the phase: synchronous (0) and evenly staggered (0.5) differ
    limits = [sd.periodic_hold_limit(sd.StaggeredLoop(two_inputs, phases=[0.0, o])) for o in (0.0, 0.25, 0.5)]
    assert limits[0] == pytest.approx(sd.periodic_hold_limit(two_inputs), rel=1e-8)
    assert len({round(float(x), 6) for x in limits}) == 3


def _worst_pattern_radius(loop, shortest, delta, rng, trials=300, cycles=3):
    """The largest spectral radius of periodically repeated random (and extreme) gap patterns."""
    worst = 0.0
    p = loop.ngroups
    extremes = [np.full(p * cycles, v) for v in (shortest, delta)] + [
        np.where(np.arange(p * cycles) % 2 == 0, shortest, delta)]
    for gaps in extremes + [rng.uniform(shortest, delta, p * cycles) for _ in range(trials)]:
        M = np.eye(loop.nstates)
        for c in range(cycles):
            M = loop.cycle_map(gaps[c * p:(c + 1) * p]) @ M
        worst = max(worst, float(np.max(np.abs(np.linalg.eigvals(M)))))
    return worst


def test_a_certificate_holds_no_destabilising_pattern_and_rechecks(two_inputs):
    loop = sd.StaggeredLoop(two_inputs)
    cert = sd.staggered_certificate(loop, 0.9, shortest=0.45)
    assert cert.certified and cert.form is sd.Form.STAGGERED
    assert cert.matrices["P"].shape == (8, 8) and "cyclic order" in cert.claim and "0.45" in cert.claim
    assert _worst_pattern_radius(loop, 0.45, 0.9, np.random.default_rng(0)) < 1
    assert sd.verify_certificate(loop, cert).certified
    # its matrices prove their own interval only, and only for this loop
    assert not sd.verify_certificate(loop, dataclasses.replace(cert, delta=1.2)).certified
    P = cert.matrices["P"].copy()
    P[:4, :4] *= 3.0
    assert not sd.verify_certificate(loop, dataclasses.replace(cert, matrices={"P": P})).certified


def test_a_certificate_never_beyond_the_exact_periodic_gap(two_inputs):
    loop = sd.StaggeredLoop(two_inputs)
    gap = sd.periodic_hold_limit(loop) / loop.ngroups  # equal gaps of this length are periodically unstable beyond
    assert not sd.staggered_certificate(loop, 1.02 * gap, shortest=0.9 * gap).certified


def test_the_certificate_does_not_depend_on_the_time_unit(two_inputs):
    loop = sd.StaggeredLoop(two_inputs)
    ms = sd.SampledDataSystem(control.ss(two_inputs.A / 1000, two_inputs.B / 1000, np.eye(2), 0), two_inputs.K)
    a = sd.staggered_certificate(loop, 0.8, shortest=0.4)
    b = sd.staggered_certificate(sd.StaggeredLoop(ms), 800.0, shortest=400.0)
    assert a.certified and b.certified and b.delta == 800.0
    assert b.margin == pytest.approx(a.margin, rel=1e-6)


@pytest.mark.parametrize("make, msg", [
    (lambda s: sd.StaggeredLoop(s, phases=[0.0]), r"phases must be 2 fractions"),
    (lambda s: sd.StaggeredLoop(s, phases=[0.0, 1.0]), r"phases must be 2 fractions"),
    (lambda s: sd.StaggeredLoop(s, groups=[[0], [0]]), r"every input index 0..1 exactly once"),
    (lambda s: sd.StaggeredLoop(s, groups=[[0, 2]]), r"groups\[0\] must be input indices"),
    (lambda s: sd.StaggeredLoop("plant"), r"system must be a sampledata.SampledDataSystem"),
    (lambda s: sd.staggered_certificate(sd.StaggeredLoop(s), 0.5, shortest=0.0), r"shortest must be > 0"),
    (lambda s: sd.staggered_certificate(sd.StaggeredLoop(s), 0.5, shortest=0.6), r"shortest=0.6 exceeds delta"),
    (lambda s: sd.staggered_certificate(s, 0.5, shortest=0.2), r"loop must be a sampledata.StaggeredLoop"),
    (lambda s: sd.StaggeredLoop(s).cycle_map([1.0]), r"gaps must be 2 times"),
    (lambda s: sd.spectral_radius(sd.StaggeredLoop(s), 1.0, reaction_delay=0.1), r"reaction_delay is not supported"),
])
def test_bad_input(two_inputs, make, msg):
    with pytest.raises(ValueError, match=msg):
        make(two_inputs)


def test_the_ring_s_rotation_proposes_what_every_phase_verifies():
    import traffic

    ring = traffic.RingRoad(n=8, length=160.0, guided=[2, 6])
    loop = sd.StaggeredLoop(ring.sampled_data(ring.h2_controller()))
    R = ring.rotation()
    by_symmetry = sd.staggered_certificate(loop, 0.5, shortest=0.25, symmetry=R)
    general = sd.staggered_certificate(loop, 0.5, shortest=0.25)
    assert by_symmetry.certified and general.certified and by_symmetry.stats.solver == "DENSE"
    assert sd.verify_certificate(loop, by_symmetry).certified
    limit = sd.staggered_hold_limit(loop, 0.01, symmetry=R)
    assert limit.certified and limit.delta <= limit.upper == pytest.approx(sd.periodic_hold_limit(loop) / 2)
    # not a symmetry: of a ring whose guided vehicles are not evenly spaced, or of drivers who differ
    assert traffic.RingRoad(n=8, length=160.0, guided=[2, 5]).rotation() is None
    with pytest.raises(ValueError, match="it is not a symmetry of the cycle"):
        sd.staggered_certificate(loop, 0.5, shortest=0.25, symmetry=np.eye(loop.nstates)[::-1])
