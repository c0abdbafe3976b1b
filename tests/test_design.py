"""lqrd, the exact held cost, and the cheapest gain certified for a hold."""

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import sampledata as sd

PLANT = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
Q, R = np.diag([1.0, 0.5]), np.eye(1)


def test_lqrd_tends_to_lqr_as_the_hold_vanishes():
    K, _, _ = control.lqr(PLANT, Q, R)
    np.testing.assert_allclose(sd.lqrd(PLANT, Q, R, 1e-5).K, K, rtol=1e-4)


def test_lqrd_is_dlqr_on_the_exact_discretisation():
    res = sd.lqrd(PLANT, Q, R, 1.3)
    Kd, S, E = control.dlqr(res.Phi, res.Gamma, res.Qd, res.Rd, res.Nd)
    np.testing.assert_allclose(res.K, Kd, rtol=1e-9)
    np.testing.assert_allclose(res.S, S, rtol=1e-9)
    # The exact discretisation of the plant is python-control's zero-order hold.
    zoh = control.sample_system(PLANT, 1.3, method="zoh")
    np.testing.assert_allclose(res.Phi, zoh.A, atol=1e-12)
    np.testing.assert_allclose(res.Gamma, zoh.B, atol=1e-12)
    assert np.max(np.abs(res.E)) < 1
    assert sd.spectral_radius(sd.SampledDataSystem(PLANT, res.K), 1.3) < 1


def test_discretised_weights_match_quadrature():
    h = 0.9
    N = np.array([[0.1], [-0.2]])
    _, _, Qd, Rd, Nd = sd.discretised_weights(PLANT.A, PLANT.B, Q, R, h, N)
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = PLANT.A, PLANT.B
    W = np.block([[Q, N], [N.T, R]])
    ts = np.linspace(0.0, h, 2001)
    quad = scipy.integrate.simpson([scipy.linalg.expm(M.T * t) @ W @ scipy.linalg.expm(M * t) for t in ts], x=ts,
                                   axis=0)
    np.testing.assert_allclose(np.block([[Qd, Nd], [Nd.T, Rd]]), quad, atol=1e-10)


def simulated_cost(sys, h, x0, horizon=120.0, substeps=400):
    """Plain quadrature of the continuous cost along an exact ZOH trajectory."""
    A, B, K = sys.A, sys.B, sys.K
    dt = h / substeps
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 3))]]) * dt)
    x, total = np.array(x0, dtype=float), 0.0
    for _ in range(int(round(horizon / h))):
        u = -K @ x
        xs = [x]
        for _ in range(substeps):
            x = E[:2, :2] @ x + E[:2, 2:] @ u
            xs.append(x)
        xs = np.array(xs)
        integrand = np.einsum("ti,ij,tj->t", xs, Q, xs) + float(u @ R @ u)
        total += scipy.integrate.simpson(integrand, dx=dt)
    return total


@pytest.mark.parametrize("h", [0.4, 1.5])
def test_held_cost_matches_a_fine_simulation(h):
    sys = sd.SampledDataSystem(PLANT, sd.lqrd(PLANT, Q, R, 1.0).K)
    exact = sd.held_cost(sys, Q, R, h)
    sim = sum(simulated_cost(sys, h, e) for e in np.eye(2))
    assert exact == pytest.approx(sim, rel=1e-6)


def test_lqrd_gain_is_the_cheapest_held_gain():
    # Optimality is the oracle: no other gain held for h costs less, from any initial state.
    h = 1.2
    best = sd.lqrd(PLANT, Q, R, h)
    sys = sd.SampledDataSystem(PLANT, best.K)
    assert sd.held_cost(sys, Q, R, h) == pytest.approx(np.trace(best.S), rel=1e-9)
    rng = np.random.default_rng(1)
    others = [control.lqr(PLANT, Q, R)[0], sd.lqrd(PLANT, Q, R, 0.3).K]
    others += [best.K * (1 + 0.2 * rng.normal(size=best.K.shape)) for _ in range(20)]
    for K in others:
        for X0 in (np.eye(2), np.diag([1.0, 0.0]), np.diag([0.0, 1.0])):
            assert sd.held_cost(sys, Q, R, h, X0) <= sd.held_cost(sd.SampledDataSystem(PLANT, K), Q, R, h, X0) + 1e-9


def test_optimal_held_cost_grows_under_coarser_holds():
    # Inputs held for 2h are inputs held for h: the optimum can only rise (dyadic monotonicity),
    # and the continuous LQR cost is below every held one.
    _, S, _ = control.lqr(PLANT, Q, R)
    costs = [np.trace(sd.lqrd(PLANT, Q, R, h).S) for h in (0.25, 0.5, 1.0, 2.0, 4.0)]
    assert np.trace(S) <= costs[0]
    assert all(a <= b for a, b in zip(costs, costs[1:]))


def test_held_cost_is_infinite_where_the_held_loop_is_unstable(classic):
    assert sd.held_cost(classic, Q, R, 1.8) == math.inf  # beyond the periodic limit 1.7294 s
    assert math.isfinite(sd.held_cost(classic, Q, R, 1.7))


@pytest.mark.parametrize("kwargs, msg", [({"R": np.zeros((1, 1))}, "R must be symmetric positive definite"),
                                         ({"Q": np.eye(3)}, r"Q has shape \(3, 3\)"),
                                         ({"h": 0.0}, "h must be > 0")])
def test_lqrd_bad_input(kwargs, msg):
    args = {"Q": Q, "R": R, "h": 1.0, **kwargs}
    with pytest.raises(ValueError, match=msg):
        sd.lqrd(PLANT, args["Q"], args["R"], args["h"])


def test_design_for_a_hold_is_certified_and_cheapest_of_the_certified():
    hold = 3.0  # beyond the classic gain's periodic limit 1.73 s
    design = sd.design_for_hold(PLANT, Q, R, hold)
    assert design.certified and design.certificate.form is sd.Form.PROP2
    sys = sd.SampledDataSystem(PLANT, design.K)
    assert sd.lk_certificate(sys, hold).certified  # re-check
    assert sd.periodic_hold_limit(sys) >= hold
    assert design.cost == pytest.approx(sd.held_cost(sys, Q, R, hold))
    # Every cheaper candidate was examined and not certified.
    for d, s, exact, cost, status in design.candidates:
        if cost < design.cost:
            assert status not in (None, "CERTIFIED")
    costs = [c[3] for c in design.candidates]
    assert costs == sorted(costs)


def test_long_holds_of_an_unstable_plant_keep_the_weights_positive():
    # Van Loan's single exponential cancels catastrophically here (an indefinite cost on
    # the OVM ring at 45 s); the doubled pieces stay positive semidefinite and accurate.
    A = np.array([[0.5, 1.0], [0.0, 0.3]])
    B = np.array([[0.0], [1.0]])
    h = 40.0
    _, _, Qd, Rd, Nd = sd.discretised_weights(A, B, Q, R, h)
    Wd = np.block([[Qd, Nd], [Nd.T, Rd]])
    assert np.linalg.eigvalsh(Wd).min() > 0
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = A, B
    W = scipy.linalg.block_diag(Q, R)
    ts = np.linspace(0.0, h, 40001)
    quad = scipy.integrate.simpson([scipy.linalg.expm(M.T * t) @ W @ scipy.linalg.expm(M * t) for t in ts], x=ts,
                                   axis=0)
    np.testing.assert_allclose(Wd, quad, rtol=1e-6)
    plant = control.ss(A, B, np.eye(2), 0)
    gain = sd.lqrd(plant, Q, R, 20.0)  # the plant grows by e^10 per hold
    cost = sd.held_cost(sd.SampledDataSystem(plant, gain.K), Q, R, 20.0)
    assert cost > 0 and cost == pytest.approx(np.trace(gain.S), rel=1e-6)
    # At e^20 per hold the Riccati solver's answer fails its residual: said, not returned.
    with pytest.raises(sd.IllConditionedError, match="relative residual"):
        sd.lqrd(plant, Q, R, h)


def test_the_old_spellings_warn_and_agree(classic):
    # issue 21: held_cost takes lqrd's order (sys, Q, R, h); 0.1's (sys, h, Q, R) warns for one release
    Q, R = np.eye(2), np.eye(1)
    new = sd.held_cost(classic, Q, R, 1.2)
    with pytest.warns(DeprecationWarning, match="held_cost"):
        assert sd.held_cost(classic, 1.2, Q, R) == new
    one = sd.SampledDataSystem(control.ss([[-1.0]], [[1.0]], [[1.0]], 0), [[0.5]])
    assert sd.held_cost(one, [[2.0]], 1.0, 0.5) == sd.held_cost(one, np.eye(1) * 2, np.eye(1), 0.5)
    with pytest.raises(sd.InvalidValueError, match="ambiguous"):
        sd.held_cost(one, 2.0, 1.0, 0.5)
    with pytest.warns(DeprecationWarning, match="grid_size"):
        old = sd.lifted_certificate(classic, 1.6, grid=6)
    assert old.grid == sd.lifted_certificate(classic, 1.6, grid_size=6).grid and len(old.grid) >= 6
    with pytest.raises(ValueError, match="grid_size must be an integer >= 2"):
        sd.lifted_certificate(classic, 1.0, grid_size=1)
    with pytest.warns(DeprecationWarning, match="delta"):
        design = sd.design_for_hold(PLANT, Q, R, hold=1.0, max_certificates=1)
    assert design.delta == design.hold == 1.0
    with pytest.raises(sd.InvalidValueError, match="delta, the longest hold"):
        sd.design_for_hold(PLANT, Q, R)


@pytest.mark.parametrize("sigma", [0.3, 0.5, 0.7])
def test_the_held_cost_with_a_reaction_delay_matches_a_hybrid_simulation(classic, sigma):
    # instructions u_k = -K x(k h) act on [k h + sigma, (k + 1) h + sigma); the input is 0 before the first
    import scipy.integrate

    h, x0, T = 0.5, np.array([1.0, -0.5]), 80.0
    Q, R = np.diag([1.0, 0.5]), np.array([[2.0]])
    A, B, K = classic.A, np.array([[0.0], [0.1]]), np.array([[3.75, 11.5]])
    assert sd.spectral_radius(classic, h, reaction_delay=sigma) < 1
    events = sorted({k * h for k in range(int(T / h) + 1)} | {k * h + sigma for k in range(int(T / h))})
    events = [t for t in events if t <= T]
    x, J, u, pending = x0.copy(), 0.0, np.zeros(1), {}
    for t0, t1 in zip(events[:-1], events[1:]):
        k = round(t0 / h)
        if abs(t0 - k * h) < 1e-12:
            pending[round((k * h + sigma) / h * 1e6)] = -K @ x
        key = round(t0 / h * 1e6)
        if key in pending:
            u = pending.pop(key)

        def rhs(t, y, u=u):
            xs = y[:2]
            return np.concatenate([A @ xs + B @ u, [xs @ Q @ xs + u @ R @ u]])

        sol = scipy.integrate.solve_ivp(rhs, (t0, t1), np.concatenate([x, [0.0]]), rtol=1e-11, atol=1e-13)
        x, J = sol.y[:2, -1], J + sol.y[2, -1]
    exact = sd.held_cost(classic, Q, R, h, np.outer(x0, x0), reaction_delay=sigma)
    assert exact == pytest.approx(J, rel=1e-6)
    assert exact != pytest.approx(sd.held_cost(classic, Q, R, h, np.outer(x0, x0)), rel=1e-3)  # the delay costs
