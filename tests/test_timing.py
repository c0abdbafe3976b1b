"""Timing as it is: responses for any holds, and mean-square stability and cost under random holds."""

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.stats

import sampledata as sd

from test_digital import PI, PLANT


def _lifted_samples(loop, holds, z0):
    z, out = np.asarray(z0, dtype=float), []
    for h in holds:
        z = loop.lifted_matrix(h) @ z
        out.append(z.copy())
    return np.array(out)


def test_a_response_agrees_with_the_lifted_maps_at_the_samples(classic):
    holds = np.random.default_rng(0).uniform(0.1, 1.6, 12)
    res = sd.simulate(classic, holds, [1.0, -0.5])
    assert isinstance(res, control.TimeResponseData)
    at = np.searchsorted(res.time, np.cumsum(holds) - 1e-12)
    assert np.allclose(res.states[:, at].T, _lifted_samples(classic, holds, [1.0, -0.5]), rtol=1e-9, atol=1e-12)
    # between samples: the held input, against a quadrature of the ODE over the first hold
    t = res.time[(res.time > 0) & (res.time < holds[0])][3]
    u = -np.array([[3.75, 11.5]]) @ np.array([1.0, -0.5])
    sol = scipy.integrate.solve_ivp(lambda s, x: classic.A @ x + np.array([0.0, 0.1]) * u[0], (0, t), [1.0, -0.5],
                                    rtol=1e-12, atol=1e-14)
    assert np.allclose(res.states[:, res.time == t].ravel(), sol.y[:, -1], atol=1e-9)


def test_a_digital_loop_and_a_constant_delay_agree_with_their_maps(classic):
    loop = sd.DigitalLoop(PLANT, PI)
    holds = [0.1, 0.15, 0.12, 0.2, 0.1]
    z0 = np.array([1.0, 0.5, -0.2])
    res = sd.simulate(loop, holds, z0)
    at = np.searchsorted(res.time, np.cumsum(holds) - 1e-12)
    assert np.allclose(res.states[:, at].T, _lifted_samples(loop, holds, z0)[:, :2], atol=1e-10)
    # a constant delay of 0.3 s with periodic holds of 0.5 s: the delayed lifted map, nothing pending at first
    res = sd.simulate(classic, [0.5] * 8, [1.0, -0.5], reaction_delay=0.3)
    Phi = classic.delayed_lifted_matrix(0.5, 0.3)
    z = np.array([1.0, -0.5, 0.0])
    for k in range(8):
        z = Phi @ z
        t = 0.5 * (k + 1)
        assert np.allclose(res.states[:, np.argmin(abs(res.time - t))], z[:2], atol=1e-10)
    # per-update delays: a late instruction overtaken by the next one never acts
    res = sd.simulate(classic, [0.5, 0.5], [1.0, -0.5], reaction_delay=[0.8, 0.1])
    assert np.allclose(res.inputs[:, res.time < 0.6], 0.0)  # nothing acted before 0.6
    first = -np.array([3.75, 11.5]) @ np.array([1.0, -0.5])
    assert not np.any(np.isclose(res.inputs.ravel(), first)) and np.any(res.inputs != 0)


def test_bad_timing_is_refused(classic):
    with pytest.raises(sd.InvalidValueError, match="holds must be"):
        sd.simulate(classic, [0.5, -1.0], [1.0, 0.0])
    with pytest.raises(sd.InvalidValueError, match="reaction_delay must be >= 0"):
        sd.simulate(classic, [0.5, 0.5], [1.0, 0.0], reaction_delay=[0.1])
    with pytest.raises(sd.InvalidValueError, match=r"x0 has shape \(3,\)"):
        sd.simulate(classic, [0.5], [1.0, 0.0, 0.0])
    with pytest.raises(sd.InvalidValueError, match="probabilities >= 0 summing to 1"):
        sd.mean_square_radius(classic, sd.Holds.discrete([0.5, 1.0], [0.5, 0.6]))
    with pytest.raises(sd.InvalidValueError, match=r"distribution on \(0, inf\); its support starts at 0"):
        sd.mean_square_radius(classic, scipy.stats.randint(0, 3))  # a hold of 0
    with pytest.raises(sd.InvalidValueError, match="family must be"):
        sd.mean_square_hold_limit(classic, "gamma")
    with pytest.raises(sd.InvalidValueError, match=r"spread must be in \(0, 1\]"):
        sd.mean_square_hold_limit(classic, spread=1.5)


def test_a_point_mass_is_the_periodic_hold(classic):
    Q, R = np.eye(2), np.eye(1)
    for h in (0.5, 1.5):
        r = sd.mean_square_radius(classic, sd.Holds.periodic(h))
        assert r == pytest.approx(sd.spectral_radius(classic, h) ** 2, rel=1e-10) and r.kind is sd.AnswerKind.EXACT
        assert sd.expected_cost(classic, sd.Holds.periodic(h), Q, R) == pytest.approx(
            sd.held_cost(classic, Q, R, h), rel=1e-9)
    beyond = sd.expected_cost(classic, sd.Holds.periodic(1.8), Q, R)  # beyond the periodic limit
    assert beyond == np.inf and beyond.verdict is sd.Verdict.UNSTABLE


def test_the_classic_loops_mean_square_limits():
    # Issue 23's figures, measured there with an independent quadrature of E[Phi (x) Phi]: uniform on [0, a] about
    # 2.47 s, on [a/2, a] about 2.19 s, exponential holds of mean about 0.73 s (the worst case is 1.729 s)
    classic = sd.SampledDataSystem(control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0), [[3.75, 11.5]])
    assert sd.mean_square_hold_limit(classic, "uniform") == pytest.approx(2.47, abs=0.01)
    assert sd.mean_square_hold_limit(classic, "uniform", spread=0.5) == pytest.approx(2.19, abs=0.01)
    assert sd.mean_square_hold_limit(classic, "exponential") == pytest.approx(0.73, abs=0.01)


@pytest.mark.parametrize("dist", [scipy.stats.uniform(0.0, 2.4), scipy.stats.expon(scale=0.7),
                                  scipy.stats.truncnorm(-2, 2, loc=1.0, scale=0.3)])
def test_the_enclosure_is_tight_and_holds_an_adaptive_quadrature(classic, dist):
    # the oracle: E[Phi (x) Phi] by scipy's adaptive quadrature on the Kronecker entries, its spectral radius
    lo, hi = dist.support()
    def integrand(h):
        P = classic.lifted_matrix(h)
        return dist.pdf(h) * np.kron(P, P)
    M, _ = scipy.integrate.quad_vec(integrand, max(lo, 1e-12), hi, epsabs=1e-13, epsrel=1e-12)
    truth = float(max(abs(np.linalg.eigvals(M))))
    r = sd.mean_square_radius(classic, sd.Holds.random(dist))
    assert r.upper - r.lower <= 1e-9 * truth
    assert r.lower - 1e-9 <= truth <= r.upper + 1e-9
    assert r == pytest.approx(truth, rel=1e-8)


@pytest.mark.parametrize("holds, probs", [((0.5, 2.0), (0.6, 0.4)), ((0.5, 2.0), (0.3, 0.7))])
def test_the_second_moment_and_the_cost_against_monte_carlo(classic, holds, probs):
    rng = np.random.default_rng(1)
    runs, steps = 10_000, 12
    Phis = np.array([classic.lifted_matrix(h) for h in holds])
    radius = sd.mean_square_radius(classic, sd.Holds.discrete(holds, probs))
    x0 = np.array([1.0, -0.5])
    X = np.outer(x0, x0)
    for _ in range(steps):  # the exact second moment
        X = sum(p * P @ X @ P.T for p, P in zip(probs, Phis))
    picks = rng.choice(len(holds), size=(steps, runs), p=probs)
    Z = np.tile(x0, (runs, 1))
    for k in range(steps):
        Z = np.einsum("rij,rj->ri", Phis[picks[k]], Z)
    sq = np.sum(Z**2, axis=1)
    assert abs(sq.mean() - np.trace(X)) <= 5 * sq.std() / np.sqrt(runs)
    # the exact second moment grows, in the long run, at the rate of the mean-square radius
    traces = []
    for _ in range(120):
        X = sum(p * P @ X @ P.T for p, P in zip(probs, Phis))
        traces.append(np.trace(X))
    assert traces[-1] / traces[-2] == pytest.approx(radius, rel=1e-3)
    assert (traces[-1] > x0 @ x0) == (radius > 1)
    if radius < 1:  # the expected cost, every hold's exact cost summed until the state has died out
        Q, R = np.eye(2), np.eye(1)
        B, L = np.array([[0.0], [0.1]]), -np.array([[3.75, 11.5]])
        E = np.vstack([np.eye(2), L])
        C = []
        for h in holds:
            _, _, Qd, Rd, Nd = sd.discretised_weights(classic.A, B, Q, R, h)
            C.append(E.T @ np.block([[Qd, Nd], [Nd.T, Rd]]) @ E)
        C = np.array(C)
        picks = rng.choice(len(holds), size=(200, runs), p=probs)
        Z, J = np.tile(x0, (runs, 1)), np.zeros(runs)
        for k in range(200):
            J += np.einsum("ri,rij,rj->r", Z, C[picks[k]], Z)
            Z = np.einsum("rij,rj->ri", Phis[picks[k]], Z)
        exact = sd.expected_cost(classic, sd.Holds.discrete(holds, probs), Q, R, np.outer(x0, x0))
        assert abs(J.mean() - exact) <= 5 * J.std() / np.sqrt(runs)
    else:
        assert sd.expected_cost(classic, sd.Holds.discrete(holds, probs), np.eye(2), np.eye(1)) == np.inf


def test_a_destabilising_pattern_is_found_where_no_periodic_hold_fails(classic):
    # The robustness tutorial's hand-found pattern, found by the search: with a delay of 0.3 s every periodic hold up
    # to 2.46 s is stable, yet holds in [0.3, 1.5] repeated as a pattern are not.
    pattern = sd.destabilising_pattern(classic, 1.5, reaction_delay=0.3)
    assert pattern.destabilising and all(0.3 <= h <= 1.5 for h in pattern.holds) and len(pattern.holds) > 1
    assert all(sd.spectral_radius(classic, h, reaction_delay=0.3) < 1 for h in pattern.holds)
    beyond = sd.destabilising_pattern(classic, 1.8)
    assert beyond.destabilising and beyond.holds == (1.8,)  # beyond the periodic limit one hold suffices
    assert beyond.radius == pytest.approx(sd.spectral_radius(classic, 1.8), rel=1e-12)
    assert "destabilising" in str(pattern)


@pytest.mark.parametrize("case", ["static", "delayed", "digital"])
def test_no_pattern_in_a_certified_box_destabilises(classic, case):
    # every certificate claims every pattern of holds in its box: the search is an independent check of the claim
    if case == "static":
        loop, kw = classic, {}
    elif case == "delayed":
        loop, kw = classic, {"reaction_delay": 0.3}
    else:
        loop, kw = sd.DigitalLoop(PLANT, PI), {}
    res = sd.lifted_hold_limit(loop, **kw)
    assert res.certified
    cert = res.certificate
    pattern = sd.destabilising_pattern(loop, res.delta, shortest=cert.shortest_hold or None, **kw)
    assert not pattern.destabilising


def test_the_pattern_search_keeps_its_budget_and_refuses_bad_boxes(classic):
    small = sd.destabilising_pattern(classic, 1.6, max_products=10, refine=0)
    assert small.searched == 10
    with pytest.raises(sd.InvalidValueError, match=r"shortest must be in \[reaction_delay, delta\]"):
        sd.destabilising_pattern(classic, 1.0, reaction_delay=0.3, shortest=0.2)
    with pytest.raises(sd.InvalidValueError, match="length must be an integer >= 1"):
        sd.destabilising_pattern(classic, 1.0, length=0)


def test_markov_timing_modes(classic):
    # Jitterbug's model: a chain of timing modes, each with its hold distribution
    Q, R = np.eye(2), np.eye(1)
    mix = sd.Holds.discrete([0.5, 1.9], [0.7, 0.3])
    iid = sd.TimingModes((0.5, 1.9), [[0.7, 0.3], [0.7, 0.3]], initial=[0.7, 0.3])
    # rows all equal: the modes are drawn independently, which is the mixture
    assert sd.mean_square_radius(classic, iid) == pytest.approx(sd.mean_square_radius(classic, mix), rel=1e-9)
    assert sd.expected_cost(classic, iid, Q, R) == pytest.approx(sd.expected_cost(classic, mix, Q, R), rel=1e-9)
    # strict alternation of two holds: the periodic pattern (h1, h2), its radius per sample and its exact cost
    alt = sd.TimingModes((sd.Holds.periodic(0.5), sd.Holds.periodic(1.9)), [[0.0, 1.0], [1.0, 0.0]],
                         initial=[1.0, 0.0])
    P1, P2 = classic.lifted_matrix(0.5), classic.lifted_matrix(1.9)
    per_pair = max(abs(np.linalg.eigvals(P2 @ P1)))
    assert sd.mean_square_radius(classic, alt) == pytest.approx(per_pair, rel=1e-9)
    B, L = np.array([[0.0], [0.1]]), -np.array([[3.75, 11.5]])
    E = np.vstack([np.eye(2), L])
    C = {}
    for h in (0.5, 1.9):
        _, _, Qd, Rd, Nd = sd.discretised_weights(classic.A, B, Q, R, h)
        C[h] = E.T @ np.block([[Qd, Nd], [Nd.T, Rd]]) @ E
    x0 = np.array([1.0, -0.5])
    z, J = x0.copy(), 0.0
    for k in range(400):
        h = 0.5 if k % 2 == 0 else 1.9
        J += z @ C[h] @ z
        z = classic.lifted_matrix(h) @ z
    assert sd.expected_cost(classic, alt, Q, R, np.outer(x0, x0)) == pytest.approx(J, rel=1e-9)
    with pytest.raises(sd.InvalidValueError, match="transition must have rows"):
        sd.TimingModes((0.5, 1.9), [[0.5, 0.6], [1.0, 0.0]])
    with pytest.raises(sd.DimensionError, match=r"transition has shape \(1, 1\); expected \(2, 2\)"):
        sd.TimingModes((0.5, 1.9), [[1.0]])


def test_observed_holds_scaled_to_a_mean(classic):
    # one observed hold scaled to mean a is the periodic hold a: its mean-square limit is the periodic limit
    exact = float(sd.periodic_hold_limit(classic))
    assert sd.mean_square_hold_limit(classic, sd.HoldFamily.scaled([0.7])) == pytest.approx(exact, rel=1e-5)
    # observed holds with a spread: the limit of their mean lies where the scaled sample set reaches radius 1
    observed = np.array([0.6, 1.0, 1.4])
    a = sd.mean_square_hold_limit(classic, sd.HoldFamily.scaled(observed))
    assert a.parameter == "mean hold" and a.mean_hold == float(a)
    assert sd.mean_square_radius(classic, sd.Holds.observed(observed * (a / observed.mean()))) == pytest.approx(
        1.0, abs=1e-4)
    with pytest.warns(DeprecationWarning, match=r"sd.HoldFamily.scaled\(samples\)"):
        assert sd.mean_square_hold_limit(classic, observed) == pytest.approx(float(a), rel=1e-12)
    with pytest.raises(sd.InvalidValueError, match="family as observed holds"):
        sd.mean_square_hold_limit(classic, [0.5, -1.0])


def test_a_constant_delay_and_one_hold_give_the_delayed_periodic_answers(classic):
    Q, R = np.eye(2), np.eye(1)
    for h, sigma in ((1.0, 0.3), (0.6, 0.6)):
        assert sd.mean_square_radius(classic, sd.Holds.periodic(h), reaction_delay=sigma) == pytest.approx(
            sd.spectral_radius(classic, h, reaction_delay=sigma) ** 2, rel=1e-9)
        assert sd.expected_cost(classic, sd.Holds.periodic(h), Q, R,
                                reaction_delay=sd.Delay.discrete([sigma], [1.0])) == pytest.approx(
            sd.held_cost(classic, Q, R, h, reaction_delay=sigma), rel=1e-9)


def test_random_delays_against_the_simulated_response_and_monte_carlo(classic):
    from sampledata.cost import delayed_step_cost as _delayed_step_cost
    from sampledata.lmi.jitter import JitterFamily

    holds, hp = np.array([0.6, 1.2]), np.array([0.5, 0.5])
    delays, dp = np.array([0.1, 0.4]), np.array([0.7, 0.3])
    Q, R = np.eye(2), np.eye(1)
    B, L = np.array([[0.0], [0.1]]), -np.array([[3.75, 11.5]])
    family = JitterFamily(classic)
    Ex, old, late = np.eye(2, 3), np.eye(1, 3, 2), np.hstack([L, [[0.0]]])
    # the maps and the cost of one hold, against the exact response and the cost integrated along it
    rng = np.random.default_rng(5)
    hs, ts = rng.choice(holds, 8, p=hp), rng.choice(delays, 8, p=dp)
    x0 = np.array([1.0, -0.5])
    res = sd.simulate(classic, hs, x0, reaction_delay=ts, points_per_hold=400)
    z, J = np.array([*x0, 0.0]), 0.0
    for h, t in zip(hs, ts):
        C, x_next = _delayed_step_cost(classic.A, B, Q, R, None, h, t, Ex, old, late)
        J += z @ C @ z
        assert np.allclose(np.vstack([x_next, late]), family.maps(h, t)[0], atol=1e-12)  # the same map, two ways
        z = family.maps(h, t)[0] @ z
    assert np.allclose(res.states[:, -1], z[:2], atol=1e-10)
    x, u, time = res.states, np.asarray(res.inputs), res.time
    # x is smooth between events (trapezoids); u is constant from each instant to the next (exact sums)
    cost = np.trapezoid(np.sum(x * x, axis=0), time) + np.sum(u[:, :-1] ** 2 * np.diff(time))
    assert cost == pytest.approx(J, rel=1e-5)
    # Monte Carlo of the sampled chain (10,000 runs) against the expected cost's linear solve
    runs = 10_000
    pairs = [(h, t) for h in holds for t in delays]
    probs = np.outer(hp, dp).ravel()
    Phis = np.array([family.maps(h, t)[0] for h, t in pairs])
    Cs = np.array([_delayed_step_cost(classic.A, B, Q, R, None, h, t, Ex, old, late)[0] for h, t in pairs])
    picks = rng.choice(len(pairs), size=(150, runs), p=probs)
    Z, total = np.tile([*x0, 0.0], (runs, 1)), np.zeros(runs)
    for k in range(150):
        total += np.einsum("ri,rij,rj->r", Z, Cs[picks[k]], Z)
        Z = np.einsum("rij,rj->ri", Phis[picks[k]], Z)
    exact = sd.expected_cost(classic, sd.Holds.discrete(holds, hp), Q, R, np.outer(x0, x0),
                             reaction_delay=sd.Delay.discrete(delays, dp))
    assert abs(total.mean() - exact) <= 5 * total.std() / np.sqrt(runs)
    assert sd.mean_square_radius(classic, sd.Holds.discrete(holds, hp), reaction_delay=sd.Delay.discrete(delays, dp)
                                 ).stable


def test_delays_longer_than_a_hold_are_refused(classic):
    with pytest.raises(sd.InvalidValueError, match="every reaction delay must be at most every hold"):
        sd.mean_square_radius(classic, scipy.stats.uniform(0, 1), reaction_delay=0.1)
    with pytest.raises(sd.InvalidValueError, match="every reaction delay must be at most every hold"):
        sd.expected_cost(classic, sd.Holds.discrete([0.5, 1.0], [0.5, 0.5]), np.eye(2), np.eye(1),
                         reaction_delay=sd.Delay.observed([0.2, 0.7]))
    with pytest.raises(sd.InvalidValueError, match="reaction_delay must be a non-empty sequence of finite values >= 0"):
        sd.mean_square_radius(classic, sd.Holds.periodic(1.0), reaction_delay=sd.Delay.observed([-0.1]))
