"""The dense interior-point method of the lifted certificates, against brute force and Clarabel."""

import cvxpy as cp
import numpy as np
import pytest

import sampledata as sd
from sampledata.lmi import _interval, _static
from sampledata._symmetric import Svec as _Svec
from sampledata.lmi.dense import Congruence, _Stack, max_margin
from sampledata.lmi.solve import DENSE, solve_congruences
from sampledata.results import Status


def _random_blocks(rng, n):
    terms = tuple((rng.normal(size=(n, n)), rng.normal(size=(n, n)), c) for c in (1.3, -0.4))
    return [Congruence(terms, tau=0.7), Congruence(((np.eye(n), np.eye(n), 1.0),), tau=-1.0)]


@pytest.mark.parametrize("n", [1, 3, 5])
def test_schur_complement_is_the_adjoint_of_the_scaled_operator(n):
    rng = np.random.default_rng(n)
    st, sv = _Stack(_random_blocks(rng, n)), _Svec(n)
    W = np.array([X @ X.T + np.eye(n) for X in rng.normal(size=(2, n, n))])
    H = st.schur(sv, W)
    brute = np.zeros_like(H)
    for q in range(sv.m + 1):
        e = np.zeros(sv.m + 1)
        e[q] = 1.0
        P_part, t_part = st.adjoint(W @ st.apply(sv.mat(e[:-1]), e[-1]) @ W)
        brute[:, q] = np.append(sv.vec(P_part), t_part)
    assert np.abs(H - brute).max() <= 1e-11 * np.abs(brute).max()


def _stable_stein_family(rng, n, k):
    # maps Phi_i = rho_i Q_i rotations of a common contraction: a common P exists
    T = rng.normal(size=(n, n)) + 3 * np.eye(n)
    out = []
    for _ in range(k):
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        out.append(T @ (0.8 * Q) @ np.linalg.inv(T))
    return out


def _cvxpy_margin(blocks, n):
    P = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    cons = [P >> t * np.eye(n), P << np.eye(n)]
    for terms in blocks:
        M = sum(c * (L.T @ P @ R) for L, R, c in terms)
        cons.append((M + M.T) / 2 << -t * np.eye(n))
    cp.Problem(cp.Maximize(t), cons).solve(solver="CLARABEL")
    return float(t.value)


@pytest.mark.parametrize("family", ["lifted", "stein"])
def test_the_optimum_matches_clarabel_and_the_point_satisfies_the_lmis(classic, family):
    rng = np.random.default_rng(7)
    if family == "lifted":
        n, Acl = classic.nstates, classic.closed_loop_matrix
        hs = np.linspace(0.0, 1.6, 6)
        Ms = [_static.held_integrals(classic.A, h)[0] @ Acl for h in hs]
        blocks = [[(M, np.eye(n) + h / 2 * M, 2.0)] for h, M in zip(hs, Ms)]
    else:
        n = 4
        blocks = [[(Phi, Phi, 1.0), (np.eye(n), np.eye(n), -1.0)] for Phi in _stable_stein_family(rng, n, 5)]
    failure, stats, t, P = solve_congruences(blocks, n, DENSE)
    assert failure is None and stats.raw_status == "optimal"
    assert t == pytest.approx(_cvxpy_margin(blocks, n), rel=1e-5)
    # residuals of the returned point, in numpy
    assert np.linalg.eigvalsh(P)[0] >= t - 1e-8 and np.linalg.eigvalsh(P)[-1] <= 1 + 1e-8
    for terms in blocks:
        M = sum(c * (L.T @ P @ R) for L, R, c in terms)
        assert np.linalg.eigvalsh((M + M.T) / 2)[-1] <= -t + 1e-8


def test_nothing_certifiable_is_not_feasible(classic):
    # beyond the periodic limit Phi(1.9) is unstable: the only common P is 0 and t* = 0
    I = np.eye(2)
    Phi = classic.lifted_matrix(1.9)
    failure, stats, t, _ = solve_congruences([[(Phi, Phi, 1.0), (I, I, -1.0)]], 2, DENSE)
    assert failure in (Status.NOT_FEASIBLE, Status.SOLVER_FAILED)
    assert not t > 1e-7


def test_an_inaccurate_or_perturbed_proposal_is_never_certified(classic, monkeypatch):
    real = _interval.solve_congruences

    def perturbed(blocks, n, solver, **options):
        failure, stats, t, P = real(blocks, n, solver, **options)
        return failure, stats, t, P + np.diag([0.0, 5.0])  # fails F(h) < 0 somewhere on [0, delta]

    assert sd.lifted_certificate(classic, 1.7).certified
    monkeypatch.setattr(_interval, "solve_congruences", perturbed)
    cert = sd.lifted_certificate(classic, 1.7, rounds=2)
    assert cert.status is Status.NOT_VERIFIED and not cert.certified


def test_bad_blocks_are_refused():
    with pytest.raises(ValueError, match="at least one term"):
        Congruence(())
    with pytest.raises(ValueError, match=r"terms\[0\] has shapes"):
        Congruence(((np.eye(2), np.eye(3), 1.0),))
    with pytest.raises(ValueError, match="every block must be 2 x 2"):
        max_margin([Congruence(((np.eye(2), np.eye(2), 1.0),)), Congruence(((np.eye(3), np.eye(3), 1.0),))])


def test_a_solve_stopped_early_keeps_half_the_margin_in_fewer_iterations(classic):
    n, Acl = classic.nstates, classic.closed_loop_matrix
    hs = np.linspace(0.0, 1.6, 6)
    Ms = [_static.held_integrals(classic.A, h)[0] @ Acl for h in hs]
    blocks = [[(M, np.eye(n) + h / 2 * M, 2.0)] for h, M in zip(hs, Ms)]
    _, full, t_full, _ = solve_congruences(blocks, n, DENSE)
    failure, early, t, P = solve_congruences(blocks, n, DENSE, early=0.5)
    assert failure is None and early.raw_status == "early" and early.num_iters < full.num_iters
    assert 0.5 * t_full <= t <= t_full * (1 + 1e-9)  # the primal objective bounds the optimum from above
    for terms in blocks:  # a point of the LMIs, checked in numpy
        M = sum(c * (L.T @ P @ R) for L, R, c in terms)
        assert np.linalg.eigvalsh((M + M.T) / 2)[-1] <= -t + 1e-8
    with pytest.raises(ValueError, match="early"):
        solve_congruences(blocks, n, DENSE, early=1.0)


def test_an_early_proposal_that_fails_is_solved_again_to_the_optimum(classic, monkeypatch):
    real = _interval.solve_congruences
    calls = []

    def spoiled_when_early(blocks, n, solver, **options):
        failure, stats, t, P = real(blocks, n, solver, **options)
        calls.append(options.get("early", 0.0))
        return failure, stats, t, P + np.diag([0.0, 5.0]) if options.get("early") else P

    monkeypatch.setattr(_interval, "EARLY_STATES", 1)  # the classic loop's SDP stopped early too
    monkeypatch.setattr(_interval, "solve_congruences", spoiled_when_early)
    cert = sd.lifted_certificate(classic, 1.7, rounds=1)
    assert cert.certified and calls == [_interval.EARLY, 0.0]
    assert cert.stats.raw_status == "optimal"  # the evidence is the solve whose P was checked
