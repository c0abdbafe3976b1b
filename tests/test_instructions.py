"""Rounded instructions: the band every held run ends in, against a closed form, the periodic worst case and runs."""

from __future__ import annotations

import json
import os

import control
import numpy as np
import pytest

import sampledata as sd
import traffic
from traffic.cli import main
from traffic.instructions import rounded_band
from traffic.presets import preset
from traffic.sumo import simulate_sumo, sumo_available


def test_the_integrator_s_band_is_the_closed_form_or_above_it():
    # x' = u, u = -k x_k + e with |e| <= w: x_(k+1) = (1 - k h) x_k + h e, whose worst case is w / k for every
    # hold pattern with k h < 1 (every term's weight sums to 1 / k); the certified band may not be below it
    k, w, delta = 2.0, 0.25, 0.3
    sys = sd.SampledDataSystem(control.ss(0.0, 1.0, 1.0, 0.0), [[k]])
    safe = sd.safe_level(sys, [[1.0], [-1.0]], [10.0, 10.0], delta, disturbance=[[1.0]])
    band = np.sqrt(safe.reach(w) / safe.P[0, 0])
    assert safe.certified and w / k <= band <= 2 * w / k / (1 - k * delta / 2)


@pytest.fixture(scope="module")
def band():
    ring = preset("sugiyama").road()
    return ring, ring.h2_controller(), rounded_band(ring, None, 1.0, 0.5)


def test_the_certified_band_holds_the_exact_periodic_worst_case(band):
    _, _, b = band
    assert b.certified and np.isfinite(b.dv) and np.isfinite(b.ds)
    assert b.periodic_dv <= b.dv and b.periodic_ds <= b.ds
    assert "every run ends within" in b.summary()


def _worst_end(sim, ring, every):
    v, p = sim.velocities[:, -every:], sim.positions[:, -every:]
    s = np.concatenate([p[..., -1:] + ring.length - p[..., :1], p[..., :-1] - p[..., 1:]], axis=-1)
    return float(np.abs(v - ring.equilibrium[1]).max()), float(np.abs(s - np.asarray(ring.spacings)).max())


def test_our_runs_with_rounded_instructions_end_in_the_band(band):
    ring, K, b = band
    sim = traffic.simulate(ring, K, 1.0, trajectories=5, quantum=0.5, settle=0.0)
    assert not sim.collided.any() and not sim.converged.any()  # chatter, not convergence
    dv, ds = _worst_end(sim, ring, 60)
    assert 0 < dv <= b.dv and ds <= b.ds
    # and inside the linear loop's exact worst case for periodic holds (at its updates; these runs are measured at
    # every recorded second of the nonlinear ring, so this could fail, and does not)
    assert dv <= b.periodic_dv and ds <= b.periodic_ds


@pytest.mark.skipif(not sumo_available() and not os.environ.get("TRAFFIC_REQUIRE_SUMO"),
                    reason="the sumo extra is not installed")
def test_sumo_s_runs_with_rounded_instructions_end_in_the_band(band):
    ring, K, b = band
    sim = simulate_sumo(ring, K, 1.0, trajectories=3, quantum=0.5, settle=0.0)
    dv, ds = _worst_end(sim, ring, 60)
    assert not sim.collided.any() and 0 < dv <= b.dv and ds <= b.ds


def test_the_instructions_are_rounded_to_the_quantum():
    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    sim = traffic.simulate(ring, K, 1.0, trajectories=1, horizon=20.0, record_every=0.01, quantum=0.5, settle=0.0,
                           diverge=0.0)
    a = np.diff(sim.velocities[0, :, 0]) / 0.01
    moving = sim.velocities[0, 1:, 0] > 0.5
    np.testing.assert_allclose(a[moving] / 0.5, np.round(a[moving] / 0.5), atol=1e-6)


def test_a_quantum_must_be_positive():
    ring = preset("sugiyama").road()
    with pytest.raises(sd.InvalidValueError, match="quantum"):
        traffic.simulate(ring, ring.h2_controller(), 1.0, quantum=0.0)
    with pytest.raises(sd.InvalidValueError, match="quantum"):
        rounded_band(ring, None, 1.0, -0.5)


def test_safety_and_simulate_take_a_quantum(capsys, tmp_path):
    assert main(["safety", "--preset", "sugiyama", "--hold", "1", "--quantum", "0.5", "--linear-only", "--json",
                 "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)["ultimate_bound"]
    assert out["certified"] and out["periodic_dv"] <= out["dv"] and out["quantum"] == 0.5
    assert main(["simulate", "--preset", "sugiyama", "--hold", "1", "--quantum", "0.5", "--trajectories", "2",
                 "--json", "--quiet", "--out", str(tmp_path / "x.png")]) == 0
    assert json.loads(capsys.readouterr().out)["quantum"] == 0.5
    with pytest.raises(SystemExit):
        main(["simulate", "--preset", "sugiyama", "--hold", "1", "--quantum", "0", "--quiet"])


# --- comfortable accelerations: the instruction saturated to [lo, hi] ---

def test_from_the_corners_of_the_never_saturated_box_the_runs_converge_unsaturated():
    from traffic.safety import safe_perturbation
    from traffic.simulate import PAPER_PERTURBATION

    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    res = safe_perturbation(ring, K, 1.0, accel_bounds=(-1.0, 0.5))
    free = safe_perturbation(ring, K, 1.0)
    assert res.certified and res.binding.startswith("accel bound") and res.paper_scale < free.paper_scale
    rng = np.random.default_rng(1)
    signs = rng.choice([-1.0, 1.0], size=(6, 2 * ring.n))
    corners = signs * np.tile(np.asarray(PAPER_PERTURBATION), ring.n) * res.paper_scale
    bounded = traffic.simulate(ring, K, 1.0, trajectories=6, start=corners, accel_bounds=(-1.0, 0.5),
                               record_every=0.5)
    linear = traffic.simulate(ring, K, 1.0, trajectories=6, start=corners, record_every=0.5)
    assert bounded.stable and not bounded.collided.any()
    # the saturation never acted: the same runs as without it
    np.testing.assert_array_equal(bounded.velocities, linear.velocities)


def test_bounds_that_do_not_hold_zero_are_refused():
    ring = preset("sugiyama").road()
    K = ring.h2_controller()
    for bad in ((0.0, 2.0), (-3.0, -1.0), (1.0,)):
        with pytest.raises(sd.InvalidValueError, match="accel_bounds"):
            traffic.simulate(ring, K, 1.0, accel_bounds=bad)
    velocity = traffic.RingRoad(guidance="velocity")
    with pytest.raises(sd.InvalidValueError, match="acceleration instruction"):
        traffic.simulate(velocity, velocity.h2_controller(), 1.0, accel_bounds=(-3.0, 2.0))
    with pytest.raises(SystemExit):
        main(["safety", "--hold", "1", "--accel-bounds=0,2", "--quiet"])
