
import control
import numpy as np
import pytest
import scipy.linalg

import sampledata as sd
from sampledata.errors import DimensionError, InvalidValueError, TimeDomainError


def test_closed_loop_and_lifted_map(classic):
    cl = classic.closed_loop()
    assert isinstance(cl, control.StateSpace)
    np.testing.assert_allclose(cl.A, classic.A - classic.B @ classic.K)
    h = 0.7
    lifted = classic.lifted(h)
    assert lifted.dt == h
    # Independent computation of Phi(h) by quadrature of e^{As}.
    A, A1 = classic.A, classic.A1
    s = np.linspace(0, h, 2001)
    integral = scipy.integrate.trapezoid(np.array([scipy.linalg.expm(A * t) for t in s]), s, axis=0)
    np.testing.assert_allclose(lifted.A, scipy.linalg.expm(A * h) + integral @ A1, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(classic.lifted_matrix(h), lifted.A)


def test_from_matrices_has_no_input_data():
    sys = sd.SampledDataSystem.from_matrices([[0, 1], [-2, 0.1]], [[0, 0], [1, 0]])
    assert sys.nstates == 2 and sys.ninputs is None
    with pytest.raises(sd.MissingDataError, match="B and K"):
        sys.require_input_data("reaction delay")


def test_immutable(classic):
    with pytest.raises(Exception):
        classic.A = np.eye(2)
    with pytest.raises(ValueError):
        classic.A[0, 0] = 5.0


PLANT = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)


@pytest.mark.parametrize(
    "make, exc, msg",
    [
        (lambda: sd.SampledDataSystem(PLANT, [[1.0, 2.0, 3.0]]), DimensionError,
         r"K has shape \(1, 3\); expected \(1, 2\)"),
        (lambda: sd.SampledDataSystem(PLANT, [[np.nan, 1.0]]), InvalidValueError, "K contains NaN"),
        (lambda: sd.SampledDataSystem(PLANT, [[np.inf, 1.0]]), InvalidValueError, "K contains NaN or inf"),
        (lambda: sd.SampledDataSystem(control.c2d(PLANT, 0.1), [[1.0, 1.0]]), TimeDomainError, "continuous-time"),
        (lambda: sd.SampledDataSystem(PLANT.A, [[1.0, 1.0]]), InvalidValueError, "control.StateSpace"),
        (lambda: sd.SampledDataSystem.from_matrices(np.ones((2, 3)), np.ones((2, 3))), DimensionError, "square"),
        (lambda: sd.SampledDataSystem.from_matrices(np.eye(2), np.ones((3, 3))), DimensionError,
         r"A1 has shape \(3, 3\)"),
        (lambda: sd.SampledDataSystem.from_matrices(np.ones((2, 2, 2)), np.eye(2)), DimensionError, "2-D"),
    ],
)
def test_bad_input(make, exc, msg):
    with pytest.raises(exc, match=msg):
        make()
    assert issubclass(exc, ValueError)
