"""Digital (dynamic) controllers held on a continuous plant: the exact lifted maps."""

import math
import pathlib
import runpy
import warnings

import control
import numpy as np
import pytest
import scipy.linalg

import sampledata as sd
from sampledata.lmi._interval import Verifier

PLANT = control.tf([1], [1, 1, 0])  # position servo 1/(s(s+1))
PI = control.sample_system(control.tf([2.0, 1.0], [1, 0]), 0.1, method="tustin")


def hybrid(plant, controller, z0, holds, substeps=40):
    """Direct simulation: the plant by exact discretisation between samples, the controller at the samples."""
    P, C = control.ss(plant), control.ss(controller)
    n = P.nstates
    x, xc = z0[:n].copy(), z0[n:].copy()
    for h in holds:
        y = P.C @ x
        u = np.linalg.solve(np.eye(P.ninputs) + C.D @ P.D, C.C @ xc - C.D @ y)
        e = -(y + P.D @ u)
        xc = C.A @ xc + C.B @ e
        step = scipy.linalg.expm(np.block([[P.A, P.B], [np.zeros((P.ninputs, n + P.ninputs))]]) * (h / substeps))
        for _ in range(substeps):
            x = step[:n, :n] @ x + step[:n, n:] @ u
    return np.concatenate([x, xc])


@pytest.mark.parametrize("holds", [[0.3] * 6, [0.05, 0.4, 0.17, 0.9, 0.02, 0.33]], ids=["periodic", "varying"])
def test_lifted_maps_match_the_hybrid_loop(holds):
    loop = sd.DigitalLoop(PLANT, PI)
    rng = np.random.default_rng(3)
    for z0 in rng.normal(size=(3, loop.nstates)):
        Phi = np.eye(loop.nstates)
        for h in holds:
            Phi = loop.lifted_matrix(h) @ Phi
        np.testing.assert_allclose(Phi @ z0, hybrid(PLANT, PI, z0, holds), atol=1e-10)


def test_feedthrough_in_plant_and_controller_match_the_hybrid_loop():
    plant = control.ss([[0, 1], [-2, -0.5]], [[0], [1]], [[1, 0]], [[0.3]])
    controller = control.ss([[0.9]], [[0.1]], [[1.0]], [[0.8]], dt=0.2)
    loop = sd.DigitalLoop(plant, controller)
    z0 = np.array([1.0, -0.5, 0.2])
    np.testing.assert_allclose(loop.lifted_matrix(0.25) @ z0, hybrid(plant, controller, z0, [0.25]), atol=1e-10)


def test_a_static_controller_is_output_feedback():
    static = sd.DigitalLoop(PLANT, control.ss([], [], [], [[2.0]], dt=0.1))
    ref = sd.SampledDataSystem.from_output_feedback(PLANT, [[2.0]])
    for h in (0.3, 1.1):
        assert sd.spectral_radius(static, h) == pytest.approx(sd.spectral_radius(ref, h), rel=1e-12)
    assert float(sd.periodic_hold_limit(static)) == pytest.approx(float(sd.periodic_hold_limit(ref)), rel=1e-8)


def test_periodic_limit_of_a_digital_pi_and_its_stable_interval():
    loop = sd.DigitalLoop(PLANT, PI)
    limit = sd.periodic_hold_limit(loop)
    assert limit.reason is sd.LimitReason.CROSSING and limit > 0.1
    assert sd.spectral_radius(loop, limit * 0.999) < 1 < sd.spectral_radius(loop, limit * 1.001)
    # The plant freezes as h -> 0 while the integrator keeps stepping: short holds are unstable.
    (lo, hi), = sd.stability_map(loop, np.arange(0.005, 2.0, 0.005)).intervals
    assert lo > 0.005 and hi == pytest.approx(float(limit), rel=1e-6)


def test_the_servo_example_runs_and_its_simulation_agrees():
    out = runpy.run_path(str(pathlib.Path(__file__).parents[1] / "examples" / "digital_servo.py"))["main"]()
    limit = out["exact periodic limit"]
    assert out["nominal period"] < limit
    peaks = [v for k, v in out.items() if k.startswith("simulated peak")]
    assert peaks[0] < 1 < peaks[1]  # decays below the limit, grows above it
    assert out["Prop. 2 (LK)"].startswith("not applicable")


@pytest.mark.parametrize("make, exc, msg", [
    (lambda: sd.DigitalLoop(PLANT, control.tf([1], [1, 1])), sd.TimeDomainError, "discrete-time"),
    (lambda: sd.DigitalLoop(PLANT, control.ss([], [], [], [[1.0, 2.0]], dt=0.1)), sd.DimensionError,
     r"controller.D has shape \(1, 2\)"),
    (lambda: sd.DigitalLoop(control.ss([[-1]], [[1]], [[1]], [[1]]), control.ss([], [], [], [[-1.0]], dt=0.1)),
     sd.InvalidValueError, "ill posed"),
    (lambda: sd.lk_hold_limit(sd.DigitalLoop(PLANT, PI)), sd.InvalidValueError, "needs static feedback"),
    (lambda: sd.hinf_min_gamma(sd.DigitalLoop(PLANT, PI), 0.2), sd.InvalidValueError, "needs static feedback"),
    (lambda: sd.spectral_radius(sd.DigitalLoop(control.ss([[-1]], [[1]], [[1]], [[0.5]]), PI), 0.2,
                                reaction_delay=0.1), sd.InvalidValueError, "strictly proper plant"),
])
def test_bad_input_and_what_does_not_apply(make, exc, msg):
    with pytest.raises(exc, match=msg):
        make()


def test_lifted_certificate_of_a_digital_loop_covers_every_hold_pattern():
    loop = sd.DigitalLoop(PLANT, PI)
    res = sd.lifted_hold_limit(loop)
    cert = res.certificate
    assert res.certified and cert.form is sd.Form.LIFTED_DIGITAL
    assert cert.shortest_hold == pytest.approx(0.1) and res.delta <= sd.periodic_hold_limit(loop)
    assert f"[{cert.shortest_hold:g}, {res.delta:g}]" in cert.claim
    P = cert.matrices["P"]
    assert np.linalg.eigvalsh(P).min() > 0
    hs = np.linspace(cert.shortest_hold, res.delta, 200)
    for h in hs:
        Phi = loop.lifted_matrix(h)
        assert np.linalg.eigvalsh(Phi.T @ P @ Phi - P).max() < 0
    # The oracle: no product of lifted maps (pairs and triples on a grid) grows.
    maps = [loop.lifted_matrix(h) for h in np.linspace(cert.shortest_hold, res.delta, 12)]
    for k in (2, 3):
        for idx in np.ndindex(*(len(maps),) * k):
            M = np.linalg.multi_dot([maps[i] for i in idx])
            assert np.max(np.abs(np.linalg.eigvals(M))) < 1
    with pytest.raises(sd.InvalidValueError, match="shortest=0.5 exceeds delta=0.2"):
        sd.lifted_certificate(loop, 0.2, shortest=0.5)


def hybrid_delayed(plant, controller, z0, h, sigma, holds, substeps=200):
    """Direct simulation with the controller's outputs acting sigma late (zero before the first one acts)."""
    P, C = control.ss(plant), control.ss(controller)
    n, dt = P.nstates, h / substeps
    step = scipy.linalg.expm(np.block([[P.A, P.B], [np.zeros((1, n + 1))]]) * dt)
    x, xc = z0[:n].copy(), z0[n:].copy()
    outputs = []  # (time it starts acting, value)
    for k in range(holds):
        e = -(P.C @ x)
        outputs.append((k * h + sigma, C.C @ xc + C.D @ e))
        xc = C.A @ xc + C.B @ e
        for i in range(substeps):
            t = k * h + (i + 0.5) * dt
            acting = [u for start, u in outputs if start <= t]
            x = step[:n, :n] @ x + step[:n, n:] @ (acting[-1] if acting else np.zeros(1))
    return np.concatenate([x, xc])


@pytest.mark.parametrize("h, sigma", [(0.3, 0.06), (0.2, 0.45)])
def test_delayed_digital_map_matches_the_hybrid_loop(h, sigma):
    loop = sd.DigitalLoop(PLANT, PI)
    Phi = loop.delayed_lifted_matrix(h, sigma)
    z0 = np.array([0.4, -0.3, 0.2])
    w = np.concatenate([z0, np.zeros(Phi.shape[0] - 3)])
    for _ in range(6):
        w = Phi @ w
    np.testing.assert_allclose(w[:3], hybrid_delayed(PLANT, PI, z0, h, sigma, 6), atol=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sd.HoldLimitWarning)
        limit = sd.periodic_hold_limit(loop, reaction_delay=sigma)
    if limit.reason is sd.LimitReason.UNSTABLE_FROM_START:  # the long delay breaks the loop at its own period
        assert limit == 0 and sd.spectral_radius(loop, loop.dt, reaction_delay=sigma) >= 1
    else:
        assert limit.reason is sd.LimitReason.CROSSING
        below = sd.spectral_radius(loop, limit * 0.999, reaction_delay=sigma)
        assert below < 1 < sd.spectral_radius(loop, limit * 1.001, reaction_delay=sigma)


@pytest.mark.parametrize("seed", range(4))
def test_the_digital_interval_bound_is_an_upper_bound(seed):
    from sampledata.lmi import stein

    rng = np.random.default_rng(seed)
    plant = control.ss(rng.uniform(-1, 1, (2, 2)), rng.uniform(-1, 1, (2, 1)), rng.uniform(-1, 1, (1, 2)), 0)
    controller = control.ss(rng.uniform(-0.5, 0.5, (1, 1)), rng.uniform(-1, 1, (1, 1)), rng.uniform(-1, 1, (1, 1)),
                            rng.uniform(-1, 1, (1, 1)), dt=0.1)
    loop = sd.DigitalLoop(plant, controller)
    X = rng.normal(size=(3, 3))
    v = Verifier(stein.digital_family(loop), X @ X.T + 0.1 * np.eye(3), budget=10)
    for a, b in ((0.1, 0.3), (0.5, 0.9), (1.0, 1.6)):
        ub = v.bound(a, b)
        for h in np.linspace(a, b, 41):
            Phi = loop.lifted_matrix(h)
            assert np.linalg.eigvalsh(Phi.T @ v.P @ Phi - v.P).max() <= ub + 1e-12


def test_held_cost_of_a_digital_loop_matches_a_hybrid_simulation():
    # the audit: held_cost(DigitalLoop) raised AttributeError 'require_input_data'
    import scipy.integrate

    J, b, Km, R_, L_ = 0.01, 0.1, 0.01, 1.0, 0.5  # the DC motor of examples/digital_servo.py
    plant = control.ss(control.tf([Km], [J * L_, J * R_ + b * L_, b * R_ + Km**2]))
    pi = control.ss(control.sample_system(control.tf([100.0, 200.0], [1.0, 0.0]), 0.05, method="tustin"))
    loop = sd.DigitalLoop(plant, pi)
    Q, R = np.diag([1.0, 0.5]), np.array([[0.01]])
    z0 = np.array([0.3, -0.2, 0.1])
    h = 0.08
    n = plant.nstates

    def rhs(t, y, u):
        x = y[:n]
        return np.concatenate([plant.A @ x + plant.B @ u, [x @ Q @ x + u @ R @ u]])

    x, xc, cost = z0[:n].copy(), z0[n:].copy(), 0.0
    for _ in range(400):  # 32 s: the loop settles in about 2 s
        e = -(plant.C @ x)
        u = pi.C @ xc + pi.D @ e
        xc = pi.A @ xc + pi.B @ e
        sol = scipy.integrate.solve_ivp(rhs, (0.0, h), np.concatenate([x, [0.0]]), args=(u,), rtol=1e-11,
                                        atol=1e-13)
        x, cost = sol.y[:n, -1], cost + sol.y[n, -1]
    exact = sd.held_cost(loop, Q, R, h, np.outer(z0, z0))
    assert exact == pytest.approx(cost, rel=1e-6)
    assert sd.held_cost(loop, Q, R, 0.19) == math.inf  # beyond the stable interval (0.0085, 0.1832)


@pytest.mark.parametrize("T", [np.diag([1e3, 1.0]), np.diag([1e-3, 1e3]), np.diag([3e-5, 7e2])],
                         ids=lambda T: f"diag{tuple(T.diagonal())}")
def test_digital_answers_do_not_depend_on_the_state_coordinates_or_the_time_unit(T):
    # the lifted certificate of a DigitalLoop solved in the user's coordinates: diag(1e3, 1) gave nothing
    plant = control.ss(control.tf([0.01], [0.005, 0.06, 0.1001]))
    pi = control.ss(control.sample_system(control.tf([100.0, 200.0], [1.0, 0.0]), 0.05, method="tustin"))
    ref = sd.lifted_hold_limit(sd.DigitalLoop(plant, pi), shortest=0.05)
    Ti = np.linalg.inv(T)
    loop = sd.DigitalLoop(control.ss(T @ plant.A @ Ti, T @ plant.B, plant.C @ Ti, plant.D), pi)
    res = sd.lifted_hold_limit(loop, shortest=0.05)
    assert res.certified and res.delta == pytest.approx(ref.delta, abs=res.resolution)
    P = res.certificate.matrices["P"]  # in the user's coordinates
    for h in np.linspace(0.05, res.delta, 40):
        Phi = loop.lifted_matrix(h)
        assert np.linalg.eigvalsh(Phi.T @ P @ Phi - P).max() < 0
    for f in (1e-3, 1e3):  # the time unit: the same limits times the scale
        timed = sd.DigitalLoop(control.ss(plant.A / f, plant.B / f, plant.C, plant.D),
                               control.ss(pi.A, pi.B, pi.C, pi.D, 0.05 * f))
        assert float(sd.periodic_hold_limit(timed)) == pytest.approx(f * float(sd.periodic_hold_limit(
            sd.DigitalLoop(plant, pi))), rel=1e-9)
        assert sd.lifted_hold_limit(timed, shortest=0.05 * f).delta == pytest.approx(f * ref.delta, rel=1e-9)
