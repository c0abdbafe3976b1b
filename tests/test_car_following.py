"""Car-following models beyond the OVM: their equilibria, exact partials and roads, against independent code."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

import sampledata as sd
import traffic
from traffic.drivers import common_equilibrium, drivers, random_drivers

MODELS = [traffic.OVM(), traffic.IDM(), traffic.FVDM(), traffic.IDM(v0=20.0, T=1.5, delta=2.0, length=4.0)]
SPACINGS = {traffic.OVM: [12.0, 20.0, 30.0], traffic.IDM: [8.0, 10.4545, 25.0, 60.0], traffic.FVDM: [9.0, 15.0, 30.0]}


def _spacings(model):
    return SPACINGS[type(model)]


@pytest.mark.parametrize("model", MODELS, ids=repr)
def test_the_equilibrium_is_a_rest_point_and_the_inverse_of_its_spacing(model):
    for s in _spacings(model):
        v = float(model.equilibrium_velocity(s))
        assert 0 < v < model.v_max
        assert abs(float(model.acceleration(s, v, v))) < 1e-9
        assert float(model.equilibrium_spacing(v)) == pytest.approx(s, rel=1e-10)


@pytest.mark.parametrize("model", MODELS, ids=repr)
def test_the_partials_are_the_acceleration_s_derivatives(model):
    # central differences of the model's own acceleration, an independent computation of each partial
    for s in _spacings(model):
        v = float(model.equilibrium_velocity(s))
        h = 1e-5 * max(1.0, s)
        f = model.acceleration
        numeric = ((f(s + h, v, v) - f(s - h, v, v)) / (2 * h),
                   (f(s, v + 1e-6, v) - f(s, v - 1e-6, v)) / 2e-6,
                   (f(s, v, v + 1e-6) - f(s, v, v - 1e-6)) / 2e-6)
        np.testing.assert_allclose(model.partials(s), numeric, rtol=1e-6, atol=1e-9)


def test_the_sugiyama_ring_forms_waves_without_guidance():
    # the independent numbers: equilibrium 3.454 m/s, an open-loop mode growing at 0.023 1/s
    ring = traffic.RingRoad(n=22, length=230.0, model=traffic.IDM())
    gap = 230.0 / 22 - 5.0
    v = scipy.optimize.brentq(lambda v: (2 + v) / math.sqrt(1 - (v / 30) ** 4) - gap, 0, 29.9)
    assert ring.equilibrium[1] == pytest.approx(v, rel=1e-12) and round(v, 3) == 3.454
    # every vehicle an IDM driver (vehicle 1's row is the plant's with its own driver put back)
    A = ring.plant().A.copy()
    a1, a2, a3 = traffic.IDM().coefficients(230 / 22)
    A[1, 0], A[1, 1], A[1, -1] = a1, -a2, a3
    assert round(np.linalg.eigvals(A).real.max(), 3) == 0.023
    assert ring.string_stability < 0
    # held at u = 0 the guided vehicle keeps its speed and leads a platoon: no growing mode
    assert np.linalg.eigvals(ring.plant().A).real.max() <= 1e-12


def test_the_string_criterion_is_the_transfer_gain():
    # a2^2 - a3^2 - 2 a1 >= 0 exactly when |(a3 jw + a1) / (-w^2 + a2 jw + a1)| <= 1 at every frequency
    for model in MODELS:
        for s in _spacings(model):
            a1, a2, a3 = model.coefficients(s)
            w = np.logspace(-3, 2, 4000)
            gain = np.abs((a3 * 1j * w + a1) / (-(w**2) + a2 * 1j * w + a1)).max()
            criterion = traffic.CarFollowingModel.string_stability(model, s)
            assert (criterion >= 0) == (gain <= 1 + 1e-12), (model, s, criterion, gain)


def test_any_model_gets_every_limit_and_the_lifted_one_is_the_exact_one_at_most():
    ring = traffic.RingRoad(n=10, length=110.0, model=traffic.IDM())
    K = ring.h2_controller()
    lim = traffic.hold_limits(ring, K)
    assert lim.lk_result.certified and lim.lifted_result.certified
    assert lim.lk <= lim.lifted <= lim.exact
    assert sd.spectral_radius(ring.sampled_data(K), 0.5 * lim.exact) < 1 < sd.spectral_radius(
        ring.sampled_data(K), 1.05 * lim.exact)


def test_the_simulator_runs_the_model_s_own_acceleration():
    # an IDM ring at its equilibrium, one vehicle nudged: the kernel's first Euler step is the model's acceleration
    ring = traffic.RingRoad(n=6, length=72.0, model=traffic.IDM())
    s_star, v_star = ring.equilibrium
    start = np.zeros((1, 12))
    start[0, 4], start[0, 5] = 0.3, 0.2  # vehicle 3 moved forward and faster
    sim = traffic.simulate(ring, None, hold=1.0, trajectories=1, horizon=0.02, dt=0.01, start=start,
                           record_every=0.01, settle=0.0, diverge=0.0)
    v0, v1 = sim.velocities[0, 0], sim.velocities[0, 1]
    p0 = sim.positions[0, 0]
    s = np.concatenate([[p0[-1] + 72.0 - p0[0]], p0[:-1] - p0[1:]])
    lead = np.roll(v0, 1)
    np.testing.assert_allclose((v1 - v0) / 0.01, traffic.IDM().acceleration(s, v0, lead), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("model, length", [(traffic.IDM(), 230.0), (traffic.IDM(), 260.0), (traffic.FVDM(), 22 * 17.0)],
                         ids=["sugiyama", "stern", "fvdm"])
def test_guided_below_the_limit_the_waves_die_out_and_beyond_they_grow(model, length):
    # 22 vehicles: rings whose uncontrolled linearisation grows (Sugiyama's 0.023 1/s, the FVDM's 0.026 1/s)
    ring = traffic.RingRoad(n=22, length=length, model=model)
    K = ring.h2_controller()
    exact = traffic.hold_limits(ring, K, lifted=False).exact
    below = traffic.simulate(ring, K, hold=0.6 * exact, trajectories=3, horizon=400, seed=0)
    beyond = traffic.simulate(ring, K, hold=1.1 * exact, trajectories=3, horizon=400, seed=0)
    uncontrolled = traffic.simulate(ring, None, hold=1.0, trajectories=3, horizon=400, seed=0)
    assert below.stable, below
    assert not beyond.stable and not uncontrolled.stable, (beyond, uncontrolled)


def test_a_road_of_mixed_models():
    population = [traffic.IDM()] * 4 + [traffic.FVDM(), traffic.OVM(), traffic.IDM(T=1.4), traffic.FVDM(kappa=0.5)]
    ring = traffic.RingRoad(n=8, length=8 * 16.0, model=population, guided=[1, 5])
    spacings, v = common_equilibrium(population, 8 * 16.0)
    assert spacings.sum() == pytest.approx(128.0) and ring.equilibrium[1] == v
    for d, s in zip(population, spacings):
        assert abs(float(d.acceleration(s, v, v))) < 1e-8
    assert "5 IDM" in repr(ring) and "2 FVDM" in repr(ring) and "1 OVM" in repr(ring) and len(repr(ring)) < 400
    K = ring.h2_controller()
    assert sd.spectral_radius(ring.sampled_data(K), 0.2) < 1


def test_populations_of_other_models():
    pop = random_drivers(12, 0.1, seed=3, model=traffic.IDM())
    assert all(isinstance(d, traffic.IDM) and d.delta == 4.0 and d.length == 5.0 for d in pop)
    assert len({d.T for d in pop}) == 12
    assert [d.T for d in drivers(3, traffic.IDM(), T=[1.0, 1.2, 1.4])] == [1.0, 1.2, 1.4]
    ovm = random_drivers(5, 0.1, seed=1)
    assert ovm == random_drivers(5, 0.1, seed=1, ovm=traffic.OVM())  # the old keyword draws the same drivers


@pytest.mark.parametrize("make, match", [
    (lambda: traffic.IDM(T=0.0), r"IDM.T must be a finite number > 0"),
    (lambda: traffic.IDM(length=-1.0), r"IDM.length must be a finite number >= 0"),
    (lambda: traffic.FVDM(V1=9.0, V2=8.0), r"V2 > V1"),
    (lambda: traffic.RingRoad(n=22, length=22 * 6.5, model=traffic.IDM()), r"outside IDM's range \(7, inf\)"),
    (lambda: traffic.RingRoad(n=5, length=100.0, model=traffic.IDM(), guidance="velocity"),
     r"IDM \(vehicle 1\) does not have; use guidance='acceleration'"),
    (lambda: traffic.RingRoad(n=5, length=100.0, model=traffic.IDM(), ovm=traffic.OVM()), r"not both"),
    (lambda: traffic.RingRoad(n=3, length=60.0, model=["idm"] * 3), r"model\[0\] must be a car-following model"),
    (lambda: drivers(3, traffic.IDM(), alpha=0.5), r"unknown IDM parameters \['alpha'\]"),
    (lambda: random_drivers(3, 0.1, model=traffic.IDM(), ranges={"delta": (2, 4)}), r"drawn are"),
])
def test_bad_models_are_refused_with_the_argument_named(make, match):
    with pytest.raises(sd.InvalidValueError, match=match):
        make()


def test_velocity_guidance_of_an_fvdm_driver_sets_its_desired_velocity():
    ring = traffic.RingRoad(n=6, length=6 * 15.0, model=traffic.FVDM(), guidance="velocity")
    B = ring.plant().B
    assert B[1, 0] == traffic.FVDM().kappa and np.count_nonzero(B) == 1


def test_the_fvdm_curvature_is_its_largest_second_derivative():
    fvdm = traffic.FVDM()
    for lo, hi in [(8.0, 10.0), (10.0, 30.0), (15.0, 16.0), (25.0, 60.0)]:
        s = np.linspace(lo, hi, 20001)
        second = np.abs(np.gradient(np.gradient(fvdm.V(s), s), s))[2:-2]
        assert second.max() <= fvdm.curvature(lo, hi) <= second.max() * (1 + 1e-3) + 1e-9


def test_random_holds_and_staggered_guidance_on_an_idm_ring():
    from traffic.mixed_study import staggered_limits
    from traffic.timing_study import mean_square_limit

    ring = traffic.RingRoad(n=8, length=8 * 11.0, model=traffic.IDM(), guided=[1, 5])
    K = ring.h2_controller()
    loop = ring.sampled_data(K)
    exact = sd.periodic_hold_limit(loop)
    # exponential holds of mean h: some far longer than h, so their mean-square limit is below the periodic one
    assert 0 < mean_square_limit(loop, "exponential", 0.0) < exact
    staggered = staggered_limits(ring, K, simulate=True, trajectories=3, horizon=150.0)
    assert 0 < staggered.certified <= staggered.exact
    assert staggered.simulated <= staggered.exact * (1 + 0.02)  # the simulated limit, on a 0.01 s grid
