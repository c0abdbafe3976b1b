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
