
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


def test_output_feedback_with_full_state_output_is_state_feedback(classic):
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
    sys = sd.SampledDataSystem.from_output_feedback(plant, [[3.75, 11.5]])
    assert np.array_equal(sys.A1, classic.A1)
    assert sd.lk_hold_limit(sys).delta == sd.lk_hold_limit(classic).delta


def test_output_feedback_with_feedthrough_matches_python_control_feedback():
    # As h -> 0 the held loop is the continuous one, which control.feedback builds.
    plant = control.ss([[0, 1], [-1, -0.2]], [[0], [1]], [[1, 0], [0, 1]], [[0.5], [0.0]])
    K = np.array([[2.0, 1.0]])
    sys = sd.SampledDataSystem.from_output_feedback(plant, K)
    loop = control.feedback(plant, control.ss([], [], [], K))
    np.testing.assert_allclose(sys.closed_loop_matrix, loop.A, atol=1e-12)
    Phi = sys.lifted_matrix(1e-6)
    np.testing.assert_allclose((Phi - np.eye(2)) / 1e-6, loop.A, atol=1e-5)


@pytest.mark.parametrize("make, msg", [
    (lambda: sd.SampledDataSystem.from_output_feedback(control.ss([[-1]], [[1]], [[1]], [[1]]), [[-1.0]]),
     "ill posed"),
    (lambda: sd.SampledDataSystem.from_output_feedback(control.ss([[-1]], [[1]], [[1]], [[0]]), [[1.0, 2.0]]),
     r"K has shape \(1, 2\); expected \(1, 1\)"),
    (lambda: sd.SampledDataSystem(control.tf([1], [1, 1], 0.1), [[1.0]]), "continuous-time"),
])
def test_output_feedback_bad_input(make, msg):
    with pytest.raises(ValueError, match=msg):
        make()


def test_a_transfer_function_plant_is_realised():
    tf = control.tf([1], [1, 0.1, 0])
    sys = sd.SampledDataSystem.from_output_feedback(tf, [[0.5]])
    ss = control.ss(tf)
    np.testing.assert_allclose(sys.A, ss.A)
    assert sd.periodic_hold_limit(sys) > 0


def test_control_and_disturbance_inputs_by_signal_name():
    plant = control.ss([[0, 1], [0, -0.1]], [[0, 1], [0.1, 0]], np.eye(2), 0, inputs=["u", "w"])
    sys = sd.SampledDataSystem(plant, [[3.75, 11.5]], inputs=["u"])
    classic = sd.SampledDataSystem(control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0), [[3.75, 11.5]])
    assert np.array_equal(sys.A1, classic.A1) and sys.ninputs == 1
    np.testing.assert_array_equal(sys.Bw, [[1.0], [0.0]])
    # Prop. 4 takes the disturbance inputs as its Bd by default.
    assert sd.hinf_min_gamma(sys, 1.0).gamma == pytest.approx(sd.hinf_min_gamma(classic, 1.0, Bd=[[1], [0]]).gamma,
                                                               rel=1e-6)
    assert sd.SampledDataSystem(plant, [[3.75, 11.5]], inputs=[0]).Bw.shape == (2, 1)
    assert sd.SampledDataSystem(plant, [[3.75, 11.5], [0, 0]]).Bw is None


@pytest.mark.parametrize("inputs, msg", [(["v"], "not one of the plant's inputs"), ([2], r"indices in \[0, 2\)"),
                                         (["u", "u"], "distinct")])
def test_bad_input_names(inputs, msg):
    plant = control.ss([[0, 1], [0, -0.1]], [[0, 1], [0.1, 0]], np.eye(2), 0, inputs=["u", "w"])
    with pytest.raises(sd.InvalidValueError, match=msg):
        sd.SampledDataSystem(plant, [[3.75, 11.5]], inputs=inputs)


def test_open_road_head_velocity_is_the_disturbance():
    import traffic

    road = traffic.OpenRoad(n=5, guided=3)
    plant = road.plant(disturbance=True)
    sys = sd.SampledDataSystem(plant, road.analysis_gain(road.h2_controller()), inputs=["u"])
    assert sys.Bw.shape == (10, 1) and np.array_equal(sys.A1, road.sampled_data(road.h2_controller()).A1)
