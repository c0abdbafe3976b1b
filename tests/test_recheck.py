"""verify_certificate checks every certified result again, from its evidence alone (issue 35, item 4).

Each result is re-checked for its own loop (certified again), for another
loop (not), and after an edit of what it claims (not): the claim may never
exceed what the fresh check proves.
"""

import dataclasses

import control
import numpy as np
import pytest
import scipy.stats

import sampledata as sd


def _plant():
    # the classic benchmark (Fridman 2010, Automatica 46): exact periodic limit 1.7294 s with K = [3.75, 11.5]
    return control.ss([[0, 1], [0, -0.1]], [[0], [0.1]], np.eye(2), 0)


@pytest.fixture(scope="module")
def classic():
    return sd.SampledDataSystem(_plant(), [[3.75, 11.5]])


@pytest.fixture(scope="module")
def other():
    # the same plant under a stronger gain: exact periodic limit 0.667 s, so nothing holds for it at 1 s
    return sd.SampledDataSystem(_plant(), [[3.75, 30.0]])


BOX = (np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), np.array([1.0, 1.0, 0.5, 0.5]))


def test_a_guaranteed_cost_is_checked_again(classic, other):
    g = sd.guaranteed_cost(classic, np.eye(2), np.eye(1), 1.0, np.diag([2.0, 0.5]))
    again = sd.verify_certificate(classic, g)
    assert again.certified and again.bound == g.bound and again.margin == pytest.approx(g.margin, rel=1e-12)
    assert not sd.verify_certificate(other, g).certified  # its P is not a cost bound of the other loop
    assert not sd.verify_certificate(classic, dataclasses.replace(g, bound=0.9 * g.bound)).certified
    assert not sd.verify_certificate(classic, dataclasses.replace(g, delta=1.7)).certified
    weaker = dataclasses.replace(g, X0=2 * g.X0)  # a covariance the bound does not cover
    assert not sd.verify_certificate(classic, weaker).certified
    # a demand far beyond the margin of P (inflated by 1e-4 over the SDP's tight optimum) is refused
    assert not sd.verify_certificate(classic, g, margin=1e-2).certified
    nothing = sd.guaranteed_cost(classic, np.eye(2), np.eye(1), 1.8)  # beyond the periodic limit
    assert not nothing.certified and sd.verify_certificate(classic, nothing).status is sd.Status.NOT_VERIFIED


def test_a_safe_set_is_checked_again(classic, other):
    assert float(sd.periodic_hold_limit(other)) < 1.0
    H, b = BOX
    c = np.array([[1.0, 0.3]])
    for kwargs in (dict(input_bounds=[2.0]), dict(output_bounds=(c, np.zeros((1, 1)), [0.8])),
                   dict(disturbance=[0.0, 1.0])):
        safe = sd.largest_safe_set(classic, H, b, 1.0, **kwargs)
        assert safe.certified
        again = sd.verify_certificate(classic, safe)
        assert again.certified and again.level == safe.level and again.w_max == safe.w_max, kwargs
        assert not sd.verify_certificate(other, safe).certified, kwargs
        assert not sd.verify_certificate(classic, dataclasses.replace(safe, level=1.01 * safe.level)).certified
        rows = safe.row_levels.copy()
        rows[0] *= 1.01
        assert not sd.verify_certificate(classic, dataclasses.replace(safe, row_levels=rows)).certified
        if "disturbance" in kwargs:
            assert not sd.verify_certificate(classic, dataclasses.replace(safe, w_max=1.01 * safe.w_max)).certified
            assert not sd.verify_certificate(classic, dataclasses.replace(safe, gains=0.99 * safe.gains)).certified
            assert not sd.verify_certificate(classic, dataclasses.replace(safe, decay=1.01 * safe.decay)).certified
    # a P that is not the certificate's
    safe = sd.safe_level(classic, H, b, 1.0)
    assert sd.verify_certificate(classic, safe).certified
    assert not sd.verify_certificate(classic, dataclasses.replace(safe, P=2 * safe.P)).certified


def test_what_carries_no_evidence_is_refused(classic):
    with pytest.raises(sd.InvalidValueError, match="cert must be a Certificate or a Verifiable"):
        sd.verify_certificate(classic, sd.periodic_hold_limit(classic))
    g = sd.guaranteed_cost(classic, np.eye(2), np.eye(1), 1.0)
    with pytest.raises(sd.InvalidValueError, match="no weights"):
        sd.verify_certificate(classic, dataclasses.replace(g, Q=None))
    with pytest.raises(sd.InvalidValueError, match="loop must be"):
        sd.verify_certificate(_plant(), g)


def test_the_syntheses_are_checked_again(classic, other):
    plant, Q, R = _plant(), np.eye(2), np.eye(1)
    lifted = sd.lifted_state_feedback(plant, 2.0, objective="cost", Q=Q, R=R)
    lk = sd.lk_state_feedback(plant, 1.0)
    design = sd.design_for_hold(plant, Q, R, 1.0)
    lifted_design = sd.design_for_hold(plant, Q, R, 2.0, method="lifted")  # checked through its synthesis
    random = sd.random_hold_state_feedback(plant, Q, R, scipy.stats.uniform(0.0, 1.0), points=4)
    for res in (lifted, lk, design, lifted_design, random):
        assert res.certified, type(res).__name__
        again = sd.verify_certificate(plant, res)
        assert again.certified and np.array_equal(again.K, res.K), type(res).__name__
        # the closed loop may be given instead of the plant, but only with the result's own gain
        assert sd.verify_certificate(sd.SampledDataSystem(plant, res.K), res).certified
        with pytest.raises(sd.InvalidValueError, match="gain is not the synthesis's K"):
            sd.verify_certificate(other, res)
        # a gain edited to the other loop's: nothing it claims holds for it at these holds
        edited = dataclasses.replace(res, K=other.K)
        assert not sd.verify_certificate(plant, edited).certified, type(res).__name__
    assert sd.verify_certificate(plant, lifted).guaranteed_cost == lifted.guaranteed_cost
    assert not sd.verify_certificate(plant, dataclasses.replace(
        lifted, cost=dataclasses.replace(lifted.cost, bound=0.5 * lifted.cost.bound))).certified
    again = sd.verify_certificate(plant, random)
    assert again.radius.upper == random.radius.upper and again.expected_cost.upper == random.expected_cost.upper
    # a certified result whose gain was dropped: there is nothing to check
    for res in (lifted, lk, design, lifted_design, random):
        dropped = sd.verify_certificate(plant, dataclasses.replace(res, K=None))
        assert not dropped.certified, type(res).__name__
