"""One lifted certificate for a set of loops: sound for each loop and for switching among them."""

import dataclasses

import control
import numpy as np
import pytest

import sampledata as sd
import traffic
from traffic.drivers import random_drivers


def _variant(friction, gain=0.1):
    plant = control.ss([[0, 1], [0, -friction]], [[0], [gain]], np.eye(2), 0)
    return sd.SampledDataSystem(plant, [[3.75, 11.5]])


@pytest.fixture(scope="module")
def variants():
    return [_variant(0.1), _variant(0.3), _variant(0.1, 0.12)]


def test_the_common_limit_is_below_every_loops_exact_limit(variants):
    res = sd.robust_hold_limit(variants)
    assert res.certified and res.certificate.form is sd.Form.LIFTED_ROBUST
    exact = [float(sd.periodic_hold_limit(s)) for s in variants]
    assert res.upper == pytest.approx(min(exact)) and res.delta <= min(exact)
    # the common P is a lifted certificate of each loop on its own: never above each loop's lifted limit's bracket
    for s in variants:
        assert sd.verify_certificate(s, res.certificate).certified


def test_no_switching_pattern_destabilises_a_certified_set(variants):
    cert = sd.robust_certificate(variants, 1.3)
    assert isinstance(cert, sd.RobustCertificate) and "each of the 3 loops" in cert.claim
    assert cert.certified and sd.verify_certificate(sd.LoopSet(tuple(variants)), cert).certified
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(400):
        M = np.eye(2)
        for _ in range(6):  # a random loop and a random hold at every sample, the pattern repeated forever
            M = variants[rng.integers(len(variants))].lifted_matrix(rng.uniform(1e-3, 1.3)) @ M
        worst = max(worst, float(np.max(np.abs(np.linalg.eigvals(M)))))
    assert worst < 1


def test_identical_loops_are_the_lifted_certificate(classic):
    assert sd.robust_hold_limit([classic, classic]).delta == pytest.approx(sd.lifted_hold_limit(classic).delta,
                                                                           abs=0.011)


def test_a_loop_outside_the_set_is_not_covered(variants, classic):
    cert = sd.robust_certificate(variants[:2], 1.3)
    assert cert.certified
    faster = _variant(0.1, 0.3)  # periodically unstable at 1.3 s
    assert sd.spectral_radius(faster, 1.3) > 1
    assert not sd.verify_certificate(faster, cert).certified
    assert not sd.verify_certificate(variants[:2], dataclasses.replace(cert, delta=1.9)).certified


def test_drivers_who_differ_on_a_small_ring():
    # one gain, three populations of drivers: a common certificate, never beyond any population's exact limit
    nominal = traffic.RingRoad(n=5, length=100.0)
    K = nominal.h2_controller()
    systems = [traffic.RingRoad(n=5, length=100.0, ovm=random_drivers(5, 0.1, seed=s)).sampled_data(K)
               for s in range(3)]
    res = sd.robust_hold_limit(systems, 0.05)
    assert res.certified and 0 < res.delta <= min(float(sd.periodic_hold_limit(s)) for s in systems)


@pytest.mark.parametrize("make, msg", [
    (lambda c: sd.LoopSet(()), "systems must be a non-empty sequence"),
    (lambda c: sd.LoopSet((c, sd.SampledDataSystem.from_matrices(-np.eye(3), np.zeros((3, 3))))),
     "systems\\[1\\] has 3 states; systems\\[0\\] has 2"),
    (lambda c: sd.robust_certificate("loops", 1.0), "loops must be a LoopSet or a sequence"),
    (lambda c: sd.robust_certificate([c], 1.0, candidates=[np.eye(3)]), r"candidates\[0\] has shape \(3, 3\)"),
])
def test_bad_input(classic, make, msg):
    with pytest.raises(ValueError, match=msg):
        make(classic)
