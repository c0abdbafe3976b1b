"""Eclipse SUMO as the second simulator: a real SUMO run through libsumo, beside ours and the exact limit.

Skipped where the ``sumo`` extra is not installed, unless TRAFFIC_REQUIRE_SUMO is set (as .ci/run sets it):
then a missing SUMO fails instead of skipping.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import sampledata as sd
import traffic
from traffic.presets import preset
from traffic.sumo import simulate_sumo, sumo_available

if not sumo_available():
    if os.environ.get("TRAFFIC_REQUIRE_SUMO"):
        raise RuntimeError("TRAFFIC_REQUIRE_SUMO is set but Eclipse SUMO is not installed: pip install '.[sumo]'")
    pytest.skip("the sumo extra is not installed (pip install '.[sumo]')", allow_module_level=True)


@pytest.fixture(scope="module")
def sugiyama():
    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    return ring, K, traffic.hold_limits(ring, K, lifted=False).exact


def test_the_ring_built_by_netconvert_has_the_road_s_length(tmp_path):
    import libsumo
    import sumo

    from traffic.sumo import _network

    net = _network(str(tmp_path), 230.0, 40.0, os.path.join(sumo.SUMO_HOME, "bin", "netconvert"))
    libsumo.start(["sumo", "-n", net, "--no-step-log", "true"])
    try:
        total = sum(libsumo.lane.getLength(lane) for lane in libsumo.lane.getIDList())
    finally:
        libsumo.close()
    assert total == pytest.approx(230.0, abs=1e-9)


def test_without_guidance_sumo_s_idm_drivers_form_the_stop_and_go_wave(sugiyama):
    ring, _, _ = sugiyama
    sim = simulate_sumo(ring, None, 1.0, trajectories=2, horizon=300.0, settle=0.0)
    assert sim.engine == "sumo" and sim.verdict is traffic.Verdict.DIVERGING and not sim.collided.any()
    assert np.all(sim.speed_spread > 5.0)  # the wave stands: speeds from near 0 to about 8 m/s


def test_guided_below_the_exact_limit_the_wave_dies_out_in_both_simulators(sugiyama):
    ring, K, exact = sugiyama
    for engine in (simulate_sumo, traffic.simulate):
        below = engine(ring, K, 0.6 * exact, trajectories=2, horizon=300.0, settle=0.0)
        beyond = engine(ring, K, 1.3 * exact, trajectories=2, horizon=300.0, settle=0.0)
        assert below.stable and np.all(below.speed_spread < 1e-3), (engine.__name__, below)
        assert all(v is not traffic.Verdict.CONVERGED for v in beyond.verdicts), (engine.__name__, beyond)


def test_the_same_drivers_agree_between_the_simulators_before_the_wave_grows(sugiyama):
    # the same start: SUMO's IDM (step 0.1 s, position moved with the new speed) and ours (Euler, 0.01 s)
    ring, _, _ = sugiyama
    opts = dict(trajectories=1, horizon=10.0, settle=0.0, diverge=0.0, record_every=0.1, seed=2)
    theirs, ours = simulate_sumo(ring, None, 1.0, **opts), traffic.simulate(ring, None, 1.0, **opts)
    assert theirs.velocities.shape == ours.velocities.shape
    assert np.abs(theirs.velocities - ours.velocities).max() < 0.1  # m/s, against starts of +-0.86 m/s
    assert np.abs(theirs.positions - ours.positions).max() < 0.3  # m


def test_staggered_and_random_holds_run_in_sumo_as_in_ours():
    import scipy.stats

    ring = traffic.RingRoad(n=12, length=12 * 10.4545, model=traffic.IDM(), guided=[1, 7])
    K = ring.h2_controller()
    staggered = simulate_sumo(ring, K, 1.0, offsets=[0.0, 0.5], horizon=200.0, settle=0.0)
    random = simulate_sumo(ring, K, scipy.stats.uniform(0.2, 0.8), horizon=200.0, settle=0.0)
    assert staggered.stable and random.stable


def test_the_open_road_runs_in_sumo_as_in_ours():
    # a platoon of IDM drivers behind a braking head vehicle (the default HeadBrake), from equilibrium
    road = traffic.OpenRoad(10, 30.0, model=traffic.IDM())
    K = road.h2_controller()
    opts = dict(trajectories=1, record_every=0.1, perturbation=(0.0, 0.0))
    ours, theirs = traffic.simulate(road, K, 1.0, **opts), simulate_sumo(road, K, 1.0, **opts)
    assert ours.stable and theirs.stable and theirs.engine == "sumo"
    dip = road.equilibrium[1] - np.nanmin(theirs.velocities[0, :, -1])
    assert dip > 0.1  # the head's brake reaches the tail
    assert np.nanmax(np.abs(ours.velocities - theirs.velocities)) < 0.1 * dip
    with pytest.raises(sd.InvalidValueError, match="a RingRoad has none"):
        simulate_sumo(preset("stern").road(), K, 1.0, head=traffic.HeadBrake())


@pytest.mark.parametrize("make, match", [
    (lambda: simulate_sumo(traffic.RingRoad(n=5, length=100.0, model=traffic.IDM()).replace(),
                           None, 1.0, dt=0.0), "dt must be a SUMO step"),
    (lambda: simulate_sumo(traffic.RingRoad(n=5, length=100.0), None, 1.0), r"has \['OVM'\] drivers"),
    (lambda: simulate_sumo(preset("stern").road(), None, 1.0, action_step=0.25), "multiple of dt=0.1"),
    (lambda: simulate_sumo(preset("stern").road(), None, 1.0, car_following="Wiedemann"), "car_following"),
])
def test_what_sumo_cannot_run_is_refused(make, match):
    with pytest.raises(sd.InvalidValueError, match=match):
        make()


def test_the_command_line_runs_either_engine_and_says_so_in_json(capsys, tmp_path):
    from traffic import cli

    base = ["simulate", "--preset", "stern", "--hold", "1.2", "--trajectories", "2", "--quiet", "--json",
            "--out", str(tmp_path / "x.png")]
    for engine in ("numba", "sumo"):
        assert cli.main([*base, "--engine", engine]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["engine"] == engine and out["verdict"] == "converged" and out["speed_spread"] < 1e-3
        assert out["growth_rate"] < 0 and len(out["speed_spreads"]) == 2
    # drivers who decide every 0.5 s run in either engine; SUMO's own options want SUMO
    for engine in ("numba", "sumo"):
        assert cli.main([*base, "--engine", engine, "--action-step", "0.5"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["action_step"] == 0.5 and out["engine"] == engine
    assert cli.main([*base, "--safe-speed"]) == 2
    assert "add --engine sumo" in capsys.readouterr().err


def test_the_sumo_study_puts_both_simulators_beside_the_limits_and_resumes(tmp_path, monkeypatch):
    from test_figures import _assert_honest

    from traffic import plots, sumo_study

    roads = {"small": traffic.RingRoad(n=10, length=10 * 10.4545, model=traffic.IDM())}
    opts = dict(trajectories=2, horizon=150.0, agreement=(10.0,), checkpoint=tmp_path / "sumo.jsonl")
    limits, runs, agreed = sumo_study.sumo_study(roads, (0.0, 0.5, 1.3), **opts)
    lim = limits[0]
    assert lim.lk <= lim.lifted <= lim.exact  # a certificate never beats the exact answer
    by = {(r.engine, r.fraction): r for r in runs}
    for engine in sumo_study.ENGINES:
        assert by[(engine, 0.5)].verdict == "converged" and by[(engine, 0.5)].converged == 2
        assert by[(engine, 1.3)].verdict != "converged"
    assert by[("sumo", 0.5)].hold == pytest.approx(round(0.5 * lim.exact, 1))  # SUMO's 0.1 s step
    assert agreed[0].max_dv < 0.1
    # a second run reads every row back: nothing is simulated again
    monkeypatch.setattr(sumo_study, "simulate_sumo", None)
    monkeypatch.setattr(sumo_study, "simulate", None)
    assert sumo_study.sumo_study(roads, (0.0, 0.5, 1.3), **opts) == (limits, runs, agreed)
    fig, _ = plots.sumo_figure(limits, runs)
    _assert_honest(fig)


def test_the_sumo_study_needs_idm_drivers(tmp_path, capsys):
    from traffic import cli

    assert cli.main(["study", "sumo", "--out", str(tmp_path / "s")]) == 2
    assert "study sumo runs SUMO's IDM drivers" in capsys.readouterr().err and not (tmp_path / "s").exists()


def test_sumo_s_krauss_drivers_are_another_model_and_form_no_wave():
    # the certificates are the IDM's; SUMO's Krauss drivers (sigma 0) on the same ring keep no wave: model mismatch
    ring = preset("sugiyama").road()
    krauss = simulate_sumo(ring, None, 1.0, trajectories=2, horizon=300.0, settle=0.0, car_following="Krauss")
    idm = simulate_sumo(ring, None, 1.0, trajectories=2, horizon=300.0, settle=0.0)
    assert krauss.stable and np.all(krauss.speed_spread < 0.1)
    assert not idm.stable


def test_a_slower_decision_interval_is_run_and_changes_the_drivers():
    ring = preset("stern").road()
    every_step = simulate_sumo(ring, None, 1.0, horizon=60.0, settle=0.0, diverge=0.0, record_every=0.1)
    half_second = simulate_sumo(ring, None, 1.0, horizon=60.0, settle=0.0, diverge=0.0, record_every=0.1,
                                action_step=0.5)
    assert np.abs(every_step.velocities - half_second.velocities).max() > 1e-3


def test_drivers_who_decide_every_second_are_another_plant_than_the_certificate_s(sugiyama):
    # the certificates assume drivers who react continuously; SUMO's drivers deciding every 1 s hold their own
    # acceleration (a sampled-data plant of its own): guided at half the exact limit the runs do not converge,
    # colliding with the guided vehicle unchecked, or, with SUMO's safe-speed checks on it, keeping the wave
    ring, K, exact = sugiyama
    opts = dict(trajectories=3, horizon=300.0, settle=0.0, action_step=1.0)
    unchecked = simulate_sumo(ring, K, 0.5 * exact, **opts)
    checked = simulate_sumo(ring, K, 0.5 * exact, safe_speed=True, **opts)
    assert unchecked.collided.any() and not checked.collided.any()
    # a wave that stays (metres per second of spread) or a run that blew up (stopped early, no spread: nan)
    assert not unchecked.stable and all(v is traffic.Verdict.DIVERGING for v in checked.verdicts)
    assert np.all(np.nan_to_num(checked.speed_spread, nan=np.inf) > 1.0)
    every_step = simulate_sumo(ring, K, 0.5 * exact, trajectories=3, horizon=300.0, settle=0.0, safe_speed=True)
    # deciding every 0.1 s step the wave decays even with the checks on (where they bind, more slowly)
    assert not any(v is traffic.Verdict.DIVERGING for v in every_step.verdicts)
    assert np.all(every_step.growth_rate < 0)


def test_the_on_ramp_forms_stop_and_go_waves_and_runs_guided(tmp_path, capsys):
    from traffic import cli
    from traffic.onramp import simulate_onramp

    unguided = simulate_onramp(guided=False, horizon=300.0)
    assert unguided.guided_count == 0 and unguided.inserted > 100
    assert np.nanmin(unguided.speeds[150:]) < 1.0 and unguided.speed_spread > 10.0  # stop and go
    guided = simulate_onramp(hold=1.0, horizon=300.0)
    assert guided.guided and guided.guided_count > 5 and np.isfinite(guided.speed_spread)
    # SUMO's safe speed may brake a guided vehicle harder than its comfortable deceleration: nobody runs into anyone
    assert guided.collisions == 0 and unguided.collisions == 0
    assert guided.kind is sd.AnswerKind.SIMULATED and "guided" in guided.summary()
    base = ["simulate", "--scenario", "on-ramp", "--model", "idm", "--hold", "1", "--quiet", "--json",
            "--out", str(tmp_path / "r.png")]
    assert cli.main([*base, "--engine", "sumo", "--uncontrolled"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "on-ramp" and out["guided"] is False and out["speed_spread"] > 10.0
    assert cli.main(base) == 2 and "add --engine sumo" in capsys.readouterr().err
    assert cli.main([*base, "--engine", "sumo", "--model", "ovm"]) == 2
    assert "IDM drivers" in capsys.readouterr().err
    with pytest.raises(sd.InvalidValueError, match="multiples of dt"):
        simulate_onramp(hold=0.25)
