"""The open road as an application: a platoon behind a braking head vehicle."""

import dataclasses
import json

import numpy as np
import pytest

import sampledata as sd
import traffic


def _V(ovm, s):
    return np.where(s <= ovm.s_st, 0.0, np.where(s >= ovm.s_go, ovm.v_max,
                    ovm.v_max / 2 * (1 - np.cos(np.pi * (s - ovm.s_st) / (ovm.s_go - ovm.s_st)))))


def _rhs(road, s, v, lead_head, u):
    """The nonlinear right-hand side: OVM drivers, the guided one following its instruction ``u``."""
    ovm, g = road.ovm, road.guided[0] - 1
    lead = np.concatenate([[lead_head], v[:-1]])
    a = ovm.alpha * (_V(ovm, s) - v) + ovm.beta * (lead - v)
    if u is not None:
        v_star = road.equilibrium[1]
        a[g] = u if road.guidance == "acceleration" else ovm.alpha * (v_star + u - v[g]) + ovm.beta * (lead[g] - v[g])
    return a


def _numpy_platoon(road, K, hold_steps, head_v, dt, nsteps):
    """Forward Euler of the platoon behind the head in plain numpy (braking never triggers here)."""
    n = road.n
    s_star, v_star = road.equilibrium
    p = -(np.arange(n) + 1.0) * s_star
    v = np.full(n, v_star)
    hp, u = 0.0, None
    ps, vs = [p.copy()], [v.copy()]
    for k in range(nsteps):
        s = np.concatenate([[hp - p[0]], p[:-1] - p[1:]])
        if K is not None and k % hold_steps == 0:
            x = np.empty(2 * n)
            x[0::2], x[1::2] = s - s_star, v - v_star
            u = float(-K[0] @ x)
        a = _rhs(road, s, v, head_v[k], u)
        hp += head_v[k] * dt
        p, v = p + v * dt, np.maximum(v + a * dt, 0.0)
        ps.append(p.copy())
        vs.append(v.copy())
    return np.array(ps), np.array(vs)


@pytest.mark.parametrize("guided", [False, True])
def test_the_platoon_matches_plain_numpy(guided):
    road = traffic.OpenRoad(n=6, guided=3)
    K = road.h2_controller() if guided else None
    brake = traffic.HeadBrake(depth=1.0, duration=8.0, start=1.0)
    sim = traffic.simulate(road, K, 0.7, trajectories=1, horizon=20.0, dt=0.01, record_every=0.01, head=brake,
                           perturbation=(0.0, 0.0))
    head_v = brake.velocity(np.arange(2001) * 0.01, road.equilibrium[1])
    ps, vs = _numpy_platoon(road, K, 70, head_v, 0.01, 2000)
    assert sim.braking_steps[0] == 0 and sim.clamped_steps[0] == 0
    assert np.abs(sim.positions[0] - ps).max() < 1e-8 and np.abs(sim.velocities[0] - vs).max() < 1e-9
    assert np.allclose(sim.head_velocity, head_v)


def test_at_equilibrium_with_a_steady_head_nothing_moves():
    road = traffic.OpenRoad(n=5, guided=2)
    v_star = road.equilibrium[1]
    sim = traffic.simulate(road, road.h2_controller(), 1.0, trajectories=2, horizon=30.0,
                           head=lambda t: np.full_like(t, v_star), perturbation=(0.0, 0.0))
    assert np.abs(sim.velocities - v_star).max() < 1e-9 and sim.stable  # round-off only


@pytest.mark.parametrize("guidance", ["acceleration", "velocity"])
def test_the_linearised_plant_is_the_jacobian_of_the_nonlinear_model(guidance):
    road = traffic.OpenRoad(n=4, guided=2, guidance=guidance)
    plant = road.plant(disturbance=True)
    s_star, v_star = road.equilibrium
    n, eps = road.n, 1e-6

    def f(x, u, v0):
        s, v = x[0::2] + s_star, x[1::2] + v_star
        lead = np.concatenate([[v_star + v0], v[:-1]])
        out = np.empty(2 * n)
        out[0::2], out[1::2] = lead - v, _rhs(road, s, v, v_star + v0, u)
        return out

    x0 = np.zeros(2 * n)
    J = np.column_stack([(f(x0 + eps * e, 0.0, 0.0) - f(x0 - eps * e, 0.0, 0.0)) / (2 * eps) for e in np.eye(2 * n)])
    assert np.allclose(J, plant.A, atol=1e-6)
    assert np.allclose((f(x0, eps, 0.0) - f(x0, -eps, 0.0)) / (2 * eps), plant.B[:, 0], atol=1e-6)
    assert np.allclose((f(x0, 0.0, eps) - f(x0, 0.0, -eps)) / (2 * eps), plant.B[:, 1], atol=1e-6)


def test_small_waves_stay_below_the_certified_h_infinity_level():
    road = traffic.OpenRoad(n=5, guided=3)
    K = road.h2_controller()
    sys = sd.SampledDataSystem(road.plant(disturbance=True), K, inputs=["u"])
    hold = 0.5
    level = sd.hinf_min_gamma(sys, hold)
    assert level.certified
    brake = traffic.HeadBrake(depth=0.05, duration=8.0, start=1.0)
    sim = traffic.simulate(road, K, hold, trajectories=1, horizon=120.0, record_every=0.05, head=brake,
                           perturbation=(0.0, 0.0))
    _, l2 = traffic.wave_amplification(sim)
    assert l2 <= level.gamma
    assert 0 < l2


@pytest.mark.parametrize("make, msg", [
    (lambda: traffic.OpenRoad(n=5, guided=6), r"guided must be an integer in \[1, n=5\]"),
    (lambda: traffic.OpenRoad(n=5, guided=0), r"guided must be an integer in \[1, n=5\]"),
    (lambda: traffic.OpenRoad(n=5, spacing=40.0), r"lies outside \(s_st, s_go\)"),
    (lambda: traffic.simulate(traffic.OpenRoad(n=3), None, 1.0, horizon=5.0,
                              head=lambda t: np.where(t > 1, np.nan, 10.0)), "finite and >= 0"),
    (lambda: traffic.simulate(traffic.OpenRoad(n=3), None, 1.0, horizon=5.0, head=lambda t: 3.0),
     "must return real velocities of shape"),
    (lambda: traffic.simulate(traffic.OpenRoad(n=3), None, 1.0, horizon=5.0,
                              head=traffic.HeadBrake(depth=50.0)), "exceeds v\\*"),
    (lambda: traffic.HeadBrake(duration=0.0), "duration must be > 0"),
])
def test_bad_open_road_input(make, msg):
    with pytest.raises(ValueError, match=msg):
        make()


def test_the_wave_study_resumes_and_draws(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from traffic import plots, waves

    road = traffic.OpenRoad(n=4)
    opts = dict(positions=(1, 4), holds=(0.5, 3.0), horizon=60.0, checkpoint=tmp_path / "w.jsonl")
    rows = waves.wave_study(road, **opts)
    assert [(r.position, r.hold) for r in rows] == [(0, 0.0), (1, 0.5), (1, 3.0), (4, 0.5), (4, 3.0)]
    for r in rows[1:]:
        assert (r.hold < r.exact) == np.isfinite(r.level)  # Prop. 4 never certifies beyond the exact limit
        if np.isfinite(r.level):
            assert r.l2 <= r.level
    monkeypatch.setattr(waves, "simulate", lambda *a, **k: pytest.fail("a finished row was recomputed"))
    np.testing.assert_equal([dataclasses.astuple(r) for r in waves.wave_study(road, **opts)],
                            [dataclasses.astuple(r) for r in rows])  # nan == nan here
    fig, _ = plots.wave_figure(rows)
    fig.savefig(tmp_path / "w.png")


def test_cli_open_road(tmp_path, capsys):
    from traffic.cli import main

    small = ["--n", "4", "--length", "80"]
    assert main(["hold-limit", "--road", "open", "--guided", "2", "--json", "--no-simulation", *small]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lk"] <= out["lifted"] <= out["exact_periodic"]
    fig = tmp_path / "open.png"
    assert main(["simulate", "--road", "open", "--hold", "1.0", "--head-brake", "1,6", "--horizon", "40",
                 "--trajectories", "1", "--perturbation", "0,0", "--out", str(fig), *small]) == 0
    assert fig.exists() and "wave at the tail" in capsys.readouterr().out
    assert main(["study", "open-road", "--holds", "0.5", "--positions", "1", "--horizon", "40", "--jobs", "2",
                 "--out", str(tmp_path / "s"), *small]) == 0
    assert (tmp_path / "s" / "open_road.png").exists() and "Prop. 4 level" in capsys.readouterr().out
    # on the ring every position is alike: guiding vehicle 3 is guiding vehicle 1
    quick = ["--json", "--no-simulation", "--no-lifted", *small]
    limits = []
    for who in ("1", "3"):
        assert main(["hold-limit", "--guided", who, *quick]) == 0
        limits.append(json.loads(capsys.readouterr().out)["exact_periodic"])
    assert limits[1] == pytest.approx(limits[0], rel=1e-9)
    with pytest.raises(SystemExit):
        main(["simulate", "--road", "open", "--hold", "1", "--head-brake", "deep"])
