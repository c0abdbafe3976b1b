"""Several guided vehicles, drivers who differ, and instructions refreshed out of step, on both roads."""

import json
import math

import numpy as np
import pytest

import sampledata as sd
import traffic
from traffic.drivers import NoEquilibriumError, common_equilibrium, drivers, random_drivers


def _vector_field(road, x, u):
    """The nonlinear OVM road in error coordinates, written out independently of the plant's blocks."""
    n, v_star = road.n, road.equilibrium[1]
    s = road.spacings + x[0::2]
    v = v_star + x[1::2]
    ring = isinstance(road, traffic.RingRoad)
    lead = np.concatenate([[v[-1] if ring else v_star], v[:-1]])
    out = np.empty(2 * n)
    out[0::2] = lead - v
    for i, d in enumerate(road.drivers):
        acc = d.alpha * (d.V(s[i]) - v[i]) + d.beta * (lead[i] - v[i])
        if i + 1 in road.guided:
            c = road.guided.index(i + 1)
            acc = u[c] if road.guidance == "acceleration" else d.alpha * (v_star + u[c] - v[i]) + d.beta * (
                lead[i] - v[i])
        out[2 * i + 1] = acc
    return out


@pytest.mark.parametrize("road", [
    traffic.RingRoad(n=6, length=120.0, ovm=random_drivers(6, 0.1, seed=1), guided=[2, 5]),
    traffic.RingRoad(n=5, length=100.0, ovm=random_drivers(5, 0.2, seed=2), guided=[1, 3, 4], guidance="velocity"),
    traffic.OpenRoad(n=5, spacing=18.0, guided=[1, 4], ovm=random_drivers(5, 0.1, seed=3)),
    traffic.OpenRoad(n=4, guided=[4, 2], guidance="velocity", ovm=drivers(4, beta=[0.8, 0.9, 1.0, 1.1])),
])
def test_the_plant_is_the_jacobian_of_the_nonlinear_road(road):
    n, m = road.n, road.ninputs
    plant = road.plant()
    eps = 1e-6
    x0, u0 = np.zeros(2 * n), np.zeros(m)
    assert np.abs(_vector_field(road, x0, u0)).max() < 1e-9  # an equilibrium
    A = np.column_stack([(_vector_field(road, eps * e, u0) - _vector_field(road, -eps * e, u0)) / (2 * eps)
                         for e in np.eye(2 * n)])
    B = np.column_stack([(_vector_field(road, x0, eps * e) - _vector_field(road, x0, -eps * e)) / (2 * eps)
                         for e in np.eye(m)])
    np.testing.assert_allclose(plant.A, A, atol=1e-6)
    np.testing.assert_allclose(plant.B, B, atol=1e-6)


def test_one_guided_vehicle_and_alike_drivers_change_nothing():
    ring = traffic.RingRoad()
    same = traffic.RingRoad(guided=[1], ovm=drivers(20))
    assert same.homogeneous and same.ovm == traffic.OVM() and same.guided == (1,)
    np.testing.assert_array_equal(same.plant().A, ring.plant().A)
    np.testing.assert_array_equal(same.h2_controller(), ring.h2_controller())
    # Li, Dong, Wu: the default ring's exact periodic limit is about 1.667 s
    assert sd.periodic_hold_limit(ring.sampled_data(ring.h2_controller())) == pytest.approx(1.6672, abs=1e-4)
    assert repr(ring) == repr(same)


def test_drivers_who_differ_share_one_velocity_and_fill_the_ring():
    population = random_drivers(20, 0.2, seed=7)
    ring = traffic.RingRoad(ovm=population)
    s_bar, v_star = ring.equilibrium
    assert not ring.homogeneous and s_bar == 20.0
    assert ring.spacings.sum() == pytest.approx(400.0, rel=1e-12)
    np.testing.assert_allclose([d.V(s) for d, s in zip(population, ring.spacings)], v_star, rtol=1e-10)
    assert np.ptp(ring.spacings) > 1.0  # they do differ
    assert random_drivers(20, 0.2, seed=7) == population and random_drivers(20, 0.2, seed=8) != population
    assert random_drivers(3, 0.0) == (traffic.OVM(),) * 3
    ranged = random_drivers(50, ranges={"beta": (0.8, 1.0), "v_max": (25.0, 30.0)}, seed=3)
    assert all(0.8 <= d.beta <= 1.0 and 25.0 <= d.v_max <= 30.0 and d.alpha == 0.6 for d in ranged)
    assert np.ptp([d.beta for d in ranged]) > 0.1


def test_no_equilibrium_is_a_clear_error():
    population = drivers(3, s_st=[5.0, 6.0, 7.0])
    with pytest.raises(NoEquilibriumError, match="spacings must sum to 15 m"):
        common_equilibrium(population, 15.0)
    with pytest.raises(NoEquilibriumError, match="slowest driver's"):
        traffic.RingRoad(n=3, length=150.0, ovm=drivers(3, v_max=[30.0, 25.0, 30.0]))


def test_the_h2_gain_of_several_guided_vehicles():
    ring = traffic.RingRoad(guided=[1, 6, 11, 16])
    K = ring.h2_controller()
    assert K.shape == (4, 40) and ring.plant().input_labels == ["u1", "u6", "u11", "u16"]
    sys = ring.sampled_data(K)
    assert sys.continuous_abscissa() < 0
    heavy = ring.h2_controller(gamma_u=[1.0, 1.0, 1.0, 100.0])
    assert np.linalg.norm(heavy[3]) < np.linalg.norm(K[3])  # a dearer input is used less
    # evenly spaced guided vehicles hold longer than one
    assert sd.periodic_hold_limit(sys) > sd.periodic_hold_limit(traffic.RingRoad().sampled_data(
        traffic.RingRoad().h2_controller()))


def test_the_simulator_follows_the_staggered_linear_loop():
    # tiny perturbations: the nonlinear Euler run and the exact cycle maps agree (Euler's O(dt) aside)
    ring = traffic.RingRoad(n=8, length=160.0, ovm=random_drivers(8, 0.1, seed=4), guided=[1, 5])
    K = ring.h2_controller()
    T, offsets = 1.2, [0.0, 0.6]
    sim = traffic.simulate(ring, K, T, offsets=offsets, trajectories=1, horizon=12.0, record_every=T, dt=0.001,
                           perturbation=(1e-3, 1e-3), settle=0.0, diverge=0.0)
    s_bar, v_star = ring.equilibrium
    p, v = sim.positions[0], sim.velocities[0]
    spacing = np.concatenate([p[:, -1:] + ring.length, p[:, :-1]], axis=1) - p
    x = np.empty((p.shape[0], 16))
    x[:, 0::2], x[:, 1::2] = spacing - ring.spacings, v - v_star
    loop = sd.StaggeredLoop(ring.sampled_data(K), phases=np.array(offsets) / T)
    z = np.concatenate([ring.S @ x[0], np.zeros(2)])
    cycle = loop.lifted_matrix(T)
    for k in range(1, 10):
        z = cycle @ z
        assert np.linalg.norm(z[:15] - ring.S @ x[k]) <= 0.01 * np.linalg.norm(ring.S @ x[k])  # unstaggered: 23 %+


@pytest.mark.parametrize("make, msg", [
    (lambda: traffic.RingRoad(guided=[1, 1]), "guided lists a vehicle twice"),
    (lambda: traffic.RingRoad(guided=[0, 3]), r"guided must be an integer in \[1, n=20\]"),
    (lambda: traffic.OpenRoad(n=5, guided=[]), r"guided must be an integer in \[1, n=5\]"),
    (lambda: traffic.RingRoad(n=4, length=80.0, ovm=drivers(3)), r"model has 3 drivers; expected one per vehicle"),
    (lambda: drivers(3, beta=[1.0, 2.0]), r"beta has shape \(2,\); expected a number or shape \(3,\)"),
    (lambda: drivers(3, gamma=1.0), "unknown OVM parameters"),
    (lambda: random_drivers(3, 1.5), r"spread must be a number in \[0, 1\)"),
    (lambda: random_drivers(3, ranges={"beta": (1.0, 0.5)}), r"ranges\['beta'\] must be \(low, high\)"),
    (lambda: random_drivers(3, ranges={"gamma": (1.0, 2.0)}), "ranges names unknown OVM parameters"),
    (lambda: traffic.RingRoad(guided=[1, 6]).h2_controller(gamma_u=[1.0, 2.0, 3.0]), "gamma_u has shape"),
    (lambda: traffic.RingRoad(guided=[1, 6]).check_gain(np.zeros((1, 40))),
     r"K has shape \(1, 40\); expected \(2, 40\)"),
    (lambda: traffic.simulate(traffic.RingRoad(guided=[1, 6]), np.zeros((2, 40)), 1.0, offsets=[0.0, 1.0]),
     r"offsets must be one time in \[0, hold=1\) s per guided vehicle"),
])
def test_bad_input(make, msg):
    with pytest.raises(ValueError, match=msg):
        make()


def test_the_penetration_study_resumes_and_never_certifies_beyond_the_exact_limit(tmp_path, capsys):
    from traffic.cli import main

    args = ["study", "penetration", "--n", "10", "--length", "200", "--counts", "1", "2", "--trajectories", "5",
            "--horizon", "150", "--out", str(tmp_path)]
    assert main(args) == 0
    first = (tmp_path / "penetration.jsonl").read_text()
    assert (tmp_path / "penetration.png").exists() and "staggered" in capsys.readouterr().out
    assert main(args) == 0 and (tmp_path / "penetration.jsonl").read_text() == first  # resumed, nothing recomputed
    from traffic.mixed_study import penetration_study

    rows = penetration_study(traffic.RingRoad(n=10, length=200.0), (1, 2), checkpoint=tmp_path / "penetration.jsonl")
    by = {(r.count, r.timing): r for r in rows}
    for r in rows:
        assert r.certified <= r.exact and (math.isnan(r.prop2) or r.prop2 <= r.certified)
    # one guided vehicle: staggering is nothing; two: each driver refreshed at its own half of the period
    assert by[1, "staggered"].exact == pytest.approx(by[1, "synchronous"].exact, rel=1e-8)
    assert by[2, "staggered"].exact != pytest.approx(by[2, "synchronous"].exact, rel=1e-3)


def test_the_drivers_study_and_its_common_certificate(tmp_path):
    from traffic.mixed_study import drivers_study

    rows, robust = drivers_study(traffic.RingRoad(n=6, length=120.0), (0.0, 0.1), populations=2,
                                 checkpoint=tmp_path / "drivers")
    assert [(r.spread, r.population) for r in rows] == [(0.0, 0), (0.1, 0), (0.1, 1)]
    for r in rows:
        assert 0 < r.lifted <= r.exact
    for r in robust:
        least = min(x.exact for x in rows if x.spread == r.spread)
        assert r.least_exact == pytest.approx(least) and 0 < r.robust <= least
        assert r.robust <= min(x.lifted for x in rows if x.spread == r.spread) + 0.011


def test_hold_limit_with_several_guided_drivers_staggered(capsys):
    from traffic.cli import main

    assert main(["hold-limit", "--n", "10", "--length", "200", "--guided", "1,6", "--staggered", "--json",
                 "--no-simulation", "--driver-spread", "0.1", "--seed", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["staggered_certified"] <= out["staggered_exact"] and out["lifted"] <= out["exact_periodic"]
    assert out["staggered_certified"] == pytest.approx(2 * out["staggered_certified_gap"])
    assert main(["hold-limit", "--guided", "1,1", "--no-simulation", "--no-lifted"]) == 2
    assert "guided lists a vehicle twice" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["hold-limit", "--guided", "1,x"])
