"""Safe perturbations of guided roads: the polytope in the road's coordinates, the box bound, the simulation."""

import json

import numpy as np
import pytest
import scipy.linalg

import sampledata as sd
from traffic import OpenRoad, RingRoad
from traffic.safety import (_remainders, braking_depth, nonlinear_level, perturbation_map, remainder_columns,
                            safe_perturbation, safe_polytope)
from traffic.safety_study import _full_state, adversarial_holds, boundary_validation, safety_study
from traffic.scenarios import HeadBrake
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


def test_the_curvature_bound_is_the_largest_second_derivative():
    ovm = RingRoad().ovm
    rng = np.random.default_rng(2)
    for lo, width in zip(rng.uniform(0, 40, size=30), rng.uniform(0.01, 20, size=30)):
        s = np.linspace(lo, lo + width, 20001)
        h = s[1] - s[0]
        second = np.abs(np.diff(ovm.V(s), 2)) / h ** 2  # V'' between grid points (jumps at s_st, s_go)
        bound = ovm.curvature(lo, lo + width)
        assert second.max() <= bound * (1 + 1e-6) + 1e-9
        assert bound <= second.max() * (1 + 1e-3) + 1e-9  # the largest, not just a bound
    with pytest.raises(ValueError, match="lo must be at most hi"):
        ovm.curvature(2.0, 1.0)


def test_the_remainder_is_bounded_on_the_nonlinear_set():
    road = _ring()
    res = safe_perturbation(road, delta=1.0, brake=True, nonlinear=True)
    nl = res.nonlinear
    assert nl is not None and 0 < res.nonlinear_scale < res.paper_scale
    c = nonlinear_level(road, nl)
    assert 0 < c < nl.level
    Bw, vehicles = remainder_columns(road)
    bounds = _remainders(road, nl)
    # the invariance condition holds at c and fails a little above it (the bisection's answer is the largest)
    gains = nl.gains[:len(vehicles)]
    assert gains @ bounds(c) <= np.sqrt(c)
    assert gains @ bounds(1.001 * c) > np.sqrt(1.001 * c)
    # every state of the set: each vehicle's linearisation error within its bound
    rng = np.random.default_rng(3)
    L = np.linalg.cholesky(np.linalg.inv(nl.P))
    u = rng.normal(size=(4000, nl.P.shape[0]))
    z = np.sqrt(c) * (u / np.linalg.norm(u, axis=1, keepdims=True)) * rng.uniform(0, 1, (4000, 1)) ** 0.1
    x = (z @ L.T) @ road.T.T
    s_star = road.spacings[vehicles]
    e = x[:, [2 * i for i in vehicles]]
    ovm = road.ovm
    r = ovm.V(s_star + e) - ovm.V(s_star) - ovm.dV(s_star) * e
    assert np.all(np.abs(r) <= bounds(c) * (1 + 1e-9) + 1e-15)
    assert np.abs(r).max() > 0.1 * bounds(c).max()  # the bound is of the right size


@pytest.mark.parametrize("make", [lambda: _ring(), lambda: _idm_ring()], ids=["ovm", "idm"])
def test_the_nonlinear_set_is_never_left_by_the_simulator(make):
    # the nonlinear road (OVM, or IDM with its interval-enclosed remainder) from the boundary of its certified set
    # with holds pushed to a face: x'Px stays within the level (up to the forward-Euler error of the simulator,
    # whose step is 1e-3 s here)
    road = make()
    K = road.h2_controller()
    res = safe_perturbation(road, K, delta=1.0, brake=True, nonlinear=True)
    nl = res.nonlinear
    c = nonlinear_level(road, nl)
    rng = np.random.default_rng(4)
    L = np.linalg.cholesky(np.linalg.inv(nl.P))
    u = rng.normal(size=(64, nl.P.shape[0]))
    z = np.sqrt(c) * (u / np.linalg.norm(u, axis=1, keepdims=True)) @ L.T
    sys = road.sampled_data(K)
    holds, _ = adversarial_holds(sys, nl.H, nl.b, z, 1.0, count=20)
    sim = simulate(road, K, holds, trajectories=64, horizon=25.0, dt=1e-3, start=z @ np.linalg.pinv(
        perturbation_map(road)).T, record_every=0.01, settle=0.0, diverge=0.0)
    states = _full_state(road, sim)
    V = np.einsum("rti,ij,rtj->rt", states, nl.P, states) / c
    assert not sim.collided.any() and not sim.braking_steps.any()
    assert V[:, 0] == pytest.approx(1.0, rel=1e-6)
    assert np.nanmax(V) <= 1 + 1e-3


def test_the_boundary_of_the_linear_set_under_adversarial_holds():
    road = _ring()
    K = road.h2_controller()
    res = safe_perturbation(road, K, delta=1.0, brake=True)
    got = boundary_validation(road, res.safe, K, runs=300, batch=150, horizon=30.0)
    assert got.runs == 300 and got.collisions == 0 and got.braked == 0
    assert got.predicted <= 1 + 1e-9  # the linear loop reaches the faces (its starts touch them), never crosses
    assert got.predicted >= 1 - 1e-6 and got.barrier <= 1 + 1e-3
    assert got.invariance == pytest.approx(1.0, rel=1e-6)  # the starts are on the boundary; the set is not left


def _linear_open_run(road, K, P, holds, depth, rng, points=20):
    """The linear open road pushed by a head error ``|v~0| <= depth``: bang-bang steepest ascent or random signs."""
    plant = road.plant(disturbance=True)
    A, B = plant.A, plant.B
    n, m = A.shape[0], B.shape[1] - 1
    M = np.zeros((n + m + 1, n + m + 1))
    M[:n, :n], M[:n, n:] = A, B
    x, path = np.zeros(n), [np.zeros(n)]
    for h in holds:
        u = -K @ x
        E = scipy.linalg.expm(M * h / points)[:n]
        for _ in range(points):
            w = depth * (np.sign(B[:, -1] @ P @ x) or 1.0) if rng is None else depth * rng.choice([-1.0, 1.0])
            x = E @ np.r_[x, u, w]
            path.append(x)
    return np.array(path)


def test_the_certified_braking_depth_keeps_the_open_road_safe():
    road = OpenRoad(5, guided=2)
    K = road.h2_controller()
    got = braking_depth(road, K, 1.0, brake=True)
    assert got.certified and 0 < got.nonlinear_depth < got.depth
    safe = got.safe
    H, b = safe_polytope(road, brake=True)
    rng = np.random.default_rng(5)
    worst_row, worst_V = -np.inf, 0.0
    for k in range(12):
        holds = rng.uniform(0.05, 1.0, size=15) if k % 2 else np.full(15, 1.0)
        for signs in (None, rng):
            path = _linear_open_run(road, K, safe.P, holds, got.depth, signs)
            worst_row = max(worst_row, float(np.max(path @ H.T / b)))
            worst_V = max(worst_V, float(np.max(np.einsum("ti,ij,tj->t", path, safe.P, path))))
    assert worst_row <= 1 + 1e-9 and worst_V <= safe.level * (1 + 1e-9)
    # the nonlinear road behind a head braking by the certified depth: no brake, no collision
    sim = simulate(road, K, 1.0, trajectories=1, horizon=60.0, perturbation=(0.0, 0.0),
                   head=HeadBrake(got.depth, 10.0))
    assert not sim.collided.any() and not sim.braking_steps.any()
    with pytest.raises(ValueError, match="road must be an OpenRoad"):
        braking_depth(_ring(), None, 1.0)
    # beyond the periodic limit (2.18 s) no lifted certificate exists: no depth, and the summary says why
    far = braking_depth(road, K, 3.0)
    assert not far.certified and far.depth == 0 and not far.safe.certified
    assert far.safe.status.message in far.summary()


def test_explicit_starts_and_holds_are_validated():
    road = _ring()
    K = road.h2_controller()
    with pytest.raises(ValueError, match=r"start must hold finite perturbations of shape \(trajectories=2"):
        simulate(road, K, 1.0, trajectories=2, start=np.zeros((3, 16)))
    with pytest.raises(ValueError, match="hold as an array must hold positive holds"):
        simulate(road, K, np.zeros((2, 3)), trajectories=2)
    # given holds [a, b] repeat b: the same run as the periodic hold when a = b
    start = np.tile([1.0, 0.5] * road.n, (2, 1))
    a = simulate(road, K, np.full((2, 1), 0.8), trajectories=2, horizon=20.0, start=start, settle=0.0, diverge=0.0)
    p = simulate(road, K, 0.8, trajectories=2, horizon=20.0, start=start, settle=0.0, diverge=0.0)
    assert np.array_equal(a.positions, p.positions)


def test_the_safety_study_resumes_its_rows(tmp_path):
    ring, open_road = RingRoad(6, 120.0), OpenRoad(4)
    kw = dict(ring=ring, open_road=open_road, positions=[1], trajectories=10, horizon=30.0)
    rings, opens = safety_study([1.0], checkpoint=tmp_path / "safety", **kw)
    assert len(rings) == 1 and len(opens) == 1
    r, o = rings[0], opens[0]
    assert 0 < r.nonlinear_scale < r.paper_scale <= r.unsafe_scale
    assert 0 < o.nonlinear_depth < o.depth <= o.unsafe_depth <= o.collision_depth
    assert r.unsafe_scale <= r.collision_scale
    again = safety_study([1.0], checkpoint=tmp_path / "safety", **kw)
    assert again == (rings, opens)


def test_the_safety_command_prints_and_writes_json(capsys):
    from traffic.cli import main

    small = ["--n", "6", "--length", "120"]
    assert main(["safety", "--hold", "1", "--json", "--linear-only", *small]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] and out["braking_depth"] is None and out["nonlinear"] is None
    p = out["perturbation"]
    assert p["dp"] == pytest.approx(7.5 * p["scale"]) and p["dv"] == pytest.approx(4.5 * p["scale"])
    direct = safe_perturbation(RingRoad(6, 120.0), None, 1.0, brake=True)
    assert p["scale"] == pytest.approx(direct.paper_scale, rel=1e-9)
    assert main(["safety", "--hold", "1", "--road", "open", "--guided", "2", "--json", *small]) == 0
    out = json.loads(capsys.readouterr().out)
    d = out["braking_depth"]
    assert d["certified"] and 0 < d["nonlinear"] < d["linear"]
    assert 0 < out["nonlinear"]["scale"] < out["perturbation"]["scale"]
    assert main(["safety", "--hold", "1", *small]) == 0
    text = capsys.readouterr().out
    assert "linear loop" in text and "nonlinear OVM" in text and "emergency brake untriggered" in text
    assert main(["safety", "--hold", "-1", *small]) == 2
    assert "delta" in capsys.readouterr().err


def test_the_safety_study_command_writes_its_figure(tmp_path, capsys):
    from traffic.cli import main

    args = ["study", "safety", "--n", "6", "--length", "120", "--holds", "1", "--positions", "1",
            "--trajectories", "10", "--horizon", "30", "--out", str(tmp_path)]
    assert main(args) == 0
    assert (tmp_path / "safety.png").stat().st_size > 0
    assert (tmp_path / "safety.ring.jsonl").exists() and (tmp_path / "safety.open.jsonl").exists()
    assert "simulated unsafe" in capsys.readouterr().out


@pytest.mark.slow
def test_ten_thousand_nonlinear_runs_from_the_boundaries_under_adversarial_holds():
    # the validation on Table I's ring at 1 s: the linear set (brake rows) and the proved nonlinear one
    road = RingRoad()
    K = road.h2_controller()
    res = safe_perturbation(road, K, 1.0, brake=True, nonlinear=True)
    linear = boundary_validation(road, res.safe, K, runs=10_000, horizon=60.0)
    assert linear.collisions == 0 and linear.braked == 0 and linear.barrier <= 1 + 1e-3
    c = nonlinear_level(road, res.nonlinear)
    proved = boundary_validation(road, res.nonlinear, K, runs=10_000, horizon=60.0, level=c, seed=1)
    assert proved.collisions == 0 and proved.braked == 0
    assert proved.invariance <= 1 + 1e-2  # the nonlinear set is not left (up to the Euler error at dt = 0.01 s)


def _idm_ring():
    import traffic

    return RingRoad(6, 72.0, traffic.IDM())


def test_the_idm_remainder_is_bounded_on_its_nonlinear_set():
    # the IDM is nonlinear in spacing, own and leader's velocity: the bound encloses its gradient on the box
    road = _idm_ring()
    res = safe_perturbation(road, delta=1.0, brake=True, nonlinear=True)
    nl = res.nonlinear
    c = nonlinear_level(road, nl)
    assert 0 < c < nl.level and 0 < res.nonlinear_scale < res.paper_scale
    _, vehicles = remainder_columns(road)
    bounds = _remainders(road, nl)
    rng = np.random.default_rng(5)
    L = np.linalg.cholesky(np.linalg.inv(nl.P))
    u = rng.normal(size=(4000, nl.P.shape[0]))
    z = np.sqrt(c) * (u / np.linalg.norm(u, axis=1, keepdims=True)) * rng.uniform(0, 1, (4000, 1)) ** 0.1
    x = (z @ L.T) @ road.T.T
    idm = road.model
    s_star, v_star = road.spacings[vehicles], road.equilibrium[1]
    e_s, e_v = x[:, [2 * i for i in vehicles]], x[:, [2 * i + 1 for i in vehicles]]
    e_l = x[:, [2 * ((i - 1) % road.n) + 1 for i in vehicles]]
    f_s, f_v, f_l = idm.partials(float(s_star[0]))
    r = (idm.acceleration(s_star + e_s, v_star + e_v, v_star + e_l)
         - (f_s * e_s + f_v * e_v + f_l * e_l))
    assert np.all(np.abs(r) <= bounds(c) * (1 + 1e-9) + 1e-15)  # sound (on the ellipsoid, about 24 times loose)


@pytest.mark.parametrize("radii", [(0.1, 0.05, 0.05), (0.5, 0.3, 0.3), (1.0, 0.5, 0.5)])
def test_the_idm_remainder_bound_encloses_the_remainder_on_its_box_and_is_of_its_size(radii):
    import traffic

    idm = traffic.IDM()
    s = 230.0 / 22
    v = float(idm.equilibrium_velocity(s))
    e = np.random.default_rng(0).uniform(-1, 1, size=(200_000, 3)) * np.array(radii)
    e[:8] = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * np.array(radii)  # corners
    f_s, f_v, f_l = idm.partials(s)
    r = idm.acceleration(s + e[:, 0], v + e[:, 1], v + e[:, 2]) - (f_s * e[:, 0] + f_v * e[:, 1] + f_l * e[:, 2])
    bound = idm.remainder_bound(s, radii)
    assert np.abs(r).max() <= bound <= 4 * np.abs(r).max()  # measured: 2.1 to 2.6 times the largest seen
