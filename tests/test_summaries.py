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
