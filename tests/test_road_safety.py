"""Safe perturbations of guided roads: the polytope in the road's coordinates, the box bound, the simulation."""

import numpy as np
import pytest

import sampledata as sd
from traffic import OpenRoad, RingRoad
from traffic.safety import perturbation_map, safe_perturbation, safe_polytope
from traffic.simulate import PAPER_PERTURBATION, S_D, simulate


def _ring():
    return RingRoad(8, 160.0)


@pytest.mark.parametrize("road", [_ring(), OpenRoad(6)], ids=["ring", "open"])
def test_the_perturbation_map_gives_the_simulators_spacings(road):
    rng = np.random.default_rng(0)
    n = road.n
    s_star, _ = road.equilibrium
    dp, dv = rng.normal(size=n), rng.normal(size=n)
    places = -(np.arange(n) + (0 if isinstance(road, RingRoad) else 1)) * s_star + dp
    head = places[-1] + road.length if isinstance(road, RingRoad) else 0.0
    gaps = np.r_[head - places[0], places[:-1] - places[1:]]  # as the simulator computes them
    full = np.ravel(np.column_stack([gaps - s_star, dv]))
    p = np.ravel(np.column_stack([dp, dv]))
    assert np.allclose(road.T @ (perturbation_map(road) @ p), full)


def test_the_polytope_is_the_safe_distance_and_the_speed_range():
    road = _ring()
    H, b = safe_polytope(road)
    s_star, v_star = road.equilibrium
    x = np.zeros(2 * road.n)
    x[2], x[4] = -(s_star - S_D), s_star - S_D  # vehicle 2 at the safe distance, vehicle 3 far behind its leader
    z = road.S @ x
    assert np.allclose(road.T @ z, x)  # a state of the ring (its spacings sum to the length)
    slack = H @ z - b
    assert slack[3] == pytest.approx(0.0, abs=1e-12) and np.delete(slack, 3).max() < 0
    assert H.shape == (3 * road.n, 2 * road.n - 1)
    assert np.allclose(b[1::3], road.ovm.v_max - v_star) and np.allclose(b[2::3], v_star)
    with pytest.raises(ValueError, match="s_d=30 m must be below every equilibrium spacing"):
        safe_polytope(road, 30.0)


def test_the_certified_box_lies_in_the_safe_set_and_its_runs_do_not_collide():
    road = _ring()
    res = safe_perturbation(road, delta=1.0)
    assert res.certified and 0 < res.paper_scale and 0 < res.radius
    safe = res.safe
    M = perturbation_map(road)
    a = res.paper_scale * np.tile(PAPER_PERTURBATION, road.n)
    rng = np.random.default_rng(1)
    corners = a * rng.choice([-1.0, 1.0], size=(2000, a.size))  # the worst of a box is at its corners
    values = np.einsum("ij,jk,ik->i", corners @ M.T, safe.P, corners @ M.T)
    assert values.max() <= safe.level * (1 + 1e-12)
    # the bound is sound but not exact: the worst sampled corner is below the level
    assert values.max() > 0.2 * safe.level
    # the nonlinear road from the same box, held for 1 s: no collision (validation, not proof)
    sim = simulate(road, road.h2_controller(), 1.0, trajectories=20, horizon=200.0,
                   perturbation=tuple(res.paper_scale * np.asarray(PAPER_PERTURBATION)))
    assert not sim.collided.any() and sim.converged.all()


def test_beyond_the_limit_nothing_is_certified_and_the_box_is_scale_free():
    road = _ring()
    K = road.h2_controller()
    limit = float(sd.periodic_hold_limit(road.sampled_data(K)))
    far = safe_perturbation(road, K, 1.2 * limit)
    assert not far.certified and far.paper_scale == 0.0
    with pytest.raises(ValueError, match="shape must be 'paper' or 'ball'"):
        safe_perturbation(road, K, 1.0, shape="box")
    ball = safe_perturbation(road, K, 1.0, shape="ball")
    paper = safe_perturbation(road, K, 1.0)
    assert ball.radius >= paper.radius * (1 - 1e-6)  # the ball shape is the largest radius


def test_the_brake_rows_keep_the_simulators_emergency_brake_untriggered():
    # on states of the polytope with the brake rows, the simulator's condition never holds
    from traffic.simulate import A_MIN

    road = _ring()
    H, b = safe_polytope(road, brake=True)
    assert H.shape[0] == 4 * road.n
    s_star, v_star = road.equilibrium
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(20000):
        z = rng.normal(size=H.shape[1]) * rng.uniform(0.1, 20)
        if np.any(H @ z > b):
            continue
        x = road.T @ z
        s, v = s_star + x[0::2], v_star + x[1::2]
        lead = np.roll(v, 1)  # vehicle 1 follows vehicle n
        triggered = (v > lead) & ((s <= S_D) | (v * v - lead * lead >= 2 * abs(A_MIN) * (s - S_D)))
        assert not triggered.any()
        checked += 1
    assert checked > 1000
    # and the brake can be what binds: the certified perturbation is no larger with it
    plain = safe_perturbation(road, delta=1.0)
    braked = safe_perturbation(road, delta=1.0, brake=True)
    assert braked.certified and braked.paper_scale <= plain.paper_scale * (1 + 1e-9)
