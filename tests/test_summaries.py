"""Results print as a few lines that say what was asked and answered; evidence stays in attributes."""

import control
import matplotlib
import numpy as np
import pytest

import sampledata as sd
import traffic

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def classic():
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], [[1, 0]], 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5]])


def _short(result, *must):
    text = str(result)
    assert text == repr(result) and len(text.splitlines()) <= 6 and len(text) < 700, text
    assert result._repr_html_().startswith("<pre>")
    for word in must:
        assert word in text, (word, text)
    return text


def test_a_certified_limit_prints_in_a_few_lines(classic):
    # The issue: print(sd.lk_hold_limit(sys)) printed 4,206 characters for the classic 2-state loop.
    res = sd.lk_hold_limit(classic)
    _short(res, "1.61 certified", "Prop. 2", "claim:", "probes", "upper bracket")
    _short(res.certificate, "certified", "verified margin", "P 2x2", "CLARABEL")
    assert res.certificate.matrices["P"].shape == (2, 2)  # the evidence is still there
    _short(res.probes[0], "Probe(")
    failed = sd.lk_certificate(classic, 1.72)
    _short(failed, "not certified", "status:")


def test_every_result_type_summarises(classic):
    _short(sd.lyapunov_hold_bound(classic), "Prop. 1", "not a certificate")
    _short(sd.lyapunov_ultimate_bound(classic, 0.1), "Prop. 3", "||x|| <=")
    _short(sd.stability_map(classic, np.linspace(0.05, 3, 60)), "stable intervals", "(0.05, 1.729)")
    _short(sd.hinf_min_gamma(classic, 1.0), "Prop. 4", "gamma")
    _short(sd.lifted_hold_limit(classic), "lifted maps", "certified")
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
    _short(sd.lqrd(plant, np.eye(2), [[1.0]], 1.0), "LQRD", "h = 1")
    _short(sd.design_for_hold(plant, np.eye(2), [[1.0]], 1.0), "HoldDesign", "held cost")
    _short(sd.lk_state_feedback(plant, 1.0, 1.0), "Cor. 1", "re-certified")
    ring = traffic.RingRoad(5, 100.0)
    _short(traffic.hold_limits(ring, ring.h2_controller(), lifted=False), "exact periodic", "Prop. 2")


def test_plot_methods_draw_on_given_axes(classic):
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2)
    smap = sd.stability_map(classic, np.linspace(0.05, 3, 60))
    assert smap.plot(ax=a) is a and a.get_ylabel() == "rho(Phi(h))"
    assert len(a.patches) == len(smap.intervals)  # each stable interval shaded
    res = sd.lk_hold_limit(classic)
    assert res.plot(ax=b) is b and b.get_xlabel() == "hold length delta"
    plt.close(fig)


def test_a_response_and_a_road_print_short(classic):
    # issue 37: print(sd.held_response(...)) was a bare object repr, a road of drivers who differ 2,654 characters
    res = sd.held_response(classic, [0.5, 1.0, 1.5], [1.0, 0.0])
    text = _short(res, "HeldResponse", "3 holds of 0.5 to 1.5 s", "2 states, 1 input;")
    assert f"{np.linalg.norm(res.states[:, -1]):.3g} at the last sample" in text
    assert res.states.shape == (2, res.time.size)  # still python-control's response
    from traffic.drivers import random_drivers

    ring = traffic.RingRoad(20, 400.0, random_drivers(20, 0.1, seed=0))
    text = repr(ring)
    assert len(text) < 300 and "20 drivers who differ" in text
    assert f"alpha {min(d.alpha for d in ring.drivers):.4g}" in text
    assert repr(traffic.RingRoad()) == ("RingRoad(n=20, length=400.0, model=OVM(alpha=0.6, beta=0.9, s_st=5.0, "
                                        "s_go=35.0, v_max=30.0), guidance='acceleration')")


def test_a_safe_set_draws_its_slice(classic):
    import matplotlib.pyplot as plt

    H, b = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), np.array([1.0, 1.0, 0.5, 0.5])
    loop = sd.SampledDataSystem(control.ss(classic.A, classic.B, np.eye(2), 0), classic.K)
    safe = sd.largest_safe_set(loop, H, b, 1.0)
    fig, ax = plt.subplots()
    assert safe.plot(ax=ax) is ax
    ring = ax.get_lines()[0].get_xydata()
    # the drawn ellipse is the level set: x'Px = level on it, and inside every row of the box
    assert np.allclose(np.einsum("ti,ij,tj->t", ring, safe.P, ring), safe.level, rtol=1e-9)
    assert np.all(ring @ H.T <= b * (1 + 1e-9))
    assert len(ax.get_lines()) == 1 + len(b)
    with pytest.raises(sd.InvalidValueError, match="states must be"):
        safe.plot(states=(0, 0))
    plt.close(fig)
