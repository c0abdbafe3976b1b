import numpy as np
import pytest

import sampledata as sd


def test_parts_and_residual(classic):
    b = sd.lyapunov_hold_bound(classic)
    Acl = classic.closed_loop_matrix
    # Residual of the paper's equation (A + A1) P + P (A + A1)^T = -Q.
    np.testing.assert_allclose(Acl @ b.P + b.P @ Acl.T, -np.eye(2), atol=1e-10)
    assert b.sigma_min_Q == pytest.approx(1.0)
    assert b.sigma_max_A == pytest.approx(np.linalg.norm(classic.A, 2))
    assert b.sigma_max_A1 == pytest.approx(np.linalg.norm(classic.A1, 2))
    expected = 1.0 / (b.sigma_max_P * (b.sigma_max_A + b.sigma_max_A1) ** 2)
    assert b.delta == pytest.approx(expected)
    assert b.delta < sd.periodic_hold_limit(classic)


def test_transposed_form(classic):
    b = sd.lyapunov_hold_bound(classic, form="transposed", c_prime=2.0)
    Acl = classic.closed_loop_matrix
    np.testing.assert_allclose(Acl.T @ b.P + b.P @ Acl, -np.eye(2), atol=1e-10)
    assert b.c_prime == 2.0
    assert b.delta == pytest.approx(2.0 / (b.sigma_max_P * (b.sigma_max_A + b.sigma_max_A1) ** 2))


def test_unstable_loop_is_an_error():
    sys = sd.SampledDataSystem.from_matrices([[0, 1], [-2, 0.1]], [[0, 0], [1, 0]])
    with pytest.raises(sd.UnstableLoopError, match="not Hurwitz"):
        sd.lyapunov_hold_bound(sys)


@pytest.mark.parametrize("kw, msg", [({"form": "other"}, "form must be"), ({"c_prime": 0}, "c_prime must be > 0"),
                                     ({"Q": -np.eye(2)}, "positive definite"), ({"Q": np.eye(3)}, r"Q has shape")])
def test_bad_input(classic, kw, msg):
    with pytest.raises(ValueError, match=msg):
        sd.lyapunov_hold_bound(classic, **kw)


def test_prop3_and_prop5_shrink_monotonically(classic):
    base = sd.lyapunov_hold_bound(classic).delta
    vanishing = [sd.lyapunov_hold_bound(classic, d_v=dv).delta for dv in (0.0, 0.01, 0.02, 0.05)]
    delayed = [sd.lyapunov_hold_bound(classic, reaction_delay=s, D_v=0.1).delta for s in (0.0, 0.1, 0.2, 0.4)]
    assert vanishing[0] == pytest.approx(base) and delayed[0] == pytest.approx(base)
    assert all(a > b for a, b in zip(vanishing, vanishing[1:]))
    assert all(a > b for a, b in zip(delayed, delayed[1:]) if a > 0)
    # Prop. 5 is linear in Sigma (the paper's Fig. 8, bottom right).
    assert delayed[1] - delayed[2] == pytest.approx(0.1 * 0.1)
    # Large errors leave no hold length: clipped at 0, not negative.
    assert sd.lyapunov_hold_bound(classic, d_v=100.0).delta == 0.0


def test_prop3_ultimate_bound_is_linear_in_the_error(classic):
    Bd = np.diag([0.0, 1.0])
    b1 = sd.lyapunov_ultimate_bound(classic, 0.1, Bd=Bd)
    b2 = sd.lyapunov_ultimate_bound(classic, 0.2, Bd=Bd)
    assert b2.bound == pytest.approx(2 * b1.bound) and b1.bound > 0
    P = b1.hold_bound.P
    assert b1.sigma_max_BdP == pytest.approx(np.linalg.norm(Bd @ P + P @ Bd.T, 2))
    assert b1.bound == pytest.approx(10 * 2.0 * b1.sigma_max_BdP * 0.1)
    # The documented default Bd is the identity (it once gave nan: Prop. 1 leaves the norm undefined).
    default = sd.lyapunov_ultimate_bound(classic, 0.1)
    assert default.bound == pytest.approx(sd.lyapunov_ultimate_bound(classic, 0.1, Bd=np.eye(2)).bound)
    assert default.sigma_max_BdP == pytest.approx(2 * np.linalg.norm(P, 2))
    with pytest.raises(ValueError, match="d must be > 1"):
        sd.lyapunov_ultimate_bound(classic, 0.1, d=1.0)
    with pytest.raises(ValueError, match=r"Bd has shape"):
        sd.lyapunov_ultimate_bound(classic, 0.1, Bd=np.eye(3))
