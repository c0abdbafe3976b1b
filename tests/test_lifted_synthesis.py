"""Lifted synthesis and the guaranteed cost: the structured solver, the bound's soundness, the designs."""

import control
import numpy as np
import pytest

import sampledata as sd
from sampledata.cost import discretised_weights
from sampledata.lmi.dense import Block, Stacked, _StackedOperator
from sampledata.lmi.lifted_synthesis import synthesis_blocks
from sampledata.lmi.solve import DENSE, solve_blocks
from sampledata.results import Status


def _plant():
    # the classic benchmark's plant (Fridman 2010, Automatica 46)
    return control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)


def test_stacked_schur_complement_is_the_adjoint_of_the_scaled_operator():
    rng = np.random.default_rng(0)
    n, m = 3, 2
    unknown = Stacked(((n, True), (m, False), (n, True)), n)
    p = unknown.rows

    def terms(N):
        return tuple((rng.normal(size=(p, N)), rng.normal(size=(n, N)), c) for c in (1.0, -0.5))

    blocks = [Block(terms(5), tau=1.0), Block(terms(5), tau=0.3), Block(terms(4), tau=1.0, C=np.eye(4))]
    op = _StackedOperator(unknown, blocks, np.zeros((p, n)), 1.0)
    W = [np.array([X @ X.T + np.eye(len(X)) for X in rng.normal(size=(len(g), g[0].size, g[0].size))])
         for g in op.groups]
    H = op.schur(W)
    brute = np.zeros_like(H)
    for i in range(op.b.size):
        e = np.zeros(op.b.size)
        e[i] = 1.0
        brute[:, i] = op.adjoint([Wg @ Ag @ Wg for Wg, Ag in zip(W, op.apply(e))])
    assert np.abs(H - brute).max() <= 1e-11 * np.abs(brute).max()
    # apply and adjoint are adjoint
    y = rng.normal(size=op.b.size)
    Z = [(lambda M: M + M.transpose(0, 2, 1))(rng.normal(size=C.shape)) for C in op.C]
    assert sum(np.vdot(a, z) for a, z in zip(op.apply(y), Z)) == pytest.approx(y @ op.adjoint(Z), rel=1e-12)


@pytest.mark.parametrize("weights", [False, True])
def test_the_structured_solver_matches_clarabel_on_the_synthesis_sdp(weights):
    plant = _plant()
    # in a time unit of 4 s, as the synthesis normalises it: in seconds Clarabel stops inaccurate
    A, B = 4 * plant.A, 4 * plant.B
    n, m = 2, 1
    hs = np.linspace(0.0, 0.25, 5)
    if weights:
        unknown = Stacked(((n, True), (m, False), (n, True)), n)
        goal = np.zeros((unknown.rows, n))
        goal[n + m:] = -np.eye(n)
        blocks = synthesis_blocks(A, B, hs, unknown, weights=(4 * np.eye(n), 4 * np.eye(m)), X0h=np.eye(n))
    else:
        unknown = Stacked(((n, True), (m, False)), n)
        goal = np.zeros((unknown.rows, n))
        blocks = synthesis_blocks(A, B, hs, unknown)
    ours = solve_blocks(unknown, blocks, goal, t_weight=1.0, solver=DENSE)
    theirs = solve_blocks(unknown, blocks, goal, t_weight=1.0, solver="CLARABEL")
    assert ours[0] is None and ours[1].raw_status == "optimal" and theirs[0] is None

    def value(X, t):
        return np.vdot(goal, X) + (0 if weights else t)

    assert value(ours[2], ours[3]) == pytest.approx(value(theirs[2], theirs[3]), rel=1e-5, abs=1e-7)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_the_structured_solver_does_not_depend_on_the_scale_of_the_objective(scale):
    # a weighted objective far from the constraints' norms (the initial covariance of states in
    # small units) once made the method stall from its start, P diverging: the start is scaled to the data
    plant = _plant()
    A, B, n, m = 4 * plant.A, 4 * plant.B, 2, 1
    unknown = Stacked(((n, True), (m, False), (n, True)), n)
    goal = np.zeros((unknown.rows, n))
    goal[n + m:] = -np.eye(n)
    blocks = synthesis_blocks(A, B, np.linspace(0.0, 0.25, 5), unknown,
                              weights=(4 * np.eye(n), 4 * np.eye(m)), X0h=np.eye(n))
    base = solve_blocks(unknown, blocks, goal, solver=DENSE)
    scaled = solve_blocks(unknown, blocks, scale * goal, solver=DENSE)
    assert base[1].raw_status == "optimal" and scaled[1].raw_status == "optimal"
    assert np.vdot(goal, scaled[2]) == pytest.approx(np.vdot(goal, base[2]), rel=1e-5)


def _pattern_cost(plant, K, Q, R, holds, P):
    """``sum_k Phi_k^T S(h_k) Phi_k + Phi_N^T P Phi_N`` for a finite hold sequence, a matrix of ``x0``.

    The guaranteed cost says it is at most ``P`` for every sequence, however short (the telescoped decrease).
    """
    A, B = plant.A, plant.B
    T = np.vstack([np.eye(A.shape[0]), -K])
    total, Phi = np.zeros_like(A, dtype=float), np.eye(A.shape[0])
    for h in holds:
        E, G, Qd, Rd, Nd = discretised_weights(A, B, Q, R, h)
        total += Phi.T @ T.T @ np.block([[Qd, Nd], [Nd.T, Rd]]) @ T @ Phi
        Phi = (E - G @ K) @ Phi
    return total + Phi.T @ P @ Phi


def _greedy_pattern(plant, K, Q, R, P, delta, steps=40):
    """Holds chosen one at a time from a grid to push ``cost so far + V(x_k)`` furthest above ``V(x_0)``."""
    A, B = plant.A, plant.B
    T = np.vstack([np.eye(A.shape[0]), -K])
    steps_of = []
    for h in np.linspace(delta / 20, delta, 20):
        E, G, Qd, Rd, Nd = discretised_weights(A, B, Q, R, h)
        steps_of.append((h, T.T @ np.block([[Qd, Nd], [Nd.T, Rd]]) @ T, E - G @ K))
    P_half = np.linalg.cholesky(np.linalg.inv(P))
    total, Phi, holds = np.zeros_like(P), np.eye(len(P)), []
    for _ in range(steps):
        def score(step):
            _, S, M = step
            return np.linalg.eigvalsh(P_half.T @ (total + Phi.T @ (S + M.T @ P @ M) @ Phi) @ P_half)[-1]
        h, S, M = max(steps_of, key=score)
        total, Phi = total + Phi.T @ S @ Phi, M @ Phi
        holds.append(h)
    return np.array(holds)


@pytest.mark.parametrize("seed", range(4))
def test_no_hold_pattern_exceeds_the_guaranteed_cost_on_random_plants(seed):
    rng = np.random.default_rng(seed)
    n = 3
    plant = control.ss(rng.normal(size=(n, n)), rng.normal(size=(n, 1)), np.eye(n), 0)
    Q, R = np.diag(rng.uniform(0.5, 2, n)), np.eye(1)
    K = sd.lqrd(plant, Q, R, 0.2).K
    sys = sd.SampledDataSystem(plant, K)
    delta = 0.7 * float(sd.lifted_hold_limit(sys, 0.05).delta)
    g = sd.guaranteed_cost(sys, Q, R, delta)
    assert g.certified
    # random, extreme and periodic patterns
    patterns = [rng.uniform(0, delta, 60) for _ in range(20)]
    patterns += [rng.choice([1e-3, delta], 60) for _ in range(20)]
    patterns += [np.full(60, h) for h in np.linspace(0.05, 1, 6) * delta]
    patterns.append(_greedy_pattern(plant, K, Q, R, g.P, delta))
    scale = np.linalg.norm(g.P, 2)
    for hs in patterns:
        assert np.linalg.eigvalsh(g.P - _pattern_cost(plant, K, Q, R, hs, g.P))[0] >= -1e-9 * scale
    # the search has teeth: 5 % below the bound, some pattern exceeds it
    assert any(np.linalg.eigvalsh(0.95 * g.P - _pattern_cost(plant, K, Q, R, hs, 0.95 * g.P))[0] < 0
               for hs in patterns)
    # and the bound is tight: the longest periodic hold comes within a few percent
    assert sd.held_cost(sys, Q, R, delta) <= g.bound <= 1.1 * sd.held_cost(sys, Q, R, delta)


def test_the_guaranteed_cost_is_the_held_cost_in_the_limit_of_short_holds():
    plant, Q, R = _plant(), np.eye(2), np.eye(1)
    K = sd.lqrd(plant, Q, R, 0.01).K
    sys = sd.SampledDataSystem(plant, K)
    g = sd.guaranteed_cost(sys, Q, R, 0.01)
    # continuous LQ cost of the loop: the Lyapunov equation of A - B K with Q + K'RK
    Acl = plant.A - plant.B @ K
    P = control.lyap(Acl.T, Q + K.T @ R @ K)
    assert g.certified and g.bound == pytest.approx(np.trace(P), rel=2e-2)
    assert g.bound >= sd.held_cost(sys, Q, R, 0.01)


def test_a_cost_bound_beyond_the_limit_is_not_certified(classic):
    # above the periodic limit (1.7294 s) no bound exists: the SDP is infeasible or its P fails
    g = sd.guaranteed_cost(classic, np.eye(2), np.eye(1), 1.8)
    assert not g.certified and g.bound == np.inf


@pytest.mark.parametrize("objective", ["margin", "cost"])
def test_lifted_designs_are_certified_and_below_their_exact_limit(objective):
    plant, Q, R = _plant(), np.eye(2), np.eye(1)
    for delta in (1.0, 4.0):
        res = sd.lifted_state_feedback(plant, delta, objective=objective, Q=Q, R=R)
        assert res.certified and res.certificate.form is sd.Form.LIFTED
        sys = sd.SampledDataSystem(plant, res.K)
        assert float(sd.periodic_hold_limit(sys)) >= delta
        if objective == "cost":
            # the worst periodic hold's cost is below the guaranteed bound, and near it
            assert sd.held_cost(sys, Q, R, delta) <= res.guaranteed_cost <= 1.01 * sd.held_cost(sys, Q, R, delta)


def test_the_cost_design_beats_lqrd_on_the_worst_case_bound():
    plant, Q, R = _plant(), np.eye(2), np.eye(1)
    delta = 4.0
    ours = sd.lifted_state_feedback(plant, delta, objective="cost", Q=Q, R=R)
    lq = sd.SampledDataSystem(plant, sd.lqrd(plant, Q, R, delta).K)
    theirs = sd.guaranteed_cost(lq, Q, R, delta)
    # lqrd is optimal for the periodic hold, the design for the worst pattern
    assert sd.held_cost(lq, Q, R, delta) <= sd.held_cost(sd.SampledDataSystem(plant, ours.K), Q, R, delta)
    assert ours.guaranteed_cost <= theirs.bound


def test_the_design_does_not_depend_on_the_time_unit():
    plant, Q, R = _plant(), np.eye(2), np.eye(1)
    a = sd.lifted_state_feedback(plant, 2.0, objective="cost", Q=Q, R=R)
    ms = control.ss(plant.A / 1000, plant.B / 1000, plant.C, 0)  # time in milliseconds
    b = sd.lifted_state_feedback(ms, 2000.0, objective="cost", Q=Q / 1000, R=R / 1000)
    assert np.allclose(a.K, b.K, rtol=1e-5)
    assert b.guaranteed_cost == pytest.approx(a.guaranteed_cost, rel=1e-6)


def test_bad_input_is_named():
    plant = _plant()
    with pytest.raises(sd.InvalidValueError, match="objective"):
        sd.lifted_state_feedback(plant, 1.0, objective="fast")
    with pytest.raises(sd.InvalidValueError, match="Q and R"):
        sd.lifted_state_feedback(plant, 1.0, objective="cost")
    with pytest.raises(sd.InvalidValueError, match="delta"):
        sd.lifted_state_feedback(plant, -1.0)
    with pytest.raises(ValueError, match="X0"):
        sd.guaranteed_cost(sd.SampledDataSystem(plant, [[1.0, 2.0]]), np.eye(2), np.eye(1), 1.0, X0=np.eye(3))


def test_an_unstable_loop_has_no_guaranteed_cost():
    sys = sd.SampledDataSystem(_plant(), [[-1.0, 0.0]])
    assert sd.guaranteed_cost(sys, np.eye(2), np.eye(1), 0.5).status is Status.UNSTABLE_LOOP


def test_random_hold_design_is_the_least_expected_cost_and_simulates_to_it():
    import scipy.stats as st
    plant, Q, R = _plant(), np.eye(2), np.eye(1)
    discrete = sd.Holds.discrete([1.0, 3.0], [0.5, 0.5])
    res = sd.random_hold_state_feedback(plant, discrete, Q, R)
    assert res.certified and res.radius < 1
    # a discrete distribution is used exactly: the SDP's bound is the gain's expected cost
    assert res.value == pytest.approx(res.expected_cost, rel=1e-6)
    for h in (0.5, 1.0, 2.0, 3.0, 5.0):  # no lqrd gain does better in expectation
        lq = sd.SampledDataSystem(plant, sd.lqrd(plant, Q, R, h).K)
        assert sd.expected_cost(lq, discrete, Q, R) >= res.expected_cost * (1 - 1e-6)
    # a continuous distribution: the gain's exact expected cost against a Monte Carlo run of its loop
    uniform = st.uniform(1.0, 3.0)
    res = sd.random_hold_state_feedback(plant, uniform, Q, R)
    rng = np.random.default_rng(3)
    samples = [np.trace(_pattern_cost(plant, res.K, Q, R, uniform.rvs(30, random_state=rng), np.zeros((2, 2))))
               for _ in range(120)]
    mean, se = np.mean(samples), np.std(samples) / np.sqrt(len(samples))
    assert abs(mean - res.expected_cost) <= 4 * se
