import importlib
import json
import warnings

import numpy as np
import pytest

import sampledata as sd
import traffic
from traffic.cli import main

sim_module = importlib.import_module("traffic.simulate")  # the module: traffic.simulate is the function


@pytest.fixture(scope="module")
def ring_and_gain():
    ring = traffic.RingRoad()
    return ring, ring.h2_controller()


def test_paper_figures_2_and_3(ring_and_gain):
    ring, K = ring_and_gain
    # Li, Dong, Wu Fig. 2: the uncontrolled ring forms stop-and-go waves.
    unc = traffic.simulate(ring, None, 1.0, trajectories=10, settle=0.0, diverge=0.0)
    assert not unc.stable
    v = unc.velocities[0, -50:]
    assert v.max() - v.min() > 10.0  # waves, not a small wobble
    # Fig. 3: held 1.59 s stable, 2.29 s unstable.
    assert traffic.simulate(ring, K, 1.59).stable
    assert not traffic.simulate(ring, K, 2.29).stable


def test_reproducible_and_seeded(ring_and_gain):
    ring, K = ring_and_gain
    a = traffic.simulate(ring, K, 1.2, trajectories=5, horizon=30.0, seed=3, settle=0.0)
    b = traffic.simulate(ring, K, 1.2, trajectories=5, horizon=30.0, seed=3, settle=0.0)
    c = traffic.simulate(ring, K, 1.2, trajectories=5, horizon=30.0, seed=4, settle=0.0)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)
    assert a.positions.shape == (5, 31, 20)


@pytest.mark.parametrize("hold", [1.2, 1.66, 1.7, 2.29])
def test_early_stops_do_not_change_verdicts(ring_and_gain, hold):
    ring, K = ring_and_gain
    fast = traffic.simulate(ring, K, hold, trajectories=10, record_every=None)
    full = traffic.simulate(ring, K, hold, trajectories=10, record_every=None, settle=0.0, diverge=0.0)
    assert fast.stable == full.stable
    np.testing.assert_array_equal(fast.converged, full.converged)


@pytest.mark.parametrize("hold", [1.59, 1.66, 1.67, 2.29])
def test_verdicts_do_not_hinge_on_braking_or_speed_clipping(ring_and_gain, hold):
    ring, K = ring_and_gain
    base = traffic.simulate(ring, K, hold, record_every=None)
    no_brakes = traffic.simulate(ring, K, hold, record_every=None, emergency_braking=False)
    assert base.stable == no_brakes.stable
    assert no_brakes.braking_steps.sum() == 0
    if base.stable:
        assert base.clamped_steps.sum() == 0  # no speed ever clipped at 0 in a stable run


def test_convergence_tolerance_matches_the_exact_boundary(ring_and_gain):
    # tol = 0.01 separates 1.66 s (rho = 0.983) from 1.67 s (rho = 1.0066); a lax
    # tol = 0.1 would call the linearly unstable 1.67 s hold convergent in 300 s.
    ring, K = ring_and_gain
    assert traffic.simulate(ring, K, 1.66).stable and not traffic.simulate(ring, K, 1.67).stable
    assert traffic.simulate(ring, K, 1.67, tol=0.1).stable


def test_linear_agreement_near_equilibrium(ring_and_gain):
    # Small perturbations: the nonlinear simulation follows the exact periodic analysis.
    ring, K = ring_and_gain
    small = dict(trajectories=4, perturbation=(0.05, 0.05))
    assert traffic.simulate(ring, K, 1.64, **small).stable
    assert not traffic.simulate(ring, K, 1.69, **small).stable


def test_simulation_hold_limit_default(ring_and_gain):
    ring, K = ring_and_gain
    # Paper: 1.66 s (binary search on [0, 10] at 0.01 s).
    res = traffic.simulation_hold_limit(ring, K)
    assert res.delta == pytest.approx(1.66, abs=1e-9)
    by_hold = {round(p.hold, 2): p.stable for p in res.probes}
    assert by_hold.get(1.66, True) and not by_hold.get(1.67, False)
    # A bracket changes the cost, not the answer, even a wrong one.
    assert traffic.simulation_hold_limit(ring, K, bracket=(1.6, 1.7)).delta == res.delta
    assert traffic.simulation_hold_limit(ring, K, bracket=(0.5, 0.6)).delta == res.delta
    assert traffic.simulation_hold_limit(ring, K, bracket="exact").delta == res.delta
    with pytest.raises(ValueError, match="bracket must be"):
        traffic.simulation_hold_limit(ring, K, bracket="guess")


def test_human_errors(ring_and_gain):
    ring, K = ring_and_gain
    kw = dict(trajectories=5, record_every=None)
    small = traffic.simulate(ring, K, 1.0, d_nv=0.05, **kw)
    large = traffic.simulate(ring, K, 1.0, d_nv=0.2, **kw)
    assert 0 < small.ultimate_bound < large.ultimate_bound
    assert traffic.simulate(ring, K, 1.2, d_v=0.02, **kw).stable
    assert traffic.simulate(ring, K, 1.2, reaction_delay=0.3, **kw).stable
    assert not traffic.simulate(ring, K, 1.6, reaction_delay=1.0, **kw).stable


@pytest.mark.parametrize(
    "kw, msg",
    [({"hold": 0.0}, "hold must be > 0"), ({"hold": 0.001}, "hold must be >= dt"),
     ({"hold": 1.0, "trajectories": 0}, "trajectories must be"), ({"hold": 1.0, "d_v": -1.0}, "d_v must be >= 0")],
)
def test_bad_input(ring_and_gain, kw, msg):
    ring, K = ring_and_gain
    with pytest.raises(ValueError, match=msg):
        traffic.simulate(ring, K, **kw)
    with pytest.raises(ValueError, match="a RingRoad has none"):
        traffic.simulate(ring, K, 1.0, head=traffic.HeadBrake())


def test_cli_hold_limit_json(capsys):
    assert main(["hold-limit", "--json", "--no-simulation", "--n", "8", "--length", "160"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lk_certified"] and 0 < out["lk"] < out["exact_periodic"]
    assert out["string_stability"] == pytest.approx(traffic.RingRoad(8, 160.0).string_stability)


def test_cli_simulate_writes_figure(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["simulate", "--hold", "1.59", "--trajectories", "3", "--horizon", "60", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "figure written" in capsys.readouterr().out


def test_cli_bad_parameter_is_a_clean_error(capsys):
    assert main(["hold-limit", "--s-go", "4"]) == 2
    assert "s_go must exceed s_st" in capsys.readouterr().err


def test_overlapping_initial_positions_are_reported():
    # s* = 14 m < 2 x 7.5 m: the paper's perturbation can start a vehicle behind its leader's rear.
    dense = traffic.RingRoad(20, 280.0)
    with pytest.warns(traffic.InitialOverlapWarning, match="non-positive gap"):
        sim = traffic.simulate(dense, dense.h2_controller(), 0.5, trajectories=50, horizon=1.0, record_every=None)
    assert sim.collided.any()
    with warnings.catch_warnings():
        warnings.simplefilter("error", traffic.InitialOverlapWarning)
        traffic.simulate(traffic.RingRoad(), None, 1.0, trajectories=50, horizon=1.0, record_every=None)


def test_cli_hold_limit_with_the_lifted_certificate(capsys):
    assert main(["hold-limit", "--json", "--no-simulation", "--n", "5", "--length", "100"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lifted_certified"] and out["lk"] <= out["lifted"] <= out["exact_periodic"]
    assert main(["hold-limit", "--json", "--no-simulation", "--no-lifted", "--n", "5", "--length", "100"]) == 0
    assert "lifted" not in json.loads(capsys.readouterr().out)


def test_the_simulated_limit_never_leaves_the_search_range(ring_and_gain, monkeypatch):
    # a non-monotone verdict (stable below 0.5 s and again from 1.5 s) with the exact limit (1.667 s)
    # above the search's upper end once gave a bracket above that end
    ring, K = ring_and_gain

    class Verdict:
        def __init__(self, hold):
            self.stable = hold < 0.5 or hold >= 1.5
            self.collided = np.zeros(1, dtype=bool)
            self.final_error = np.zeros(1)
            self.verdict = traffic.Verdict.CONVERGED if self.stable else traffic.Verdict.DIVERGING
            self.counts = {v: int(v is self.verdict) for v in traffic.Verdict}
            self.growth_rate = np.zeros(1)

    monkeypatch.setattr(sim_module, "simulate", lambda road, K, hold, **kw: Verdict(hold))
    res = traffic.simulation_hold_limit(ring, K, 0.05, upper=1.0, bracket="exact")
    assert res.delta <= 1.0


def test_cli_hold_limit_with_random_holds(capsys):
    args = ["hold-limit", "--json", "--no-simulation", "--no-lifted", "--n", "5", "--length", "100"]
    assert main([*args, "--holds", "uniform", "--spread", "0.5", "--mean-hold", "0.5"]) == 0
    out = json.loads(capsys.readouterr().out)
    sys = traffic.RingRoad(5, 100.0).sampled_data(traffic.RingRoad(5, 100.0).h2_controller())
    # the family's parameter is the longest hold; the command reports the mean (3/4 of it)
    assert out["mean_square_limit"] == pytest.approx(0.75 * sd.mean_square_hold_limit(sys, spread=0.5), rel=1e-9)
    assert out["mean_square_stable"] and 0 < out["expected_cost"] and out["mean_hold"] == 0.5
    # almost-sure stability is certified wherever mean-square stability is proved (up to the bisection's 1 %)
    assert out["almost_sure_limit"] >= 0.98 * out["mean_square_limit"]
    lo, hi = out["expected_cost_bracket"]
    assert lo <= out["expected_cost"] <= hi
    args.append("--no-almost-sure")
    assert out["periodic_cost"] == pytest.approx(sd.held_cost(sys, *traffic.RingRoad(5, 100.0).cost_weights(), 0.5))
    # beyond the limit the cost is unbounded: null in JSON, "unbounded" in the text
    assert main([*args, "--holds", "exponential", "--mean-hold", str(2 * out["exact_periodic"])]) == 0
    far = json.loads(capsys.readouterr().out)
    assert far["expected_cost"] is None and not far["mean_square_stable"] and far["spread"] is None
    assert main([*args[:1], *args[2:], "--holds", "exponential", "--mean-hold", "5"]) == 0
    assert "unbounded" in capsys.readouterr().out
    assert main([*args, "--holds", "uniform", "--spread", "1.5"]) == 2
    assert "--spread must be in (0, 1]" in capsys.readouterr().err


def test_random_timing_with_a_point_mass_is_the_periodic_run(ring_and_gain):
    import scipy.stats

    ring, K = ring_and_gain
    kw = dict(trajectories=6, horizon=60.0, seed=4)
    periodic = traffic.simulate(ring, K, 1.2, reaction_delay=0.3, **kw)
    point = traffic.simulate(ring, K, scipy.stats.rv_discrete(values=([1.2], [1.0])),
                             reaction_delay=scipy.stats.rv_discrete(values=([0.3], [1.0])), **kw)
    assert np.array_equal(periodic.positions, point.positions, equal_nan=True)
    assert np.array_equal(periodic.growth_rate, point.growth_rate, equal_nan=True)


def test_random_holds_are_reproducible_and_follow_mean_square_stability(ring_and_gain):
    import scipy.stats

    ring, K = ring_and_gain
    sys = ring.sampled_data(K)
    kw = dict(trajectories=8, horizon=200.0, record_every=None)
    calm = scipy.stats.uniform(0.2, 1.0)  # mean 0.7 s, far inside the mean-square limit
    assert sd.mean_square_radius(sys, calm) < 0.9
    first = traffic.simulate(ring, K, calm, reaction_delay=scipy.stats.uniform(0, 0.2), seed=2, **kw)
    again = traffic.simulate(ring, K, calm, reaction_delay=scipy.stats.uniform(0, 0.2), seed=2, **kw)
    other = traffic.simulate(ring, K, calm, reaction_delay=scipy.stats.uniform(0, 0.2), seed=3, **kw)
    assert np.array_equal(first.final_error, again.final_error)
    assert not np.array_equal(first.final_error, other.final_error)
    assert first.stable and first.hold == pytest.approx(0.7)
    # exponential holds whose mean is twice the mean-square limit: the second moment grows. It grows through
    # rare long holds, so it is a claim about the average, not about every run: some runs still converge
    wild = scipy.stats.expon(scale=2 * sd.mean_square_hold_limit(sys, "exponential", rtol=1e-3))
    assert sd.mean_square_radius(sys, wild) > 1
    runs = traffic.simulate(ring, K, wild, seed=2, **kw)
    assert not runs.stable and runs.converged.any()


def test_random_timing_is_validated(ring_and_gain):
    import scipy.stats

    ring, K = ring_and_gain
    with pytest.raises(ValueError, match="hold as a distribution needs a support in"):
        traffic.simulate(ring, K, scipy.stats.norm(1.0, 0.1), trajectories=2, horizon=10.0)
    with pytest.raises(ValueError, match="reaction_delay as a distribution needs"):
        traffic.simulate(ring, K, 1.0, reaction_delay=scipy.stats.cauchy(), trajectories=2, horizon=10.0)
