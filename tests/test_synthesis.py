import control
import numpy as np
import pytest

import sampledata as sd

PLANT = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)


@pytest.mark.filterwarnings("ignore::sampledata.HoldLimitWarning")
@pytest.mark.parametrize("objective", ["max_margin", "feasibility"])
@pytest.mark.parametrize("delta", [1.0, 3.0])
def test_designed_gain_is_certified_and_holds(objective, delta):
    res = sd.lk_state_feedback(PLANT, delta, objective=objective)
    assert res.K.shape == (1, 2) and np.all(np.isfinite(res.K))
    assert res.certified and res.certificate.delta == delta     # re-certified by Prop. 2
    sys = sd.SampledDataSystem(PLANT, res.K)
    assert sd.periodic_hold_limit(sys) >= delta                   # the exact oracle agrees
    assert sd.continuous_abscissa(sys) < 0


def test_sign_convention_is_u_equals_minus_Kx():
    res = sd.lk_state_feedback(PLANT, 1.0)
    # u = -K x stabilises this plant only with positive gains on both states.
    assert np.all(res.K > 0)


def test_deterministic_objective_is_reproducible():
    a = sd.lk_state_feedback(PLANT, 2.0)
    b = sd.lk_state_feedback(PLANT, 2.0)
    np.testing.assert_allclose(a.K, b.K, rtol=1e-6)
    assert a.design_margin > 0


@pytest.mark.parametrize("kw, msg", [({"delta": 0.0}, "delta must be > 0"),
                                     ({"delta": 1.0, "epsilon": -1.0}, "epsilon"),
                                     ({"delta": 1.0, "objective": "fast"}, "objective must be")])
def test_bad_input(kw, msg):
    with pytest.raises(ValueError, match=msg):
        sd.lk_state_feedback(PLANT, **kw)


def test_a_failed_design_is_a_result_without_a_gain():
    # An unstable mode no input reaches: no gain exists, and the design says so instead of returning NaN.
    plant = control.ss([[1.0, 0.0], [0.0, 1.0]], [[1.0], [0.0]], np.eye(2), 0)
    res = sd.lk_state_feedback(plant, 1.0)
    assert not res.designed and res.K is None
    assert not res.certified and res.status is not sd.Status.CERTIFIED
