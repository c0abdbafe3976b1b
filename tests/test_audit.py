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


def test_transfer_function_plants_wherever_a_system_takes_them():
    # design.py and synthesis.py refused a TransferFunction that SampledDataSystem accepts
    tf = control.tf([0.1], [1, 0.1, 0])
    realised = control.ss(tf)  # the realisation (and state order) every function uses
    Q, R = np.eye(2), [[1.0]]
    np.testing.assert_array_equal(sd.lqrd(tf, Q, R, 1.0).K, sd.lqrd(realised, Q, R, 1.0).K)
    np.testing.assert_allclose(sd.h2_state_feedback(tf, Q, R), sd.h2_state_feedback(realised, Q, R))
    assert sd.lk_state_feedback(tf, 1.0, 1.0).certified
    design = sd.design_for_hold(tf, Q, R, 1.0)
    assert design.certified
    sys = sd.SampledDataSystem(tf, design.K)
    assert sys.A.tolist() == realised.A.tolist()
    assert sys.plant.A.tolist() == realised.A.tolist()  # the realisation the gain acts on, for the user


def test_stability_map_takes_a_reaction_delay(classic):
    m = sd.stability_map(classic, np.linspace(0.05, 3, 60), reaction_delay=0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        limit = sd.periodic_hold_limit(classic, reaction_delay=0.3)
    assert m.intervals[0][1] == pytest.approx(float(limit), rel=1e-6)
    assert m.radii[0] == pytest.approx(sd.spectral_radius(classic, 0.05, reaction_delay=0.3))


def test_full_output_is_deprecated(classic):
    with pytest.warns(DeprecationWarning, match="full_output"):
        sd.periodic_hold_limit(classic, full_output=True)
