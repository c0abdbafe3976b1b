"""Three verdicts, and simulated limits that never contradict the linear analysis."""

import argparse
import math
import re
import warnings

import numpy as np
import pytest

import sampledata as sd
import traffic
from traffic.cli import _parser, main
from traffic._runs import growth_rates

V = traffic.Verdict


@pytest.fixture(scope="module")
def ring_and_gain():
    ring = traffic.RingRoad()
    return ring, ring.h2_controller()


def _exact(road, K):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        return sd.periodic_hold_limit(road.sampled_data(K))


def test_a_stable_hold_converges_and_the_uncontrolled_ring_diverges(ring_and_gain):
    ring, K = ring_and_gain
    sim = traffic.simulate(ring, K, 1.59, trajectories=10, record_every=None)
    assert sim.verdict is V.CONVERGED and sim.stable and sim.counts[V.CONVERGED] == 10
    assert np.all(sim.growth_rate < 0)
    unc = traffic.simulate(ring, None, 1.0, trajectories=10, record_every=None, settle=0.0, diverge=0.0)
    assert unc.verdict is V.DIVERGING and not unc.stable and unc.guided is None
    assert "uncontrolled" in unc.summary() and "hold" not in unc.summary().splitlines()[0]


def test_a_short_horizon_is_inconclusive_not_unstable(ring_and_gain):
    # The example: `traffic simulate --horizon 20` at a stable 1 s hold called it "unstable".
    ring, K = ring_and_gain
    sim = traffic.simulate(ring, K, 1.0, trajectories=20, horizon=20.0, record_every=None)
    assert not sim.stable  # the paper's criterion still says "not stable within 20 s"
    assert sim.counts[V.DIVERGING] == 0 and sim.counts[V.INCONCLUSIVE] > 0
    assert sim.verdict is V.INCONCLUSIVE
    assert np.all(sim.growth_rate[np.array([v is V.INCONCLUSIVE for v in sim.verdicts])] < 0)


def test_a_growing_mode_is_measured_by_its_rate(ring_and_gain):
    # 2.29 s: rho > 1 on the ring (Fig. 3's sawtooth); the open road at 1.66 s, rho = 1.02.
    ring, K = ring_and_gain
    assert traffic.simulate(ring, K, 2.29, trajectories=10, record_every=None).verdict is V.DIVERGING
    road = traffic.OpenRoad()
    sim = traffic.simulate(road, road.h2_controller(), 1.66, trajectories=10, record_every=None)
    assert sd.spectral_radius(road.sampled_data(road.h2_controller()), 1.66) > 1
    assert sim.verdict is V.DIVERGING and np.nanmax(sim.growth_rate) > 0


def test_the_growth_rate_estimator_reads_an_envelope():
    t = np.arange(400) * 0.5
    rows = np.array([np.exp(0.01 * t) * (1.5 + np.cos(t)), np.exp(-0.02 * t) * (1.5 + np.sin(0.7 * t))])
    rates = growth_rates(rows, 0.5)
    assert rates == pytest.approx([0.01, -0.02], abs=2e-3)
    stopped = np.concatenate([rows[:1, :6], np.full((1, 394), np.nan)], axis=1)
    assert np.isnan(growth_rates(stopped, 0.5)[0])


@pytest.mark.parametrize("road", [
    traffic.RingRoad(),
    traffic.RingRoad(8, 160.0),
    traffic.OpenRoad(n=20, guided=1),
    traffic.OpenRoad(n=20, guided=10),
    traffic.OpenRoad(n=20, guided=20),
    traffic.OpenRoad(n=10, guided=5),
], ids=repr)
def test_the_simulated_limit_is_never_above_the_exact_one(road):
    # An eigenvalue of the sampled linearisation outside the unit circle makes the nonlinear
    # equilibrium unstable (Lyapunov's indirect method): no simulation may call such a hold stable.
    K = road.h2_controller()
    exact = _exact(road, K)
    lim = traffic.simulation_hold_limit(road, K, bracket="exact", trajectories=20)
    assert 0 < lim.delta <= exact
    assert lim.above in ("diverging", "inconclusive")
    assert lim.limiting.hold == pytest.approx(lim.delta + 0.01)
    for probe in lim.probes:
        if probe.hold > exact:
            assert not probe.stable and probe.verdict is not V.CONVERGED


def test_a_search_summary_says_what_is_above_the_limit(ring_and_gain):
    ring, K = ring_and_gain
    lim = traffic.simulation_hold_limit(ring, K, bracket="exact", trajectories=10)
    text = lim.summary()
    assert f"{lim.delta:.2f} s" in text and "above it:" in text and len(text.splitlines()) <= 5
    assert repr(lim) == text and "<pre>" in lim._repr_html_()
    soft = traffic.simulation_hold_limit(ring, ring.h2_controller(k_mult=0.005), bracket="exact", trajectories=10,
                                         upper=1.0)
    # The softest gain converges too slowly for 300 s: the simulation cannot decide, and says so.
    assert soft.above == "inconclusive" and "cannot place the limit" in soft.summary()


def _options():
    parser = _parser()
    todo = [("traffic", parser)]
    while todo:
        name, p = todo.pop()
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                todo += [(f"{name} {sub}", sp) for sub, sp in action.choices.items()]
            elif not isinstance(action, argparse._HelpAction):
                yield name, p, action


def test_every_option_of_every_subcommand_explains_itself():
    seen = 0
    for name, p, action in _options():
        seen += 1
        assert action.help and action.help != argparse.SUPPRESS, f"{name} {action.option_strings} has no help"
    assert seen > 60
    for name, p, action in _options():
        text = p.format_help()
        assert "``" not in text and ":func:" not in text and ":class:" not in text, name
        if action.option_strings and action.default not in (None, False, True) and not action.required:
            shown = p._get_formatter()._expand_help(action)
            assert "(default: " in shown, f"{name} {action.option_strings[0]} does not show its default"


def test_the_default_options_show_their_units():
    text = _parser().format_help() + "".join(p.format_help() for _, p, _ in _options())
    for unit in ("(m)", "(m/s)", "(1/s)", "(s)"):
        assert unit in text
    assert re.search(r"--horizon HORIZON\s+simulated time \(s\)", text)


def test_cli_simulate_prints_three_verdicts(tmp_path, capsys):
    out = tmp_path / "u.png"
    assert main(["simulate", "--uncontrolled", "--hold", "1", "--trajectories", "2", "--horizon", "60",
                 "--n", "8", "--length", "160", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Simulation: uncontrolled" in text and "verdict:" in text and "hold 1.00" not in text
    assert math.isfinite(float(re.search(r"growth rate of \|\|x\(t_k\)\|\|: ([-+0-9.e]+)", text).group(1)))


def test_converged_runs_that_stop_early_have_a_speed_spread_and_diverging_runs_say_why():
    # issue 43: settled runs stopped early gave nan; a standing wave "diverging" beside a rate of 1e-6 needs its reason
    import traffic
    from traffic.presets import preset

    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    sim = traffic.simulate(ring, K, 1.0, trajectories=2, horizon=300.0)
    assert sim.stable and np.all(np.isfinite(sim.speed_spread)) and np.all(sim.speed_spread < 0.5)
    assert sim.diverging_reasons() == ""
    wave = traffic.simulate(ring, None, 1.0, trajectories=2, horizon=300.0)
    assert wave.verdict.name == "DIVERGING"
    assert "diverging because:" in str(wave) and wave.diverging_reasons()
    assert np.all(wave.speed_spread > 1.0)  # the uncontrolled ring's wave
