
import numpy as np
import pytest

import sampledata as sd
import traffic


def test_ovm_defaults():
    ovm = traffic.OVM()
    ring = traffic.RingRoad()
    assert ring.equilibrium == pytest.approx((20.0, 15.0))
    a1, a2, a3 = ovm.coefficients(20.0)
    assert a1 == pytest.approx(0.6 * np.pi / 2) and a2 == pytest.approx(1.5) and a3 == pytest.approx(0.9)
    assert ring.string_stability == pytest.approx(2.4 - np.pi)
    # V' against a central difference, and the clipping.
    s = np.array([6.0, 12.0, 20.0, 30.0])
    np.testing.assert_allclose(ovm.dV(s), (ovm.V(s + 1e-6) - ovm.V(s - 1e-6)) / 2e-6, rtol=1e-6)
    assert ovm.V(2.0) == 0.0 and ovm.V(40.0) == 30.0 and ovm.dV(40.0) == 0.0


def test_plant_labels_and_structure():
    ring = traffic.RingRoad(n=4, length=80.0)
    full = ring.plant()
    assert full.nstates == 8 and list(full.state_labels[:3]) == ["s~1", "v~1", "s~2"]
    # Vehicle 1 follows vehicle n: s~1' = v~n - v~1.
    np.testing.assert_array_equal(full.A[0], [0, -1, 0, 0, 0, 0, 0, 1])
    red = ring.plant(reduced=True)
    assert red.nstates == 7 and red.state_labels[0] == "v~1"


def test_reduced_and_full_spectra_agree():
    ring = traffic.RingRoad()
    K = ring.h2_controller()
    full = ring.plant()
    eig_full = np.linalg.eigvals(full.A - full.B @ K)
    eig_red = np.linalg.eigvals(ring.sampled_data(K).closed_loop_matrix)
    zero = np.argmin(abs(eig_full))
    assert abs(eig_full[zero]) < 1e-9  # the structural zero of the invariant spacing sum
    rest = np.delete(eig_full, zero)
    np.testing.assert_allclose(np.sort_complex(rest), np.sort_complex(eig_red), atol=1e-8)
    Kr = ring.reduced_gain(K)
    np.testing.assert_allclose(ring.reduced_gain(ring.full_gain(Kr)), Kr)


def test_h2_gain_stabilises_and_matches_lqr():
    ring = traffic.RingRoad()
    K = ring.h2_controller()
    K_sdp = ring.h2_controller(method="sdp")
    assert np.max(abs(K_sdp - K)) <= 1e-6 * np.max(abs(K))
    assert sd.continuous_abscissa(ring.sampled_data(K)) < 0


def test_default_hold_limits():
    ring = traffic.RingRoad()
    K = ring.h2_controller()
    lim = traffic.hold_limits(ring, K)
    # Li, Dong, Wu: the default H2 loop's hold limit is about 1.66-1.67 s.
    assert lim.exact == pytest.approx(1.667, abs=2e-3)
    assert 0 < lim.lk < lim.exact
    assert lim.lk_result.certified
    assert lim.lifted_result.certified and lim.lk < lim.lifted <= lim.exact
    assert 0 < lim.lyapunov < lim.lk
    assert lim.string_stability == pytest.approx(2.4 - np.pi)
    # The paper's text convention (Q^(1/2) = diag(gamma)) gives a hold limit near 3.1 s.
    K_text = ring.h2_controller(convention="text")
    assert sd.periodic_hold_limit(ring.sampled_data(K_text)) == pytest.approx(3.1, abs=0.05)


def test_velocity_guidance_and_open_road():
    ring = traffic.RingRoad(n=6, length=120.0, guidance="velocity")
    assert ring.plant().B[1, 0] == pytest.approx(ring.ovm.alpha)
    road = traffic.OpenRoad(n=5, guided=3)
    plant = road.plant(disturbance=True)
    assert plant.ninputs == 2
    # No invariant to remove: PBH rank at 0 is full, the full loop is Hurwitz.
    A, B = plant.A, plant.B[:, :1]
    assert np.linalg.matrix_rank(np.hstack([A, B])) == A.shape[0]
    K = road.h2_controller()
    sys = road.sampled_data(K)
    assert sys.nstates == 10 and sd.continuous_abscissa(sys) < 0
    assert sd.periodic_hold_limit(sys) > 0


@pytest.mark.parametrize(
    "make, msg",
    [
        (lambda: traffic.OVM(s_st=35.0, s_go=5.0), "s_go must exceed s_st"),
        (lambda: traffic.OVM(s_st=10.0, s_go=10.0), "s_go must exceed s_st"),
        (lambda: traffic.OVM(alpha=-1.0), "alpha must be"),
        (lambda: traffic.RingRoad(n=1), "n must be an integer >= 2"),
        (lambda: traffic.RingRoad(length=50.0), r"outside \(s_st, s_go\).*V'\(s\*\) = 0"),
        (lambda: traffic.RingRoad(length=800.0), "outside"),
        (lambda: traffic.RingRoad(guidance="jerk"), "guidance must be"),
        (lambda: traffic.RingRoad().sampled_data(np.ones((1, 39))), r"K has shape \(1, 39\); expected \(1, 40\)"),
        (lambda: traffic.OpenRoad(guided=0), "guided must be"),
        (lambda: traffic.RingRoad().h2_controller(k_mult=0.0), "k_mult must be > 0"),
    ],
)
def test_bad_input(make, msg):
    with pytest.raises(ValueError, match=msg):
        make()
