"""The command line takes options by their whole names only (issue 37: "--hold 1.5" was read as "--holds")."""

import argparse
import json
import math

import pytest

import traffic

from traffic import cli
from traffic.cli import _parser


def _commands(parser: argparse.ArgumentParser, path=()):
    """``(argv prefix, parser)`` of every command and study, nested."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for action in subs:
        for name, sub in action.choices.items():
            yield from _commands(sub, path + (name,))


def test_no_option_is_taken_by_a_prefix_of_its_name():
    checked = 0
    for path, parser in _commands(_parser()):
        longs = {o for a in parser._actions for o in a.option_strings if o.startswith("--")}
        required = [x for a in parser._actions if a.required and a.option_strings for x in (a.option_strings[0], "1")]
        for option in longs:
            prefix = option[:-1]
            if len(prefix) < 4 or prefix in longs:
                continue
            _, extra = parser.parse_known_args(required + [prefix, "1"])
            assert prefix in extra, (path, option)
            checked += 1
    assert checked > 50  # every command's options, not a few


def test_the_audits_case_names_the_unknown_option(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["hold-limit", "--hold", "1.5"])
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert "unrecognized arguments: --hold" in err and "invalid choice" not in err


def _strict(text: str):
    """JSON as a strict reader (JavaScript, jq) takes it: NaN and Infinity are not numbers there."""
    def refuse(token):
        raise AssertionError(f"non-standard JSON constant {token}")
    return json.loads(text, parse_constant=refuse)


SMALL = ["--n", "5", "--length", "100"]


def test_hold_limit_opens_with_its_answer(capsys):
    assert cli.main(["hold-limit", "--no-simulation", *SMALL]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert cli.main(["hold-limit", "--no-simulation", "--json", *SMALL]) == 0
    out = _strict(capsys.readouterr().out)
    assert out["lifted_certified"]
    assert first.startswith(f"The instruction may be held up to {out['lifted']:.2f} s between updates, for every "
                            "pattern of holds (certified by the lifted maps)")
    assert f"held periodically, up to {out['exact_periodic']:.4f} s (exact)" in first


def test_the_random_holds_option_has_one_name(capsys):
    args = ["hold-limit", "--no-simulation", "--no-lifted", "--no-almost-sure", "--json", *SMALL]
    assert cli.main([*args, "--random-holds", "exponential"]) == 0
    new = _strict(capsys.readouterr().out)
    assert cli.main([*args, "--holds", "exponential"]) == 0
    captured = capsys.readouterr()
    assert _strict(captured.out)["mean_square_limit"] == new["mean_square_limit"]
    assert "--random-holds" in captured.err


@pytest.mark.parametrize("argv, message", [
    (["hold-limit", "--random-holds", "uniform", "--spread", "2"], "--spread must be in (0, 1]"),
    (["hold-limit", "--mean-hold", "-1"], "--mean-hold must be > 0"),
    (["hold-limit", "--driver-spread", "2"], "--driver-spread must be in [0, 1)"),
    (["safety", "--hold", "1", "--trajectories", "5"], "--trajectories has no effect on traffic safety"),
    (["simulate", "--hold", "1", "--out", "no_such_folder/x.png"], "does not exist"),
])
def test_bad_values_are_refused_before_any_work(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main([*argv, *SMALL]) == 2
    err = capsys.readouterr().err
    assert message in err and "certifying" not in err and "simulating" not in err


@pytest.mark.parametrize("argv, message", [
    (["study", "drivers", "--horizon", "10"], "--horizon has no effect on study drivers"),
    (["study", "open-road", "--trajectories", "3"], "--trajectories has no effect on study open-road"),
    (["study", "penetration", "--guided", "2"], "--guided has no effect on study penetration"),
])
def test_a_study_refuses_the_options_it_does_not_use(argv, message, capsys, tmp_path):
    out = tmp_path / "out"
    assert cli.main([*argv, "--out", str(out), *SMALL]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_a_bad_study_value_stops_before_the_output_exists(capsys, tmp_path):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stop:
        cli.main(["study", "timing", "--means", "-1", "--out", str(out)])
    assert stop.value.code == 2 and "--means" in capsys.readouterr().err and not out.exists()


def test_ctrl_c_ends_with_a_line_not_a_traceback(capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli._hold_limit, "run", interrupted)
    assert cli.main(["hold-limit"]) == 130
    assert "interrupted" in capsys.readouterr().err


def test_a_checkpoint_is_standard_json_and_reads_back(tmp_path):
    from traffic import sweep
    from traffic.studies import ErrorRow

    path = tmp_path / "rows.jsonl"
    rows = sweep.resume(path, ErrorRow, [0.1, 0.2], lambda r: r.level,
                        lambda k: ErrorRow(k, math.inf if k < 0.15 else math.nan, -math.inf))
    for line in path.read_text().splitlines():
        _strict(line)
    again = sweep.read_rows(path, ErrorRow, lambda r: r.level)
    assert again[0.1].simulated == math.inf and again[0.1].theory == -math.inf and math.isnan(again[0.2].simulated)
    assert [r.level for r in rows] == [0.1, 0.2]


def test_a_long_point_still_gets_progress_lines(capsys, monkeypatch):
    import time

    from traffic import sweep
    from traffic.studies import ErrorRow

    monkeypatch.setattr(sweep, "LINE_EVERY", 0.05)

    def slow(k):
        time.sleep(0.4)
        return ErrorRow(k, 1.0, 2.0)

    with sweep.config(progress=True):
        sweep.resume(None, ErrorRow, [0.1], lambda r: r.level, slow)
    err = capsys.readouterr().err
    assert "ErrorRow: 0/1 points in 0 s, the first still running" in err
    assert err.rstrip().endswith("ErrorRow: 1/1 points in 0 s")


def test_jobs_has_one_meaning_and_default_everywhere():
    from traffic.cli import _parser

    parser = _parser()
    for argv in (["reproduce"], ["study", "timing"], ["study", "designs"]):
        assert parser.parse_args(argv).jobs == 0, argv
    with pytest.raises(SystemExit):
        parser.parse_args(["study", "timing", "--jobs", "-1"])


def test_progress_lines_without_a_terminal_and_quiet_turns_them_off(capsys):
    from traffic import sweep
    from traffic.studies import ErrorRow

    with sweep.config(progress=True):  # what the command line passes: stderr here is not a terminal
        sweep.resume(None, ErrorRow, [0.1, 0.2], lambda r: r.level, lambda k: ErrorRow(k, 1.0, 2.0))
    err = capsys.readouterr().err
    assert "ErrorRow: 2 points to compute" in err and "ErrorRow: 2/2 points in" in err
    with sweep.config():  # the library's default: nothing unless stderr is a terminal (notebooks stay clean)
        sweep.resume(None, ErrorRow, [0.3], lambda r: r.level, lambda k: ErrorRow(k, 1.0, 2.0))
    assert capsys.readouterr().err == ""
    assert cli.main(["hold-limit", "--no-simulation", "--no-lifted", *SMALL]) == 0
    assert "certified in" in capsys.readouterr().err
    assert cli.main(["hold-limit", "--no-simulation", "--no-lifted", "--quiet", *SMALL]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out.startswith("The instruction may be held")


def test_a_large_road_is_announced_with_an_estimate(capsys):
    from traffic.cli._common import warn_size

    warn_size(traffic.RingRoad(60, 1200.0), False)
    assert "note: 60 vehicles (120 states): the certificates take roughly" in capsys.readouterr().err
    warn_size(traffic.RingRoad(), False)  # the default ring: seconds, no note
    assert capsys.readouterr().err == ""


def test_the_default_mean_hold_has_a_finite_cost(capsys):
    # the certified hold as the default mean lay beyond the mean-square limit: the cost always printed "unbounded"
    for family in ("uniform", "exponential"):
        assert cli.main(["hold-limit", "--no-simulation", "--no-lifted", "--no-almost-sure", "--json",
                         "--random-holds", family, *SMALL]) == 0
        out = _strict(capsys.readouterr().out)
        assert out["mean_hold"] == pytest.approx(0.5 * out["mean_square_limit"], rel=1e-12)
        assert out["mean_square_stable"] and out["expected_cost"] is not None and out["expected_cost"] > 0


def test_a_study_opens_with_its_answer(capsys, tmp_path):
    args = ["study", "penetration", "--counts", "1", "2", "--no-staggered", "--no-prop2", "--trajectories", "2",
            "--horizon", "60", "--quiet", "--out", str(tmp_path), *SMALL]
    assert cli.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("Every pattern of holds is certified up to ") and "with 2 guided vehicles" in lines[0]
    assert "nan" not in "\n".join(lines)  # Prop. 2 skipped: "-", not nan
    for spread in ("0", "2"):
        assert cli.main(["study", "timing", "--spreads", spread, "--out", str(tmp_path / "t")]) == 2
        assert "--spreads must be in (0, 1]" in capsys.readouterr().err and not (tmp_path / "t").exists()


def test_a_preset_and_a_model_from_the_command_line(capsys):
    assert cli.main(["hold-limit", "--preset", "sugiyama", "--no-simulation", "--no-lifted", "--json",
                     "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    ring = traffic.presets.preset("sugiyama").road()
    assert (ring.n, ring.length, type(ring.model)) == (22, 230.0, traffic.IDM)
    lim = traffic.hold_limits(ring, ring.h2_controller(), lifted=False)
    assert out["exact_periodic"] == pytest.approx(lim.exact, rel=1e-9)
    assert out["string_stability"] == pytest.approx(ring.string_stability) and out["string_stability"] < 0
    # an option given overrides the preset; a model's parameter reaches the drivers
    assert cli.main(["hold-limit", "--preset", "stern", "--n", "10", "--idm-T", "1.3", "--no-simulation",
                     "--no-lifted", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "ring, n=10, L=260.0 m" in text and "T=1.3" in text and "1/s^2 (a2^2 - a3^2 - 2 a1)" in text
    assert cli.main(["hold-limit", "--model", "fvdm", *SMALL, "--no-simulation", "--no-lifted", "--quiet"]) == 0
    assert "FVDM(kappa=0.41" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--model", "idm", "--alpha", "0.5"], "--alpha is a parameter of the OVM drivers; the drivers are IDM"),
    (["--idm-T", "1.2"], "--idm-T is a parameter of the IDM drivers; the drivers are OVM (add --model idm)"),
    (["--preset", "sugiyama", "--fvdm-kappa", "0.3"], "--fvdm-kappa is a parameter of the FVDM drivers"),
    (["--model", "idm", "--guidance", "velocity"], "IDM (vehicle 1) does not have"),
    (["--model", "idm", "--idm-T", "0"], "IDM.T must be a finite number > 0"),
])
def test_a_model_s_options_are_checked_before_any_work(argv, message, capsys):
    assert cli.main(["hold-limit", "--no-simulation", *argv]) == 2
    assert message in capsys.readouterr().err


def test_the_sensitivity_study_of_other_drivers_sweeps_what_they_have(tmp_path, capsys):
    argv = ["study", "sensitivity", "--model", "idm", "--n", "5", "--length", "60", "--quiet", "--out", str(tmp_path)]
    assert cli.main([*argv, "--parameter", "alpha"]) == 2
    assert "alpha is a parameter of the paper's OVM; the drivers are IDM" in capsys.readouterr().err
    assert cli.main([*argv, "--parameter", "gamma_v", "--values", "0.15", "--trajectories", "2", "--horizon", "60",
                     "--jobs", "1"]) == 0
    assert "string criterion, 1/s^2 (a2^2 - a3^2 - 2 a1)" in capsys.readouterr().out


def test_a_long_stage_says_it_is_still_running_and_how_long_is_left(capsys, monkeypatch):
    import time as _time

    from traffic.cli import _common

    monkeypatch.setattr(_common, "HEARTBEAT_AFTER", 0.05)
    monkeypatch.setattr(_common, "LINE_EVERY", 0.05)
    with _common.stage("working ...", "worked", False, estimate=100.0):
        _time.sleep(0.3)
    err = capsys.readouterr().err
    assert err.startswith("working ...") and "still running" in err and "s left by the estimate" in err
    assert err.rstrip().endswith("s") and "worked in" in err
    with _common.stage("quiet ...", "done", True):
        _time.sleep(0.1)
    assert capsys.readouterr().err == ""
