"""Safe sets of held loops: sound against hold patterns searched for a violation, tight, and invariant."""

import dataclasses

import control
import numpy as np
import pytest
import scipy.linalg

import sampledata as sd
from sampledata.errors import DimensionError, InvalidValueError
from sampledata.results import Status


def _classic():
    # the classic benchmark (Fridman 2010, Automatica 46): exact periodic limit 1.7294 s
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5]])


BOX = (np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), np.array([1.0, 1.0, 0.5, 0.5]))


def _random_loop(seed):
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, 1))
    K, _, _ = control.lqr(A, B, np.eye(n), np.eye(1))
    sys = sd.SampledDataSystem(control.ss(A, B, np.eye(n), 0), K)
    H = np.vstack([np.eye(n), -np.eye(n), rng.normal(size=(2, n))])
    b = rng.uniform(0.5, 2.0, size=len(H))
    return sys, H, b, 0.8 * float(sd.periodic_hold_limit(sys))


def _worst_excursion(sys, H, b, x0, holds, points=24):
    """``max_i (H x(t))_i / b_i`` along the held trajectory, sampled inside every hold."""
    worst = np.max(H @ x0 / b)
    x = x0
    for h in holds:
        for tau in np.linspace(h / points, h, points):
            worst = max(worst, np.max(H @ (sys.lifted_matrix(tau) @ x) / b))
        x = sys.lifted_matrix(h) @ x
    return worst


def _greedy_holds(sys, H, b, x0, delta, steps=30):
    """Holds chosen one at a time from a grid to push the next update's state furthest towards a face."""
    grid = np.linspace(delta / 15, delta, 15)
    x, holds = x0, []
    for _ in range(steps):
        h = max(grid, key=lambda g: np.max(H @ (sys.lifted_matrix(g) @ x) / b))
        holds.append(h)
        x = sys.lifted_matrix(h) @ x
    return holds


@pytest.mark.parametrize("seed", range(3))
def test_no_hold_pattern_leaves_the_polytope_from_the_safe_set(seed):
    sys, H, b, delta = _random_loop(seed)
    safe = sd.largest_safe_set(sys, H, b, delta)
    assert safe.certified and safe.level > 0
    rng = np.random.default_rng(100 + seed)
    Pi = np.linalg.inv(safe.P)
    L = np.linalg.cholesky(Pi)
    i = safe.binding
    starts = [np.sqrt(safe.level) * Pi @ H[i] / np.sqrt(H[i] @ Pi @ H[i])]  # where the set touches its face
    for _ in range(40):
        u = rng.normal(size=sys.nstates)
        starts.append(np.sqrt(safe.level) * L @ (u / np.linalg.norm(u)))  # on the boundary of the set
    worst = 0.0
    for x0 in starts:
        assert safe.contains(0.999999 * x0)
        patterns = [rng.uniform(1e-3, delta, size=20), _greedy_holds(sys, H, b, x0, delta)]
        worst = max(worst, *(_worst_excursion(sys, H, b, x0, holds) for holds in patterns))
    assert 1 - 1e-9 <= worst <= 1 + 1e-9  # the face is reached, never crossed


def test_the_level_is_the_largest_for_its_certificate():
    sys = _classic()
    H, b = BOX
    safe = sd.safe_level(sys, H, b, 1.0)
    i = safe.binding
    Pi = np.linalg.inv(safe.P)
    x = np.sqrt(safe.level) * Pi @ H[i] / np.sqrt(H[i] @ Pi @ H[i])  # the point of the set furthest along row i
    assert H[i] @ x == pytest.approx(b[i], rel=1e-9)  # the level is shaved by 1e-10 against rounding
    assert H[i] @ x <= b[i]
    assert np.all(H @ x <= b * (1 + 1e-12))


def test_the_largest_ball_reaches_the_input_bound_on_the_classic_loop():
    # |u| = |K x| <= 2 on a ball of radius r needs r <= 2 / |K| (0.16534): the optimum reaches it
    sys = _classic()
    H, b = BOX
    given = sd.safe_level(sys, H, b, 1.0, input_bounds=[2.0])
    best = sd.largest_safe_set(sys, H, b, 1.0, input_bounds=[2.0])
    limit = 2.0 / np.linalg.norm(sys.K)
    assert best.certified and best.binding == len(b)  # the input row
    assert given.radius < best.radius <= limit
    assert best.radius == pytest.approx(limit, rel=1e-3)
    along = sd.largest_safe_set(sys, H, b, 1.0, shape=[1.0, 0.0], input_bounds=[2.0])
    # along x1 the face x1 <= 1 and |u| <= 2 allow 2 / 3.75; invariance allows somewhat less
    assert best.scale([1.0, 0.0]) < along.scale([1.0, 0.0]) <= min(b[0], 2.0 / 3.75)


@pytest.mark.parametrize("seed", range(3))
def test_the_chosen_certificate_is_never_smaller_than_the_plain_one(seed):
    sys, H, b, delta = _random_loop(seed)
    plain = sd.safe_level(sys, H, b, delta)
    best = sd.largest_safe_set(sys, H, b, delta)
    assert best.radius >= plain.radius * (1 - 1e-9)
    assert best.radius <= np.min(b / np.linalg.norm(H, axis=1)) * (1 + 1e-12)


def test_beyond_the_limit_nothing_is_safe():
    sys = _classic()
    H, b = BOX
    safe = sd.largest_safe_set(sys, H, b, 1.9)
    assert not safe.certified and safe.level == 0.0 and safe.radius == 0.0
    assert "not certified" in safe.summary()


def test_the_safe_set_does_not_depend_on_the_time_unit_or_the_coordinates():
    sys = _classic()
    H, b = BOX
    base = sd.largest_safe_set(sys, H, b, 1.0)
    # minutes: A, B times 60, holds divided by 60
    plant = control.ss(60 * sys.A, 60 * sys.B, np.eye(2), 0)
    minutes = sd.largest_safe_set(sd.SampledDataSystem(plant, sys.K), H, b, 1.0 / 60)
    assert minutes.radius == pytest.approx(base.radius, rel=1e-6)
    # x = T xt with T = diag(1000, 0.01): rows H T, the ball |x| <= r as the shape (T^T T)^-1
    T = np.diag([1000.0, 0.01])
    Ti = np.linalg.inv(T)
    plant = control.ss(Ti @ sys.A @ T, Ti @ sys.B, np.eye(2), 0)
    scaled = sd.largest_safe_set(sd.SampledDataSystem(plant, sys.K @ T), H @ T, b, 1.0, shape=Ti @ Ti.T)
    d = np.array([1.0, 1.0])
    assert scaled.scale(Ti @ d) == pytest.approx(base.scale(d), rel=1e-4)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(H=np.eye(3)), DimensionError, r"H has shape \(3, 3\)"),
    (dict(b=[1.0, 1.0]), DimensionError, "b has 2 entries; expected 4"),
    (dict(b=[1.0, 0.0, 1.0, 1.0]), InvalidValueError, "every entry of b must be > 0"),
    (dict(input_bounds=[0.0]), InvalidValueError, "input_bounds must hold 1 numbers > 0"),
    (dict(shape=[0.0, 0.0]), InvalidValueError, "direction must be nonzero"),
    (dict(shape=-np.eye(2)), InvalidValueError, "positive definite"),
    (dict(delta=-1.0), InvalidValueError, "delta"),
])
def test_bad_input_is_named(kwargs, error, match):
    H, b = BOX
    args = dict(H=H, b=b, delta=1.0) | kwargs
    with pytest.raises(error, match=match):
        sd.largest_safe_set(_classic(), **args)


def test_a_foreign_certificate_is_refused():
    sys = _classic()
    H, b = BOX
    prop2 = sd.lk_certificate(sys, 0.5)
    with pytest.raises(InvalidValueError, match="lifted Certificate"):
        sd.safe_level(sys, H, b, 1.0, certificate=prop2)
    short = sd.lifted_certificate(sys, 0.5)
    with pytest.raises(InvalidValueError, match="at least delta=1"):
        sd.safe_level(sys, H, b, 1.0, certificate=short)
    assert sd.safe_level(sys, H, b, 0.5, certificate=short).status is Status.CERTIFIED
    # a certificate's status is not evidence: one whose P was replaced is checked again and refused
    forged = dataclasses.replace(short, matrices={"P": np.diag([1.0, 1e-6])})
    assert forged.certified and not sd.safe_level(sys, H, b, 0.5, certificate=forged).certified


def _phi(sys, tau):
    return np.eye(sys.nstates) if tau == 0 else sys.lifted_matrix(tau)


def _output_reach(sys, safe, c, d, delta, points=400):
    """``(max over tau of sqrt(level f(tau)), the tau)``: the output ``c^T x + d^T u`` from the set, a fine grid."""
    Pi = np.linalg.inv(safe.P)
    best = (0.0, 0.0)
    for tau in np.linspace(0.0, delta, points):
        r = _phi(sys, tau).T @ c - sys.K.T @ d
        best = max(best, (float(np.sqrt(safe.level * r @ Pi @ r)), float(tau)))
    return best


@pytest.mark.parametrize("seed", range(2))
def test_an_output_between_updates_stays_bounded_and_its_bound_is_reached(seed):
    sys, H, b, delta = _random_loop(seed)
    rng = np.random.default_rng(200 + seed)
    c, d = rng.normal(size=sys.nstates), rng.normal(size=1)
    plain = sd.largest_safe_set(sys, H, b, delta)
    y = 0.5 * _output_reach(sys, plain, c, d, delta)[0]  # half the plain set's reach: the output binds
    safe = sd.largest_safe_set(sys, H, b, delta, output_bounds=(c[None, :], d[None, :], [y]))
    assert safe.certified and safe.binding == len(b)
    reach, tau = _output_reach(sys, safe, c, d, delta)
    assert reach <= y * (1 + 1e-9)
    assert reach >= y / np.sqrt(1 + 1e-3) * (1 - 1e-4)  # the proved maximum is within tol of the true one
    # the state from which it is reached, held tau: the output touches its bound
    Pi = np.linalg.inv(safe.P)
    r = _phi(sys, tau).T @ c - sys.K.T @ d
    x0 = np.sqrt(safe.level) * Pi @ r / np.sqrt(r @ Pi @ r)
    assert c @ _phi(sys, tau) @ x0 - d @ sys.K @ x0 == pytest.approx(reach, rel=1e-9)
    # and no hold pattern from the boundary pushes it over
    L = np.linalg.cholesky(Pi)
    worst = 0.0
    for _ in range(20):
        u = rng.normal(size=sys.nstates)
        x = np.sqrt(safe.level) * L @ (u / np.linalg.norm(u))
        for h in rng.uniform(1e-3, delta, size=15):
            for s in np.linspace(h / 20, h, 20):
                worst = max(worst, (c @ sys.lifted_matrix(s) @ x - d @ sys.K @ x) / y)
            x = sys.lifted_matrix(h) @ x
    assert worst <= 1 + 1e-9
    # the given certificate's level with the same output: below the chosen one, never above its own reach
    given = sd.safe_level(sys, H, b, delta, output_bounds=(c[None, :], d[None, :], [y]))
    assert given.certified and _output_reach(sys, given, c, d, delta)[0] <= y * (1 + 1e-9)


def test_bad_output_bounds_are_named():
    H, b = BOX
    sys = _classic()
    with pytest.raises(DimensionError, match=r"output_bounds D"):
        sd.safe_level(sys, H, b, 1.0, output_bounds=(np.ones((1, 2)), np.ones((2, 1)), [1.0]))
    with pytest.raises(InvalidValueError, match="every entry of output_bounds y must be > 0"):
        sd.safe_level(sys, H, b, 1.0, output_bounds=(np.ones((1, 2)), np.ones((1, 1)), [-1.0]))
    with pytest.raises(InvalidValueError, match="a triple"):
        sd.safe_level(sys, H, b, 1.0, output_bounds=(np.ones((1, 2)), np.ones((1, 1))))


def _disturbed_run(sys, Bw, P, x0, holds, w_max, rng, points=24):
    """``(max x'Px, max_i (H x)_i / b_i inputs)`` along a held trajectory pushed by a bang-bang disturbance.

    Each sub-step holds ``w = w_max sign(Bw^T P x)`` (the steepest ascent of
    ``x'Px``), or a random sign pattern (``rng`` not None), exactly integrated.
    """
    n, m, nw = sys.nstates, sys.B.shape[1], Bw.shape[1]
    M = np.zeros((n + m + nw, n + m + nw))
    M[:n, :n], M[:n, n:n + m], M[:n, n + m:] = sys.A, sys.B, Bw
    x, path = x0, [x0]
    for h in holds:
        u = -sys.K @ x
        E = scipy.linalg.expm(M * h / points)[:n]
        for _ in range(points):
            w = w_max * (np.sign(Bw.T @ P @ x) if rng is None else rng.choice([-1.0, 1.0], size=nw))
            x = E @ np.r_[x, u, w]
            path.append(x)
    return np.array(path)


@pytest.mark.parametrize("seed", range(3))
def test_no_bounded_disturbance_leaves_the_invariant_set(seed):
    sys, H, b, delta = _random_loop(seed)
    rng = np.random.default_rng(300 + seed)
    Bw = rng.normal(size=(sys.nstates, 2))
    safe = sd.largest_safe_set(sys, H, b, delta, disturbance=Bw)
    assert safe.certified and safe.w_max > 0 and safe.decay > 0
    assert safe.reach(safe.w_max) == pytest.approx(safe.level, rel=1e-9)
    L = np.linalg.cholesky(np.linalg.inv(safe.P))
    worst_V, worst_row = 0.0, 0.0
    for k in range(30):
        u = rng.normal(size=sys.nstates)
        x0 = np.sqrt(safe.level) * L @ (u / np.linalg.norm(u)) if k else np.zeros(sys.nstates)
        holds = rng.uniform(1e-3, delta, size=12) if k % 2 else np.full(12, delta)
        for signs in (None, rng):
            path = _disturbed_run(sys, Bw, safe.P, x0, holds, safe.w_max, signs)
            worst_V = max(worst_V, float(np.max(np.einsum("ti,ij,tj->t", path, safe.P, path))) / safe.level)
            worst_row = max(worst_row, float(np.max(path @ H.T / b)))
    assert worst_V <= 1 + 1e-9 and worst_row <= 1 + 1e-9


def test_the_disturbance_reach_holds_the_steady_states_it_can_reach():
    # a constant disturbance w and a periodic hold h settle at the periodic state (I - Phi(h))^-1 Gamma_w(h) w,
    # and between updates beyond it: every one of them lies in the reach of |w| (a necessary condition)
    sys = _classic()
    H, b = BOX
    Bw = np.array([0.0, 1.0])
    safe = sd.largest_safe_set(sys, H, b, 1.0, disturbance=Bw)
    assert safe.certified and safe.w_max > 0
    n = sys.nstates
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:n + 1], M[:n, n + 1] = sys.A, sys.B, Bw
    top = 0.0
    for h in np.linspace(0.05, 1.0, 12):
        E = scipy.linalg.expm(M * h)[:n]
        Phi, Gw = E[:, :n] - E[:, n:n + 1] @ sys.K, E[:, n + 1]
        x = np.linalg.solve(np.eye(n) - Phi, Gw)
        for tau in np.linspace(0.0, h, 20):
            Et = scipy.linalg.expm(M * tau)[:n]
            xt = (Et[:, :n] - Et[:, n:n + 1] @ sys.K) @ x + Et[:, n + 1]
            top = max(top, float(xt @ safe.P @ xt))
    assert top <= safe.reach(1.0)
    # conservative (the push's norm bound, the worst-direction decay): 10.6x in x'Px (3.3x in |x|_P) measured
    assert safe.reach(1.0) <= 30 * top


def test_the_kept_decay_rate_is_the_best_by_the_key():
    # each rate alone (decay=) is one candidate; without decay= the result is the best candidate by key
    sys = _classic()
    H, b = BOX
    Bw = np.array([0.0, 1.0])
    top = sd.fastest_decay(sys, 1.0)
    alone = [sd.largest_safe_set(sys, H, b, 1.0, disturbance=Bw, decay=f * top, rounds=1)
             for f in sd.safety.DECAY_FRACTIONS]
    assert all(s.certified for s in alone) and len({round(s.level, 9) for s in alone}) == len(alone)
    for key in (lambda s: s.level, lambda s: -s.level, lambda s: (s.w_max, s.level)):
        kept = sd.largest_safe_set(sys, H, b, 1.0, disturbance=Bw, rounds=1, key=key)
        assert key(kept) == max(key(s) for s in alone)


def test_the_disturbance_bound_does_not_depend_on_the_time_unit_or_the_coordinates():
    sys = _classic()
    H, b = BOX
    Bw = np.array([[0.0], [1.0]])
    cert = sd.lifted_certificate(sys, 1.0)
    base = sd.safe_level(sys, H, b, 1.0, disturbance=Bw, certificate=cert)
    plant = control.ss(60 * sys.A, 60 * sys.B, np.eye(2), 0)
    msys = sd.SampledDataSystem(plant, sys.K)
    minutes = sd.safe_level(msys, H, b, 1.0 / 60, disturbance=60 * Bw,
                            certificate=sd.lifted_certificate(msys, 1.0 / 60, candidates=[cert.matrices["P"]]))
    assert minutes.w_max == pytest.approx(base.w_max, rel=1e-3)
    assert minutes.decay == pytest.approx(60 * base.decay, rel=1e-3)
    T = np.diag([1000.0, 0.01])
    Ti = np.linalg.inv(T)
    tsys = sd.SampledDataSystem(control.ss(Ti @ sys.A @ T, Ti @ sys.B, np.eye(2), 0), sys.K @ T)
    scaled = sd.safe_level(tsys, H @ T, b, 1.0, disturbance=Ti @ Bw,
                           certificate=sd.lifted_certificate(tsys, 1.0, candidates=[T.T @ cert.matrices["P"] @ T]))
    assert scaled.w_max == pytest.approx(base.w_max, rel=1e-3)


def test_bad_disturbances_are_named():
    H, b = BOX
    sys = _classic()
    with pytest.raises(DimensionError, match="disturbance"):
        sd.safe_level(sys, H, b, 1.0, disturbance=np.ones((3, 1)))
    with pytest.raises(InvalidValueError, match="every column of disturbance must be nonzero"):
        sd.safe_level(sys, H, b, 1.0, disturbance=np.zeros(2))
    with pytest.raises(InvalidValueError, match="not supported"):
        sd.safe_level(sys, H, b, 1.0, disturbance=[0.0, 1.0],
                      output_bounds=(np.ones((1, 2)), np.ones((1, 1)), [1.0]))
    with pytest.raises(InvalidValueError, match="no disturbance"):
        sd.safe_level(sys, H, b, 1.0).reach(1.0)
