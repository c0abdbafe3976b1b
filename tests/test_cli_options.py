"""The command line takes options by their whole names only (issue 37: "--hold 1.5" was read as "--holds")."""

import argparse

import pytest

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
