"""The audit's defects, each with its snippet (issue 21, item 7)."""

import warnings

import control
import numpy as np
import pytest

import sampledata as sd


@pytest.fixture
def classic():
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], [[1, 0]], 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5]])


def test_a_hold_whose_map_overflows_is_a_typed_error(classic):
    # was numpy's LinAlgError: Array must not contain infs or NaNs
    with pytest.raises(sd.MapOverflowError, match=r"h = 1e\+300 overflows"):
        sd.spectral_radius(classic, 1e300)
    with pytest.raises(ValueError, match="overflows"):
        classic.delayed_lifted_matrix(1e300, 0.5)
    assert issubclass(sd.MapOverflowError, sd.InvalidValueError)


@pytest.mark.parametrize("make", [
    lambda: sd.SampledDataSystem(control.ss([], [], [], [[1.0]]), np.zeros((1, 0))),
    lambda: sd.SampledDataSystem.from_matrices(np.zeros((0, 0)), np.zeros((0, 0))),
    lambda: sd.DigitalLoop(control.ss([], [], [], [[1.0]]), control.ss([], [], [], [[2.0]], dt=0.1)),
])
def test_a_loop_without_states_is_refused_at_construction(make):
    # was accepted, then periodic_hold_limit raised "zero-size array"
    with pytest.raises(sd.DimensionError, match="no states"):
        make()


@pytest.mark.parametrize("fast", [1e2, 1e5, 1e7])
def test_the_exact_scan_reaches_the_slow_modes_of_a_stiff_loop(classic, fast):
    # A fast stable state read by nothing sets the loop's time unit: 250 of them were 0.0305 s at
    # fast = 1e5, where the scan stopped with a bound far below the first crossing (1.7294 s).
    plant = control.ss([[0, 1, 0], [0, -0.1, 0], [1, 0, -fast]], [[0], [0.1], [0]], np.eye(3), 0)
    stiff = sd.SampledDataSystem(plant, [[3.75, 11.5, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", sd.HoldLimitWarning)
        limit = sd.periodic_hold_limit(stiff)
    assert limit.reason is sd.LimitReason.CROSSING
    assert float(limit) == pytest.approx(float(sd.periodic_hold_limit(classic)), rel=1e-8)
    assert sd.spectral_radius(stiff, 0.999 * limit) < 1 < sd.spectral_radius(stiff, 1.001 * limit)


def test_a_loop_stable_for_every_hold_is_still_a_bound_not_infinity():
    plant = control.ss([[-1.0]], [[1.0]], [[1.0]], 0)
    sys = sd.SampledDataSystem(plant, [[0.5]])
    with pytest.warns(sd.HoldLimitWarning, match="h_max"):
        limit = sd.periodic_hold_limit(sys)
    assert limit.bounded and limit.h_max >= 250 / 1.5  # 250 of its slowest closed-loop time constants
