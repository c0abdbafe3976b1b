"""The table of certificate forms: every form's specification, its own re-check, and a form added from outside."""

import dataclasses
import itertools
import pathlib
import pickle
import runpy

import control
import numpy as np
import pytest

import sampledata as sd
from sampledata.lmi.delay import delay_certificate
from sampledata.scaling import normalise

from test_digital import PI, PLANT

EXAMPLE = pathlib.Path(__file__).parents[1] / "examples" / "finite_holds.py"


@pytest.fixture(scope="module")
def certificates(classic):
    """One certified certificate of every form, with its loop."""
    two = control.ss([[0, 1], [0, -0.1]], np.eye(2), np.eye(2), 0)
    pair = sd.StaggeredLoop(sd.SampledDataSystem(two, [[1.0, 0.5], [0.2, 1.0]]))
    paced = sd.MultirateLoop(pair.system, periods=[0.4, 0.1], step=0.1)
    slower = sd.SampledDataSystem(control.ss([[0, 1], [0, -0.2]], [[0], [0.1]], np.eye(2), 0), [[3.75, 11.5]])
    norm = normalise(classic)
    interval = norm.restore(delay_certificate(norm.system, norm.time(0.7), norm.time(0.3), "CLARABEL", 1e-9,
                                              forms=(sd.Form.INTERVAL_DELAY,)), 0.7, 0.3)
    certs = {
        "PROP2": (classic, sd.lk_certificate(classic, 1.5)),
        "SAWTOOTH_DELAY": (classic, sd.lk_certificate(classic, 0.7, reaction_delay=0.3)),
        "INTERVAL_DELAY": (classic, interval),
        "HINF": (classic, sd.hinf_certificate(classic, 1.0, 50.0)),
        "LIFTED": (classic, sd.lifted_certificate(classic, 1.72)),
        "LIFTED_DELAY": (classic, sd.lifted_certificate(classic, 1.2, reaction_delay=0.3)),
        "LIFTED_DIGITAL": (sd.DigitalLoop(PLANT, PI), sd.lifted_certificate(sd.DigitalLoop(PLANT, PI), 0.12)),
        "LIFTED_JITTER": (classic, sd.lifted_certificate(classic, 1.0, reaction_delay=sd.Delay.range(0.1, 0.3))),
        "STAGGERED": (pair, sd.staggered_certificate(pair, 0.6, shortest=0.3)),
        "LIFTED_ROBUST": (sd.LoopSet((classic, slower)), sd.robust_certificate([classic, slower], 1.5)),
        "MULTIRATE": (paced, sd.multirate_certificate(paced, 1.0)),
    }
    return certs


def test_every_form_says_what_it_is_and_what_computes_it():
    names = {form.name for form in sd.Form}
    assert {"PROP2", "SAWTOOTH_DELAY", "INTERVAL_DELAY", "HINF", "LIFTED", "LIFTED_DIGITAL",
            "LIFTED_DELAY", "LIFTED_JITTER", "STAGGERED", "LIFTED_ROBUST", "MULTIRATE"} <= names
    for form in sd.Form:
        assert sd.Form[form.name] is form and getattr(sd.Form, form.name) is form and form in sd.Form
        assert form.claim.startswith(form.title) and "delta" in form.claim and form.applies_to
        assert "P" in form.rate_powers
        if not form.search.startswith("none"):
            assert callable(getattr(sd, form.certificate)) and callable(getattr(sd, form.search))
        assert pickle.loads(pickle.dumps(form)) is form  # a certificate sent to a worker keeps its form


def test_an_unknown_form_or_matrix_is_an_error_never_dropped(classic):
    with pytest.raises(sd.UnknownFormError, match="no certificate form 'NOPE'"):
        sd.Form["NOPE"]
    with pytest.raises(KeyError):
        sd.Form["NOPE"]
    with pytest.raises(AttributeError, match="NOPE"):
        sd.Form.NOPE  # noqa: B018
    with pytest.raises(sd.InvalidValueError, match="registered already"):
        sd.Form.register(dataclasses.replace(sd.Form.PROP2))
    norm = normalise(classic)
    cert = sd.lk_certificate(classic, 1.0)
    with pytest.raises(sd.InvalidValueError, match=r"no rate power for the matrices \['W'\]"):
        norm.restore(dataclasses.replace(cert, matrices={**cert.matrices, "W": np.eye(2)}), 1.0)
    with pytest.raises(sd.InvalidValueError, match="without a form"):
        norm.restore(dataclasses.replace(cert, form=None), 1.0)
    with pytest.raises(sd.InvalidValueError, match="upper-case identifier"):
        sd.Form("bad name", "x", {}, "", "", "", lambda *a: None, normalise)


@pytest.mark.parametrize("name", ["PROP2", "SAWTOOTH_DELAY", "INTERVAL_DELAY", "HINF", "LIFTED", "LIFTED_DELAY",
                                  "LIFTED_DIGITAL", "LIFTED_JITTER", "STAGGERED", "LIFTED_ROBUST", "MULTIRATE"])
def test_each_form_rechecks_its_own_certificates_and_refuses_tampered_ones(certificates, name):
    loop, cert = certificates[name]
    assert cert.certified and cert.form is sd.Form[name]
    again = sd.verify_certificate(loop, cert)
    assert again.certified and again.margin == pytest.approx(cert.margin, rel=1e-6)
    # P negated: no form may accept it
    tampered = dataclasses.replace(cert, matrices={**cert.matrices, "P": -cert.matrices["P"]})
    assert not sd.verify_certificate(loop, tampered).certified
    # nothing to check
    assert sd.verify_certificate(loop, dataclasses.replace(cert, matrices={})).status is sd.Status.NOT_VERIFIED


def test_a_certificate_is_not_a_certificate_of_another_loop(classic, certificates):
    _, cert = certificates["LIFTED"]
    faster = sd.SampledDataSystem(control.ss(classic.A, [[0], [0.1]], np.eye(2), 0), [[3 * 3.75, 3 * 11.5]])
    assert not sd.verify_certificate(faster, cert).certified
    with pytest.raises(sd.InvalidValueError, match="needs static feedback"):
        sd.verify_certificate(sd.DigitalLoop(PLANT, PI), cert)
    with pytest.raises(sd.InvalidValueError, match=r"cert.matrices\['P'\] has shape \(2, 2\)"):
        sd.verify_certificate(sd.SampledDataSystem.from_matrices(-np.eye(3), np.zeros((3, 3))), cert)
    with pytest.raises(sd.InvalidValueError, match="cert must be a Certificate"):
        sd.verify_certificate(classic, "P")


def test_a_form_added_from_outside_touches_nothing_else(classic):
    # examples/finite_holds.py: its module registers the form; restore, verify_certificate and summaries read it
    try:
        example = runpy.run_path(str(EXAMPLE))
        form = sd.Form.FINITE_HOLDS
        out = example["main"]()
        cert, too_long = out["cert"], out["too_long"]
        assert cert.certified and cert.form is form and "1.6" in cert.claim and not too_long.certified
        # the oracle: no product of the certified holds' maps grows (every sequence of them is stable)
        maps = [classic.lifted_matrix(h) for h in cert.grid]
        for k in (1, 2, 3, 4):
            for word in itertools.product(maps, repeat=k):
                assert max(abs(np.linalg.eigvals(np.linalg.multi_dot(word) if k > 1 else word[0]))) < 1
        # unit-free like every form: the same certificate in milliseconds
        ms = sd.SampledDataSystem.from_matrices(classic.A / 1e3, classic.A1 / 1e3)
        assert example["finite_holds_certificate"](ms, [500.0, 1600.0]).certified
    finally:
        sd.Form._table.pop("FINITE_HOLDS", None)
