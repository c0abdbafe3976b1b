"""Every search takes a deadline, and every certificate runs one loop with one set of options.

A spent deadline starts no new step; the answer is then what was proved by
that time, never more. The deadlines are made to expire after a counted number
of checks (not of seconds) so that each test is the same on every machine.
"""

import inspect

import numpy as np
import pytest

import sampledata as sd
import traffic
from sampledata.lmi import _rounds
from sampledata.options import DEFAULTS, CertifyOptions
from sampledata.search import Deadline, scan_and_bisect


@pytest.fixture
def after(monkeypatch):
    """``after(k)``: every Deadline expires at its (k + 1)-th check."""
    def install(k: int) -> None:
        def expired(self) -> bool:
            self._checks = getattr(self, "_checks", 0) + 1
            if self._checks > k:
                self.spent = True
            return self.spent
        monkeypatch.setattr(Deadline, "expired", expired)
    return install


def test_a_spent_deadline_starts_nothing(classic):
    ms = sd.mean_square_hold_limit(classic, "exponential", time_limit=1e-12)
    assert ms.spent and float(ms) == 0.0 and ms.kind is sd.AnswerKind.NONE and ms.probes == ()
    assert "time limit" in ms.summary()
    a_s = sd.almost_sure_hold_limit(classic, "exponential", time_limit=1e-12, estimate=True)
    assert a_s.spent and float(a_s) == 0.0 and a_s.probes == () and np.isnan(a_s.estimated)
    jm = sd.jitter_margin(classic, 0.1, 1.0, time_limit=1e-12)
    assert jm.spent and jm.lifted == 0.0 and jm.probes == () and not jm.upper_proved
    sim = traffic.simulation_hold_limit(traffic.RingRoad(n=8, length=160.0), traffic.RingRoad(
        n=8, length=160.0).h2_controller(), time_limit=1e-12)
    assert sim.spent and sim.delta == 0.0 and sim.probes == () and sim.above == "spent"


def test_the_mean_square_limit_cut_short_is_still_proved(classic, after):
    full = sd.mean_square_hold_limit(classic, "exponential", scan=8, rtol=1e-3)
    assert not full.spent and float(full) > 0
    after(6)  # the scan's first points, then the deadline
    cut = sd.mean_square_hold_limit(classic, "exponential", scan=8, rtol=1e-3)
    assert cut.spent and len(cut.probes) <= 6
    assert float(cut) <= float(full)
    if float(cut) > 0:  # proved by its own enclosure at the value
        assert sd.mean_square_radius(classic, sd.HoldFamily.exponential().at(float(cut))).stable


def test_the_jitter_margin_cut_short_is_never_above_the_full_one(classic, after):
    full = sd.jitter_margin(classic, 0.1, 1.0)
    after(40)
    cut = sd.jitter_margin(classic, 0.1, 1.0)
    assert cut.spent
    assert cut.lifted <= full.lifted
    # a stopped refinement of the proved supremum is a larger (sound) bound: a smaller margin
    assert cut.frequency <= full.frequency + 1e-12


def test_scan_and_bisect_against_a_known_threshold():
    lo, hi = scan_and_bisect(lambda a: a < 0.3, 1.0, 10, 1e-6)
    assert lo < 0.3 <= hi and hi - lo <= 1e-6 * hi
    assert scan_and_bisect(lambda a: True, 1.0, 10, 1e-6) == (1.0, None)
    lo, hi = scan_and_bisect(lambda a: a < 0.3, 1.0, 10, 1e-6, Deadline(1e-12))
    assert (lo, hi) == (0.0, 0.1)  # nothing evaluated: the first scan point is the top


def test_the_certify_loop_counts_rounds_and_stops_as_told():
    class Result:
        def __init__(self, certified):
            self.certified = certified

    seen = []

    def propose(hs):
        seen.append(list(hs))
        return len(hs)

    def check(proposal, hs):
        return Result(proposal >= 5), max(hs) + 1.0  # the failing hold: beyond the grid

    got = _rounds.refine_rounds(propose, check, [0.0, 1.0], 8, _rounds.add_failing_hold)
    assert got.certified and [len(h) for h in seen] == [2, 3, 4, 5]
    seen.clear()
    assert not _rounds.refine_rounds(propose, check, [0.0, 1.0], 2, _rounds.add_failing_hold).certified
    assert len(seen) == 2  # rounds counts proposals
    seen.clear()
    stopped = _rounds.refine_rounds(lambda hs: _rounds.Stop("infeasible"), check, [0.0], 8, _rounds.add_failing_hold)
    assert stopped == "infeasible"
    # no progress (the failing hold is already on the grid) ends the rounds
    assert not _rounds.refine_rounds(propose, lambda p, hs: (Result(False), hs[0]), [0.0, 1.0], 8,
                                     _rounds.add_failing_hold).certified
    assert _rounds.finer_grid([0.0, 1.0, 2.0], None) == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert len(_rounds.doubled_grid([0.0, 1.0, 2.0], None)) == 6


def test_one_options_object_holds_every_default():
    for func in (sd.lifted_certificate, sd.lifted_hold_limit, sd.robust_certificate, sd.robust_hold_limit):
        params = inspect.signature(func).parameters
        for name in ("grid_size", "rounds", "budget", "solver", "margin"):
            assert params[name].default == getattr(DEFAULTS, name), (func.__name__, name)
    assert inspect.signature(sd.staggered_certificate).parameters["grid_size"].default == 6
    assert CertifyOptions(budget=8000).replace(rounds=2) == CertifyOptions(rounds=2, budget=8000)
    for bad, name in ((dict(grid_size=1), "grid_size"), (dict(rounds=0), "rounds"), (dict(budget=True), "budget"),
                      (dict(margin=0.0), "margin"), (dict(time_limit=-1.0), "time_limit")):
        with pytest.raises(sd.InvalidValueError, match=name):
            CertifyOptions(**bad)
    with pytest.raises(sd.InvalidValueError, match="rounds"):
        sd.lifted_certificate(sd.SampledDataSystem.from_matrices([[0.0]], [[-1.0]]), 0.5, rounds=0)


def test_roads_say_what_they_are():
    ring, road = traffic.RingRoad(n=8, length=160.0), traffic.OpenRoad(n=6)
    assert ring.closed and not road.closed
    assert ring.length == 160.0 and road.length == pytest.approx(6 * road.equilibrium[0])
    assert road.rotation() is None
    moved = ring.replace(guided=(1, 5))
    assert isinstance(moved, traffic.RingRoad) and moved.guided == (1, 5) and moved.length == ring.length
    assert ring.replace(guided=(1, 5)).rotation() is not None  # evenly spaced alike drivers: a symmetry
    other = road.replace(guided=2)
    assert isinstance(other, traffic.OpenRoad) and other.guided == (2,) and other.equilibrium == road.equilibrium


def test_a_ring_study_on_the_open_road_is_a_clear_error(tmp_path, capsys):
    from traffic.cli import main

    assert main(["study", "sensitivity", "--road", "open", "--out", str(tmp_path)]) == 2
    assert "--road ring" in capsys.readouterr().err


def test_progress_lines_come_only_when_asked_and_only_after_the_first_seconds(capsys):
    from sampledata.search import Progress

    Progress(False, "off", after=0.0, every=0.0).update("x")
    quiet = Progress(True, "early", after=60.0).update("x")
    assert quiet is None and capsys.readouterr().err == ""
    on = Progress(True, "a search", 10.0, after=0.0, every=0.0)
    on.update("3 probes")
    err = capsys.readouterr().err
    assert "a search: 3 probes" in err and "s left" in err


def test_the_random_timing_searches_have_a_default_time_limit():
    import inspect

    for f in (sd.mean_square_hold_limit, sd.almost_sure_hold_limit):
        default = inspect.signature(f).parameters["time_limit"].default
        assert default is not None and default > 0
        assert inspect.signature(f).parameters["progress"].default is False
