"""Drivers who decide every T seconds: the exact limit of the linearised ring, our simulator and SUMO's drivers.

The SUMO tests run where the ``sumo`` extra is installed (TRAFFIC_REQUIRE_SUMO makes a missing SUMO fail).
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import scipy.linalg

import sampledata as sd
import traffic
from traffic.cli import main
from traffic.presets import preset
from traffic.sumo import simulate_sumo, sumo_available

needs_sumo = pytest.mark.skipif(not sumo_available() and not os.environ.get("TRAFFIC_REQUIRE_SUMO"),
                                reason="the sumo extra is not installed (pip install '.[sumo]')")


@pytest.fixture(scope="module")
def sugiyama():
    ring = preset("sugiyama").road()
    return ring, ring.h2_controller()


def _limit(ring, K, T, step):
    return sd.multirate_periodic_limit(ring.with_action_step(T).multirate_loop(K, step, step=step), 1)


def test_drivers_who_decide_every_step_are_the_continuous_drivers_in_the_limit(sugiyama):
    # the oracle: the ring's exact periodic limit with drivers who react continuously (lifted spectral radius)
    ring, K = sugiyama
    exact = float(sd.periodic_hold_limit(ring.sampled_data(K)))
    lim = _limit(ring, K, 0.01, 0.01)
    assert abs(lim.delta - exact) <= 0.02


def test_the_linearised_drivers_are_the_road_s_own(sugiyama):
    # every driver's gain is its linearised law: fed back continuously they are the road's closed loop
    ring, K = sugiyama
    loop = ring.with_action_step(0.5).multirate_loop(K, 1.0, step=0.1)
    closed = loop.A - loop.B @ loop.K
    sys = ring.sampled_data(K)
    np.testing.assert_allclose(closed, sys.A - sys.B @ sys.K, atol=1e-12)
    assert loop.groups[0] == tuple(range(21)) and loop.periods == pytest.approx((0.5, 1.0))


def _per_step_radius(loop):
    """An independent oracle: the hyperperiod's map as one held-flow exponential per grid step, updates where due."""
    n, N = loop.system.nstates, loop.nstates
    Abar = np.zeros((N, N))
    Abar[:n, :n], Abar[:n, n:] = loop.A, loop.B
    E = scipy.linalg.expm(Abar * loop.step)
    ticks = [(round(T / loop.step), round(o / loop.step)) for T, o in zip(loop.periods, loop.phases)]
    M = np.eye(N)
    for k in range(int(np.lcm.reduce([t for t, _ in ticks]))):
        J = np.eye(N)
        for i, (period, phase) in enumerate(ticks):
            if (k - phase) % period == 0:
                for j in loop.groups[i]:
                    J[n + j] = 0.0
                    J[n + j, :n] = -loop.K[j]
        M = E @ J @ M
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def test_the_exact_limits_of_the_sugiyama_ring_against_a_per_step_product(sugiyama):
    # at the limit the independent product is stable, one grid step above it not (T = 0.5 s: 1.87 s; 1 s: 1.94 s)
    ring, K = sugiyama
    for T in (0.5, 1.0):
        lim = _limit(ring, K, T, 0.01)
        assert lim.radii[-1] >= 1 and np.all(lim.radii[:-1] < 1) and 1.5 < lim.delta < 2.0
        loop = ring.with_action_step(T).multirate_loop(K, lim.delta, step=0.01)
        above = loop.with_period(1, float(lim.holds[-1]))
        assert _per_step_radius(loop) < 1 <= _per_step_radius(above)
        assert _per_step_radius(loop) == pytest.approx(loop.spectral_radius(), rel=1e-8)


def test_a_road_of_such_drivers_refuses_the_continuous_analyses(sugiyama):
    ring, K = sugiyama
    slow = ring.with_action_step(1.0)
    assert slow.action_step == 1.0 and "action_step=1" in repr(slow) and ring.action_step is None
    with pytest.raises(sd.InvalidValueError, match="decide every action_step=1 s"):
        slow.sampled_data(K)
    with pytest.raises(sd.InvalidValueError, match="react continuously"):
        ring.multirate_loop(K, 1.0)
    with pytest.raises(sd.InvalidValueError, match="hold_limits|action_step"):
        traffic.hold_limits(slow, K)
    with pytest.raises(sd.InvalidValueError, match="action_step"):
        traffic.RingRoad(22, 230.0, traffic.IDM(), action_step=-1.0)


def test_our_drivers_hold_their_acceleration_between_decisions(sugiyama):
    ring, K = sugiyama
    sim = traffic.simulate(ring.with_action_step(0.5), K, 1.0, trajectories=1, horizon=5.0, dt=0.01,
                           record_every=0.01, settle=0.0, diverge=0.0)
    a = np.diff(sim.velocities[0], axis=0) / 0.01
    human = a[:, 5]
    for start in range(0, 450, 50):  # constant within each half second, changed at the next decision
        np.testing.assert_allclose(human[start:start + 50], human[start], atol=1e-9)
    assert np.abs(np.diff(human[::50])).max() > 1e-3
    # the guided vehicle follows its instruction, held 1 s, not the drivers' clock
    assert np.abs(a[100:150, 0] - a[100, 0]).max() < 1e-9 and abs(a[150, 0] - a[100, 0]) < 1e-9


def test_an_action_step_off_the_simulator_s_grid_is_refused_before_any_run(sugiyama):
    ring, K = sugiyama
    with pytest.raises(sd.InvalidValueError, match="action_step must be a positive multiple of the step dt=0.1"):
        traffic.simulate(ring.with_action_step(0.25), K, 1.0, dt=0.1)


def test_a_run_s_start_does_not_depend_on_how_many_runs_are_asked_for(sugiyama):
    ring, K = sugiyama
    three = traffic.simulate(ring, K, 1.0, trajectories=3, horizon=1.0, record_every=1.0)
    five = traffic.simulate(ring, K, 1.0, trajectories=5, horizon=1.0, record_every=1.0)
    np.testing.assert_array_equal(three.positions[:, 0], five.positions[:3, 0])
    np.testing.assert_array_equal(three.velocities[:, 0], five.velocities[:3, 0])
    assert not np.array_equal(five.positions[0, 0], five.positions[1, 0])


def test_the_fvdm_s_spacing_is_infinite_at_its_top_speed():
    # the parameters: V1 + V2 rounds so that atanh's argument is at (or a rounding error past) 1
    m = traffic.FVDM(kappa=1.3911, lam=0.8591, V1=6.3745, V2=12.6626)
    assert np.isinf(m.equilibrium_spacing(m.v_max))
    assert np.all(np.isfinite(m.equilibrium_spacing([0.0, 10.0, m.v_max * (1 - 1e-9)])))


def test_hold_limit_with_an_action_step_gives_the_exact_limit_and_says_why_none_is_certified(capsys):
    assert main(["hold-limit", "--preset", "sugiyama", "--action-step", "1", "--no-simulation", "--json",
                 "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["action_step"] == 1.0 and out["exact_periodic"] == pytest.approx(1.94)
    # no one Lyapunov matrix serves the ten offsets of the drivers' 1 s clock (the SDP is infeasible at 1 s gaps)
    assert out["lifted_certified"] is False and out["lifted"] == 0.0
    assert "every offset of the drivers' clock (10 on the 0.1 s grid)" in out["not_certified_because"]


@pytest.mark.slow
@needs_sumo
def test_at_half_a_second_the_certified_hold_is_run_in_both_simulators(sugiyama):
    # issue 44's goal: at 0.9 x the certified hold (on the certificate's 0.1 s grid) runs from the default start
    # converge without collision in SUMO and in ours
    ring, K = sugiyama
    slow = ring.with_action_step(0.5)
    lim = sd.multirate_hold_limit(slow.multirate_loop(K, 0.1, step=0.1))
    exact = _limit(ring, K, 0.5, 0.01)
    assert lim.certified and 1.5 <= lim.delta <= exact.delta
    assert sd.verify_certificate(slow.multirate_loop(K, 0.1, step=0.1), lim.certificate).certified
    hold = np.floor(0.9 * lim.delta / 0.1 + 1e-9) * 0.1
    for sim in (traffic.simulate(slow, K, hold, trajectories=10), simulate_sumo(slow, K, hold, trajectories=10)):
        assert sim.stable and not sim.collided.any()


def test_commands_that_do_not_take_an_action_step_refuse_it(capsys):
    assert main(["design", "--preset", "sugiyama", "--hold", "1", "--action-step", "1", "--quiet"]) == 2
    assert "--action-step is not supported by traffic design" in capsys.readouterr().err


@needs_sumo
def test_sumo_s_drivers_and_ours_agree_about_the_exact_limit_at_half_a_second(sugiyama):
    # the exact limit at T = 0.5 s is 1.87 s: below it both simulators converge, above it neither does
    ring, K = sugiyama
    slow = ring.with_action_step(0.5)
    for hold, stable in ((1.8, True), (2.0, False)):
        ours = traffic.simulate(slow, K, hold, trajectories=3)
        theirs = simulate_sumo(slow, K, hold, trajectories=3)
        assert ours.stable is stable and theirs.stable is stable


@needs_sumo
def test_sumo_s_drivers_decide_together_and_hold_their_acceleration(sugiyama):
    ring, K = sugiyama
    sim = simulate_sumo(ring.with_action_step(1.0), None, 1.0, trajectories=1, horizon=4.0, record_every=0.1,
                        settle=0.0, diverge=0.0)
    v = sim.velocities[0]
    a = np.diff(v, axis=0) / 0.1
    for start in (0, 10, 20):
        moving = v[start:start + 11].min(axis=0) > 0.5  # a driver braking to a stop is cut at speed 0
        assert moving.sum() >= ring.n - 3
        np.testing.assert_allclose(a[start:start + 10, moving], np.broadcast_to(a[start, moving],
                                                                                (10, moving.sum())), atol=1e-9)
    assert np.abs(a[10] - a[9]).max() > 1e-3  # they decided again at 1 s
    with pytest.raises(sd.InvalidValueError, match="differs from the road's action_step"):
        simulate_sumo(ring.with_action_step(1.0), K, 1.0, action_step=0.5)


def test_the_study_s_figure_is_readable():
    from test_figures import assert_readable  # (it checks the figure is honest too)

    from traffic import plots
    from traffic.as_they_are import ActionStepRow, BoundsRow, QuantumRow

    steps = [ActionStepRow(0.1, 1.81, 1.8, 1.6, "converged", 0, "converged", 0, 5, 1.0),
             ActionStepRow(1.0, 1.94, 0.0, 1.7, "diverging", 3, "diverging", 3, 5, 1.0),
             ActionStepRow(1.5, 0.0, 0.0, float("nan"), "no stable hold", 0, "no stable hold", 0, 0, 1.0)]
    quanta = [QuantumRow(q, 1.0, 20 * q, 56 * q, 1.2 * q, 0.85 * q, 1.0) for q in (0.25, 0.5, 1.0)]
    bounds = [BoundsRow(-3.0, 2.0, 1.0, 0.047, 5, 5, 1.0), BoundsRow(-1.0, 0.5, 1.0, 0.012, 5, 5, 1.0)]
    fig, _ = plots.as_they_are_figure(steps, quanta, bounds)
    assert_readable(fig)


def test_the_study_refuses_what_it_cannot_run(tmp_path, capsys):
    from traffic.as_they_are import action_step_study

    with pytest.raises(sd.InvalidValueError, match="RingRoad of IDM drivers"):
        action_step_study(traffic.RingRoad(), steps=(0.5,))
    with pytest.raises(sd.InvalidValueError, match="multiples of 0.1"):
        action_step_study(preset("sugiyama").road(), steps=(0.25,))
    assert main(["study", "as-they-are", "--out", str(tmp_path / "s")]) == 2
    assert "IDM drivers" in capsys.readouterr().err


@pytest.mark.slow
def test_the_study_runs_resumes_and_says_what_it_found(tmp_path, capsys, monkeypatch):
    from traffic import as_they_are

    out = tmp_path / "s"
    argv = ["study", "as-they-are", "--preset", "sugiyama", "--steps", "0.1", "1.5", "--quanta", "0.5",
            "--trajectories", "2", "--no-sumo", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "certified for every pattern and clock offset up to T = 0.1 s" in text and "no stable hold" in text
    assert (out / "as_they_are.png").exists()
    rows = {r["action_step"]: r for r in map(json.loads, (out / "as_they_are.steps.jsonl").read_text().splitlines())}
    assert 0 < rows[0.1]["certified"] <= rows[0.1]["exact"] and rows[1.5]["exact"] == 0.0
    # a second run reads every row back: nothing is computed again
    monkeypatch.setattr(as_they_are, "simulate", None)
    monkeypatch.setattr(as_they_are, "rounded_band", None)
    assert main(argv) == 0


def test_safety_with_an_action_step_says_when_nothing_is_certified(capsys):
    assert main(["safety", "--preset", "sugiyama", "--hold", "1.7", "--action-step", "1", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["action_step"] == 1.0 and out["certified"] is False and out["perturbation"]["scale"] == 0.0
    assert main(["safety", "--preset", "sugiyama", "--hold", "1", "--action-step", "1", "--quantum", "0.5",
                 "--quiet"]) == 2


@pytest.mark.slow
@needs_sumo
def test_from_the_safe_box_of_drivers_who_decide_every_half_second_both_simulators_converge(sugiyama):
    from traffic.safety import multirate_safe_perturbation
    from traffic.simulate import PAPER_PERTURBATION

    ring, K = sugiyama
    slow = ring.with_action_step(0.5)
    res = multirate_safe_perturbation(slow, K, 1.6)
    assert res.certified and res.paper_scale > 0
    signs = np.random.default_rng(2).choice([-1.0, 1.0], size=(5, 2 * ring.n))
    corners = signs * np.tile(np.asarray(PAPER_PERTURBATION), ring.n) * res.paper_scale
    for run in (traffic.simulate, simulate_sumo):
        sim = run(slow, K, 1.6, trajectories=5, start=corners)
        assert sim.stable and not sim.collided.any()
