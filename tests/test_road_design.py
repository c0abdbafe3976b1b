"""Design for a hold on the ring: the operator's answer, the design study and their commands."""

import json
import math

import numpy as np
import pytest

import sampledata as sd
import traffic
import traffic.plots
from traffic import design as road_design
from traffic.cli import main

SMALL = dict(n=6, length=120.0)


@pytest.fixture(scope="module")
def ring():
    return traffic.RingRoad(**SMALL)


def test_the_answer_is_certified_exact_and_cheapest_among_certified_gains(ring):
    hold = 3.0
    res = traffic.design_for_hold(ring, hold, trajectories=5, horizon=200.0)
    assert res.certified and res.simulation.stable and not res.simulation.collided.any()
    sys = ring.sampled_data(res.K)
    assert sd.lk_certificate(sys, hold).certified  # re-check in the user's coordinates
    assert sd.periodic_hold_limit(sys) >= hold
    Q, R = ring.cost_weights()
    assert sd.held_cost(sys, Q, R, hold) == pytest.approx(res.design.cost)
    # Any other gain certified for every hold up to `hold` costs at least as much there.
    plant = ring.analysis_plant()
    others = [k * ring.h2_controller() for k in (1.0, 0.5, 0.2, 0.1)]
    others += [ring.full_gain(sd.lqrd(plant, Q, R, h).K) for h in (1.0, 2.0, 5.0, 8.0)]
    for K in others:
        other = ring.sampled_data(K)
        if sd.lk_certificate(other, hold).certified:
            assert sd.held_cost(other, Q, R, hold) >= res.design.cost * (1 - 1e-9)


def test_design_command_prints_json(capsys):
    assert main(["design", "--hold", "3", "--n", "6", "--length", "120", "--trajectories", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"gain", "certified", "certificate", "exact_periodic", "simulation", "cost"} <= set(out)
    assert out["certified"] and out["certificate"] == "PROP2" and out["exact_periodic"] >= 3.0
    assert len(out["gain"]) == 12 and out["simulation"] is True


def test_design_study_rows_resume_and_draw(tmp_path, ring):
    kw = dict(k_mults=(1.0, 0.2), deltas_in=(3.0,), lqrd_holds=(1.0, 5.0), trajectories=3, horizon=150.0)
    rows = road_design.design_study(ring, checkpoint=tmp_path / "d.jsonl", **kw)
    assert [r.family for r in rows] == ["H2 x k_mult"] * 2 + ["Cor. 1 feasibility", "Cor. 1 max_margin"] + ["lqrd"] * 2
    for r in rows:
        assert r.certified <= r.exact  # a certificate for aperiodic holds never beats the periodic answer
        if r.certified > 0:
            assert math.isfinite(r.cost) and r.cost > 0
    again = road_design.design_study(ring, checkpoint=tmp_path / "d.jsonl", **kw)
    assert again == rows  # every row read back from the checkpoint
    fig, ax = traffic.plots.design_front_figure(rows, road_design.PAPER_DESIGN_LIMITS)
    assert len(ax.lines) >= 3


def test_lqrd_gain_costs_least_at_its_own_hold(ring):
    # The design study's lqrd rows are optimal at their design hold among all gains.
    Q, R = ring.cost_weights()
    res = sd.lqrd(ring.analysis_plant(), Q, R, 2.0)
    best = sd.held_cost(ring.sampled_data(ring.full_gain(res.K)), Q, R, 2.0)
    assert best == pytest.approx(np.trace(res.S), rel=1e-9)
    assert best <= sd.held_cost(ring.sampled_data(0.2 * ring.h2_controller()), Q, R, 2.0)


@pytest.mark.slow
def test_default_ring_design_for_ten_seconds():
    ring = traffic.RingRoad()
    hold = 10.0
    res = traffic.design_for_hold(ring, hold, trajectories=10)
    assert res.certified and res.simulation.stable and not res.simulation.collided.any()
    sys = ring.sampled_data(res.K)
    assert sd.lk_certificate(sys, hold).certified
    assert sd.periodic_hold_limit(sys) >= hold
    Q, R = ring.cost_weights()
    plant = ring.analysis_plant()
    for K in [k * ring.h2_controller() for k in (0.05, 0.02)] + [ring.full_gain(sd.lqrd(plant, Q, R, h).K)
                                                                  for h in (15.0, 20.0)]:
        other = ring.sampled_data(K)
        if sd.lk_certificate(other, hold).certified:
            assert sd.held_cost(other, Q, R, hold) >= res.design.cost * (1 - 1e-9)


def test_lifted_design_command_prints_the_guaranteed_cost(capsys):
    assert main(["design", "--hold", "3", "--n", "6", "--length", "120", "--trajectories", "5", "--method", "lifted",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "lifted" and out["certified"] and out["certificate"] == "LIFTED"
    # the bound covers the periodic hold too, and the periodic hold is the costliest pattern here
    assert out["cost"] <= out["guaranteed_cost"] <= 1.05 * out["cost"]
    assert out["exact_periodic"] >= 3.0 and out["simulation"] is True


def test_the_lifted_design_has_the_least_guaranteed_cost(ring, tmp_path):
    from traffic.hold_designs import FAMILIES, hold_designs
    rows = hold_designs(ring, (2.0,), simulate=False, checkpoint=tmp_path / "h.jsonl")
    assert [r.family for r in rows] == list(FAMILIES)
    for r in rows:
        assert r.designed
        assert 2.0 <= r.certified <= r.exact  # every family's gain is certified for the hold it was designed for
        assert r.cost <= r.guaranteed_cost  # the periodic hold is one pattern
    lifted = next(r for r in rows if r.family == "lifted")
    # the synthesis minimises the bound: any other certified gain's P is feasible for it (up to the inflation of
    # each verified bound, at most 10 %)
    assert all(lifted.guaranteed_cost <= 1.1 * r.guaranteed_cost for r in rows)
    again = hold_designs(ring, (2.0,), simulate=False, checkpoint=tmp_path / "h.jsonl")
    assert repr(again) == repr(rows)  # read back from the checkpoint (repr: nan, not simulated, is not == nan)


def test_designs_study_command_writes_rows_and_figure(tmp_path, capsys):
    assert main(["study", "designs", "--n", "6", "--length", "120", "--holds", "2", "--families", "lqrd", "lifted",
                 "--no-simulation", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "guaranteed" in out and "lifted" in out
    assert len((tmp_path / "designs.jsonl").read_text().splitlines()) == 2 and (tmp_path / "designs.png").exists()
