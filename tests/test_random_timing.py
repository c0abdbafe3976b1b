"""Random timing against closed forms and independent code (issue 34): tails, singular densities, the answers' kinds.

Every oracle here is computed in the test from its own formula: the scalar loop's second moment in closed
form, the uniform law by one block exponential (Van Loan), beta holds by Gauss-Jacobi, the Erlang and
geometric moment generating functions, and the Lyapunov exponent by a long product.
"""

import math
import warnings

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.special
import scipy.stats

import sampledata as sd

K = 1.02  # x' = x + u, u = -K x(t_k): Phi(h) = (1 - K) e^h + K, a growing mode at rate 1


@pytest.fixture(scope="module")
def scalar():
    return sd.SampledDataSystem(control.ss([[1.0]], [[1.0]], [[1.0]], 0), [[K]])


def scalar_second_moment(mgf):
    """``E[Phi^2] = (1-K)^2 M(2) + 2 (1-K) K M(1) + K^2`` for the moment generating function ``M`` of the hold."""
    return (1 - K) ** 2 * mgf(2.0) + 2 * (1 - K) * K * mgf(1.0) + K ** 2


def exponential_mgf(theta):
    return lambda u: 1 / (1 - u * theta) if u * theta < 1 else math.inf


@pytest.mark.parametrize("theta", [0.2, 0.4, 0.49])
def test_exponential_holds_on_the_scalar_loop_against_the_closed_form(scalar, theta):
    # issue 34: E[Phi^2] = (1-k)^2 l/(l-2) + 2(1-k)k l/(l-1) + k^2, l = 1/theta (finite for theta < 1/2)
    truth = scalar_second_moment(exponential_mgf(theta))
    r = sd.mean_square_radius(scalar, sd.Holds.random(scipy.stats.expon(scale=theta)))
    assert r.lower <= truth * (1 + 1e-12) and truth <= r.upper * (1 + 1e-12)
    assert r.width <= 1e-9 * truth and r.stable and not r.infinite


@pytest.mark.parametrize("theta", [0.5, 0.7])
def test_exponential_holds_with_an_infinite_second_moment_are_unstable(scalar, theta):
    # the audit's defect: 0.971 "mean-square stable" at theta = 0.5, where the second moment is infinite
    r = sd.mean_square_radius(scalar, sd.Holds.random(scipy.stats.expon(scale=theta)))
    assert r.infinite and r == math.inf and r.upper == math.inf and r.unstable and not r.stable
    cost = sd.expected_cost(scalar, sd.Holds.random(scipy.stats.expon(scale=theta)), [[1.0]], [[1.0]])
    assert cost == math.inf and cost.verdict is sd.Verdict.UNSTABLE


def test_the_exponential_limit_is_never_above_the_closed_form(scalar):
    # the audit: 0.5379 where the truth is 0.4950
    truth = scipy.optimize.brentq(lambda t: scalar_second_moment(exponential_mgf(t)) - 1, 0.01, 0.4999, xtol=1e-14)
    limit = sd.mean_square_hold_limit(scalar, "exponential")
    assert limit <= truth and limit == pytest.approx(truth, rel=1e-5)
    assert limit.bracket[0] <= truth


@pytest.mark.parametrize("dist", [scipy.stats.lognorm(0.5, scale=0.3), scipy.stats.weibull_min(0.7, scale=0.2),
                                  scipy.stats.pareto(3.0, scale=0.1)], ids=["lognorm", "weibull0.7", "pareto"])
def test_heavy_tails_on_a_growing_map_are_unbounded_never_a_number_below_one(scalar, dist):
    # no exponential moment at rate 2: E[Phi^2] is infinite (the audit: 17 of 57 such cases got a radius below 1)
    r = sd.mean_square_radius(scalar, sd.Holds.random(dist))
    assert r.infinite and r.unstable and r.upper == math.inf
    cost = sd.expected_cost(scalar, sd.Holds.random(dist), [[1.0]], [[1.0]])  # the audit: 40.3 for the log-normal
    assert cost == math.inf and cost.upper == math.inf


def test_a_log_normal_hold_without_a_growing_mode_is_enclosed(classic):
    # the classic plant's map grows polynomially: every moment of a log-normal is finite. The oracle: E[Phi (x) Phi]
    # by Gauss-Hermite in log h (exact for polynomials in log h; the map is smooth in it), 200 nodes
    s, scale = 0.5, 0.3
    x, w = scipy.special.roots_hermite(200)
    h = scale * np.exp(math.sqrt(2) * s * x)
    M = sum(wi / math.sqrt(math.pi) * np.kron(classic.lifted_matrix(hi), classic.lifted_matrix(hi))
            for hi, wi in zip(h, w))
    truth = float(max(abs(np.linalg.eigvals(M))))
    r = sd.mean_square_radius(classic, sd.Holds.random(scipy.stats.lognorm(s, scale=scale)))
    assert r.stable and r.lower - 1e-10 <= truth <= r.upper + 1e-10 and r.width <= 1e-6 * truth


@pytest.mark.parametrize("shape, theta", [(3, 0.1), (3, 0.3)])
def test_erlang_holds_by_their_resolvent(scalar, shape, theta):
    # E[e^{u h}] = (1 - u theta)^-k: finite iff 2 theta < 1
    mgf = lambda u: (1 - u * theta) ** -shape if u * theta < 1 else math.inf  # noqa: E731
    truth = scalar_second_moment(mgf)
    r = sd.mean_square_radius(scalar, sd.Holds.random(scipy.stats.gamma(shape, scale=theta)))
    assert r.lower <= truth * (1 + 1e-12) and truth <= r.upper * (1 + 1e-12) and r.width <= 1e-9 * truth


def test_geometric_holds_by_their_resolvent_sum(scalar):
    # holds of k s, k ~ geom(p): E[e^{u h}] = p e^u / (1 - (1-p) e^u), finite while (1-p) e^u < 1
    mgf = lambda u, p: p * math.exp(u) / (1 - (1 - p) * math.exp(u)) if (1 - p) * math.exp(u) < 1 else math.inf  # noqa: E731
    truth = scalar_second_moment(lambda u: mgf(u, 0.9))
    r = sd.mean_square_radius(scalar, sd.Holds.random(scipy.stats.geom(0.9)))
    assert r.lower <= truth * (1 + 1e-10) and truth <= r.upper * (1 + 1e-10) and r.width <= 1e-8 * truth
    r = sd.mean_square_radius(scalar, sd.Holds.random(scipy.stats.geom(0.8)))  # (1 - p) e^2 > 1: infinite
    assert r.infinite and r.unstable


def _block_exponential_radius(loop, a):
    """``rho(E[Phi (x) Phi])`` for holds uniform on ``[0, a]``: ``(1/a) int_0^a e^{M h} dh`` by one Van Loan block."""
    A, A1 = np.asarray(loop.A), np.asarray(loop.A1)
    n = A.shape[0]
    M = np.block([[A, A1], [np.zeros((n, 2 * n))]])
    C, R = np.eye(n, 2 * n), np.vstack([np.eye(n), np.eye(n)])
    I = np.eye(2 * n)
    S = np.kron(M, I) + np.kron(I, M)
    m = S.shape[0]
    big = scipy.linalg.expm(np.block([[S, np.eye(m)], [np.zeros((m, 2 * m))]]) * a)
    mean = np.kron(C, C) @ big[:m, m:] @ np.kron(R, R) / a
    return float(max(abs(np.linalg.eigvals(mean))))


@pytest.mark.parametrize("seed", [0, 1])
def test_uniform_holds_against_the_block_exponential(seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 1))
    Kg, *_ = control.lqr(A, B, np.eye(3), np.eye(1))
    loop = sd.SampledDataSystem(control.ss(A, B, np.eye(3), 0), Kg)
    a = 0.8 * float(sd.periodic_hold_limit(loop))
    truth = _block_exponential_radius(loop, a)
    r = sd.mean_square_radius(loop, sd.Holds.random(scipy.stats.uniform(0, a)))
    assert r.lower - 1e-10 <= truth <= r.upper + 1e-10
    assert r == pytest.approx(truth, rel=1e-8)


def test_a_singular_beta_density_by_gauss_jacobi(classic):
    # the audit: 0.9978 ("stable") where the truth is 1.0064; the oracle integrates against the density's own weight
    a_, b_, scale = 0.5, 0.5, 2.209
    x, w = scipy.special.roots_jacobi(80, b_ - 1, a_ - 1)  # weight (1-x)^(b-1) (1+x)^(a-1) on [-1, 1]
    h = scale * (1 + x) / 2
    w = w / w.sum()
    M = sum(wi * np.kron(classic.lifted_matrix(hi), classic.lifted_matrix(hi)) for hi, wi in zip(h, w))
    truth = float(max(abs(np.linalg.eigvals(M))))
    assert truth == pytest.approx(1.0064, abs=1e-4)  # issue 34's figure
    r = sd.mean_square_radius(classic, sd.Holds.random(scipy.stats.beta(a_, b_, scale=scale)))
    assert r.lower - 1e-10 <= truth <= r.upper + 1e-10 and r.unstable and r.width <= 1e-6


def test_the_expected_cost_encloses_the_scalar_closed_form(scalar):
    # one hold's cost int_0^h (x^2 + u^2) dt from x0 = 1, and S = c / (1 - E[Phi^2]) with E[c] in closed form
    theta = 0.3
    dist = scipy.stats.expon(scale=theta)
    mgf = exponential_mgf(theta)
    # x(t) = (1-K) e^t + K, u = -K: x^2 + u^2 = (1-K)^2 e^{2t} + 2K(1-K) e^t + 2K^2; int_0^h then E over h
    ec = (1 - K) ** 2 * (mgf(2.0) - 1) / 2 + 2 * K * (1 - K) * (mgf(1.0) - 1) + 2 * K ** 2 * theta
    truth = ec / (1 - scalar_second_moment(mgf))
    cost = sd.expected_cost(scalar, sd.Holds.random(dist), [[1.0]], [[1.0]])
    assert cost.lower <= truth * (1 + 1e-9) and truth <= cost.upper * (1 + 1e-9)
    assert cost == pytest.approx(truth, rel=1e-8)


def test_the_lyapunov_exponent_against_a_long_product(classic):
    # the oracle: the growth of a product of 100 000 maps of independent exponential holds, renormalised each step;
    # each map from its own exponential of the generator of (x, x_k)
    dist = scipy.stats.expon(scale=0.9)
    holds = dist.rvs(size=100_000, random_state=np.random.default_rng(7))
    A, A1 = np.asarray(classic.A), np.asarray(classic.A1)
    M = np.block([[A, A1], [np.zeros((2, 4))]])
    maps = scipy.linalg.expm(holds[:, None, None] * M)[:, :2] @ np.vstack([np.eye(2), np.eye(2)])
    z, total = np.array([1.0, 0.3]), 0.0
    for Phi in maps:
        z = Phi @ z
        nz = float(np.linalg.norm(z))
        total += math.log(nz)
        z /= nz
    product = total / holds.size
    le = sd.lyapunov_exponent(classic, sd.Holds.random(dist), samples=40_000, seed=3)
    lo, hi = le.interval
    assert lo - 0.01 <= product <= hi + 0.01  # both random: the interval and 0.01 of slack
    assert le.certified and le.upper >= hi and le.upper < 0  # issue 34: mean 0.9 is almost surely stable
    assert sd.mean_square_radius(classic, sd.Holds.random(dist)).unstable  # ... where mean-square stability is lost


def test_the_scalar_lyapunov_exponent_is_bounded_by_its_closed_form(scalar):
    # one state: the exponent is E log|Phi(h)| exactly; the certified bound may not be below it
    theta = 0.6
    dist = scipy.stats.expon(scale=theta)
    # log|(1-K) e^h + K| = h + log|(1-K) + K e^-h|, without overflow
    g = lambda h: (h + math.log(abs((1 - K) + K * math.exp(-h)))) * dist.pdf(h)  # noqa: E731
    zero = math.log(K / (K - 1))  # Phi(h) = 0 there: a logarithmic singularity, integrable
    truth = scipy.integrate.quad(g, 0, zero, limit=400)[0] + scipy.integrate.quad(g, zero, np.inf, limit=400)[0]
    le = sd.lyapunov_exponent(scalar, sd.Holds.random(dist), samples=20_000)
    assert le.upper >= truth - 1e-9
    assert le.interval[0] - 0.01 <= truth <= le.interval[1] + 0.01


def test_bad_parameters_get_typed_errors(classic):
    with pytest.raises(sd.InvalidValueError, match="rtol"):
        sd.mean_square_hold_limit(classic, "uniform", rtol=0)  # the audit: never ended
    with pytest.raises(sd.InvalidValueError, match="scan"):
        sd.mean_square_hold_limit(classic, "uniform", scan=0)  # the audit: ZeroDivisionError
    with pytest.raises(sd.InvalidValueError, match="rtol"):
        sd.mean_square_radius(classic, sd.Holds.periodic(1.0), rtol=-1e-3)
    with pytest.raises(sd.InvalidValueError, match="scan"):
        sd.almost_sure_hold_limit(classic, "exponential", scan=0)
    with pytest.raises(sd.InvalidValueError, match="X0"):  # the audit: a negative cost
        sd.expected_cost(classic, sd.Holds.periodic(1.0), np.eye(2), np.eye(1), X0=[[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(sd.InvalidValueError, match="x0"):  # the audit: NaN trajectories
        sd.simulate(classic, [0.5, 0.5], [np.nan, 0.0])
    with pytest.raises(sd.InvalidValueError, match="holds"):  # the audit: flattened into four holds
        sd.simulate(classic, [[0.5, 1.0], [0.5, 0.5]], [1.0, 0.0])
    with pytest.raises(sd.InvalidValueError, match="holds"):
        sd.mean_square_radius(classic, [[0.5, 1.0], [0.5, 0.5]])
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(sd.InvalidValueError):
            sd.Holds.periodic(bad)


def test_one_syntax_no_longer_has_two_meanings(classic):
    # the audit: (0.3, 1.0) was a range in lifted_certificate and a constant 0.3 s delay in mean_square_radius
    with pytest.raises(sd.InvalidValueError, match="ambiguous"):
        sd.mean_square_radius(classic, sd.Holds.periodic(1.0), reaction_delay=(0.3, 1.0))
    with pytest.raises(sd.InvalidValueError, match="ambiguous"):
        sd.expected_cost(classic, sd.Holds.periodic(1.0), np.eye(2), np.eye(1), reaction_delay=(0.3, 1.0))
    with pytest.raises(sd.InvalidValueError, match="Delay"):
        sd.mean_square_radius(classic, sd.Holds.periodic(1.0), reaction_delay=sd.Delay.range(0.1, 0.3))
    # the old spelling of a range still works where it meant a range, and warns
    with pytest.warns(DeprecationWarning, match=r"Delay.range"):
        old = sd.lifted_certificate(classic, 0.3, reaction_delay=(0.0, 0.1))
    new = sd.lifted_certificate(classic, 0.3, reaction_delay=sd.Delay.range(0.0, 0.1))
    assert old.certified == new.certified
    # the old (values, probabilities) pair of holds warns and means what it meant
    with pytest.warns(DeprecationWarning, match=r"Holds.discrete"):
        r_old = sd.mean_square_radius(classic, ([0.5, 1.0], [0.4, 0.6]))
    assert r_old == sd.mean_square_radius(classic, sd.Holds.discrete([0.5, 1.0], [0.4, 0.6]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sd.mean_square_radius(classic, sd.Holds.discrete([0.5, 1.0], [0.4, 0.6]))  # the new spelling is silent


def test_every_result_says_the_kind_of_its_answer(classic):
    # issue 34: one shared field; CERTIFIED only on verified guarantees
    cert = sd.lk_certificate(classic, 0.5)
    assert cert.kind is (sd.AnswerKind.CERTIFIED if cert.certified else sd.AnswerKind.NONE)
    assert sd.lk_certificate(classic, 5.0).kind is sd.AnswerKind.NONE
    assert sd.periodic_hold_limit(classic).kind is sd.AnswerKind.EXACT
    assert sd.lyapunov_hold_bound(classic).kind is sd.AnswerKind.ESTIMATED
    assert sd.mean_square_radius(classic, sd.Holds.periodic(1.0)).kind is sd.AnswerKind.EXACT
    assert sd.mean_square_radius(classic, scipy.stats.uniform(0, 2)).kind is sd.AnswerKind.BOUNDED
    assert sd.lyapunov_exponent(classic, scipy.stats.uniform(0, 2), samples=2000).kind in (
        sd.AnswerKind.CERTIFIED, sd.AnswerKind.ESTIMATED)
    for name in dir(sd):
        obj = getattr(sd, name)
        if isinstance(obj, type) and issubclass(obj, sd.Result):
            assert isinstance(obj.__dict__.get("kind", sd.Result.kind), property), name


def test_a_random_hold_design_is_certified_only_by_its_enclosures():
    plant = control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)
    design = sd.random_hold_state_feedback(plant, scipy.stats.uniform(0, 1.5), np.eye(2), np.eye(1), points=4)
    assert design.certified == (design.radius.stable and math.isfinite(design.expected_cost.upper))
    assert design.kind is (sd.AnswerKind.BOUNDED if design.certified else sd.AnswerKind.NONE)
    assert "proved" in design.summary() if design.certified else "not" in design.summary()


def test_the_perron_root_of_a_clustered_point_map_is_the_largest(monkeypatch):
    # issue 35: on one BLAS thread ARPACK (2k + 1 Lanczos vectors) returned 0.92139 for this map, whose radius is
    # 0.92189 (two eigenvalues 5e-4 apart); the resolvent witness then bounded the radius by 50, and the docs'
    # almost-sure limit of the ring fell from 1.54 s to 0.18 s. Both the dense and the ARPACK path must find it.
    import traffic
    from sampledata.timing import model as timing_model

    ring = traffic.RingRoad()
    sys = ring.sampled_data(ring.h2_controller())
    a = 4.0 * float(sd.periodic_hold_limit(sys)) / 24
    G, _ = timing_model.point_map(timing_model.TimingModel(sys, sd.HoldFamily.uniform(0.5).at(a), 0.0, "a test"))
    truth = float(np.max(np.abs(np.linalg.eigvals(G))))
    assert timing_model.perron(G)[0] == pytest.approx(truth, rel=1e-12)
    monkeypatch.setattr(timing_model, "DENSE_EIG_MAX", 0)  # the ARPACK path on the same map
    rho, v = timing_model.perron(G)
    assert rho == pytest.approx(truth, rel=1e-10)
    assert np.linalg.norm(G @ v - rho * v) <= 1e-8 * np.linalg.norm(v)


def own_exponent(loop, dist, samples: int, seed: int) -> float:
    """The oracle: a renormalised product of maps, each from its own exponential of the generator of (x, x_k)."""
    holds = dist.rvs(size=samples, random_state=np.random.default_rng(seed))
    A, A1 = np.asarray(loop.A), np.asarray(loop.A1)
    n = A.shape[0]
    M = np.block([[A, A1], [np.zeros((n, 2 * n))]])
    maps = scipy.linalg.expm(holds[:, None, None] * M)[:, :n] @ np.vstack([np.eye(n), np.eye(n)])
    z, total = np.ones(n) / math.sqrt(n), 0.0
    for Phi in maps:
        z = Phi @ z
        nz = float(np.linalg.norm(z))
        total += math.log(nz)
        z /= nz
    return total / samples


@pytest.mark.parametrize("family, parameter", [("exponential", "mean hold"), ("uniform", "longest hold")])
def test_the_almost_sure_limit_is_within_a_quarter_of_the_monte_carlo_crossing(classic, family, parameter):
    # issue 43: the certified limit at least 0.8 of where the exponent crosses 0 (the directional bound
    # sup_u E log |Psi u| of two-state loops); sound: the exponent is negative at the limit, and 1.25 times it
    # (where 0.8 would be too little) is beyond the crossing
    limit = sd.almost_sure_hold_limit(classic, family)
    assert limit.parameter == parameter and limit.kind is sd.AnswerKind.CERTIFIED
    at = limit.family.at
    assert own_exponent(classic, at(float(limit)).distribution, 60_000, 1) < 0
    assert own_exponent(classic, at(1.25 * float(limit)).distribution, 60_000, 2) > 0


@pytest.mark.parametrize("scale", [0.6, 1.2, 1.5, 1.8])
def test_the_directional_bound_is_never_below_the_exponent(classic, scale):
    dist = scipy.stats.expon(scale=scale)
    le = sd.lyapunov_exponent(classic, sd.Holds.random(dist), samples=1000)
    assert le.upper >= own_exponent(classic, dist, 60_000, 5) - 0.005  # the oracle's own spread


@pytest.mark.parametrize("call, match", [
    (lambda: sd.Holds(scipy.stats.expon()), "Holds.random"),  # the dataclass called directly
    (lambda: sd.Holds("random"), "distribution="),
    (lambda: sd.Holds("periodic", [1.0, 2.0], [0.5, 0.5]), "one value"),
    (lambda: sd.Holds.random(scipy.stats.expon(scale=-1)), "parameters scipy.stats rejects"),
])
def test_holds_built_wrongly_get_clear_errors(call, match):
    with pytest.raises(sd.InvalidValueError, match=match):
        call()


def test_extreme_hold_laws_answer_quickly_and_never_claim_too_much():
    # issue 43: a scale near the largest float, a support of a million seconds, heavy tails
    integrator = sd.SampledDataSystem(control.ss([[0.0]], [[1.0]], [[1.0]], 0), [[1.0]])  # Phi(h) = 1 - h
    huge = sd.mean_square_radius(integrator, sd.Holds.random(scipy.stats.expon(scale=1e300)))
    assert not huge.stable  # E (1 - h)^2 = 1 - 2 theta + 2 theta^2: far above 1 (a closed form once said 1e-253)
    wide = sd.mean_square_radius(integrator, sd.Holds.random(scipy.stats.uniform(0, 1e6)))
    truth = 1 - 1e6 + 1e12 / 3  # E (1 - h)^2 for h uniform on [0, 1e6]
    assert wide.unstable and wide.lower <= truth * (1 + 1e-9) and truth <= wide.upper * (1 + 1e-9)
    # a Pareto hold of index 3: E (1 - h)^2 = 1 - 2 E h + E h^2 with E h = 1.5 s, E h^2 = 3 s^2 (s = scale)
    s = 0.995
    pareto = sd.mean_square_radius(integrator, sd.Holds.random(scipy.stats.pareto(3, scale=s)))
    truth = 1 - 3 * s + 3 * s * s
    assert pareto.lower <= truth <= pareto.upper and pareto.stable
    growing = sd.SampledDataSystem(control.ss([[1.0]], [[1.0]], [[1.0]], 0), [[1.02]])
    assert sd.mean_square_radius(growing, sd.Holds.random(scipy.stats.uniform(0, 1e6))).unstable


def test_a_closed_form_enclosure_rounds_outward():
    # issue 43: x' = x + u, k = 1.02, exponential holds of mean 0.4975...: both ends once came back below the value
    loop = sd.SampledDataSystem(control.ss([[1.0]], [[1.0]], [[1.0]], 0), [[1.02]])
    theta = 0.497524752475233
    mgf = exponential_mgf(theta)
    truth = scalar_second_moment(mgf)
    r = sd.mean_square_radius(loop, sd.Holds.random(scipy.stats.expon(scale=theta)))
    assert r.lower <= truth <= r.upper


def test_the_summary_of_a_limit_tells_its_ends_apart(classic):
    limit = sd.mean_square_hold_limit(classic, "uniform")
    text = str(limit)
    assert "proved unstable" in text or "not proved stable" in text
    from sampledata.timing.limits import distinct_digits
    a, b = distinct_digits(0.4406620001, 0.4406620002)
    assert a != b and float(a) < float(b)
    assert distinct_digits(1.0, 2.0) == ("1", "2")
